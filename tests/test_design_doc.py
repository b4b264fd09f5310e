"""docs/design.md is the project's design document: it lists every module of the package
with its length and purpose, and every reference to the design document points to it."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "design.md"
# | `suspopt/x.py` | <lines> | <purpose> |
ROW = r"^\| `(suspopt/[\w/]+\.py)` \| \d+ \| \S"


def test_every_module_is_listed_with_its_purpose():
    listed = set(re.findall(ROW, DOC.read_text(), re.MULTILINE))
    modules = {p.relative_to(ROOT).as_posix() for p in (ROOT / "suspopt").rglob("*.py")}
    assert modules - listed == set(), "modules missing from docs/design.md"
    assert listed - modules == set(), "docs/design.md lists modules that do not exist"


def test_references_point_to_the_document_in_the_repository():
    stale = []
    for path in [ROOT / "README.md", *(ROOT / "suspopt").rglob("*.py")]:
        for i, line in enumerate(path.read_text().splitlines(), start=1):
            if "DESIGN.md" in line:
                stale.append(f"{path.relative_to(ROOT)}:{i}")
    assert stale == [], "refer to docs/design.md"


def test_listed_lengths_are_close_to_the_modules():
    # within 20 % or 40 lines: the table stays a true picture without an edit per commit
    rows = re.findall(r"^\| `(suspopt/[\w/]+\.py)` \| (\d+) \|", DOC.read_text(), re.MULTILINE)
    off = {}
    for path, listed in rows:
        n = len((ROOT / path).read_text().splitlines())
        if abs(n - int(listed)) > max(40, 0.2 * n):
            off[path] = (int(listed), n)
    assert off == {}, "docs/design.md lists (lines, actual) far from the module's length"

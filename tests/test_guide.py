"""Every code block of the user guide (docs/guide/*.md) runs, and prints what the page says.

One convention for the whole guide: the ```python blocks of a page run in order, in one
namespace per page, in a fresh working directory, with matplotlib on the Agg backend. A
```text block that follows a ```python block with only blank lines between them is the
output that block prints, compared line by line (trailing spaces ignored); the pages print
rounded numbers, so the comparison does not hang on the last bits of rounding. Every MyST
cross-reference of a page ({func}`suspopt...`, {class}`...`) names an object that imports,
and every study a page links to (``studies/<name>.py``) exists.
"""

import contextlib
import importlib
import io
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
GUIDE = ROOT / "docs" / "guide"
PAGES = sorted(GUIDE.glob("*.md"))

#: The pages the user guide promises (one per task users come for).
EXPECTED_PAGES = {
    "describe-a-vehicle",
    "roads",
    "frequency-analysis",
    "ride-comfort",
    "dampers-and-hysteresis",
    "passive-design",
    "semi-active-control",
    "dask-sweeps",
    "fmu-export",
    "controller-export",
}

FENCE = re.compile(r"^```([\w-]*)[^\n]*\n(.*?)^```[ \t]*$", re.S | re.M)
ROLE = re.compile(r"\{(func|class|meth|attr|mod|data|obj|exc)\}`(?:[^`<]*<)?~?([\w.]+)>?`")
STUDY = re.compile(r"studies/(\w+)\.py")


def blocks(text: str) -> list[tuple[str, str | None]]:
    """The page's python blocks in order, each with the text block that is its output."""
    fences = [(m.group(1), m.group(2), m.start(), m.end()) for m in FENCE.finditer(text)]
    out = []
    for i, (lang, body, _, end) in enumerate(fences):
        if lang != "python":
            continue
        expected = None
        if i + 1 < len(fences):
            nlang, nbody, nstart, _ = fences[i + 1]
            if nlang == "text" and not text[end:nstart].strip():
                expected = nbody
        out.append((body, expected))
    return out


def resolve(target: str):
    """Import the longest module prefix of a dotted name and walk the rest as attributes."""
    parts = target.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for name in parts[cut:]:
            obj = getattr(obj, name)
        return obj
    raise ImportError(target)


def lines(s: str) -> list[str]:
    return [ln.rstrip() for ln in s.strip("\n").splitlines()]


def test_the_guide_has_its_pages():
    assert {p.stem for p in PAGES} == EXPECTED_PAGES


def test_the_block_parser_pairs_outputs_with_their_code():
    """The parser itself, on a page written here: only an adjacent text block is output."""
    page = (
        "intro\n\n```python\nprint(1)\n```\n\n```text\n1\n```\n\nprose\n\n"
        "```python\nx = 2\n```\n\nsome words\n\n```text\nnot an output\n```\n"
        "```sh\nls\n```\n"
    )
    assert blocks(page) == [("print(1)\n", "1\n"), ("x = 2\n", None)]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.stem)
def test_page_code_runs_and_prints_what_the_page_says(page, tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    code = blocks(page.read_text(encoding="utf-8"))
    assert code, f"{page.name} has no python block"
    assert any(expected is not None for _, expected in code), f"{page.name} shows no output"
    namespace: dict = {"__name__": f"guide_{page.stem.replace('-', '_')}"}
    for k, (body, expected) in enumerate(code, 1):
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            exec(compile(body, f"{page.name}[block {k}]", "exec"), namespace)
        if expected is not None:
            assert lines(buf.getvalue()) == lines(expected), f"{page.name}, block {k}"


@pytest.mark.parametrize("page", [*PAGES, ROOT / "docs" / "equations.md"], ids=lambda p: p.stem)
def test_cross_references_resolve_and_studies_exist(page):
    text = page.read_text(encoding="utf-8")
    targets = {m.group(2) for m in ROLE.finditer(text)}
    assert targets, f"{page.name} links to no API"
    for target in sorted(targets):
        assert target.startswith("suspopt"), target
        resolve(target)  # raises on a name that does not exist
    for name in set(STUDY.findall(text)):
        assert (ROOT / "studies" / f"{name}.py").is_file(), name

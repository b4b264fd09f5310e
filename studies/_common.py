"""What every study does at the end: save its figure, data tables and metadata, say where.

Not a study itself (the test suite runs every ``studies/*.py`` not starting with ``_``).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import suspopt


def save(
    out: Path,
    *,
    figures: Mapping[str, object] = {},
    tables: Mapping[str, Sequence[dict]] = {},
    metadata: Mapping[str, object] | None = None,
    dpi: int = 110,
) -> list[Path]:
    """Save a study's results into ``out``; print and return every path written.

    ``figures``: name -> matplotlib Figure; ``tables``: name -> rows of dicts, written as
    CSV with the keys as header; ``metadata.json`` gets the suspopt version added.
    """
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in figures.items():
        fig.savefig(out / name, dpi=dpi)
        written.append(out / name)
    for name, rows in tables.items():
        rows = list(rows)
        with open(out / name, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        written.append(out / name)
    meta = {"suspopt_version": suspopt.__version__, **(metadata or {})}
    (out / "metadata.json").write_text(json.dumps(meta, indent=2, default=float))
    written.append(out / "metadata.json")
    for path in written:
        print(f"wrote {path}")
    return written

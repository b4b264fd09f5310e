"""``suspopt identify``: the Bouc-Wen law fitted to a measured record (CSV)."""

from __future__ import annotations

import argparse
import csv
import io
import math
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np

from .. import __version__
from .._resources import memory_limit
from .config.files import read_text
from .config.schema import SEED, CLIError, Key, Text
from .flags import add_flags, flag_values, given, subparser
from .io import Outputs, finite_json, progress, say

__all__ = ["IDENTIFY_FLAGS", "add", "run"]


#: The flags of ``suspopt identify`` that take a value.
IDENTIFY_FLAGS: Mapping[str, Key] = MappingProxyType(
    {
        "--q-column": Key(Text(), "q", "displacement column [m]"),
        "--F-column": Key(Text(), "F", "force column [N]"),
        "--t-column": Key(Text(), "t", "time column [s], optional unless --linear"),
        "--seed": Key(SEED, 0, "seed of the global stage"),
    }
)
#: The value names of the flags in --help.
_METAVARS = {"--q-column": "NAME", "--F-column": "NAME", "--t-column": "NAME", "--seed": "N"}


def add(sub) -> None:
    """Register ``suspopt identify``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's sub-commands (``parser.add_subparsers()``); the new parser
        (``DATA.csv``, the flags of :data:`IDENTIFY_FLAGS`, ``--linear``, ``--json`` and the
        global options) gets ``run`` as its default, so ``args.run(args)`` runs it.
    """
    p = subparser(
        sub,
        "identify",
        help="fit the Bouc-Wen law to a measured force-displacement record (CSV)",
        description="Identify Bouc-Wen parameters (global search + exact-gradient refinement).",
    )
    p.add_argument("data", type=Path, metavar="DATA.csv", help="CSV (UTF-8) with a header row")
    add_flags(p, IDENTIFY_FLAGS, _METAVARS)
    p.add_argument("--linear", action="store_true", help="also fit c0 and k0 (needs t)")
    p.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the result")
    p.set_defaults(run=run)


_IDENTIFY_UNITS = {"--q-column": "m", "--F-column": "N", "--t-column": "s"}


def _read_columns(path: Path, wanted: Mapping[str, str], optional: set[str]):
    """The columns ``wanted`` (flag -> name) of a CSV, as float arrays (checked)."""
    limit = int(min(256 * 2**20, memory_limit() / 16))
    text = read_text(path, "data file", limit)
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise CLIError(f"{path}: not a CSV file ({exc}).") from None
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if len(rows) < 2:
        raise CLIError(f"{path}: needs a header row and data rows.")
    header = [h.strip() for h in rows[0]]
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise CLIError(f"{path}: line 1: column {dup[0]!r} appears twice in the header.")
    idx = {}
    for flag, name in wanted.items():
        if name not in header:
            if flag in optional:
                continue
            raise CLIError(f"{path}: no column {name!r} ({flag}); columns: {', '.join(header)}.")
        idx[flag] = header.index(name)
    cols = {flag: np.empty(len(rows) - 1) for flag in idx}
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise CLIError(f"{path}: line {i} has {len(row)} fields, the header {len(header)}.")
        for flag, j in idx.items():
            try:
                v = float(row[j])
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                raise CLIError(
                    f"{path}: line {i}, column {header[j]!r} ({flag}) = {row[j].strip()!r}: "
                    f"must be a finite number [{_IDENTIFY_UNITS[flag]}]."
                )
            cols[flag][i - 2] = v
    return cols, header


def run(args: argparse.Namespace) -> int:
    """Fit the record and print (and write) the fit; the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments: ``data`` (Path of the CSV record); ``q_column``,
        ``F_column``, ``t_column`` and ``seed`` (the texts of the flags of
        :data:`IDENTIFY_FLAGS`, None when not given: columns ``q``, ``F``, ``t``,
        seed 0); ``linear`` (bool, also fit c0 and k0, which needs the time column);
        ``json`` (Path of the JSON file to write as well, or None); ``quiet`` (bool,
        no progress bar).

    Returns
    -------
    int
        0: the parameters with their standard errors and the NRMSE printed (and
        written).

    Raises
    ------
    CLIError
        A bad flag value, a data file that cannot be read or is not a CSV with the
        columns asked for and finite numbers, a record the fit refuses (too short, no
        motion), or a ``--json`` that cannot be written or names the data file.
    SuspoptError
        The fit's solver failed.
    WriteError
        The JSON file could not be written once the checks had passed.
    """
    from ..hysteresis import identify_bouc_wen
    from ..hysteresis.identify import UNITS as BOUC_WEN_UNITS

    f = flag_values(args, IDENTIFY_FLAGS)
    wanted = {k: f[k] for k in ("--q-column", "--F-column", "--t-column")}
    optional = set() if args.linear or given(args, "--t-column") else {"--t-column"}
    cols, header = _read_columns(args.data, wanted, optional=optional)
    t = cols.get("--t-column")
    with Outputs() as out:
        path = None
        if args.json is not None:
            path = out.file(args.json, "--json", inputs=[args.data])
        try:
            with progress(args.quiet, "identify", unit="evaluations") as bar:
                fit = identify_bouc_wen(
                    cols["--q-column"],
                    cols["--F-column"],
                    t,
                    fit_linear=args.linear,
                    seed=f["--seed"],
                    progress=bar,
                )
        except (TypeError, ValueError) as exc:  # the record: too short, not a cycle ...
            raise CLIError(f"{args.data}: {exc}") from None
        say(f"Bouc-Wen fit of {args.data} ({fit.method}, alpha fixed at 1):")
        for k, v in fit.params.items():
            unit = BOUC_WEN_UNITS[k]
            se = f" ± {fit.stderr[k]:.3g}" if k in fit.stderr else " (fixed)"
            say(f"  {k:>5} = {v:.6g}{se} [{unit}]")
        say(f"  NRMSE of the fit: {fit.nrmse:.4f}")
        if path is not None:
            out.json(
                path,
                finite_json(
                    {
                        "suspopt_version": __version__,
                        "data": str(args.data),
                        "params": dict(fit.params),
                        "stderr": dict(fit.stderr),
                        "fitted": list(fit.fitted),
                        "nrmse": fit.nrmse,
                        "z0": fit.z0,
                        "message": fit.message,
                    }
                ),
            )
        out.commit()
    return 0

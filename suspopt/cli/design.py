"""``suspopt design``: optimal passive parameters (and a Pareto front) from a design file.

The file is read by :mod:`suspopt.cli.config.design`; this module runs
:func:`suspopt.design.optimize` and :func:`suspopt.design.pareto` and owns the files
of :data:`DESIGN_FILES` in its ``--out`` folder.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from .. import __version__
from .config.design import design_spec
from .config.files import read_toml
from .config.schema import CLIError
from .flags import subparser
from .io import Outputs, finite_json, progress, say

__all__ = ["DESIGN_FILES", "add", "run"]

#: The files ``suspopt design`` owns in its folder.
DESIGN_FILES = ("design.json", "pareto.csv", "pareto.png")


def add(sub) -> None:
    """Register ``suspopt design``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's sub-commands (``parser.add_subparsers()``); the new parser
        (``CONFIG.toml``, ``--out`` and the global options) gets ``run`` as its default, so
        ``args.run(args)`` runs it.
    """
    p = subparser(
        sub,
        "design",
        help="optimal passive suspension parameters (and a Pareto front) from a TOML file",
        description=(
            "Optimise passive suspension parameters on a random road (exact-gradient IPOPT, "
            "multi-start). The file has [vehicle] (a vehicle file's keys, any model with linear "
            "damper laws), "
            "[road] (class, speed_mps, level), [design] (minimize, over = {name = [lower, "
            "upper]}, subject_to = {quantity = limit or ['>=', limit]}, n_starts, seed, "
            "method, stop_after_same) and optionally [pareto] (objectives = [f1, f2], "
            "n_points); see examples/design.toml."
        ),
        epilog=(
            "DIR holds design.json and, with [pareto], pareto.csv and pareto.png; a run "
            "without [pareto] removes an earlier run's pareto.csv and pareto.png from DIR "
            "(and nothing else). A run that fails writes nothing."
        ),
    )
    p.add_argument("config", type=Path, metavar="CONFIG.toml", help="design file")
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out/design"),
        metavar="DIR",
        help="folder for design.json (and pareto.csv, pareto.png) (default out/design)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Optimise (and draw the front); the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments: ``config`` (Path of the design file), ``out`` (Path,
        the output folder, default ``out/design``) and ``quiet`` (bool, no progress
        bars).

    Returns
    -------
    int
        0: the optimum printed and ``design.json`` written (with ``[pareto]`` also
        ``pareto.csv`` and ``pareto.png``).

    Raises
    ------
    CLIError
        A bad design file or an output folder that cannot be written.
    SuspoptError
        The optimiser failed.
    WriteError
        A file could not be written once the checks had passed.
    """
    from .. import design

    doc = read_toml(args.config, "design file")
    spec = design_spec(doc, source=str(args.config), base=args.config.parent)
    model = spec["model"]
    with Outputs() as out:
        folder = out.folder(args.out, "--out", DESIGN_FILES)
        try:
            with progress(
                args.quiet, "design: starts", total=spec["config"].n_starts, unit="starts"
            ) as bar:
                res = design.optimize(
                    model,
                    spec["over"],
                    spec["minimize"],
                    spec["subject_to"],
                    spec["road"],
                    config=spec["config"],
                    progress=bar,
                )
        except (TypeError, ValueError) as exc:  # pragma: no cover - checked above
            raise CLIError(f"{args.config}: {exc}") from None
        say(
            f"{model.name}: minimise {res.objective_name} on class "
            f"{res.road.road_class} at {res.road.speed_mps:g} m/s ({res.status}, "
            f"{res.iterations} iterations)"
        )
        for k, v in res.params.items():
            say(f"  {k} = {v:.6g} [{model.param_info[k].unit}]")
        say(f"  {res.objective_name} = {res.objective:.6g}")
        for c in res.constraints:
            note = f"  (active, multiplier {c.multiplier:.4g})" if c.active else ""
            say(f"  {c.name} = {c.value:.6g} {c.op} {c.limit:g} [{c.unit}]{note}")
        data = {
            "suspopt_version": __version__,
            "design_file": str(args.config),
            "model": model.name,
            "model_params": dict(model.params),
            **res.as_dict(),
        }
        front = None
        if spec["pareto"] is not None:
            try:
                with progress(
                    args.quiet, "pareto: points", total=spec["pareto"]["n_points"], unit="points"
                ) as bar:
                    front = design.pareto(
                        model,
                        spec["over"],
                        spec["pareto"]["objectives"],
                        spec["subject_to"],
                        spec["road"],
                        n_points=spec["pareto"]["n_points"],
                        config=spec["config"],
                        progress=bar,
                    )
            except (TypeError, ValueError) as exc:  # pragma: no cover - checked above
                raise CLIError(f"{args.config}: [pareto] {exc}") from None
        out.json(folder / "design.json", finite_json(data))
        if front is not None:
            rows = front.rows()
            cols = {k: np.array([r[k] for r in rows], dtype=float) for k in rows[0]}
            out.csv(folder / "pareto.csv", [cols])
            from ..plotting import plot_pareto, subplots

            fig, (ax,) = subplots()
            plot_pareto(front, ax=ax, annotate=next(iter(spec["over"])))
            out.figure(folder / "pareto.png", fig, dpi=110)
        out.commit()
    return 0

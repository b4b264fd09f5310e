"""``suspopt demo``: the quarter-car overview (Bode chart, step response, summary).

Owns the demo's files (:data:`DEMO_FILES`) in its ``--out`` folder; the vehicle comes
from :mod:`suspopt.cli.config.vehicle`, the step response from
:func:`suspopt.cli.simulate.step_response`, the figures from :mod:`suspopt.plotting`.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict
from pathlib import Path

import numpy as np

from .. import __version__
from ..linear import invariant_points
from .config.vehicle import read_vehicle_file
from .flags import subparser
from .io import Outputs, finite_json
from .simulate import n_intervals, step_response

__all__ = ["DEMO_FACTORS", "DEMO_FILES", "add", "run"]

#: Damping factors of the demo's Bode chart (times the car's damping).
DEMO_FACTORS = (0.25, 0.5, 1.0, 2.0, 4.0)
#: The files the demo owns in its folder.
DEMO_FILES = ("bode.png", "bode.csv", "step.png", "summary.json")


def add(sub) -> None:
    """Register ``suspopt demo``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's sub-commands (``parser.add_subparsers()``); the new parser
        (``--out``, ``--vehicle`` and the global options) gets ``run`` as its default, so
        ``args.run(args)`` runs it.
    """
    p = subparser(
        sub,
        "demo",
        help="quarter-car overview: Bode chart, step response, summary",
        description="Write bode.png, bode.csv, step.png and summary.json for a quarter car.",
        epilog="The folder's bode.png, bode.csv, step.png and summary.json are replaced "
        "together at the end of the run; other files are left alone.",
    )
    p.add_argument(
        "--out", type=Path, default=Path("out/demo"), help="output folder (default: out/demo)"
    )
    p.add_argument(
        "--vehicle",
        type=Path,
        default=None,
        metavar="FILE.toml",
        help="vehicle file overriding the default quarter car",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Write the demo's files; the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments: ``out`` (Path, the output folder, default ``out/demo``)
        and ``vehicle`` (Path of a vehicle file, or None for the default quarter car).

    Returns
    -------
    int
        0: ``bode.png``, ``bode.csv``, ``step.png`` and ``summary.json`` written.

    Raises
    ------
    CLIError
        A bad vehicle file or an output folder that cannot be written.
    WriteError
        A file could not be written once the checks had passed.
    """
    checked = read_vehicle_file(args.vehicle)
    with Outputs() as out:
        folder = out.folder(args.out, "--out", DEMO_FILES)
        from .. import plotting  # matplotlib only for the subcommands that draw

        spec = checked.build()
        car = spec.model
        f_hz = np.logspace(-1, 2, 400)
        outputs = ("body_acc", "susp_defl")

        # (a) Bode chart and its data
        try:
            points = invariant_points(car)
            points_note = None
        except ValueError as exc:  # e.g. ct > 0: the points do not exist
            points, points_note = [], str(exc)
        fig, axes = plotting.subplots(2, 1, sharex=True, figsize=(7.5, 8.0))
        columns: dict[str, np.ndarray] = {"f_hz": f_hz}
        cmap = ["#1b9e77", "#d95f02", "#000000", "#7570b3", "#e7298a"]
        for i, factor in enumerate(DEMO_FACTORS):
            params = spec.scaled_damping(factor)
            ss = spec.linearised(params)
            tag = ";".join(f"{k}={v:g}" for k, v in params.items())  # no comma: CSV header
            text = ", ".join(f"{k} = {v:g} {car.param_info[k].unit}" for k, v in params.items())
            label = f"{factor:g} × damping ({text})" if params else None
            for ax, output in zip(axes, outputs, strict=True):
                columns[f"{output}/zr@{tag}"] = np.abs(ss.freqresp(f_hz, input="zr", output=output))
                plotting.plot_bode(
                    ss,
                    f_hz,
                    input="zr",
                    output=output,
                    ax=ax,
                    label=label,
                    color=cmap[i % len(cmap)],
                    linewidth=2.0 if factor == 1 else 1.2,
                )
        plotting.plot_invariant_points(points, ax_by_output=dict(zip(outputs, axes, strict=True)))
        axes[0].set_xlabel("")
        axes[0].set_title(f"Quarter car road transmissibility ({spec.damper_type} damper)")
        for ax in axes:
            ax.legend(fontsize=8, loc="lower left")
        out.figure(folder / "bode.png", fig, dpi=120)
        out.csv(folder / "bode.csv", [columns])

        # (b) step response
        t = np.arange(n_intervals(5.0, 1e-3) + 1) * 1e-3
        traj = step_response(spec, t, 0.01, 1.0)
        fig, axes = plotting.subplots(2, 1, sharex=True, figsize=(7.5, 6.5))
        plotting.plot_trajectory(traj, ["zr"], ax=axes[0], color="0.5", linestyle="--")
        plotting.plot_trajectory(traj, ["body_pos", "wheel_pos", "susp_defl"], ax=axes[0])
        plotting.plot_trajectory(traj, ["body_acc"], ax=axes[1], color="C3")
        axes[0].set_xlabel("")
        axes[0].set_title("Response to a 10 mm road step at t = 1 s")
        for ax in axes:
            ax.legend(fontsize=8, loc="upper right")
        out.figure(folder / "step.png", fig, dpi=120)

        # (c) summary
        undamped = {**spec.scaled_damping(0.0), "ct": 0.0}
        summary = {
            "suspopt_version": __version__,
            "vehicle": spec.source,
            "model": car.name,
            "params": dict(car.params),
            "param_units": {k: info.unit for k, info in car.param_info.items()},
            "damper": spec.damper_summary(),
            **spec.modes(),
            "undamped_natural_frequencies_hz": spec.modes(undamped)["natural_frequencies_hz"],
            "invariant_points": [asdict(pt) for pt in points],
            "invariant_points_note": points_note,
            "bode_damping_factors": list(DEMO_FACTORS),
            "step": {
                "height_m": 0.01,
                "at_s": 1.0,
                "duration_s": 5.0,
                "dt_s": 1e-3,
                "method": traj.method,
            },
        }
        out.json(folder / "summary.json", finite_json(summary))
        out.commit()
    return 0

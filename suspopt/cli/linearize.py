"""``suspopt linearize``: natural frequencies and damping ratios of a vehicle file."""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import __version__
from .config.vehicle import read_vehicle_file
from .flags import subparser
from .io import Outputs, finite_json, say

__all__ = ["add", "run"]


def add(sub) -> None:
    """Register ``suspopt linearize``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's sub-commands (``parser.add_subparsers()``); the new parser
        (``--vehicle``, ``--json`` and the global options) gets ``run`` as its default, so
        ``args.run(args)`` runs it.
    """
    p = subparser(
        sub,
        "linearize",
        help="natural frequencies and damping ratios of a vehicle",
        description="Linearise the vehicle about static equilibrium and print its modes.",
    )
    p.add_argument("--vehicle", type=Path, required=True, metavar="FILE.toml", help="vehicle file")
    p.add_argument(
        "--json",
        type=Path,
        default=None,
        metavar="FILE",
        help="also write the modes to this JSON file",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Print (and write) the modes; the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments: ``vehicle`` (Path of the vehicle file) and ``json``
        (Path of the JSON file to write as well, or None).

    Returns
    -------
    int
        0: the natural frequencies [Hz] and damping ratios printed (and written).

    Raises
    ------
    CLIError
        A bad vehicle file, a damper law that cannot be linearised, or a ``--json``
        that cannot be written or names the vehicle file.
    WriteError
        The JSON file could not be written once the checks had passed.
    """
    checked = read_vehicle_file(args.vehicle)
    with Outputs() as out:
        path = None
        if args.json is not None:
            path = out.file(args.json, "--json", inputs=[args.vehicle])
        spec = checked.build()
        modes = spec.modes()
        say(
            f"{spec.model.name} from {spec.source} ({spec.damper_type} damper), "
            "linearised about static equilibrium:"
        )
        say(f"  {'mode':>4}  {'f_n [Hz]':>10}  {'damping ratio':>13}")
        for i, (f, z) in enumerate(
            zip(modes["natural_frequencies_hz"], modes["damping_ratios"], strict=True), start=1
        ):
            say(f"  {i:>4}  {f:>10.4f}  {z:>13.4f}")
        if path is not None:
            out.json(
                path,
                finite_json(
                    {
                        "suspopt_version": __version__,
                        "vehicle": spec.source,
                        "model": spec.model.name,
                        "params": dict(spec.model.params),
                        "damper": spec.damper_summary(),
                        **modes,
                    }
                ),
            )
        out.commit()
    return 0

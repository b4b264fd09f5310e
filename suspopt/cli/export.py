"""``suspopt export fmu``: a vehicle file's model as an FMI 2.0 FMU.

The FMU is :func:`suspopt.export.fmu`'s (its docstring says what the FMU does: inputs,
outputs, parameters, step, failure behaviour); this module checks the flags, builds the
vehicle and writes the file whole through :class:`~suspopt.cli.io.Outputs`.
"""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

from ..export import fmu as export_fmu
from .config.schema import CLIError, Integer, Key, positive
from .config.vehicle import read_vehicle_file
from .flags import FILE_EPILOG, add_flags, flag_values, subparser
from .io import Outputs, say

__all__ = ["EXPORT_FLAGS", "add", "run"]

#: The value flags of ``suspopt export``.
EXPORT_FLAGS: Mapping[str, Key] = MappingProxyType(
    {
        "--dt-s": Key(positive("s"), 1e-3, "the FMU's step (DefaultExperiment stepSize)"),
        "--substeps": Key(Integer(1, 1000), 1, "RK4 steps per --dt-s"),
    }
)
_METAVARS = {"--dt-s": "S", "--substeps": "N"}

_EPILOG = (
    "The FMU (FMI 2.0, co-simulation and model exchange) takes suspopt simulate's RK4 "
    "step in co-simulation and gives the model's right-hand side in model exchange: inputs the "
    "damper commands (held over a step) and the road inputs zr[<wheel>] [m], "
    "zr_dot[<wheel>] [m/s] (linear over a step with their derivatives), outputs every "
    "named output, the states as local variables, every parameter tunable with its unit "
    "and range; a communication step must be a whole multiple of --dt-s. Its binary is "
    "built for this machine with the C compiler, its sources/ rebuild it elsewhere. " + FILE_EPILOG
)


def add(sub) -> None:
    """Register ``suspopt export``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's sub-commands (``parser.add_subparsers()``); the new parser
        (``FORMAT``, ``FILE``, ``--out``, the flags of :data:`EXPORT_FLAGS` and the global
        options) gets ``run`` as its default, so ``args.run(args)`` runs it.
    """
    p = subparser(
        sub,
        "export",
        help="a vehicle as an FMI 2.0 FMU (co-simulation and model exchange)",
        description=(
            "Export a vehicle file's model as an FMI 2.0 FMU, co-simulation and model "
            "exchange (suspopt export "
            "fmu FILE.toml --out FILE.fmu)."
        ),
        epilog=_EPILOG,
    )
    p.add_argument("format", choices=("fmu",), metavar="FORMAT", help="what to write: fmu")
    p.add_argument("vehicle", type=Path, metavar="FILE.toml", help="vehicle file")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.fmu", help="the FMU to write")
    add_flags(p, EXPORT_FLAGS, _METAVARS)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Write the FMU; the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments: ``format`` (``"fmu"``), ``vehicle`` (Path of the vehicle
        file), ``out`` (Path of the FMU) and the flags of :data:`EXPORT_FLAGS`.

    Returns
    -------
    int
        0: the FMU written (what it holds and its path printed).

    Raises
    ------
    CLIError
        A bad flag value, an ``--out`` that does not end in ``.fmu``, names a folder or
        an input or cannot be written, a bad vehicle file, or a ``--dt-s`` past RK4's
        stability limit for a linear vehicle.
    SuspoptError
        No C compiler, or compiling failed.
    WriteError
        The FMU could not be written once the checks had passed.
    """
    f = flag_values(args, EXPORT_FLAGS)
    out_path = Path(args.out)
    if out_path.suffix.lower() != ".fmu":
        raise CLIError(f"--out = {out_path}: must end in .fmu (an FMU is a zip archive).")
    checked = read_vehicle_file(args.vehicle)
    with Outputs() as out:
        out.file(out_path, "--out", inputs=[args.vehicle])
        model = checked.build().model
        with tempfile.TemporaryDirectory(prefix="suspopt-export-") as tmp:
            try:
                built = export_fmu(
                    model, Path(tmp) / out_path.name, dt=f["--dt-s"], substeps=f["--substeps"]
                )
            except ValueError as exc:  # only the step is left to refuse: the rest is checked
                text = str(exc).removeprefix("export.fmu: ")
                raise CLIError(
                    f"--dt-s = {f['--dt-s']:g}, --substeps = {f['--substeps']}: {text}"
                ) from None
            with out.open(out_path, "wb") as fh:
                fh.write(built.read_bytes())
        say(
            f"{model.name} from {args.vehicle}: FMI 2.0 FMU (co-simulation, model exchange), step "
            f"{f['--dt-s']:g} s ({f['--substeps']} RK4 step{'s' if f['--substeps'] > 1 else ''} "
            f"each); {model.nu} control and {model.nw} road inputs, {model.ny} outputs, "
            f"{model.nx} states, {len(model.param_names)} parameters"
        )
        out.commit()
    return 0

"""``suspopt export fmu`` and ``suspopt export controller``: a model as an FMU, a controller as C.

``export fmu VEHICLE.toml --out FILE.fmu``: the FMU is :func:`suspopt.export.fmu`'s (its
docstring says what the FMU does: inputs, outputs, parameters, step, failure behaviour);
this module checks the flags, builds the vehicle and writes the file whole through
:class:`~suspopt.cli.io.Outputs`.

``export controller MPC.toml --out DIR [--controller NAME] [--prefix P]``: one controller
of a comparison file (``suspopt mpc``'s, its vehicle and settings) as the C99 package of
:func:`suspopt.export.controller`, which writes the folder whole. ``export fmu MPC.toml
--controller NAME --out FILE.fmu``: that controller in the loop with its vehicle, one
co-simulation FMU stepping at the controller's sample time
(:class:`suspopt.export.ClosedLoop`).
"""

from __future__ import annotations

import argparse
import json
import tempfile
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

from ..export import ClosedLoop
from ..export import controller as export_controller
from ..export import fmu as export_fmu
from ..export.package import MANIFEST
from .config.files import read_toml
from .config.mpc import CONTROLLERS, build_mpc, check_mpc
from .config.schema import CLIError, Integer, Key, positive
from .config.vehicle import read_vehicle_file
from .flags import FILE_EPILOG, add_flags, flag_values, given, subparser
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
    "built for this machine with the C compiler, its sources/ rebuild it elsewhere. "
    + FILE_EPILOG
    + " The controller package (C99, no allocation: header, sources, Makefile, CMake, "
    "README with the signals, units, sample time and failure behaviour) is one controller "
    "of a suspopt mpc comparison file, for its vehicle: the law or MPC, each damper's "
    "command map and the projection onto its admissible set; it is compiled once with "
    "-std=c99 -Wall -Wextra -Werror before the folder is written, whole (an earlier "
    "export's folder is replaced)."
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
        help="a vehicle as an FMI 2.0 FMU, or a controller as a C99 package",
        description=(
            "Export a vehicle file's model as an FMI 2.0 FMU, co-simulation and model "
            "exchange (suspopt export fmu VEHICLE.toml --out FILE.fmu), or a controller of "
            "a comparison file as a self-contained C99 package (suspopt export controller "
            "MPC.toml --out DIR)."
        ),
        epilog=_EPILOG,
    )
    p.add_argument(
        "format",
        choices=("fmu", "controller"),
        metavar="FORMAT",
        help="what to write: fmu (of a vehicle file) or controller (of an mpc file)",
    )
    p.add_argument(
        "vehicle",
        type=Path,
        metavar="FILE.toml",
        help="vehicle file (fmu) or comparison file of suspopt mpc (controller)",
    )
    p.add_argument(
        "--out", type=Path, required=True, metavar="PATH", help="the FMU or the package's folder"
    )
    add_flags(p, EXPORT_FLAGS, _METAVARS)
    p.add_argument(
        "--controller",
        choices=CONTROLLERS,
        metavar="NAME",
        help="controller: which one of the file (default: its only one in [controllers] use); "
        "fmu: the FMU is that controller in the loop with the comparison file's vehicle; "
        + ", ".join(CONTROLLERS),
    )
    p.add_argument(
        "--prefix",
        metavar="NAME",
        help="controller: the C prefix of every name (default suspopt_ctrl)",
    )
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
    if args.format == "controller":
        return _controller(args)
    if args.prefix is not None:
        raise CLIError("--prefix is a flag of export controller, not of export fmu.")
    f = flag_values(args, EXPORT_FLAGS)
    out_path = Path(args.out)
    if out_path.suffix.lower() != ".fmu":
        raise CLIError(f"--out = {out_path}: must end in .fmu (an FMU is a zip archive).")
    loop = None
    if args.controller is None:
        checked = read_vehicle_file(args.vehicle)
    else:  # a closed loop: FILE.toml is a comparison file
        ctrl, model, _ = _chosen(args)
        if given(args, "--dt-s") and f["--dt-s"] != ctrl.dt:
            raise CLIError(
                f"--dt-s = {f['--dt-s']:g}: a closed-loop FMU steps at the controller's sample "
                f"time, {ctrl.dt:g} s for --controller = {args.controller}; leave --dt-s out."
            )
        f["--dt-s"] = ctrl.dt
        loop = ClosedLoop(model, ctrl)
    with Outputs() as out:
        out.file(out_path, "--out", inputs=[args.vehicle])
        model = checked.build().model if loop is None else loop.model
        with tempfile.TemporaryDirectory(prefix="suspopt-export-") as tmp:
            try:
                built = export_fmu(
                    model if loop is None else loop,
                    Path(tmp) / out_path.name,
                    dt=f["--dt-s"],
                    substeps=f["--substeps"],
                )
            except ValueError as exc:  # only the step is left to refuse: the rest is checked
                text = str(exc).removeprefix("export.fmu: ")
                if loop is not None and (
                    text.startswith("export.controller: ") or "road preview" in text
                ):  # the controller cannot be in an FMU's loop
                    text = text.removeprefix("export.controller: ")
                    raise CLIError(f"--controller = {args.controller}: {text}") from None
                raise CLIError(
                    f"--dt-s = {f['--dt-s']:g}, --substeps = {f['--substeps']}: {text}"
                ) from None
            with out.open(out_path, "wb") as fh:
                fh.write(built.read_bytes())
        kind = "co-simulation, model exchange"
        if loop is not None:
            kind = f"co-simulation, in closed loop with {loop.controller.label}"
        say(
            f"{model.name} from {args.vehicle}: FMI 2.0 FMU ({kind}), step "
            f"{f['--dt-s']:g} s ({f['--substeps']} RK4 step{'s' if f['--substeps'] > 1 else ''} "
            f"each); {model.nu} control and {model.nw} road inputs, {model.ny} outputs, "
            f"{model.nx} states, {len(model.param_names)} parameters"
        )
        out.commit()
    return 0


def _controller(args: argparse.Namespace) -> int:
    """``export controller``: one controller of a comparison file as a C99 package."""
    for flag in EXPORT_FLAGS:
        if given(args, flag):
            raise CLIError(
                f"{flag} is a flag of export fmu; a controller's sample time is its own "
                "(dt of [mpc], 1 ms for the classic laws)."
            )
    ctrl, model, name = _chosen(args)
    out = Path(args.out)
    kw = {} if args.prefix is None else {"prefix": args.prefix}
    try:
        folder = export_controller(ctrl, model, out, **kw)
    except ValueError as exc:
        text = str(exc).removeprefix("export.controller: ")
        if text.startswith("prefix"):
            raise CLIError(f"--prefix = {args.prefix}: {text.removeprefix('prefix ')}") from None
        if text.startswith("directory"):
            raise CLIError(f"--out = {out}: {text.split(': ', 1)[-1]}") from None
        raise CLIError(f"--controller = {name}: {text}") from None
    meta = json.loads((folder / MANIFEST).read_text())

    def count(n: int, what: str) -> str:
        return f"{n} {what}{'' if n == 1 else 's'}"

    say(
        f"{ctrl.label} for {model.name} from {args.vehicle}: C99 package, step every "
        f"{meta['dt_s']:g} s; {count(len(meta['inputs']), 'input')}, "
        f"{count(len(meta['preview']), 'preview row')}, "
        f"{count(len(meta['commands']), 'command')}"
    )
    say(f"wrote {folder}")
    return 0


def _chosen(args: argparse.Namespace):
    """(controller, model, name): ``--controller`` of the comparison file ``FILE.toml``."""
    config = read_toml(args.vehicle, "mpc file")
    plan = check_mpc(config, str(args.vehicle), base=args.vehicle.parent)
    use = list(plan.tables["controllers"]["use"])
    name = args.controller
    if name is None:
        if len(use) != 1:
            raise CLIError(
                f"{args.vehicle}: [controllers] use names {len(use)} controllers "
                f"({', '.join(use)}); choose one with --controller."
            )
        name = use[0]
    if name not in use:  # build it with the file's settings all the same
        config = {**config, "controllers": {**config.get("controllers", {}), "use": [name]}}
        plan = check_mpc(config, str(args.vehicle), base=args.vehicle.parent)
    spec = build_mpc(plan)
    return spec["controllers"][name], spec["model"], name

"""Any vehicle model as an FMI 2.0 FMU, co-simulation and model exchange (:func:`fmu`).

The FMU is a zip archive of ``modelDescription.xml``, ``binaries/<platform>/<id>.so``
(compiled here with the machine's C compiler), ``sources/`` (every C file and header the
binary was built from, so that it can be rebuilt for another target) and
``documentation/licenses/`` (the licence of the FMI headers). The C is CasADi's code of
the model's RK4 step (``suspopt._integrators.rk4_step``, the step
:func:`suspopt.simulate` takes with ``method="rk4"``), of its outputs and of its
right-hand side (``model.ode``, for model exchange), under one
hand-written FMI 2.0 layer (``fmu.c``, package data beside this module) that is the same
for every model; the model's sizes, names, defaults and ranges go into a generated
``fmu_config.h``.

The FMI 2.0 headers are shipped with suspopt (``suspopt/export/fmi2/``, BSD-2, the
Modelica Association's, as FMPy 0.3.32 ships them, with their licence text): exporting
needs no FMPy, only a C compiler, and every FMU is built from the same headers whatever
is installed.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import sys
import tempfile
import uuid
import warnings
import xml.etree.ElementTree as ET
import zipfile
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from .._integrators import (
    MAX_SUBSTEPS,
    RK4_LIMIT,
    fastest_mode_at_rest,
    rk4_step,
    too_fast,
)
from .._validation import positive
from .._version import __version__
from ..errors import SuspoptError, SuspoptWarning
from ..models.core import Model, road_signal
from .ccode import CFLAGS, c_double, c_string, compile, compiler, generated
from .loop import ClosedLoop, LoopCode, loop_code

__all__ = ["fmu"]

_WHERE = "export.fmu"
#: The FMI 2.0 headers copied into every FMU's ``sources/``.
HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")

# SI base-unit exponents (kg, m, s, A, K, mol, cd, rad) of the unit symbols of ParamInfo.
_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_SYMBOLS: dict[str, tuple[int, ...]] = {
    "kg": (1, 0, 0, 0, 0, 0, 0, 0),
    "m": (0, 1, 0, 0, 0, 0, 0, 0),
    "s": (0, 0, 1, 0, 0, 0, 0, 0),
    "A": (0, 0, 0, 1, 0, 0, 0, 0),
    "K": (0, 0, 0, 0, 1, 0, 0, 0),
    "rad": (0, 0, 0, 0, 0, 0, 0, 1),
    "N": (1, 1, -2, 0, 0, 0, 0, 0),
    "Hz": (0, 0, -1, 0, 0, 0, 0, 0),
    "J": (1, 2, -2, 0, 0, 0, 0, 0),
    "W": (1, 2, -3, 0, 0, 0, 0, 0),
    "Pa": (1, -1, -2, 0, 0, 0, 0, 0),
    "V": (1, 2, -3, -1, 0, 0, 0, 0),
    "T": (1, 0, -2, -1, 0, 0, 0, 0),
}
_POWERS = {"²": 2, "³": 3}


def base_unit(unit: str) -> dict[str, int] | None:
    """The SI base-unit exponents of a unit as ``ParamInfo`` writes it, or None.

    Products are spaces, one ``/`` divides (a parenthesised denominator is a product),
    powers are ``²``, ``³`` or ``^k`` (an integer); ``"-"`` and ``"1"`` are dimensionless.

    Parameters
    ----------
    unit : str
        For example ``"N s/m"``, ``"kg m²"``, ``"N s/(m V)"``.

    Returns
    -------
    dict or None
        The non-zero exponents by FMI ``BaseUnit`` attribute (``{"kg": 1, "s": -1}``),
        ``{}`` for a dimensionless unit, None for a symbol this table does not know
        (the FMU then names the unit without its base units).

    Examples
    --------
    >>> base_unit("N s/m")
    {'kg': 1, 's': -1}
    >>> base_unit("1/m^n") is None
    True
    """
    text = unit.strip()
    if text in ("-", "1"):
        return {}
    num, _, den = text.partition("/")
    if "/" in den:
        return None
    den = den.strip()
    if den.startswith("(") and den.endswith(")"):
        den = den[1:-1]
    total = [0] * len(_BASE)
    for part, sign in ((num, 1), (den, -1)):
        for token in part.split():
            if token == "1":
                continue
            m = re.fullmatch(r"([A-Za-z]+)(?:([²³])|\^(-?\d+))?", token)
            if m is None or m.group(1) not in _SYMBOLS:
                return None
            power = _POWERS[m.group(2)] if m.group(2) else int(m.group(3) or 1)
            for i, e in enumerate(_SYMBOLS[m.group(1)]):
                total[i] += sign * power * e
    return {b: e for b, e in zip(_BASE, total, strict=True) if e}


# ------------------------------------------------------------------ the arguments
def _checked_path(path) -> Path:
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(
            f"{_WHERE}: path must be a file name ending in .fmu (str or path); got {path!r}."
        )
    p = Path(os.fspath(path)).expanduser()
    if p.suffix.lower() != ".fmu":
        raise ValueError(
            f"{_WHERE}: path must end in .fmu (an FMU is a zip archive); got {str(p)!r}."
        )
    if p.is_dir():
        raise ValueError(f"{_WHERE}: path {str(p)!r} is a folder; give the FMU's file name.")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise ValueError(f"{_WHERE}: path {str(p)!r}: the folder {str(folder)!r} does not exist.")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{_WHERE}: path {str(p)!r}: the folder {str(folder)!r} is not writable.")
    return p


def _identifier(path: Path) -> str:
    """The FMU's model identifier: the file's stem as a C identifier."""
    ident = re.sub(r"[^A-Za-z0-9_]", "_", path.stem) or "model"
    return "_" + ident if ident[0].isdigit() else ident


def _platform() -> tuple[str, str]:
    """(FMI 2.0 platform folder, shared-library suffix) of this machine."""
    bits64 = sys.maxsize > 2**32
    if sys.platform.startswith("linux"):
        return ("linux64" if bits64 else "linux32"), ".so"
    if sys.platform == "darwin":
        return "darwin64", ".dylib"
    raise SuspoptError(
        f"{_WHERE}: building the FMU's binary on {sys.platform} is not supported (linux, "
        "darwin); the C sources can be built there by hand."
    )


def _functions(model: Model, substeps: int) -> tuple[ca.Function, ...]:
    step = rk4_step(model, substeps)
    x = ca.SX.sym("x", model.nx)
    w0, w1, h = ca.SX.sym("w0", model.nw), ca.SX.sym("w1", model.nw), ca.SX.sym("h")
    fstep = ca.Function(
        "fmu_step", [x, model.u, w0, w1, h, model.p], [step(x, model.u, w0, w1, h, model.p)]
    )
    fout = ca.Function("fmu_out", [model.x, model.u, model.w, model.p], [ca.densify(model.y)])
    fode = ca.Function("fmu_ode", [model.x, model.u, model.w, model.p], [ca.densify(model.xdot)])
    return fstep, fout, fode


def _generated(model: Model, substeps: int) -> tuple[str, str]:
    """(model.c, model.h): CasADi's C of the step, the outputs and the right-hand side."""
    return generated("model", _functions(model, substeps))


def _names(model: Model) -> list[str]:
    return [
        *model.input_names,
        *model.disturbance_names,
        *model.output_names,
        *model.state_names,
        *_derivative_names(model),
        *model.param_names,
    ]


def _derivative_names(model: Model) -> list[str]:
    """``der(<state>)``, the FMI convention for a state's derivative."""
    return [f"der({n})" for n in model.state_names]


def _config(
    model: Model, ident: str, guid: str, dt: float, substeps: int, loop: LoopCode | None
) -> str:
    info = [model.param_info[n] for n in model.param_names]
    commanded = set(loop.commanded) if loop is not None else set()
    starts = [model.params[n] for n in model.param_names]

    def table(ctype: str, name: str, items: list[str], spare: str) -> str:
        body = ",\n    ".join([*items, spare])
        return f"static const {ctype} {name}[] = {{\n    {body}\n}};\n"

    return (
        "/* Generated by suspopt.export.fmu for this model: sizes, names, parameters. */\n"
        "#ifndef FMU_CONFIG_H\n#define FMU_CONFIG_H\n\n#include <math.h>\n\n"
        f"#define FMU_ID {c_string(ident)}\n"
        f"#define FMU_GUID {c_string(guid)}\n"
        f"#define FMU_DT {dt!r} /* the step [s]: DefaultExperiment stepSize */\n"
        f"#define FMU_SUBSTEPS {substeps} /* RK4 steps per FMU_DT, inside fmu_step */\n"
        f"#define FMU_NU {model.nu}\n#define FMU_NW {model.nw}\n#define FMU_NY {model.ny}\n"
        f"#define FMU_NX {model.nx}\n#define FMU_NP {len(model.param_names)}\n\n"
        "/* every variable's name by value reference (u, w, y, x, der(x), p), then a spare */\n"
        + table("char* const", "fmu_names", [c_string(n) for n in _names(model)], '""')
        + table("double", "fmu_param_start", [c_double(v) for v in starts], "0.0")
        + table("double", "fmu_param_lower", [c_double(i.lower) for i in info], "0.0")
        + table("int", "fmu_param_strict", [str(int(i.strict)) for i in info], "0")
        + table("char* const", "fmu_param_rule", [c_string(i.rule()) for i in info], '""')
        + "/* 1 for a control input the controller in the loop sets (an output then) */\n"
        + table("int", "fmu_commanded", [str(int(n in commanded)) for n in model.input_names], "0")
        + ('\n#define FMU_CLOSED_LOOP 1\n#include "loop.h"\n' if loop is not None else "")
        + "\n#endif\n"
    )


# ------------------------------------------------------------------ modelDescription.xml
def _real(parent: ET.Element, **attrs: str) -> None:
    ET.SubElement(parent, "Real", {k: v for k, v in attrs.items() if v})


def _input_units(model: Model) -> dict[str, tuple[str, str]]:
    """Input name -> (unit, description) for the control and road inputs."""
    out: dict[str, tuple[str, str]] = {}
    for ch in model.channels:
        for i, name in enumerate(model.input_names):
            if ca.is_equal(ch.symbol, model.u[i]):
                where = f" at {ch.corner}" if ch.corner else ""
                out[name] = (
                    ch.unit,
                    f"{ch.command} command of the semi-active damper{where}; held over each "
                    "step (zero-order hold)",
                )
    for name in model.input_names:
        out.setdefault(name, ("", "control input; held over each step (zero-order hold)"))
    road = "linear over a step with its derivative (fmi2SetRealInputDerivatives), else held"
    for name in model.disturbance_names:
        unit, what = road_signal(name)
        out[name] = (unit, f"{what}; {road}")
    return out


def _description(
    model: Model, ident: str, dt: float, substeps: int, guid: str, loop: LoopCode | None
) -> str:
    info = [model.param_info[n] for n in model.param_names]
    commanded = set(loop.commanded) if loop is not None else set()
    units_in = _input_units(model)
    units = sorted(
        {i.unit for i in info if i.unit} | {u for u, _ in units_in.values() if u} | {"s"}
    )
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": model.name,
            "guid": guid,
            "description": (
                f"suspopt {model.name}: classical RK4, {substeps} step(s) per {dt!r} s, road "
                "inputs linear over a step, control inputs held (as suspopt.simulate, "
                "method='rk4')"
                + (
                    f"; in closed loop with {loop.label}, sampled every step (as "
                    "suspopt.control.evaluate with record_dt = dt)"
                    if loop is not None
                    else ""
                )
            ),
            "generationTool": f"suspopt {__version__} (suspopt.export.fmu)",
            "variableNamingConvention": "flat",
            "numberOfEventIndicators": "0",
        },
    )
    cs = ET.Element(
        "CoSimulation",
        {
            "modelIdentifier": ident,
            "canHandleVariableCommunicationStepSize": "false",
            "canInterpolateInputs": "true",
            "maxOutputDerivativeOrder": "0",
            "canRunAsynchronuously": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "false",
            "canGetAndSetFMUstate": "false",
            "canSerializeFMUstate": "false",
            "providesDirectionalDerivative": "false",
        },
    )
    me = ET.Element(
        "ModelExchange",
        {
            "modelIdentifier": ident,
            "completedIntegratorStepNotNeeded": "true",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "false",
            "canGetAndSetFMUstate": "false",
            "canSerializeFMUstate": "false",
            "providesDirectionalDerivative": "false",
        },
    )
    parts = (cs,) if loop is not None else (me, cs)  # a sampled loop: co-simulation only
    for part in parts:  # ModelExchange before CoSimulation, as the schema orders them
        root.append(part)
        files = ET.SubElement(part, "SourceFiles")
        for name in ("model.c", "fmu.c", *(loop.sources if loop is not None else ())):
            ET.SubElement(files, "File", {"name": name})
    defs = ET.SubElement(root, "UnitDefinitions")
    for u in units:
        el = ET.SubElement(defs, "Unit", {"name": u})
        base = base_unit(u)
        if base is not None:
            ET.SubElement(el, "BaseUnit", {k: str(v) for k, v in base.items()})
    cats = ET.SubElement(root, "LogCategories")
    for name, what in (
        ("logStatusWarning", "warnings (a control input's derivative ignored)"),
        ("logStatusError", "errors: refused values, step sizes, a non-finite state"),
    ):
        ET.SubElement(cats, "Category", {"name": name, "description": what})
    ET.SubElement(root, "DefaultExperiment", {"startTime": "0.0", "stepSize": repr(dt)})
    mv = ET.SubElement(root, "ModelVariables")
    vr = 0

    def variable(name: str, attrs: dict[str, str], description: str) -> ET.Element:
        nonlocal vr
        el = ET.SubElement(
            mv,
            "ScalarVariable",
            {"name": name, "valueReference": str(vr), **attrs, "description": description},
        )
        vr += 1
        return el

    outputs = []
    for name in (*model.input_names, *model.disturbance_names):
        unit, what = units_in[name]
        if name in commanded:
            outputs.append(vr + 1)
            what = what.split(";")[0] + f"; set by {loop.label} at the start of each step, held"
            el = variable(name, {"causality": "output", "variability": "discrete"}, what)
            _real(el, unit=unit)
            continue
        el = variable(name, {"causality": "input", "variability": "continuous"}, what)
        _real(el, start="0.0", unit=unit)
    for name in model.output_names:
        outputs.append(vr + 1)
        el = variable(name, {"causality": "output", "variability": "continuous"}, "output")
        _real(el)
    states = []
    for name in model.state_names:
        states.append(vr + 1)
        el = variable(
            name,
            {"causality": "local", "variability": "continuous", "initial": "exact"},
            "state; settable before fmi2ExitInitializationMode (the initial state)",
        )
        _real(el, start="0.0")
    rates = []
    for name, index in zip(_derivative_names(model), states, strict=True):
        rates.append(vr + 1)
        el = variable(name, {"causality": "local", "variability": "continuous"}, "state derivative")
        _real(el, derivative=str(index))
    for name, i in zip(model.param_names, info, strict=True):
        el = variable(
            name,
            {"causality": "parameter", "variability": "tunable", "initial": "exact"},
            f"{i.doc}; admissible: {i.rule()}",
        )
        lower = "" if (i.strict or i.lower == -math.inf) else repr(float(i.lower))
        _real(el, start=repr(float(model.params[name])), unit=i.unit, min=lower)
    ms = ET.SubElement(root, "ModelStructure")
    for tag, indices in (
        ("Outputs", outputs),
        ("Derivatives", rates),
        ("InitialUnknowns", outputs + rates),
    ):
        block = ET.SubElement(ms, tag)
        for index in indices:
            ET.SubElement(block, "Unknown", {"index": str(index)})
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "unicode") + "\n"


# ------------------------------------------------------------------ build and write
def _package_file(name: str) -> bytes:
    return resources.files(__package__).joinpath(name).read_bytes()


def _sources(
    model: Model, ident: str, dt: float, substeps: int, loop: LoopCode | None
) -> tuple[dict[str, bytes], str]:
    """({file name: content} of ``sources/``, modelDescription.xml), the GUID their digest."""
    model_c, model_h = _generated(model, substeps)
    files = {
        "model.c": model_c.encode(),
        "model.h": model_h.encode(),
        "fmu.c": _package_file("fmu.c"),
        **{h: _package_file(f"fmi2/{h}") for h in HEADERS},
        **({n: t.encode() for n, t in loop.files.items()} if loop is not None else {}),
    }
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + files[name] + b"\0")
    digest.update(_description(model, ident, dt, substeps, "", loop).encode())
    digest.update(_config(model, ident, "", dt, substeps, loop).encode())
    guid = "{" + str(uuid.UUID(bytes=digest.digest()[:16])) + "}"
    files["fmu_config.h"] = _config(model, ident, guid, dt, substeps, loop).encode()
    return files, _description(model, ident, dt, substeps, guid, loop)


def _compile(cc: str, folder: Path, library: Path, loop: LoopCode | None) -> None:
    cmd = [cc, *CFLAGS, "-shared", "-I", str(folder), "-o", str(library)]
    extra = loop.sources if loop is not None else ()
    cmd += [str(folder / n) for n in ("model.c", "fmu.c", *extra)] + ["-lm"]
    compile(_WHERE, "the FMU's binary", cmd)


def fmu(model: Model | ClosedLoop, path, *, dt: float, substeps: int = 1) -> Path:
    """Write ``model`` as an FMI 2.0 FMU for co-simulation and model exchange.

    For co-simulation the FMU takes the steps :func:`suspopt.simulate` takes with
    ``method="rk4"`` and ``substeps``, on a grid of step ``dt``: driven with the same
    inputs it gives the same outputs at the sample points (to rounding). For model
    exchange it gives the model's own right-hand side (``model.ode``, the laws as they
    are, non-smooth ones included) to the importer's integrator.

    What the FMU is, for whoever drives it:

    - **Variables** (value references in this order, all Real): the control inputs
      (semi-active damper commands, unit from the damper's channel) and the road inputs
      (``zr`` [m], ``zr_dot`` [m/s], per wheel) as ``causality="input"``, start 0; every
      named output as ``causality="output"``; the states as ``causality="local"``,
      ``initial="exact"``, start 0 (static equilibrium), settable before
      ``fmi2ExitInitializationMode`` (the initial state), then their derivatives
      ``der(<state>)`` (readable in both interfaces); every model parameter as
      ``causality="parameter"``, ``variability="tunable"``, start its default,
      ``unit`` from ``ParamInfo`` (declared in ``UnitDefinitions``, with SI base units
      where the unit's symbols are known), description its meaning and admissible
      range, ``min`` where the lower bound is admitted.
    - **Step**: fixed at export, the ``DefaultExperiment`` ``stepSize`` ``dt``; a
      ``fmi2DoStep`` of k ``dt`` (k a whole number) takes k steps of ``dt``, any other
      communication step size is ``fmi2Error`` with a log message naming both
      (``canHandleVariableCommunicationStepSize="false"``). A communication point that
      is not the FMU's time is an error too.
    - **Inputs within a step**: ``canInterpolateInputs="true"``. A road input is linear
      over a step when its first derivative is set
      (``fmi2SetRealInputDerivatives``, order 1), as ``simulate`` takes road inputs
      linear between samples; a new value through ``fmi2SetReal`` resets its derivative
      to zero (held), and a derivative holds until set again. Control inputs are held
      over each step (zero-order hold, as ``simulate``); a non-zero derivative for one
      is ignored with ``fmi2Warning``. Outputs are computed when read, from the present
      state, inputs and parameters.
    - **Parameters** are tunable in initialization and between steps; a value outside
      the ``ParamInfo`` range (or non-finite) set through ``fmi2SetReal`` is
      ``fmi2Error`` with a log message naming the parameter, the value and the range,
      and changes nothing (every value of a ``fmi2SetReal`` call is checked before any
      is set). A non-finite input or state value is refused the same way.
    - **Failure**: a non-finite state after a step is ``fmi2Error``, logged with the
      state and time; the FMU keeps the last finite state, enters its error state
      (only ``fmi2GetReal``, ``fmi2Reset`` and ``fmi2FreeInstance`` then work).
    - **Model exchange**: the continuous states are the model's states, their
      derivatives ``model.ode`` at the state, inputs and parameters last set; no event
      indicators, no time events, nominal 1 for every state
      (``completedIntegratorStepNotNeeded``). A non-finite state set or derivative
      computed is ``fmi2Error``, logged. The co-simulation functions (``fmi2DoStep``,
      ``fmi2SetRealInputDerivatives``) refuse a model-exchange instance, and the other
      way round.
    - **Memory**: allocated in ``fmi2Instantiate`` only (through the environment's
      ``allocateMemory``); no allocation in ``fmi2DoStep`` or any later call; C99, no
      global state, any number of instances.
    - Not provided: FMU state get/set, directional derivatives, output derivatives.
    - **Closed loop** (``model`` an :class:`~suspopt.export.ClosedLoop`, ``dt`` the
      controller's sample time): co-simulation only. Before each step the controller's C
      package (as :func:`~suspopt.export.package.controller` writes it) reads its
      measurements at the state, the commands in force and the road at the step's
      start, and sets each damper's input, which is then an output
      (``variability="discrete"``, refused by ``fmi2SetReal``); a non-finite
      measurement gives the controller's safe commands and ``fmi2Warning``. This is
      :func:`suspopt.control.evaluate` with ``record_dt = dt``; the controller's numbers
      are those of the parameter values it was exported for, whatever the FMU's
      parameters are set to later.

    The binary is built for this machine (``binaries/linux64`` on 64-bit Linux) with
    ``-std=c99 -Wall -Wextra -Werror`` (CasADi's generated ``model.c`` with its
    unused-parameter warning off by a pragma at its top); ``sources/`` holds everything to
    rebuild it (``model.c``, ``fmu.c`` and their headers, listed in ``SourceFiles``).

    Parameters
    ----------
    model : Model or ClosedLoop
        Any suspopt model, or a vehicle with a controller in the loop.
    path : str or os.PathLike
        The FMU file to write, ending in ``.fmu``; its stem (as a C identifier) is the
        model identifier. Written whole or not at all: to a temporary file in the same
        folder, renamed into place when complete.
    dt : float
        The FMU's step [s], > 0.
    substeps : int
        RK4 steps per ``dt``, in [1, 1000] (as ``simulate``'s ``substeps``).

    Returns
    -------
    pathlib.Path
        The FMU written.

    Raises
    ------
    ValueError
        ``model`` is not a Model, ``dt`` is not > 0, ``substeps`` is not an integer in
        range, ``path`` does not end in ``.fmu``, is a folder or its folder is missing or
        not writable, or ``dt / substeps`` is past RK4's stability limit for a linear
        model (the message says how many substeps it needs).
    SuspoptError
        No C compiler, or compiling failed.

    Warns
    -----
    SuspoptWarning
        ``dt / substeps`` is past RK4's stability limit at rest for a nonlinear model.

    Examples
    --------
    >>> import tempfile, zipfile
    >>> from pathlib import Path
    >>> from suspopt.models import quarter_car, dampers
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     written = fmu(car, Path(tmp) / "car.fmu", dt=1e-3)
    ...     sorted(zipfile.ZipFile(written).namelist())[:3]
    ['binaries/linux64/car.so', 'documentation/licenses/fmi2_headers.txt', 'modelDescription.xml']
    """
    if not isinstance(model, (Model, ClosedLoop)):
        raise ValueError(
            f"{_WHERE}: model must be a suspopt Model or an export.ClosedLoop; got "
            f"{type(model).__name__}."
        )
    try:
        step = positive(_WHERE, "dt", dt, unit="s")
    except TypeError as e:
        raise ValueError(str(e)) from None
    loop = None
    if isinstance(model, ClosedLoop):
        loop = loop_code(model, step)
        model = loop.model
    if (
        isinstance(substeps, bool)
        or not isinstance(substeps, (int, np.integer))
        or not 1 <= substeps <= MAX_SUBSTEPS
    ):
        raise ValueError(
            f"{_WHERE}: substeps must be an integer in [1, {MAX_SUBSTEPS}]; got {substeps!r}."
        )
    substeps = int(substeps)
    target = _checked_path(path)
    fastest = fastest_mode_at_rest(model, model.param_values(where=_WHERE))
    if math.isfinite(fastest) and fastest * step / substeps > RK4_LIMIT:
        if model.is_linear:
            raise ValueError(
                too_fast(
                    _WHERE,
                    "the linear model has",
                    fastest,
                    step,
                    substeps,
                    limit=RK4_LIMIT,
                    remedies=" or a shorter dt",
                )
            )
        warnings.warn(
            too_fast(
                _WHERE,
                "at rest the model has",
                fastest,
                step,
                substeps,
                remedies=" or a shorter dt",
                certain=False,
            ),
            SuspoptWarning,
            stacklevel=2,
        )
    folder_name, suffix = _platform()
    cc = compiler(_WHERE, "the FMU's binary is compiled at export")
    ident = _identifier(target)
    files, description = _sources(model, ident, step, substeps, loop)
    with tempfile.TemporaryDirectory(prefix="suspopt-fmu-") as tmp:
        build = Path(tmp)
        for name, content in files.items():
            (build / name).write_bytes(content)
        library = build / f"{ident}{suffix}"
        _compile(cc, build, library, loop)
        try:
            fd, partial = tempfile.mkstemp(
                prefix=f".{target.name}.", suffix=".tmp", dir=target.parent
            )
        except OSError as e:
            raise ValueError(
                f"{_WHERE}: path {str(target)!r} cannot be written ({e.strerror})."
            ) from None
        try:
            with os.fdopen(fd, "wb") as raw, zipfile.ZipFile(raw, "w", zipfile.ZIP_DEFLATED) as z:
                z.writestr("modelDescription.xml", description)
                z.write(library, f"binaries/{folder_name}/{ident}{suffix}")
                for name in sorted(files):
                    z.writestr(f"sources/{name}", files[name])
                z.writestr(
                    "documentation/licenses/fmi2_headers.txt", _package_file("fmi2/LICENSE.txt")
                )
            os.replace(partial, target)
        except BaseException:
            Path(partial).unlink(missing_ok=True)
            raise
    return target

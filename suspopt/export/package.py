"""A semi-active controller as a self-contained C99 package (:func:`.controller`).

The package is the whole controller a damper ECU runs every ``dt``: the law (or the MPC),
the command-to-input map of each damper's kind (:mod:`suspopt.control.commands`) and the
projection of each input onto its admissible set
(:meth:`~suspopt.models.channels.ActuatorChannel.admissible`), with no Python, no CasADi
runtime and no allocation. Its files:

``PREFIX.h``
    the sizes, the names and units of the inputs, the preview and the commands, the
    controller's memory ``PREFIX_t`` (static, a plain struct) and the three calls
    ``PREFIX_init``, ``PREFIX_step``, ``PREFIX_reset``;
``PREFIX.c``
    the calls: ``PREFIX_step`` rejects a non-finite input (status -1 and the safe command,
    the soft end of each damper's range), runs the controller's step and checks its
    commands;
the controller's own files
    CasADi's C of a law (:func:`law_code`) or the MPC's solver and data;
``Makefile``, ``CMakeLists.txt``
    a static library ``libPREFIX.a`` with ``-std=c99 -Wall -Wextra -Werror``;
``README.md``, ``controller.json``
    the signals with units, the sample time, the failure behaviour and the memory, for a
    reader and for a tool.

A controller contributes a :class:`ControllerCode` (:func:`controller_code`): a memoryless
:class:`~suspopt.control.Law` through :func:`law_code` (every classic law, and any new one
with no edit here). :func:`controller` compiles the package once with the strict flags
before it writes the folder, which it writes whole or not at all.
"""

from __future__ import annotations

import ctypes
import dataclasses
import json
import os
import platform
import re
import shutil
import tempfile
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from .._version import __version__
from ..control.commands import symbolic_input
from ..control.laws import Controller, Law
from ..control.plant import Plant
from ..models.core import Model, road_signal
from .ccode import CFLAGS, c_double, c_string, compile, compiler, generated, work_members

__all__ = [
    "ControllerCode",
    "Signal",
    "build",
    "controller",
    "controller_code",
    "input_stage",
    "law_code",
    "measured",
    "package_files",
    "road_input",
    "state_input",
]

_WHERE = "export.controller"
#: The manifest a package carries (and by which an earlier export's folder is recognised).
MANIFEST = "controller.json"
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,30}")


@dataclass(frozen=True)
class Signal:
    """One entry of a package's inputs, preview rows or commands.

    Attributes
    ----------
    name : str
        ``damper_vel[FL]``, ``state:zs``, ``road:zr[FL]``, ``c_sa[FL]``.
    unit : str
        SI unit (``""``: dimensionless or not known to suspopt).
    text : str
        One line for the header's comments and the README.
    source : {"y", "x", "w", ""}
        Where an input or a preview row comes from in the closed loop: the plant's
        measurement vector (:attr:`Plant.measurement_names`), its state or its road
        inputs (now, or ahead for a preview row); ``""`` for a command.
    index : int
        The input's position in its source (-1 for ``source=""``).
    """

    name: str
    unit: str
    text: str
    source: str = ""
    index: int = -1


@dataclass(frozen=True)
class ControllerCode:
    """What a controller puts into a package; the writer adds the calls around it.

    In the C texts, ``PREFIX`` stands for the package's prefix; ``c`` is the
    ``PREFIX_t *``, ``meas`` the inputs, ``preview`` the road preview (signal i at
    sample k is ``preview[k * PREFIXU_N_PREVIEW_ROWS + i]``) and ``commands`` the output.

    Attributes
    ----------
    label : str
        The controller, for the README (``Skyhook(c_sky=4000)``).
    dt : float
        Sample time [s].
    inputs : tuple of Signal
        The entries of ``meas``, in order.
    preview : tuple of Signal
        The rows of ``preview``; () when the controller reads none.
    preview_samples : int
        The columns of ``preview``: now and the samples ahead at ``dt`` (0 without).
    commands : tuple of Signal
        Each damper's input, admissible.
    files : Mapping[str, str]
        The controller's own files, name -> text: ``*.c`` compiled, ``*.h`` included.
    relaxed : tuple of str
        Those of ``files`` compiled without ``-Werror`` (vendored code).
    state : str
        C struct members: the controller's memory (``""``: none).
    init, reset, step : str
        C statements of ``PREFIX_init`` (may ``return -1``), ``PREFIX_reset`` and
        ``PREFIX_step`` (sets ``status``: 0 done, 1 a fallback command; ``return -2``
        for an internal failure, answered by the safe command).
    includes : tuple of str
        Headers of ``files`` that ``PREFIX.c`` includes.
    behaviour : str
        README paragraphs (Markdown): what the step does and its fallback.
    """

    label: str
    dt: float
    inputs: tuple[Signal, ...]
    preview: tuple[Signal, ...]
    preview_samples: int
    commands: tuple[Signal, ...]
    files: Mapping[str, str]
    state: str
    init: str
    reset: str
    step: str
    behaviour: str
    includes: tuple[str, ...] = ()
    relaxed: tuple[str, ...] = field(default=())


# ----------------------------------------------------------------- the signals
def measured(plant: Plant, name: str) -> Signal:
    """The input ``name`` of the plant's measurement vector, with its unit and meaning.

    Parameters
    ----------
    plant : Plant
        The vehicle.
    name : str
        An entry of :attr:`Plant.measurement_names`.

    Returns
    -------
    Signal

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> s = measured(Plant(car), "damper_vel")
    >>> s.name, s.unit, s.source
    ('damper_vel', 'm/s', 'y')
    """
    unit, text = plant.describe(name)
    return Signal(name, unit, f"{text} (measured)", "y", plant.measurement_names.index(name))


def state_input(plant: Plant, i: int) -> Signal:
    """The plant's state ``i`` as an input (``state:<name>``).

    Parameters
    ----------
    plant : Plant
        The vehicle.
    i : int
        Position in the model's states.

    Returns
    -------
    Signal

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> state_input(Plant(car), 0).name
    'state:zs'
    """
    name = plant.model.state_names[i]
    return Signal(f"state:{name}", "", "plant state (SI units)", "x", i)


def road_input(plant: Plant, i: int) -> Signal:
    """The plant's road input ``i`` now as an input (``road:<name>``).

    Parameters
    ----------
    plant : Plant
        The vehicle.
    i : int
        Position in the model's disturbances.

    Returns
    -------
    Signal

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> s = road_input(Plant(car), 0)
    >>> s.name, s.unit, s.source
    ('road:zr', 'm', 'w')
    """
    name = plant.model.disturbance_names[i]
    unit, what = road_signal(name)
    return Signal(f"road:{name}", unit, f"{what} under the wheel now", "w", i)


def _command_signals(plant: Plant) -> tuple[Signal, ...]:
    out = []
    for ch, lo, hi in zip(plant.channels, plant.command_min, plant.command_max, strict=True):
        where = f" at {ch.corner}" if ch.corner else ""
        if np.isfinite(lo) and np.isfinite(hi):
            band = f"in [{lo:g}, {hi:g}] {ch.unit}".rstrip()
        else:
            band = f"in the band between {ch.soft} and {ch.hard}"
        out.append(Signal(ch.input, ch.unit, f"{ch.command} of the damper{where}, {band}"))
    return tuple(out)


def _used(expr: ca.SX, sym: ca.SX) -> list[int]:
    return [i for i in range(sym.numel()) if ca.depends_on(expr, sym[i])]


def input_stage(plant: Plant, kind: str) -> tuple[ca.Function, tuple[str, ...]]:
    """The command-to-input map of ``kind`` and the projection, as one SX Function.

    Parameters
    ----------
    plant : Plant
        The vehicle (its channels and parameter values).
    kind : {"coefficient", "force", "level", "input"}
        What the commands are.

    Returns
    -------
    fn : casadi.Function
        ``u = fn(cmd, meas)``: each damper's input for the commands ``cmd``
        (n_channels,), at the measurements ``meas`` (the entries named by ``names``),
        projected onto its admissible set.
    names : tuple of str
        The measurements ``fn`` reads (the relative velocities and, where the map or
        the projection needs them, the band's ends), in the order of ``meas``.

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> fn, names = input_stage(Plant(car), "force")
    >>> names  # the coefficient -F v / v² needs the velocity only
    ('damper_vel',)
    >>> round(float(fn(-200.0, 0.1)), 6), float(fn(-800.0, 0.1))  # the second clipped
    (2000.0, 4000.0)
    """
    n = plant.n_channels
    cmd = ca.SX.sym("cmd", n)
    y = ca.SX.sym("y", len(plant.measurement_names))
    u = _stage(plant, kind, cmd, y)
    used = _used(u, y)
    meas = ca.vertcat(*[y[i] for i in used]) if used else ca.SX(0, 1)
    fn = ca.Function("input_stage", [cmd, meas], [u], ["cmd", "meas"], ["u"])
    return fn, tuple(plant.measurement_names[i] for i in used)


def _stage(plant: Plant, kind: str, cmd: ca.SX, y: ca.SX) -> ca.SX:
    iv, isoft, ihard = (
        plant.index([getattr(c, a) for c in plant.channels]).tolist()
        for a in ("velocity", "soft", "hard")
    )
    out = []
    for k, ch in enumerate(plant.channels):
        v, soft, hard = y[iv[k]], y[isoft[k]], y[ihard[k]]
        u = symbolic_input(ch, kind, cmd[k], v, soft, hard)
        out.append(ch.admissible(u, soft, hard))
    m = plant.model
    return ca.densify(ca.substitute(ca.vertcat(*out), m.p, ca.DM(plant.p)))


def law_code(law: Law, plant: Plant, dt: float, label: str) -> ControllerCode:
    """A memoryless law as package code: CasADi's C of law, map and projection together.

    The package's inputs are the entries of the measurement vector, the plant state
    (``state:<name>``) and the road now (``road:<name>``) that the law, the map or the
    projection reads, in that order.

    Parameters
    ----------
    law : Law
        The law (:meth:`Controller.law`).
    plant : Plant
        The vehicle.
    dt : float
        Sample time [s].
    label : str
        The controller, for the README.

    Returns
    -------
    ControllerCode

    Examples
    --------
    >>> from suspopt.control import Skyhook
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> plant = Plant(car)
    >>> code = law_code(Skyhook().law(plant), plant, 1e-3, "Skyhook")
    >>> [s.name for s in code.inputs], [s.unit for s in code.commands]
    (['damper_vel', 'sprung_vel'], ['N s/m'])
    """
    m = plant.model
    y = ca.SX.sym("y", len(plant.measurement_names))
    x = ca.SX.sym("x", m.nx)
    w = ca.SX.sym("w", m.nw)
    u = _stage(plant, law.kind, law.function(y, x, w), y)
    inputs = [measured(plant, plant.measurement_names[i]) for i in _used(u, y)]
    inputs += [state_input(plant, i) for i in _used(u, x)]
    inputs += [road_input(plant, i) for i in _used(u, w)]
    sym = {"y": y, "x": x, "w": w}
    args = ca.vertcat(*[sym[s.source][s.index] for s in inputs]) if inputs else ca.SX(0, 1)
    fn = ca.Function("PREFIX_law", [args], [u])
    src, header = generated("PREFIX_law", [fn], {"casadi_int": "int"})
    state = work_members([fn], "int")
    step = (
        "  c->arg[0] = meas;\n  c->res[0] = commands;\n"
        "  if (PREFIX_law(c->arg, c->res, c->iw, c->w, 0)) return -2;\n"
    )
    what = {
        "coefficient": "a damping coefficient per damper",
        "force": "a force request per damper",
        "level": "a level in the band per damper (0 soft, 1 hard)",
    }[law.kind]
    behaviour = (
        f"`PREFIX_step` evaluates the law ({label}: {what}), turns each command into the "
        "damper's input by the damper's own inverse (at the measured relative velocity and "
        "band) and projects it onto the damper's admissible set. The law has no memory: "
        "`PREFIX_reset` has nothing to forget and the status is 0 for every finite input."
    )
    return ControllerCode(
        label=label,
        dt=dt,
        inputs=tuple(inputs),
        preview=(),
        preview_samples=0,
        commands=_command_signals(plant),
        files={"PREFIX_law.c": src, "PREFIX_law.h": header},
        includes=("PREFIX_law.h",),
        state=state,
        init="",
        reset="",
        step=step,
        behaviour=behaviour,
    )


#: The controllers with C of their own (memory, a solver): class -> ``writer(ctrl, plant)``
#: giving its :class:`ControllerCode`. Each export module that writes one registers itself
#: here when :mod:`suspopt.export` imports it (``export.mpc``: the QP MPC), so that this
#: module imports none of them (they import it).
CODE_WRITERS: dict[type, Callable[[Controller, Plant], ControllerCode]] = {}


def controller_code(ctrl: Controller, plant: Plant) -> ControllerCode:
    """What ``ctrl`` puts into a package for ``plant``.

    A controller with a :meth:`~suspopt.control.Controller.law` exports through
    :func:`law_code` (a new law needs nothing here); a controller with memory or a solver
    exports through the module of :mod:`suspopt.export` that writes its C (registered in
    ``CODE_WRITERS``).

    Parameters
    ----------
    ctrl : Controller
        The controller.
    plant : Plant
        The vehicle.

    Returns
    -------
    ControllerCode

    Raises
    ------
    ValueError
        The controller has no memoryless law and no C of its own.

    Examples
    --------
    >>> from suspopt.control import Hybrid
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> controller_code(Hybrid(), Plant(car)).label
    'Hybrid(alpha=0.7)'
    """
    for kind, writer in CODE_WRITERS.items():
        if isinstance(ctrl, kind):
            return writer(ctrl, plant)
    law = ctrl.law(plant)
    if law is not None:
        return law_code(law, plant, ctrl.dt, ctrl.label)
    raise ValueError(
        f"{_WHERE}: {type(ctrl).__name__} has no memoryless law to export and no C of its "
        "own; the classic laws export."
    )


# ----------------------------------------------------------------- the writer
def _safe_commands(plant: Plant, code: ControllerCode) -> list[str]:
    """C expressions of each damper's safe input: the soft end of its range."""
    names = [s.name for s in code.inputs]
    out = []
    for ch, lo in zip(plant.channels, plant.command_min, strict=True):
        if np.isfinite(lo):
            out.append(c_double(float(lo)))
        elif ch.soft in names:
            k = names.index(ch.soft)
            out.append(f"(isfinite(meas[{k}]) ? meas[{k}] : 0.0)")
        else:
            out.append("0.0")
    return out


def _list(prefix: str, what: str, items) -> str:
    body = "".join(f"  {c_string(s)},\n" for s in items)
    return f"const char *const {prefix}_{what}[] = {{\n{body}  0\n}};\n"


def _header(prefix: str, code: ControllerCode, model: Model) -> str:
    P = prefix.upper()
    unused = "  int unused;\n"

    def table(sigs):
        return "".join(
            f" *   [{i}] {s.name}" + (f" [{s.unit}]" if s.unit else "") + f": {s.text}\n"
            for i, s in enumerate(sigs)
        )

    return (
        f"/* {prefix}: {code.label} for {model.name}, sample time {code.dt:g} s.\n"
        f" * Generated by suspopt {__version__}; see README.md.\n *\n"
        f" * meas ({P}_N_INPUTS):\n{table(code.inputs)}"
        + (
            f" * preview ({P}_N_PREVIEW_ROWS x {P}_N_PREVIEW_SAMPLES, sample k of row i at\n"
            f" *   preview[k * {P}_N_PREVIEW_ROWS + i], k = 0 now, k dt ahead):\n"
            f"{table(code.preview)}"
            if code.preview
            else " * preview: none (pass NULL)\n"
        )
        + f" * commands ({P}_N_COMMANDS):\n{table(code.commands)} */\n"
        f"#ifndef {P}_H\n#define {P}_H\n\n"
        f"#define {P}_N_INPUTS {len(code.inputs)}\n"
        f"#define {P}_N_PREVIEW_ROWS {len(code.preview)}\n"
        f"#define {P}_N_PREVIEW_SAMPLES {code.preview_samples}\n"
        f"#define {P}_N_COMMANDS {len(code.commands)}\n"
        f"/* sample time [s] */\n#define {P}_DT {c_double(code.dt)}\n\n"
        "/* statuses of PREFIX_step */\n"
        f"#define {P}_OK 0\n#define {P}_FALLBACK 1\n#define {P}_BAD_INPUT (-1)\n"
        f"#define {P}_FAILED (-2)\n\n"
        '#ifdef __cplusplus\nextern "C" {\n#endif\n\n'
        "/* names and units, each list ended by a null pointer */\n"
        + "".join(
            f"extern const char *const PREFIX_{w}[];\n"
            for w in (
                "input_names",
                "input_units",
                "preview_names",
                "preview_units",
                "command_names",
                "command_units",
            )
        )
        + "\n/* the controller's memory: allocate it statically, PREFIX_init it once */\n"
        + f"typedef struct {{\n{code.state or unused}}} PREFIX_t;\n\n"
        "/* set the memory up; 0 on success */\nint PREFIX_init(PREFIX_t *c);\n"
        "/* forget the past (the next step starts afresh) */\nvoid PREFIX_reset(PREFIX_t *c);\n"
        "/* one sample: commands from meas and preview; PREFIXU_OK, PREFIXU_FALLBACK, or\n"
        "   PREFIXU_BAD_INPUT / PREFIXU_FAILED with the safe commands (each damper soft) */\n"
        "int PREFIX_step(PREFIX_t *c, const double *meas, const double *preview, "
        "double *commands);\n"
        "/* sizeof(PREFIX_t) [bytes], for a harness that allocates it */\n"
        "unsigned long PREFIX_memory_size(void);\n\n"
        f"#ifdef __cplusplus\n}}\n#endif\n\n#endif /* {P}_H */\n"
    )


def _wrapper(prefix: str, code: ControllerCode, plant: Plant) -> str:
    P = prefix.upper()
    safe = "".join(f"  commands[{j}] = {e};\n" for j, e in enumerate(_safe_commands(plant, code)))
    includes = "".join(f'#include "{h}"\n' for h in code.includes)
    return (
        "/* The calls of PREFIX.h (generated by suspopt; see README.md). */\n"
        f'#include <math.h>\n#include <string.h>\n#include "PREFIX.h"\n{includes}\n'
        + _list(prefix, "input_names", [s.name for s in code.inputs])
        + _list(prefix, "input_units", [s.unit for s in code.inputs])
        + _list(prefix, "preview_names", [s.name for s in code.preview])
        + _list(prefix, "preview_units", [s.unit for s in code.preview])
        + _list(prefix, "command_names", [s.name for s in code.commands])
        + _list(prefix, "command_units", [s.unit for s in code.commands])
        + "\nstatic void PREFIX_safe(const double *meas, double *commands) {\n"
        f"  (void) meas;\n{safe}}}\n\n"
        "int PREFIX_init(PREFIX_t *c) {\n  memset(c, 0, sizeof *c);\n"
        f"{code.init}  PREFIX_reset(c);\n  return 0;\n}}\n\n"
        "unsigned long PREFIX_memory_size(void) {\n"
        "  return (unsigned long) sizeof(PREFIX_t);\n}\n\n"
        f"void PREFIX_reset(PREFIX_t *c) {{\n  (void) c;\n{code.reset}}}\n\n"
        "int PREFIX_step(PREFIX_t *c, const double *meas, const double *preview, "
        "double *commands) {\n  int status = 0, i;\n"
        f"  for (i = 0; i < {P}_N_INPUTS; ++i)\n"
        "    if (!isfinite(meas[i])) goto unsafe;\n"
        f"  for (i = 0; i < {P}_N_PREVIEW_ROWS * {P}_N_PREVIEW_SAMPLES; ++i)\n"
        "    if (!isfinite(preview[i])) goto unsafe;\n"
        f"  {{\n{code.step}  }}\n"
        f"  for (i = 0; i < {P}_N_COMMANDS; ++i)\n"
        "    if (!isfinite(commands[i])) {\n"
        f"      PREFIX_safe(meas, commands);\n      return {P}_FAILED;\n    }}\n"
        "  return status;\nunsafe:\n  PREFIX_safe(meas, commands);\n"
        f"  return {P}_BAD_INPUT;\n}}\n"
    )


def _sources(code: ControllerCode) -> list[str]:
    return ["PREFIX.c"] + sorted(n for n in code.files if n.endswith(".c"))


def _makefile(prefix: str, code: ControllerCode) -> str:
    strict = [n for n in _sources(code) if n not in code.relaxed]
    relaxed = [n for n in _sources(code) if n in code.relaxed]
    flags = " ".join(f for f in CFLAGS if f != "-fvisibility=hidden")
    return (
        f"# libPREFIX.a: {code.label} (generated by suspopt; see README.md)\n"
        f"CFLAGS ?= {flags}\n"
        "# vendored solver code: every warning shown, none an error\n"
        "CFLAGS_RELAXED ?= $(filter-out -Werror,$(CFLAGS))\n"
        "ARFLAGS = rcs\n\n"
        f"STRICT = {' '.join(strict)}\nRELAXED = {' '.join(relaxed)}\n"
        "OBJ = $(STRICT:.c=.o) $(RELAXED:.c=.o)\n\n"
        "libPREFIX.a: $(OBJ)\n\t$(AR) $(ARFLAGS) $@ $(OBJ)\n\n"
        "$(STRICT:.c=.o): %.o: %.c $(wildcard *.h)\n\t$(CC) $(CFLAGS) -c $< -o $@\n\n"
        + (
            "$(RELAXED:.c=.o): %.o: %.c $(wildcard *.h)\n\t$(CC) $(CFLAGS_RELAXED) -c $< -o $@\n\n"
            if relaxed
            else ""
        )
        + "clean:\n\trm -f $(OBJ) libPREFIX.a\n\n.PHONY: clean\n"
    )


def _cmake(prefix: str, code: ControllerCode) -> str:
    return (
        f"# {code.label} (generated by suspopt; see README.md)\n"
        "cmake_minimum_required(VERSION 3.10)\nproject(PREFIX C)\n"
        f"add_library(PREFIX STATIC {' '.join(_sources(code))})\n"
        "set_target_properties(PREFIX PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)\n"
        "target_include_directories(PREFIX PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})\n"
        "if(NOT MSVC)\n  target_link_libraries(PREFIX PUBLIC m)\n"
        "  target_compile_options(PREFIX PRIVATE -Wall -Wextra)\nendif()\n"
    )


def _readme(prefix: str, code: ControllerCode, plant: Plant, struct_note: str) -> str:
    def rows(sigs):
        if not sigs:
            return "none\n"
        out = "| index | name | unit | meaning |\n|---|---|---|---|\n"
        for i, s in enumerate(sigs):
            out += f"| {i} | `{s.name}` | {s.unit or '-'} | {s.text} |\n"
        return out

    m = plant.model
    relaxed = " (the vendored solver files: see the Makefile)" if code.relaxed else ""
    params = ", ".join(f"{n} = {v:g}" for n, v in zip(m.param_names, plant.p, strict=True))
    safe = ", ".join(
        f"`{s.name}` = "
        + (f"{e} {s.unit}".rstrip() if "meas" not in e else "the measured soft force")
        for s, e in zip(code.commands, _safe_commands(plant, code), strict=True)
    )
    preview = (
        f"`preview` holds {len(code.preview)} road signals at {code.preview_samples} samples "
        f"(now and every {code.dt:g} s ahead): signal i at sample k is "
        "`preview[k * PREFIXU_N_PREVIEW_ROWS + i]`.\n\n" + rows(code.preview)
        if code.preview
        else "This controller reads no preview: pass `NULL`.\n"
    )
    return f"""# {prefix}: {code.label}

A semi-active suspension controller for the model `{m.name}`, generated by suspopt
{__version__}. Plain C99: no allocation, no library but `libm`, no global state (all memory
is in `PREFIX_t`, so several instances may run side by side).

## Timing

Call `PREFIX_step` every **{code.dt:g} s** (`PREFIXU_DT`), with the measurements taken at
the sample; apply its commands until the next sample (zero-order hold).

## API

```c
#include "PREFIX.h"
static PREFIX_t ctrl;                 /* {struct_note} */
double meas[PREFIXU_N_INPUTS], commands[PREFIXU_N_COMMANDS];
PREFIX_init(&ctrl);                   /* once; 0 on success */
/* every PREFIXU_DT seconds: */
int status = PREFIX_step(&ctrl, meas, {"preview" if code.preview else "NULL"}, commands);
PREFIX_reset(&ctrl);                  /* to start afresh (after a stop) */
```

## Inputs `meas` (SI units)

{rows(code.inputs)}
## Preview

{preview}
## Commands (each damper's input, admissible)

{rows(code.commands)}
## What a step does

{code.behaviour}

## Failure behaviour

- `PREFIXU_OK` (0): the commands are the controller's.
- `PREFIXU_FALLBACK` (1): the controller could not compute its command and used its
  documented fallback (above); the commands are admissible.
- `PREFIXU_BAD_INPUT` (-1): an input or preview value is not finite (NaN or inf); the
  commands are the safe ones, every damper at the soft end of its range: {safe}.
- `PREFIXU_FAILED` (-2): an internal evaluation failed or gave a non-finite command; the
  safe commands as for -1.

## Build

`make` gives `libPREFIX.a` (flags in `CFLAGS`); CMake: `add_subdirectory` this folder and
link the target `PREFIX`. The sources build without a warning under
`-std=c99 -Wall -Wextra -Werror`{relaxed}.

## Made for

`{m.name}` with the parameters {params}. The controller's numbers (gains, bands, damper
ranges) are those of these values; export again for another vehicle.
""".replace("PREFIXU", prefix.upper()).replace("PREFIX", prefix)


def _manifest(prefix: str, code: ControllerCode, plant: Plant) -> str:
    def sig(s):
        where = {"source": s.source, "index": s.index} if s.source else {}
        return {"name": s.name, "unit": s.unit, "text": s.text, **where}

    data = {
        "format": "suspopt-controller/1",
        "relaxed": [n.replace("PREFIX", prefix) for n in code.relaxed],
        "prefix": prefix,
        "controller": code.label,
        "model": plant.model.name,
        "suspopt": __version__,
        "dt_s": code.dt,
        "inputs": [sig(s) for s in code.inputs],
        "preview": [sig(s) for s in code.preview],
        "preview_samples": code.preview_samples,
        "commands": [sig(s) for s in code.commands],
        "params": dict(zip(plant.model.param_names, map(float, plant.p), strict=True)),
    }
    return json.dumps(data, indent=2) + "\n"


def package_files(prefix: str, code: ControllerCode, plant: Plant) -> dict[str, str]:
    """Every file of the package but its README, the ``PREFIX`` placeholders replaced.

    Parameters
    ----------
    prefix : str
        The C prefix.
    code : ControllerCode
        The controller's part.
    plant : Plant
        The vehicle it is for.

    Returns
    -------
    dict of str to str
        File name -> text: the header, the calls, the controller's files, Makefile,
        CMakeLists.txt and the manifest.

    Examples
    --------
    >>> from suspopt.control import ADD
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> plant = Plant(car)
    >>> sorted(package_files("add", controller_code(ADD(), plant), plant))
    ['CMakeLists.txt', 'Makefile', 'add.c', 'add.h', 'add_law.c', 'add_law.h', 'controller.json']
    """

    def named(text: str) -> str:
        return text.replace("PREFIXU", prefix.upper()).replace("PREFIX", prefix)

    files = {named(k): named(v) for k, v in code.files.items()}
    files[f"{prefix}.h"] = named(_header(prefix, code, plant.model))
    files[f"{prefix}.c"] = named(_wrapper(prefix, code, plant))
    files["Makefile"] = named(_makefile(prefix, code))
    files["CMakeLists.txt"] = named(_cmake(prefix, code))
    files[MANIFEST] = _manifest(prefix, code, plant)
    return files


def build(directory, library, *, flags=(), cc: str | None = None) -> Path:
    """Compile an exported package into a shared library (for a harness or a test).

    Parameters
    ----------
    directory : str or path
        The package (:func:`controller`).
    library : str or path
        The shared library to write.
    flags : sequence of str
        Extra compiler flags (``-fsanitize=address,undefined``, ``-O3 -march=native``).
    cc : str, optional
        The compiler (default ``$CC``, gcc or cc).

    Returns
    -------
    Path
        ``library``, absolute (ready for ``ctypes.CDLL``).

    Raises
    ------
    SuspoptError
        No compiler, or the package does not compile.

    Examples
    --------
    >>> import ctypes, tempfile
    >>> from suspopt.control import ADD
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> tmp = Path(tempfile.mkdtemp())
    >>> lib = ctypes.CDLL(str(build(controller(ADD(), car, tmp / "add"), tmp / "add.so")))
    >>> lib.suspopt_ctrl_memory_size() > 0
    True
    """
    folder = Path(directory)
    meta = json.loads((folder / MANIFEST).read_text())
    relaxed = set(meta.get("relaxed", ()))
    cc = cc or compiler(_WHERE, "the package is compiled to build it")
    sources = sorted(p.name for p in folder.glob("*.c"))
    strict = [str(folder / n) for n in sources if n not in relaxed]
    loose = [str(folder / n) for n in sources if n in relaxed]
    out = Path(library).absolute()
    with tempfile.TemporaryDirectory() as tmp:
        units = []
        for group, fl in ((strict, CFLAGS), (loose, [f for f in CFLAGS if f != "-Werror"])):
            for src in group:
                obj = str(Path(tmp, Path(src).stem + ".o"))
                cmd = [cc, *fl, "-fvisibility=default", *flags, "-I", str(folder), "-c", src]
                units.append((Path(src).name, cmd + ["-o", obj], obj))
        # one compiler per core; the first failure (in file order) is the one reported
        with ThreadPoolExecutor(max_workers=max(1, os.cpu_count() or 1)) as pool:
            jobs = [pool.submit(compile, _WHERE, name, cmd) for name, cmd, _ in units]
        for job in jobs:
            job.result()
        objs = [obj for *_, obj in units]
        compile(_WHERE, "the package", [cc, "-shared", *flags, "-o", str(out), *objs, "-lm"])
    return out


def _checked_directory(directory) -> Path:
    if not isinstance(directory, (str, os.PathLike)):
        raise ValueError(
            f"{_WHERE}: directory must be a folder name (str or path); got {directory!r}."
        )
    d = Path(os.fspath(directory)).expanduser()
    if d.exists() and not d.is_dir():
        raise ValueError(f"{_WHERE}: directory {str(d)!r} is a file; give a folder.")
    if d.is_dir() and any(d.iterdir()) and not (d / MANIFEST).is_file():
        raise ValueError(
            f"{_WHERE}: directory {str(d)!r} holds files of something else (no {MANIFEST}); "
            "give an empty or new folder, or one an earlier export wrote."
        )
    parent = d.parent if str(d.parent) else Path(".")
    if not parent.is_dir():
        raise ValueError(
            f"{_WHERE}: directory {str(d)!r}: the folder {str(parent)!r} does not exist."
        )
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(
            f"{_WHERE}: directory {str(d)!r}: the folder {str(parent)!r} is not writable."
        )
    return d


def controller(
    ctrl: Controller,
    model: Model,
    directory,
    *,
    dt: float | None = None,
    params: Mapping[str, float] | None = None,
    prefix: str = "suspopt_ctrl",
) -> Path:
    """Write ``ctrl`` for ``model`` as a self-contained C99 package in ``directory``.

    See the module docstring for the files. The package is compiled once with
    ``-std=c99 -Wall -Wextra -Werror`` before the folder is written; the folder is written
    whole or not at all (an earlier export's folder is replaced).

    Parameters
    ----------
    ctrl : Controller
        A classic law (any controller with a :meth:`~suspopt.control.Controller.law`) or a
        :class:`~suspopt.mpc.SemiActiveMPC`.
    model : Model
        The vehicle with its semi-active dampers.
    directory : str or path
        The package's folder (new, empty, or an earlier export's).
    dt : float, optional
        Sample time [s], > 0; default the controller's own ``dt``. Another value is the
        controller with that ``dt`` (a law's gains are designed at it).
    params : Mapping[str, float], optional
        Parameter values overriding the model's defaults (the numbers the C carries).
    prefix : str
        The C prefix of every name (a C identifier of up to 31 characters; default
        ``"suspopt_ctrl"``).

    Returns
    -------
    Path
        The folder.

    Raises
    ------
    ValueError
        A bad argument (the message names it), or a controller that cannot be exported.
    SuspoptError
        No C compiler, or the package does not compile.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from suspopt.control import Skyhook
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> out = controller(Skyhook(), car, pathlib.Path(tempfile.mkdtemp()) / "sky")
    >>> sorted(p.name for p in out.iterdir())[:3]
    ['CMakeLists.txt', 'Makefile', 'README.md']
    """
    if not isinstance(ctrl, Controller):
        raise ValueError(
            f"{_WHERE}: ctrl must be a suspopt controller (a law of suspopt.control or a "
            f"SemiActiveMPC); got {type(ctrl).__name__}."
        )
    if not isinstance(prefix, str) or not _IDENT.fullmatch(prefix):
        raise ValueError(
            f"{_WHERE}: prefix must be a C identifier of 1 to 31 letters, digits and "
            f"underscores, not starting with a digit; got {prefix!r}."
        )
    target = _checked_directory(directory)
    if dt is not None and dt != ctrl.dt:
        if "dt" not in {f.name for f in dataclasses.fields(ctrl)}:
            raise ValueError(
                f"{_WHERE}: dt = {dt!r} s differs from the controller's {ctrl.dt:g} s; set it "
                f"in the controller's settings ({type(ctrl).__name__})."
            )
        ctrl = dataclasses.replace(ctrl, dt=dt)
    plant = Plant(model, params)
    code = controller_code(ctrl, plant)
    files = package_files(prefix, code, plant)
    stage = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        for name, text in files.items():
            (stage / name).write_text(text, encoding="utf-8")
        with tempfile.TemporaryDirectory() as tmp:
            # the strict flags' check; -O0: the Makefile's -O2 build is the tests' to check
            lib = ctypes.CDLL(str(build(stage, Path(tmp, "check.so"), flags=("-O0",))))
            size_of = getattr(lib, f"{prefix}_memory_size")
            size_of.restype = ctypes.c_ulong
            nbytes = int(size_of())
        note = f"{nbytes} bytes on {platform.machine() or 'this machine'}"
        (stage / "README.md").write_text(_readme(prefix, code, plant, note), encoding="utf-8")
        meta = json.loads(files[MANIFEST])
        meta["memory_bytes"] = nbytes  # sizeof(PREFIX_t) where the export ran
        (stage / MANIFEST).write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
        _replace_folder(stage, target)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return target


def _replace_folder(stage: Path, target: Path) -> None:
    """Move ``stage`` to ``target``, an earlier ``target`` removed only once it is in place."""
    os.chmod(stage, 0o777 & ~_umask())
    if not target.exists():
        os.replace(stage, target)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old.", dir=target.parent))
    os.replace(target, old / "x")
    try:
        os.replace(stage, target)
    except OSError:
        os.replace(old / "x", target)
        raise
    shutil.rmtree(old, ignore_errors=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask

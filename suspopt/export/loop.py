"""A vehicle with an exported controller in the loop, for the FMU (:class:`ClosedLoop`).

``export.fmu(ClosedLoop(model, controller), path, dt=controller.dt)`` writes a
co-simulation FMU whose only inputs are the road (and any control input no controller
commands): before each step the controller's C package (:func:`suspopt.export.controller`'s
code) reads its measurements, computed by CasADi's C of the plant's measurement vector at
the state, the commands in force and the road at the step's start, and sets each damper's
input, which the FMU then reports as an output. This is the closed loop of
:func:`suspopt.control.evaluate` with the recording step equal to the controller's sample
time.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca

from ..control.laws import Controller
from ..control.plant import Plant
from ..models.core import Model
from .ccode import generated, work_members
from .package import controller_code, package_files

__all__ = ["ClosedLoop", "LoopCode", "loop_code"]

_WHERE = "export.fmu"
#: The C prefix of the controller inside a closed-loop FMU.
PREFIX = "fmu_ctrl"


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """A vehicle and a controller, to be exported together as one FMU.

    Attributes
    ----------
    model : Model
        The vehicle, with its semi-active dampers.
    controller : Controller
        A controller that exports (:func:`~suspopt.export.package.controller_code`) and
        reads no road preview (the FMU does not know the road ahead).
    params : Mapping[str, float], optional
        Parameter values the controller is made for (and the FMU's parameter defaults).
    """

    model: Model
    controller: Controller
    params: Mapping[str, float] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.model, Model):
            raise ValueError(
                f"ClosedLoop: model must be a suspopt Model; got {type(self.model).__name__}."
            )
        if not isinstance(self.controller, Controller):
            raise ValueError(
                "ClosedLoop: controller must be a suspopt controller; got "
                f"{type(self.controller).__name__}."
            )


@dataclass(frozen=True)
class LoopCode:
    """The closed loop's part of an FMU: the controller's files and the loop's C.

    Attributes
    ----------
    model : Model
        The vehicle with the closed loop's parameter values as defaults.
    label : str
        The controller, for the FMU's description.
    commanded : tuple of str
        The inputs the controller sets (each damper's), outputs of the FMU.
    files : Mapping[str, str]
        ``loop.c``, ``loop.h``, ``loop_in.c``, ``loop_in.h`` and the controller package's
        C files.
    sources : tuple of str
        The C files among ``files``.
    """

    model: Model
    label: str
    commanded: tuple[str, ...]
    files: Mapping[str, str]
    sources: tuple[str, ...]


def loop_code(loop: ClosedLoop, dt: float) -> LoopCode:
    """The C of ``loop`` at the sample time ``dt``.

    Parameters
    ----------
    loop : ClosedLoop
        The vehicle and the controller.
    dt : float
        The FMU's step [s]: must be the controller's sample time.

    Returns
    -------
    LoopCode

    Raises
    ------
    ValueError
        ``dt`` is not the controller's sample time, or the controller reads a road
        preview or does not export.

    Examples
    --------
    >>> from suspopt.control import Skyhook
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> code = loop_code(ClosedLoop(car, Skyhook()), 1e-3)
    >>> code.commanded, code.sources
    (('u',), ('fmu_ctrl.c', 'fmu_ctrl_law.c', 'loop.c', 'loop_in.c'))
    """
    ctrl = loop.controller
    if abs(dt - ctrl.dt) > 1e-12 * ctrl.dt:
        raise ValueError(
            f"{_WHERE}: dt = {dt!r} s must be the controller's sample time {ctrl.dt!r} s in a "
            "closed loop (the controller runs once per FMU step)."
        )
    plant = Plant(loop.model, loop.params)
    code = controller_code(ctrl, plant)
    if code.preview:
        raise ValueError(
            f"{_WHERE}: {ctrl.label} reads a road preview of {code.preview_samples} samples; "
            "a closed-loop FMU knows only the road now (export it without preview)."
        )
    m = plant.model
    source = {"y": plant.measure(m.x, m.u, m.w, m.p), "x": m.x, "w": m.w}
    entries = [source[s.source][s.index] for s in code.inputs]
    fin = ca.Function(
        "fmu_loop_in", [m.x, m.u, m.w, m.p], [ca.densify(ca.vertcat(*entries, ca.SX(0, 1)))]
    )
    src, header = generated("loop_in", [fin])
    u_of = [m.input_names.index(ch.input) for ch in plant.channels]
    P = PREFIX.upper()
    loop_h = (
        "/* The controller in the FMU's loop (generated by suspopt.export.fmu). */\n"
        "#ifndef FMU_LOOP_H\n#define FMU_LOOP_H\n\n"
        f'#include "{PREFIX}.h"\n\n'
        "typedef struct {\n"
        f"    {PREFIX}_t ctrl;\n"
        + work_members([fin], "long long int", "    ")
        + f"    double in[{P}_N_INPUTS + 1];\n    double cmd[{P}_N_COMMANDS + 1];\n"
        "} fmu_loop_t;\n\n"
        "int fmu_loop_init(fmu_loop_t* l);\nvoid fmu_loop_reset(fmu_loop_t* l);\n"
        "/* the controller's commands into u from the state x, the commands in force u,\n"
        "   the road w and the parameters p; the controller's status */\n"
        "int fmu_loop_command(fmu_loop_t* l, const double* x, double* u, const double* w,\n"
        "                     const double* p);\n\n#endif\n"
    )
    targets = ", ".join(str(i) for i in u_of)
    loop_c = (
        "/* The controller in the FMU's loop (generated by suspopt.export.fmu). */\n"
        '#include "loop.h"\n#include "loop_in.h"\n\n'
        f"static const int fmu_loop_u[{P}_N_COMMANDS] = {{{targets}}};\n\n"
        f"int fmu_loop_init(fmu_loop_t* l) {{ return {PREFIX}_init(&l->ctrl); }}\n\n"
        f"void fmu_loop_reset(fmu_loop_t* l) {{ {PREFIX}_reset(&l->ctrl); }}\n\n"
        "int fmu_loop_command(fmu_loop_t* l, const double* x, double* u, const double* w,\n"
        "                     const double* p) {\n"
        "    int j, status;\n"
        "    l->arg[0] = x;\n    l->arg[1] = u;\n    l->arg[2] = w;\n    l->arg[3] = p;\n"
        "    l->res[0] = l->in;\n"
        "    fmu_loop_in(l->arg, l->res, l->iw, l->w, 0);\n"
        f"    status = {PREFIX}_step(&l->ctrl, l->in, 0, l->cmd);\n"
        f"    for (j = 0; j < {P}_N_COMMANDS; ++j) u[fmu_loop_u[j]] = l->cmd[j];\n"
        "    return status;\n}\n"
    )
    files = {
        name: text
        for name, text in package_files(PREFIX, code, plant).items()
        if name.endswith((".c", ".h"))
    }
    files.update({"loop.h": loop_h, "loop.c": loop_c, "loop_in.c": src, "loop_in.h": header})
    defaults = m.with_params(**dict(zip(m.param_names, map(float, plant.p), strict=True)))
    return LoopCode(
        model=defaults,
        label=code.label,
        commanded=tuple(ch.input for ch in plant.channels),
        files=files,
        sources=tuple(sorted(n for n in files if n.endswith(".c"))),
    )

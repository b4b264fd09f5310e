"""The controller package's contract (the part a controller contributes).

The package writer (header, wrapper, Makefile, CMake, README) lands from the main line;
this module holds what a controller's code generator needs of it meanwhile: the
:class:`Signal` and :class:`ControllerCode` records and :func:`input_stage`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..control.commands import symbolic_input
from ..control.plant import Plant

__all__ = ["ControllerCode", "Signal", "input_stage"]


@dataclass(frozen=True)
class Signal:
    """One entry of a vector of the exported step.

    Parameters
    ----------
    name : str
        The signal's name, e.g. ``"damper_vel[FL]"``, ``"x:zs"``, ``"zr[FL]"``.
    unit : str
        Its unit (``"m/s"``, ``"N"``, ``"N s/m"``, ``"-"``).
    text : str
        One line for the header comment and the README.
    """

    name: str
    unit: str
    text: str


@dataclass(frozen=True)
class ControllerCode:
    """What a controller contributes to an exported package.

    Parameters
    ----------
    label : str
        The controller's label.
    dt : float
        Sample time [s].
    inputs : tuple of Signal
        The measurement vector of step(), in order.
    preview : tuple of Signal
        Rows of the road preview; () when none.
    preview_samples : int
        Columns of the preview: now and the samples ahead at dt (0 if none).
    commands : tuple of Signal
        step()'s outputs: each damper's input, admissible.
    files : Mapping[str, str]
        Extra files, name -> text: ``*.c`` compiled, ``*.h`` included.
    cflags_relaxed : tuple of str
        Of ``files``, those compiled without -Werror (vendored).
    state : str
        C struct members: the controller's memory.
    init : str
        C statements of PREFIX_init.
    reset : str
        C statements of PREFIX_reset.
    step : str
        C statements of PREFIX_step.
    behaviour : str
        README paragraphs (Markdown).
    """

    label: str
    dt: float
    inputs: tuple[Signal, ...]
    preview: tuple[Signal, ...]
    preview_samples: int
    commands: tuple[Signal, ...]
    files: Mapping[str, str]
    cflags_relaxed: tuple[str, ...]
    state: str
    init: str
    reset: str
    step: str
    behaviour: str


def input_stage(plant: Plant, kind: str) -> tuple[ca.Function, tuple[str, ...]]:
    """Each damper's input for commands of ``kind``, projected onto its admissible set.

    Parameters
    ----------
    plant : Plant
        The vehicle.
    kind : str
        The command kind.

    Returns
    -------
    tuple
        ``(function, names)``: an SX Function of (cmd[n_channels], used measurements)
        and the measurement names it reads.
    """
    chans = plant.channels
    names = []
    for c in chans:
        for n in (c.velocity, c.soft, c.hard):
            if n not in names:
                names.append(n)
    cmd = ca.SX.sym("cmd", len(chans))
    meas = ca.SX.sym("meas", len(names))
    out = []
    for k, c in enumerate(chans):
        v, s, h = (meas[names.index(n)] for n in (c.velocity, c.soft, c.hard))
        e = symbolic_input(c, kind, cmd[k], v, s, h)
        lo, hi = plant.command_min[k], plant.command_max[k]
        if np.isfinite(lo):
            e = ca.fmax(e, lo)
        if np.isfinite(hi):
            e = ca.fmin(e, hi)
        if c.lower is None:  # a force request: its band
            e = ca.fmin(ca.fmax(e, ca.fmin(s, h)), ca.fmax(s, h))
        out.append(e)
    u = ca.substitute(ca.vertcat(*out), plant.model.p, ca.DM(plant.p))
    return ca.Function("PREFIX_input_stage", [cmd, meas], [ca.densify(u)]), tuple(names)

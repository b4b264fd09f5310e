"""Commands to damper inputs, for any declared channel: one rule, numeric and symbolic.

A controller's command has a kind (:mod:`suspopt.control.laws`): a damping coefficient c
[N s/m], a requested force F on the body [N], a level λ in the band (0 soft, 1 hard) or
the damper's own ``"input"``. A damper's channel
(:class:`~suspopt.models.channels.ActuatorChannel`) declares the input that realises a
request of the kinds it takes directly (always ``"force"``, its native kind, and any
other, e.g. a valve's ``"level"``). Every other kind becomes a force request first, at
the damper's relative velocity v and the two ends of its band F_soft, F_hard:

    coefficient c  ->  F = -c v,
    level λ        ->  F = F_soft + clip(λ, 0, 1) (F_hard - F_soft),

and goes through the channel's force inverse. The damper projects whatever arrives onto
its admissible set.

:class:`CommandMap` is the numeric path (one compiled CasADi Function per command kind
over all channels, the parameters bound), used by the closed loop, the observer and the
nonlinear MPC's policy; :func:`symbolic_input` the symbolic one (the nonlinear MPC's
planning model). Both are the same expressions. :data:`V_EPS` is the one velocity below
which an inverse guards its division by v.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from ..models.channels import HARD, REQUEST, SOFT, V_GUARD, VELOCITY, ActuatorChannel

__all__ = ["COMMAND_KINDS", "V_EPS", "CommandMap", "request", "symbolic_input"]

#: Velocity below which a force request is turned into a coefficient through
#: -F v / V_EPS² rather than -F / v [m/s] (every conversion of a command uses it).
V_EPS = 1e-4
#: The command kinds a controller may give.
COMMAND_KINDS = ("coefficient", "force", "level", "input")


def _check_kind(where: str, kind: str) -> None:
    if kind not in COMMAND_KINDS:
        raise ValueError(
            f"{where}: unknown command kind {kind!r}; available: {', '.join(COMMAND_KINDS)}."
        )


def request(kind: str, cmd, v, soft, hard):
    """The force request [N] a command of ``kind`` stands for (numpy arrays or CasADi SX).

    Parameters
    ----------
    kind : {"coefficient", "force", "level"}
        What ``cmd`` is: a coefficient [N s/m], a force [N] or a level in the band [-].
    cmd, v, soft, hard : array_like or casadi.SX
        The command, the relative velocity [m/s] and the band's soft and hard ends [N].

    Returns
    -------
    ndarray or casadi.SX
        -c v, F, or F_soft + clip(λ, 0, 1) (F_hard - F_soft) [N].

    Examples
    --------
    >>> float(request("coefficient", 1000.0, 0.2, -60.0, -800.0))
    -200.0
    >>> float(request("level", 0.5, 0.2, -60.0, -800.0))
    -430.0
    """
    _check_kind("request", kind)
    if kind == "force":
        return cmd
    if kind == "coefficient":
        return -cmd * v
    if kind == "level":
        if isinstance(cmd, (ca.SX, ca.MX, ca.DM)):
            lam = ca.fmin(ca.fmax(cmd, 0.0), 1.0)
        else:
            lam = np.clip(cmd, 0.0, 1.0)
        return soft + lam * (hard - soft)
    raise ValueError("request: an 'input' command is the damper's input already.")


def symbolic_input(channel: ActuatorChannel, kind: str, cmd, v, soft, hard) -> ca.SX:
    """The input of ``channel`` for a command of ``kind``, as a CasADi expression.

    Parameters
    ----------
    channel : ActuatorChannel
        The damper.
    kind : {"coefficient", "force", "level", "input"}
        What ``cmd`` is.
    cmd, v, soft, hard : casadi.SX or float
        The command, the relative velocity [m/s] and the band's soft and hard ends [N]
        (symbols, model expressions or numbers).

    Returns
    -------
    casadi.SX
        The input, an expression of ``cmd``, ``v``, ``soft``, ``hard`` and the model's
        parameters.

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> e = symbolic_input(car.channels[0], "force", -200.0, 0.1, -30.0, -400.0)
    >>> round(float(ca.evalf(e)), 6)  # the coefficient -F v / v²
    2000.0
    """
    _check_kind("symbolic_input", kind)
    if kind == "input":
        return ca.SX(cmd)
    if kind in channel.inverse:
        expr, req = channel.inverse[kind], cmd
    else:
        expr, req = channel.inverse["force"], request(kind, cmd, v, soft, hard)
    return ca.substitute(
        [ca.SX(expr)],
        [REQUEST, VELOCITY, SOFT, HARD, V_GUARD],
        [ca.SX(req), ca.SX(v), ca.SX(soft), ca.SX(hard), ca.SX(V_EPS)],
    )[0]


class CommandMap:
    """Numeric conversion of commands into the inputs of a set of channels.

    Parameters
    ----------
    channels : sequence of ActuatorChannel
        The dampers, in the order of the commands.
    p_sym : casadi.SX
        The model's parameter vector (``Model.p``).
    p : ndarray
        Its numeric values (bound into the compiled functions).

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> cm = CommandMap(car.channels, car.p, car.param_values())
    >>> cm("level", [1.0], [0.1], [-30.0], [-400.0])
    array([4000.])
    """

    def __init__(self, channels: Sequence[ActuatorChannel], p_sym: ca.SX, p) -> None:
        self.channels = tuple(channels)
        n = len(self.channels)
        cmd, v, soft, hard = (ca.SX.sym(s, n) for s in ("cmd", "v", "soft", "hard"))
        p = ca.DM(np.asarray(p, dtype=float))
        self._fns = {}
        for kind in COMMAND_KINDS[:-1]:
            exprs = [
                symbolic_input(ch, kind, cmd[k], v[k], soft[k], hard[k])
                for k, ch in enumerate(self.channels)
            ]
            e = ca.substitute(ca.vertcat(*exprs), p_sym, p) if exprs else ca.SX(0, 1)
            self._fns[kind] = ca.Function(f"input_of_{kind}", [cmd, v, soft, hard], [ca.densify(e)])
        # the hot path: one call through preallocated buffers (no argument conversion)
        self._args = np.zeros((4, n))
        self._buffers = {}
        for kind, fn in self._fns.items():
            out = np.zeros(n)
            buf, trigger = fn.buffer()
            for i in range(4):
                buf.set_arg(i, memoryview(self._args[i]))
            buf.set_res(0, memoryview(out))
            self._buffers[kind] = (buf, trigger, out)

    def __call__(self, kind: str, cmd, v, soft, hard) -> np.ndarray:
        """The inputs, shape (n_channels,), for commands of ``kind`` at ``v``, ``soft``, ``hard``.

        ``cmd``, ``v`` [m/s], ``soft`` and ``hard`` [N] have one entry per channel; an
        ``"input"`` command is returned as it is.
        """
        if kind == "input":
            return np.asarray(cmd, dtype=float)
        entry = self._buffers.get(kind)
        if entry is None:
            _check_kind("CommandMap", kind)
        _, trigger, out = entry
        args = self._args
        args[0], args[1], args[2], args[3] = cmd, v, soft, hard
        trigger()
        return out.copy()

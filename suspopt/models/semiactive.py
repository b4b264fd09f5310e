"""Semi-active damper: a controllable coefficient that can only dissipate.

A semi-active damper (variable-orifice valve, MR or ER fluid) cannot push: with v the
relative velocity across it (``damper_vel``, positive in extension) and F the force it
exerts on the body, every realisable force satisfies

    F between -c_max v and -c_min v,   i.e.   F v <= 0   and   c_min v² <= -F v <= c_max v²,

and F = 0 whenever v = 0. :class:`SemiActive` takes its command as a model input and
*projects* it onto that set, so no controller can make the simulated damper produce an
inadmissible force; the model records the requested force (output ``damper_force_req``)
beside the realised one (the builder's ``damper_force``).

This module also reads the semi-active channels back from a built model
(:func:`semi_active_channels`) and checks recorded forces against the set
(:func:`admissibility_violation`), for the controllers and the MPC of ``suspopt.control``
and ``suspopt.mpc``.

References
----------
Karnopp D, Crosby MJ, Harwood RA (1974), Vibration control using semi-active force
generators, ASME J. Eng. Industry 96:619-626 (the dissipativity constraint).
Savaresi SM, Poussot-Vassal C, Spelta C, Sename O, Dugard L (2010), Semi-Active
Suspension Control Design for Vehicles, Butterworth-Heinemann, ch. 2 (the admissible
band between the soft and hard characteristics, first-order valve dynamics).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .._validation import nonnegative, one_of, positive
from .core import Attachment, Component, ComponentContext, Constraint, Model, ParamInfo

__all__ = [
    "COMMANDS",
    "SemiActive",
    "SemiActiveChannel",
    "admissibility_violation",
    "band",
    "band_distance",
    "semi_active_channels",
]

_C = "N s/m"
#: The two ways of commanding a :class:`SemiActive` damper.
COMMANDS = ("coefficient", "force")
_CONSTRAINT = re.compile(r"^semi_active\[(?P<input>.+)\]\.(?P<command>\w+)\.(?P<side>lower|upper)$")


def _band(vel: ca.SX, c_min: ca.SX, c_max: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Lower and upper ends of the admissible force at velocity ``vel`` [N] (0 at v = 0)."""
    vp, vn = ca.fmax(vel, 0.0), ca.fmin(vel, 0.0)
    return -c_max * vp - c_min * vn, -c_min * vp - c_max * vn


@dataclass(frozen=True)
class SemiActive(Component):
    """Semi-active damper with a commanded coefficient between c_min and c_max.

    The command is a control input of the model, named ``u`` in a single-corner model
    and ``u[<corner>]`` at a corner (``u[FL]``, ``u[front]``, ``u[trailer]``).

    ``command="coefficient"``
        The input is the requested damping coefficient c_cmd [N s/m]; the damper
        realises c = clip(c_cmd, c_min, c_max) and F = -c v.
    ``command="force"``
        The input is the requested force F_req [N]; the damper realises its projection
        onto the admissible set, F = clip(F_req, min(-c_max v, -c_min v),
        max(-c_max v, -c_min v)): the realisable force nearest to the request (zero
        when v = 0).

    With ``tau > 0`` the valve responds with a first-order lag: the realised coefficient
    c follows the projected command, tau c' = c_cmd - c, with
    c_cmd = clip(-F_req v / max(v², v_eps²), c_min, c_max) in force mode (the coefficient
    that would realise the request). The lag state ``c_sa`` (``c_sa[FL]``...) is the
    realised coefficient above c_min [N s/m], so the model's origin is the soft setting,
    the valve's rest state; the force uses c = c_min + clip(c_sa, 0, c_max - c_min), so it
    stays admissible for any state, and F = -c v.

    The admissible set of the command enters ``Model.constraints`` as two constraints
    ``semi_active[<input>].<command>.lower`` and ``.upper`` (expressions >= 0): c_cmd -
    c_min and c_max - c_cmd [N s/m] for a coefficient command; F_req minus the lower end
    and the upper end minus F_req of the band [N] for a force command (which forces
    F_req = 0 at v = 0). The component adds the output ``damper_force_req`` [N], the
    requested force (-c_cmd v for a coefficient command, F_req for a force command);
    the realised force is the builder's ``damper_force``.

    Parameters
    ----------
    c_min : float
        Soft (minimum) damping coefficient [N s/m], >= 0 (model parameter ``c_min``,
        ``c_min[front]`` when an axle shares it, else ``c_min[FL]``).
    c_max : float
        Hard (maximum) damping coefficient [N s/m], > c_min (parameter ``c_max``).
    tau : float
        Time constant of the valve's first-order response [s], >= 0 (default 0: none;
        real valves and MR dampers take 5-20 ms). A model parameter ``tau`` when > 0.
    command : {"coefficient", "force"}
        What the input means (default ``"coefficient"``).
    v_eps : float
        Velocity below which a force command with a lag is turned into a coefficient
        through -F_req v / v_eps² instead of -F_req / v [m/s], > 0 (default 1e-3 m/s;
        only used when ``command="force"`` and ``tau > 0``).

    Notes
    -----
    The law is continuous but not smooth (clipping), so the model is nonlinear; every
    integrator takes it as it is. ``Model.linearize`` at rest gives the soft damper
    (c = c_min) for a zero command. The projection keeps the realised force admissible
    whatever the command or the state; ``c_min <= c_max`` is checked for the defaults
    and the parameters must keep it when overridden.

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> car.input_names, car.params["c_max"]
    (('u',), 4000.0)
    >>> import numpy as np
    >>> F = car.out(np.array([0, 0.5, 0, 0]), 9e3, np.zeros(2), car.param_values())
    >>> float(F[car.output_names.index("damper_force")])  # clipped to c_max
    -2000.0
    """

    c_min: float
    c_max: float
    tau: float = 0.0
    command: str = "coefficient"
    v_eps: float = 1e-3

    def __post_init__(self) -> None:
        w = "dampers.SemiActive"
        object.__setattr__(self, "c_min", nonnegative(w, "c_min", self.c_min, unit=_C))
        object.__setattr__(self, "c_max", positive(w, "c_max", self.c_max, unit=_C))
        if not self.c_max > self.c_min:
            raise ValueError(
                f"{w}: c_max must be > c_min [N s/m] (the hard characteristic above the soft "
                f"one); got c_min={self.c_min!r}, c_max={self.c_max!r}."
            )
        object.__setattr__(self, "tau", nonnegative(w, "tau", self.tau, unit="s"))
        object.__setattr__(self, "command", one_of(w, "command", self.command, COMMANDS))
        object.__setattr__(self, "v_eps", positive(w, "v_eps", self.v_eps, unit="m/s"))

    def attach(self, defl: ca.SX, vel: ca.SX, ctx: ComponentContext) -> Attachment:
        """Declare the command input (and the lag state) and build the projected force."""
        c_min = ctx.param("c_min", self.c_min, ParamInfo(_C, "soft damping coefficient", 0, False))
        c_max = ctx.param("c_max", self.c_max, ParamInfo(_C, "hard damping coefficient"))
        u = ctx.input("u")
        uname = u.name()
        lo, hi = _band(vel, c_min, c_max)
        if self.command == "coefficient":
            c_cmd = ca.fmin(ca.fmax(u, c_min), c_max)
            requested = -u * vel
            lower, upper = u - c_min, c_max - u
        else:
            c_cmd = ca.fmin(ca.fmax(-u * vel / ca.fmax(vel**2, self.v_eps**2), c_min), c_max)
            requested = u
            lower, upper = u - lo, hi - u
        rhs: tuple[ca.SX, ...] = ()
        if self.tau > 0.0:
            tau = ctx.param("tau", self.tau, ParamInfo("s", "valve response time constant"))
            s = ctx.state("c_sa")
            c = c_min + ca.fmin(ca.fmax(s, 0.0), c_max - c_min)
            force = -c * vel
            rhs = ((c_cmd - c_min - s) / tau,)
        elif self.command == "coefficient":
            force = -c_cmd * vel
        else:
            force = ca.fmin(ca.fmax(u, lo), hi)
        name = f"semi_active[{uname}].{self.command}"
        constraints = (
            Constraint(f"{name}.lower", lower, 0.0, math.inf),
            Constraint(f"{name}.upper", upper, 0.0, math.inf),
        )
        return Attachment(
            force=force,
            state_rhs=rhs,
            constraints=constraints,
            outputs={"damper_force_req": requested},
        )


# ---------------------------------------------------------------------------------------
# Reading the channels back from a model
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SemiActiveChannel:
    """One semi-active damper of a built model, by the names of its signals.

    Attributes
    ----------
    input : str
        The command input, e.g. ``"u[FL]"``.
    command : {"coefficient", "force"}
        What the input means.
    corner : str or None
        The corner label (``"FL"``), None in a single-corner model.
    c_min, c_max : str
        Names of the soft and hard coefficient parameters [N s/m].
    tau : str or None
        Name of the lag time-constant parameter [s], None without a lag.
    lag_state : str or None
        Name of the lag state (realised coefficient above c_min) [N s/m], or None.
    force, velocity, requested : str
        Output names of the realised force [N], the relative velocity [m/s] and the
        requested force [N] (``damper_force[FL]``, ``damper_vel[FL]``,
        ``damper_force_req[FL]``).
    """

    input: str
    command: str
    corner: str | None
    c_min: str
    c_max: str
    tau: str | None
    lag_state: str | None
    force: str
    velocity: str
    requested: str

    def bounds(self, params) -> tuple[float, float]:
        """``(c_min, c_max)`` [N s/m] from a mapping of parameter values."""
        return float(params[self.c_min]), float(params[self.c_max])


def _param_named(expr: ca.SX, model: Model, base: str) -> str:
    names = {s.name() for s in ca.symvar(expr)} & set(model.param_names)
    hits = sorted(n for n in names if n.partition("[")[0] == base)
    if len(hits) != 1:
        raise ValueError(f"semi_active_channels: cannot tell the {base} parameter of {expr}.")
    return hits[0]


def semi_active_channels(model: Model) -> tuple[SemiActiveChannel, ...]:
    """The semi-active dampers of ``model``, in the order of its inputs.

    Parameters
    ----------
    model : Model
        A model built with :class:`SemiActive` dampers (possibly beside passive parts).

    Returns
    -------
    tuple of SemiActiveChannel
        One per :class:`SemiActive` damper; empty for a passive model.

    Raises
    ------
    ValueError
        A semi-active damper sits where the builder gives it no ``damper_force`` and
        ``damper_vel`` outputs (the half truck's fifth wheel).

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0, tau=0.01))
    >>> ch, = semi_active_channels(car)
    >>> ch.input, ch.velocity, ch.lag_state, ch.tau
    ('u', 'damper_vel', 'c_sa', 'tau')
    """
    found: dict[str, dict] = {}
    for con in model.constraints:
        m = _CONSTRAINT.match(con.name)
        if m is None:
            continue
        entry = found.setdefault(m["input"], {"command": m["command"], "exprs": []})
        entry["exprs"].append(con.expr)
    channels = []
    for uname in model.input_names:
        if uname not in found:
            continue
        entry = found[uname]
        base, bracket, rest = uname.partition("[")
        corner = rest[:-1] if bracket else None
        sfx = f"[{corner}]" if corner is not None else ""
        expr = ca.vertcat(*entry["exprs"])
        c_min = _param_named(expr, model, "c_min")
        c_max = _param_named(expr, model, "c_max")
        lag = f"c_sa{sfx}" if f"c_sa{sfx}" in model.state_names else None
        tau = None
        if lag is not None:
            i = model.state_names.index(lag)
            tau = _param_named(model.xdot[i], model, "tau")
        force, vel, req = f"damper_force{sfx}", f"damper_vel{sfx}", f"damper_force_req{sfx}"
        missing = [n for n in (force, vel, req) if n not in model.output_names]
        if missing:
            raise ValueError(
                f"semi_active_channels: the semi-active damper commanded by {uname!r} has no "
                f"output {', '.join(map(repr, missing))} in {model.name}; semi-active dampers "
                "are supported at the vehicle's corners."
            )
        channels.append(
            SemiActiveChannel(
                uname, entry["command"], corner, c_min, c_max, tau, lag, force, vel, req
            )
        )
    return tuple(channels)


def admissibility_violation(force, vel, c_min, c_max) -> np.ndarray:
    """How far each force lies outside the semi-active set, as power [W] (0 when inside).

    The issue's acceptance form: F v <= 0 and c_min v² <= -F v <= c_max v²; the
    violation is the largest excess, max(F v, c_min v² + F v, -(c_max v² + F v), 0).
    At v = 0 every product vanishes; :func:`band_distance` also catches a force there.

    Parameters
    ----------
    force : array_like
        Realised damper force on the body [N], any shape.
    vel : array_like
        Relative velocity across the damper [m/s], same shape.
    c_min, c_max : float or array_like
        Soft and hard coefficients [N s/m], broadcastable.

    Returns
    -------
    ndarray
        Violation [W] >= 0, same shape as ``force``.

    Examples
    --------
    >>> admissibility_violation([-300.0, 100.0], [0.1, 0.1], 300.0, 4000.0)
    array([ 0., 13.])
    """
    F = np.asarray(force, dtype=float)
    v = np.asarray(vel, dtype=float)
    Fv = F * v
    v2 = v * v
    c_min = np.asarray(c_min, dtype=float)
    c_max = np.asarray(c_max, dtype=float)
    zero = np.zeros(np.broadcast(Fv, c_min, c_max).shape)
    return np.maximum.reduce([Fv + zero, c_min * v2 + Fv, -(c_max * v2 + Fv), zero])


def band_distance(force, vel, c_min, c_max) -> np.ndarray:
    """Distance of each force from the admissible band [N] (0 when inside).

    The band at velocity v runs from min(-c_max v, -c_min v) to max(-c_max v, -c_min v);
    at v = 0 it is the single point 0, so any nonzero force there is at distance |F|.

    Parameters
    ----------
    force : array_like
        Damper force on the body [N], any shape.
    vel : array_like
        Relative velocity across the damper [m/s], same shape.
    c_min, c_max : float or array_like
        Soft and hard coefficients [N s/m], broadcastable.

    Returns
    -------
    ndarray
        Distance [N] >= 0.

    Examples
    --------
    >>> band_distance([-300.0, 5.0, -500.0], [0.1, 0.0, 0.1], 300.0, 4000.0)
    array([  0.,   5., 100.])
    """
    F = np.asarray(force, dtype=float)
    v = np.asarray(vel, dtype=float)
    lo, hi = band(v, c_min, c_max)
    return np.maximum(np.maximum(lo - F, F - hi), 0.0)


def band(vel, c_min, c_max) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper ends of the admissible damper force at relative velocity ``vel`` [N].

    Parameters
    ----------
    vel : array_like
        Relative velocity across the damper [m/s] (positive in extension).
    c_min, c_max : float or array_like
        Soft and hard coefficients [N s/m], broadcastable.

    Returns
    -------
    lower, upper : ndarray
        min(-c_max v, -c_min v) and max(-c_max v, -c_min v) [N].

    Examples
    --------
    >>> band([0.1, -0.1], 300.0, 4000.0)
    (array([-400.,   30.]), array([-30., 400.]))
    """
    v = np.asarray(vel, dtype=float)
    vp, vn = np.maximum(v, 0.0), np.minimum(v, 0.0)
    c_min = np.asarray(c_min, dtype=float)
    c_max = np.asarray(c_max, dtype=float)
    return -c_max * vp - c_min * vn, -c_min * vp - c_max * vn

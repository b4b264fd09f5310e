"""Semi-active damper: a controllable coefficient that can only dissipate.

A semi-active damper (variable-orifice valve, MR or ER fluid) cannot push: with v the
relative velocity across it (``damper_vel``, positive in extension) and F the force it
exerts on the body, every realisable force satisfies

    F between -c_max v and -c_min v,   i.e.   F v <= 0   and   c_min v² <= -F v <= c_max v²,

and F = 0 whenever v = 0. :class:`SemiActive` takes its command as a model input and
*projects* it onto that set, so no controller can make the simulated damper produce an
inadmissible force; the model records the requested force (output ``damper_force_req``)
beside the realised one (the builder's ``damper_force``).

Real valves are not linear in v: :class:`SemiActiveCurves` (made by
:meth:`SemiActive.from_curves`) takes the band between a measured soft and hard
force-velocity characteristic, and :class:`suspopt.models.mr.MRDamper` is Spencer's
magnetorheological damper with its own hysteresis and coil states. Every semi-active
component reports the two ends of its admissible set at the current state as outputs
``damper_force_soft`` and ``damper_force_hard`` [N] (force on the body with the command
at its soft and at its hard end); the realised force always lies between them.

Each component declares its channel (:class:`~suspopt.models.channels.ActuatorChannel`:
input, command, band, lag, parameters by role and its own inverse), which the builder
collects into :attr:`Model.channels`; :func:`semi_active_channels` hands them to the
controllers and the MPC of ``suspopt.control`` and ``suspopt.mpc``, and
:func:`admissibility_violation` checks recorded forces against a coefficient band.

References
----------
Karnopp D, Crosby MJ, Harwood RA (1974), Vibration control using semi-active force
generators, ASME J. Eng. Industry 96:619-626 (the dissipativity constraint).
Savaresi SM, Poussot-Vassal C, Spelta C, Sename O, Dugard L (2010), Semi-Active
Suspension Control Design for Vehicles, Butterworth-Heinemann, ch. 2 (the admissible
band between the soft and hard characteristics, first-order valve dynamics).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .._validation import nonnegative, one_of, positive
from .channels import HARD, REQUEST, SOFT, V_GUARD, VELOCITY, ActuatorChannel, Lag
from .component import Attachment, Component, ComponentContext
from .core import Model, ParamInfo

__all__ = [
    "COMMANDS",
    "CURVE_COMMANDS",
    "SemiActive",
    "SemiActiveCurves",
    "admissibility_violation",
    "band",
    "band_distance",
    "semi_active_channels",
]

_C = "N s/m"
#: The two ways of commanding a :class:`SemiActive` damper.
COMMANDS = ("coefficient", "force")
#: Band width [N] below which a request's position in a measured band is taken as 0.
_WIDTH_EPS = 1e-9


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
    F_req = 0 at v = 0). The component adds the outputs ``damper_force_req`` [N], the
    requested force (-c_cmd v for a coefficient command, F_req for a force command),
    and the two ends of the admissible band, ``damper_force_soft`` = -c_min v and
    ``damper_force_hard`` = -c_max v [N] (the force on the body at the soft and at the
    hard setting, as every semi-active component reports them); the realised force, the
    builder's ``damper_force``, always lies between those two.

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
        """Declare the command input (and the lag state) and the channel of the band.

        Parameters
        ----------
        defl : casadi.SX
            Relative displacement across the component, upper point minus lower point,
            positive in extension [m]. Unused: the force depends on the velocity only.
        vel : casadi.SX
            Its rate [m/s]. The force band is the coefficient band times this velocity.
        ctx : ComponentContext
            Declares the parameters, states and inputs under their model names.

        Returns
        -------
        Attachment
            The force on the upper body, positive upwards [N], the lag state's derivative
            and the damper's :class:`~suspopt.models.channels.ActuatorChannel`.
        """
        c_min = ctx.param("c_min", self.c_min, ParamInfo(_C, "soft damping coefficient", 0, False))
        c_max = ctx.param("c_max", self.c_max, ParamInfo(_C, "hard damping coefficient"))
        u = ctx.input("u")
        v = VELOCITY
        lo, hi = _band(v, c_min, c_max)
        if self.command == "coefficient":
            c_cmd = ca.fmin(ca.fmax(u, c_min), c_max)
            requested = -u * v
            inverse = {
                "force": -REQUEST * v / ca.fmax(v**2, V_GUARD**2),
                "level": c_min + ca.fmin(ca.fmax(REQUEST, 0.0), 1.0) * (c_max - c_min),
            }
            lower, upper = c_min, c_max
        else:
            c_cmd = ca.fmin(ca.fmax(-u * v / ca.fmax(v**2, self.v_eps**2), c_min), c_max)
            requested = u
            inverse, lower, upper = {}, None, None
        roles = {"c_min": c_min, "c_max": c_max}
        lag, rhs = None, ()
        if self.tau > 0.0:
            tau = ctx.param("tau", self.tau, ParamInfo("s", "valve response time constant"))
            roles["tau"] = tau
            s = ctx.state("c_sa")
            lag = Lag(s, c_cmd - c_min, tau)
            force = -(c_min + ca.fmin(ca.fmax(s, 0.0), c_max - c_min)) * v
            rhs = (lag.rhs(vel),)
        elif self.command == "coefficient":
            force = -c_cmd * v
        else:
            force = ca.fmin(ca.fmax(u, lo), hi)
        channel = ActuatorChannel(
            symbol=u,
            command=self.command,
            unit=_C if self.command == "coefficient" else "N",
            vel=vel,
            force_law=force,
            soft_law=-c_min * v,
            hard_law=-c_max * v,
            requested_law=requested,
            inverse=inverse,
            lower=lower,
            upper=upper,
            lag=lag,
            roles=roles,
        )
        return channel.attachment(state_rhs=rhs)

    @classmethod
    def from_curves(
        cls,
        soft,
        hard,
        *,
        tau: float = 0.0,
        command: str = "level",
        v_eps: float = 1e-3,
    ) -> SemiActiveCurves:
        """A semi-active damper between two measured force-velocity characteristics.

        Shorthand for :class:`SemiActiveCurves` ``(soft=soft, hard=hard, tau=tau,
        command=command, v_eps=v_eps)``; see there for the law, the checks and the outputs.

        Parameters
        ----------
        soft, hard : pair of array_like
            ``(v_points, f_points)`` of the soft and the hard characteristic: relative
            velocities [m/s], strictly increasing and spanning 0, and the damper's
            resisting force f(v) [N] at them (positive in rebound, v > 0; the force on
            the body is -f(v)).
        tau : float
            Valve time constant [s], >= 0 (default 0: none).
        command : {"level", "force"}
            What the input means (default ``"level"``: the valve opening in [0, 1]).
        v_eps : float
            Velocity [m/s] setting the guard of a force command with a lag, > 0
            (default 1e-3 m/s).

        Returns
        -------
        SemiActiveCurves
            A new frozen component.

        Examples
        --------
        >>> d = SemiActive.from_curves(([-1.0, 0.0, 1.0], [-400.0, 0.0, 400.0]),
        ...                            ([-1.0, 0.0, 1.0], [-3000.0, 0.0, 3000.0]))
        >>> type(d).__name__, d.command
        ('SemiActiveCurves', 'level')
        """
        return SemiActiveCurves(soft=soft, hard=hard, tau=tau, command=command, v_eps=v_eps)


# ---------------------------------------------------------------------------------------
# Measured characteristics
# ---------------------------------------------------------------------------------------
#: The two ways of commanding a :class:`SemiActiveCurves` damper.
CURVE_COMMANDS = ("level", "force")


def _table(where: str, name: str, pair) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Validate one characteristic ``(v_points, f_points)`` and return it as two tuples."""
    what = f"{name} must be a pair (v_points [m/s], f_points [N])"
    if isinstance(pair, (str, bytes)) or not hasattr(pair, "__len__") or len(pair) != 2:
        raise TypeError(f"{where}: {what}; got {type(pair).__name__}.")
    arrays = []
    for label, unit, raw in (("v_points", "m/s", pair[0]), ("f_points", "N", pair[1])):
        try:
            arr = np.asarray(raw, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(
                f"{where}: {name} {label} must be an array of real numbers [{unit}]; got {raw!r}."
            ) from None
        if arr.ndim != 1:
            raise ValueError(f"{where}: {name} {label} must be 1-D; got shape {arr.shape}.")
        if not np.all(np.isfinite(arr)):
            k = int(np.argmin(np.isfinite(arr)))
            raise ValueError(
                f"{where}: {name} {label} must be finite [{unit}]; got {arr[k]!r} at index {k}."
            )
        arrays.append(arr)
    v, f = arrays
    if v.size != f.size or v.size < 2:
        raise ValueError(
            f"{where}: {name} v_points and f_points must have the same length >= 2; got "
            f"{v.size} and {f.size}."
        )
    if np.any(np.diff(v) <= 0.0):
        k = int(np.argmax(np.diff(v) <= 0.0))
        raise ValueError(
            f"{where}: {name} v_points must be strictly increasing [m/s]; got "
            f"v[{k}]={v[k]!r} >= v[{k + 1}]={v[k + 1]!r}."
        )
    if not v[0] <= 0.0 <= v[-1]:
        raise ValueError(
            f"{where}: {name} v_points must span v = 0 (the characteristic has to pass "
            f"through f(0) = 0) [m/s]; got [{v[0]!r}, {v[-1]!r}]."
        )
    scale = float(np.max(np.abs(f)))
    f0 = float(np.interp(0.0, v, f))
    if abs(f0) > 1e-9 * scale:
        raise ValueError(
            f"{where}: {name} must give f(0) = 0 within 1e-9 max|f| [N] (no force without "
            f"motion); got f(0) = {f0!r} N."
        )
    bad = np.flatnonzero(f * v < 0.0)
    if bad.size:
        k = int(bad[0])
        raise ValueError(
            f"{where}: {name} must be dissipative, f(v) v >= 0 at every point (f > 0 in "
            f"rebound v > 0, f < 0 in compression) [N]; got f={f[k]!r} at v={v[k]!r}."
        )
    s = np.diff(f) / np.diff(v)
    if s[0] < 0.0 or s[-1] < 0.0:
        raise ValueError(
            f"{where}: {name} must have end segments of slope >= 0 [N s/m] (the table is "
            f"extrapolated with them, and a falling end would turn f(v) v negative); got "
            f"slopes {s[0]!r} (first) and {s[-1]!r} (last)."
        )
    return tuple(map(float, v)), tuple(map(float, f))


def _evaluate(table, v) -> np.ndarray:
    """f(v) of a validated table [N]: linear between points, end slopes beyond (numpy)."""
    vp, fp = (np.asarray(a, dtype=float) for a in table)
    v = np.asarray(v, dtype=float)
    s0 = (fp[1] - fp[0]) / (vp[1] - vp[0])
    s1 = (fp[-1] - fp[-2]) / (vp[-1] - vp[-2])
    inner = np.interp(v, vp, fp)
    return np.where(
        v < vp[0], fp[0] + s0 * (v - vp[0]), np.where(v > vp[-1], fp[-1] + s1 * (v - vp[-1]), inner)
    )


def _ramps(table, vel: ca.SX) -> ca.SX:
    """f(vel) of a table as a sum of ramps: f0 + s0 (v - v0) + sum (s_i - s_{i-1}) max(v - v_i, 0).

    The exact piecewise-linear interpolant with linear extrapolation, an SX expression of
    ``vel`` (max only: code-generation friendly).
    """
    vp, fp = table
    s = [(fp[i + 1] - fp[i]) / (vp[i + 1] - vp[i]) for i in range(len(vp) - 1)]
    expr = fp[0] + s[0] * (vel - vp[0])
    for i in range(1, len(s)):
        ds = s[i] - s[i - 1]
        if ds != 0.0:
            expr = expr + ds * ca.fmax(vel - vp[i], 0.0)
    return expr


def _check_outside(where: str, soft, hard) -> None:
    """The hard characteristic outside the soft one everywhere (and not equal to it)."""
    pts = np.unique(np.concatenate([soft[0], hard[0], [0.0]]))
    fs, fh = _evaluate(soft, pts), _evaluate(hard, pts)
    scale = max(float(np.max(np.abs(soft[1]))), float(np.max(np.abs(hard[1]))), 1e-300)
    gap = np.abs(fh) - np.abs(fs)
    bad = np.flatnonzero(gap < -1e-12 * scale)
    if bad.size:
        k = int(bad[0])
        raise ValueError(
            f"{where}: the hard characteristic must lie outside the soft one, |f_hard| >= "
            f"|f_soft| at every breakpoint of either table [N]; got f_soft={fs[k]!r}, "
            f"f_hard={fh[k]!r} at v={pts[k]!r} m/s."
        )

    def slope(t, end):
        v, f = t
        i = (0, 1) if end == 0 else (-2, -1)
        return (f[i[1]] - f[i[0]]) / (v[i[1]] - v[i[0]])

    for end, side in ((0, "compression (below the tables)"), (-1, "rebound (above the tables)")):
        if slope(hard, end) < slope(soft, end):
            raise ValueError(
                f"{where}: beyond the tables in {side} the hard characteristic must not fall "
                f"back inside the soft one: its end slope must be >= the soft one's [N s/m]; "
                f"got hard {slope(hard, end)!r}, soft {slope(soft, end)!r}."
            )
    if not (np.any(gap > 0.0) or any(slope(hard, e) > slope(soft, e) for e in (0, -1))):
        raise ValueError(
            f"{where}: the hard and the soft characteristic are identical; a semi-active "
            "damper needs a band between them."
        )


@dataclass(frozen=True)
class SemiActiveCurves(Component):
    """Semi-active damper between a measured soft and hard force-velocity characteristic.

    Real valves are not linear: a damper's characteristic f(v) (the resisting force [N]
    at relative velocity v = ``damper_vel`` [m/s], positive in rebound v > 0, negative in
    compression; the force on the body is -f(v)) is measured on a rig as a table, at the
    softest and at the hardest valve setting, with different rebound and compression
    slopes and a blow-off knee. Between its breakpoints a table is interpolated linearly,
    beyond them extrapolated with the end segment's slope; in the model each is the SX
    expression f(v) = f_0 + s_0 (v - v_0) + Σ_i (s_i - s_{i-1}) max(v - v_i, 0) (exact,
    code-generation friendly).

    The command is a control input, ``u`` (``u[FL]`` at a corner), as for
    :class:`SemiActive`:

    ``command="level"``
        The input is the valve level λ [-] (normalised opening: 0 soft, 1 hard); the
        damper realises F = -(f_soft(v) + clip(λ, 0, 1) (f_hard(v) - f_soft(v))).
    ``command="force"``
        The input is the requested force on the body F_req [N]; the damper realises its
        projection onto the band [min(-f_soft, -f_hard), max(-f_soft, -f_hard)].

    With ``tau > 0`` the valve level is a state ``lam_sa`` (``lam_sa[FL]``...), the
    realised level [-], with tau λ' = λ_cmd - λ: λ_cmd = clip(λ_in, 0, 1) for a level
    command and, for a force command, the level that would realise the request,
    λ_cmd = clip((-F_req - f_soft) d / max(d², d_eps²), 0, 1) with d = f_hard - f_soft,
    where d_eps [N] (:attr:`d_eps`) is the larger band width at v = ±v_eps, at least
    1e-9 max|f| (a guard against dividing by the vanishing band near v = 0). The force
    uses clip(λ, 0, 1), so it stays admissible for any state; the origin λ = 0 is the
    soft setting.

    The admissible command enters ``Model.constraints`` as
    ``semi_active[<input>].level.lower`` and ``.upper`` (λ >= 0 and 1 - λ >= 0) or
    ``semi_active[<input>].force.lower`` and ``.upper`` (F_req minus the lower end of the
    band and the upper end minus F_req, >= 0 [N]). Outputs: ``damper_force_req`` [N],
    the requested force (F_req for a force command; -(f_soft + λ d) with the level λ as
    given, *not* clipped, for a level command, as :class:`SemiActive` reports -c_cmd v),
    ``damper_force_soft`` = -f_soft(v) and ``damper_force_hard`` = -f_hard(v) [N]; the
    realised force (the builder's ``damper_force``) always lies between the last two.

    The tables are fixed data, not model parameters (only ``tau`` is one, when > 0).
    Build one with :meth:`SemiActive.from_curves` or directly.

    Parameters
    ----------
    soft, hard : pair of array_like
        ``(v_points, f_points)``: velocities [m/s], 1-D, finite, strictly increasing,
        spanning v = 0, and the characteristic there [N], the same length >= 2, with
        f(0) = 0 (within 1e-9 max|f|), dissipative (f v >= 0 at every point) and end
        segments of slope >= 0 (so the extrapolation stays dissipative). The hard
        characteristic must lie outside the soft one: |f_hard| >= |f_soft| at every
        breakpoint of either table (and so everywhere in between) and, beyond the
        tables, end slopes at least the soft ones. Stored as tuples of floats.
    tau : float
        Valve time constant [s], >= 0 (default 0: none). Model parameter ``tau`` when > 0.
    command : {"level", "force"}
        What the input means (default ``"level"``).
    v_eps : float
        Velocity [m/s] at which the guard width d_eps of a lagged force command is taken,
        > 0 (default 1e-3 m/s; only used with ``command="force"`` and ``tau > 0``).

    Notes
    -----
    The law is continuous and piecewise linear in v (kinks at the breakpoints) and in
    the command (clipping): fixed-step integration takes it as it is. With a level
    command the force is bilinear in (v, λ); it is not a coefficient band, so
    :func:`admissibility_violation` and :func:`band` (which take c_min, c_max) do not
    apply: use :meth:`band` of this class or the soft/hard outputs.

    Examples
    --------
    A passenger-car damper, illustrative numbers (not from a source): soft 1500 N s/m in
    rebound and 700 N s/m in compression up to a blow-off knee at ±0.1 m/s, then 600 and
    300 N s/m; hard 5000 and 2500 N s/m, then 1500 and 800 N s/m.

    >>> v = [-1.0, -0.1, 0.0, 0.1, 1.0]
    >>> soft = (v, [-340.0, -70.0, 0.0, 150.0, 690.0])
    >>> hard = (v, [-970.0, -250.0, 0.0, 500.0, 1850.0])
    >>> d = SemiActive.from_curves(soft, hard)
    >>> from suspopt.models import quarter_car
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=d)
    >>> import numpy as np
    >>> y = car.out([0.0, 0.55, 0.0, 0.0], [0.5], np.zeros(2), car.param_values())
    >>> f = dict(zip(car.output_names, np.array(y).ravel()))
    >>> [round(float(f[k]), 1) for k in ("damper_force_soft", "damper_force", "damper_force_hard")]
    [-420.0, -797.5, -1175.0]
    """

    soft: tuple
    hard: tuple
    tau: float = 0.0
    command: str = "level"
    v_eps: float = 1e-3

    def __post_init__(self) -> None:
        w = "dampers.SemiActiveCurves"
        soft = _table(w, "soft", self.soft)
        hard = _table(w, "hard", self.hard)
        _check_outside(w, soft, hard)
        object.__setattr__(self, "soft", soft)
        object.__setattr__(self, "hard", hard)
        object.__setattr__(self, "tau", nonnegative(w, "tau", self.tau, unit="s"))
        object.__setattr__(self, "command", one_of(w, "command", self.command, CURVE_COMMANDS))
        object.__setattr__(self, "v_eps", positive(w, "v_eps", self.v_eps, unit="m/s"))

    @property
    def d_eps(self) -> float:
        """The guard band width of a lagged force command [N]: the wider of d(±v_eps)."""
        v = np.array([-self.v_eps, self.v_eps])
        width = np.abs(_evaluate(self.hard, v) - _evaluate(self.soft, v))
        scale = max(max(map(abs, self.soft[1])), max(map(abs, self.hard[1])))
        return float(max(width.max(), 1e-9 * scale, 1e-12))

    def characteristic(self, vel, which: str = "soft") -> np.ndarray:
        """The soft or hard characteristic f(v) [N] (resisting force, +ve in rebound).

        Parameters
        ----------
        vel : array_like
            Relative velocity [m/s], any shape.
        which : {"soft", "hard"}
            Which table.

        Returns
        -------
        ndarray
            f(v) [N], same shape (linear interpolation, end-slope extrapolation).
        """
        one_of("SemiActiveCurves.characteristic", "which", which, ("soft", "hard"))
        return _evaluate(self.soft if which == "soft" else self.hard, vel)

    def band(self, vel) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper ends of the admissible force on the body at ``vel`` [N].

        Parameters
        ----------
        vel : array_like
            Relative velocity [m/s] (positive in extension), any shape.

        Returns
        -------
        lower, upper : ndarray
            min(-f_soft, -f_hard) and max(-f_soft, -f_hard) [N].
        """
        Fs, Fh = -_evaluate(self.soft, vel), -_evaluate(self.hard, vel)
        return np.minimum(Fs, Fh), np.maximum(Fs, Fh)

    def attach(self, defl: ca.SX, vel: ca.SX, ctx: ComponentContext) -> Attachment:
        """Declare the command input (and the level state) and the channel of the band.

        Parameters
        ----------
        defl : casadi.SX
            Relative displacement across the component, upper point minus lower point,
            positive in extension [m]. Unused: the force depends on the velocity only.
        vel : casadi.SX
            Its rate [m/s]. The measured force-velocity curves are read at this velocity.
        ctx : ComponentContext
            Declares the parameters, states and inputs under their model names.

        Returns
        -------
        Attachment
            The force on the upper body, positive upwards [N], the lag state's derivative
            and the damper's :class:`~suspopt.models.channels.ActuatorChannel`.
        """
        v = VELOCITY
        fs, fh = _ramps(self.soft, v), _ramps(self.hard, v)
        d = fh - fs
        Fs, Fh = -fs, -fh
        lo, hi = ca.fmin(Fs, Fh), ca.fmax(Fs, Fh)
        u = ctx.input("u")
        if self.command == "level":
            lam_cmd = ca.fmin(ca.fmax(u, 0.0), 1.0)
            requested = -(fs + u * d)
            width = HARD - SOFT
            wide = ca.fabs(width) > _WIDTH_EPS
            lam_req = ca.fmin(ca.fmax((REQUEST - SOFT) / ca.if_else(wide, width, 1.0), 0.0), 1.0)
            inverse = {
                "force": ca.if_else(wide, lam_req, 0.0),
                "level": ca.fmin(ca.fmax(REQUEST, 0.0), 1.0),
            }
            lower, upper = 0.0, 1.0
        else:
            lam = (-u - fs) * d / ca.fmax(d * d, self.d_eps**2)
            lam_cmd = ca.fmin(ca.fmax(lam, 0.0), 1.0)
            requested = u
            inverse, lower, upper = {}, None, None
        roles, lag, rhs = {}, None, ()
        if self.tau > 0.0:
            tau = ctx.param("tau", self.tau, ParamInfo("s", "valve response time constant"))
            roles["tau"] = tau
            s = ctx.state("lam_sa")
            lag = Lag(s, lam_cmd, tau)
            force = -(fs + ca.fmin(ca.fmax(s, 0.0), 1.0) * d)
            rhs = (lag.rhs(vel),)
        elif self.command == "level":
            force = -(fs + lam_cmd * d)
        else:
            force = ca.fmin(ca.fmax(u, lo), hi)
        channel = ActuatorChannel(
            symbol=u,
            command=self.command,
            unit="-" if self.command == "level" else "N",
            vel=vel,
            force_law=force,
            soft_law=Fs,
            hard_law=Fh,
            requested_law=requested,
            inverse=inverse,
            lower=lower,
            upper=upper,
            lag=lag,
            roles=roles,
        )
        return channel.attachment(state_rhs=rhs)


# ---------------------------------------------------------------------------------------
# The channels of a built model
# ---------------------------------------------------------------------------------------
def semi_active_channels(model: Model) -> tuple[ActuatorChannel, ...]:
    """The semi-active dampers of ``model`` as controllers use them, in input order.

    :attr:`Model.channels`, the channels the components declared
    (:mod:`suspopt.models.channels`), checked to have the signals a controller reads.

    Parameters
    ----------
    model : Model
        A model built with semi-active dampers (:class:`SemiActive`,
        :class:`SemiActiveCurves`, :class:`~suspopt.models.mr.MRDamper`, or any component
        declaring an :class:`~suspopt.models.channels.ActuatorChannel`), possibly beside
        passive parts.

    Returns
    -------
    tuple of ActuatorChannel
        One per semi-active damper; empty for a passive model.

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
    >>> ch.input, ch.velocity, ch.lag_state, ch.tau, ch.command, ch.hard
    ('u', 'damper_vel', 'c_sa', 'tau', 'coefficient', 'damper_force_hard')
    """
    for ch in model.channels:
        sfx = "" if ch.corner is None else f"[{ch.corner}]"
        missing = [
            f"{base}{sfx}"
            for base, name in (
                ("damper_force", ch.force),
                ("damper_vel", ch.velocity),
                ("damper_force_req", ch.requested),
                ("damper_force_soft", ch.soft),
                ("damper_force_hard", ch.hard),
            )
            if not name
        ]
        if missing:
            raise ValueError(
                f"semi_active_channels: the semi-active damper commanded by {ch.input!r} has "
                f"no output {', '.join(map(repr, missing))} in {model.name}; semi-active "
                "dampers are supported at the vehicle's corners."
            )
    return model.channels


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

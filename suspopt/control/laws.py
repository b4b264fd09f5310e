"""Classic semi-active control laws as controller objects.

A controller is a frozen, validated dataclass of settings with a sample time ``dt``;
:meth:`Controller.bind` turns it into a :class:`Policy` for one :class:`Plant`, the
object the closed loop calls every ``dt`` with the measurement vector and returns one
command per semi-active channel. A law's command is one of (``Policy.kind``):

``"coefficient"``
    a damping coefficient c [N s/m], i.e. the request -c v;
``"force"``
    a requested force on the body [N];
``"level"``
    a position in the admissible band, 0 = soft, 1 = hard (the on-off laws);
``"input"``
    each damper's own input (coefficient, force, level or voltage, as the damper
    takes it; the nonlinear MPC).

:mod:`suspopt.control.commands` turns a command into what each damper's input means,
by the inverse the damper's channel declares (a force request into the coefficient
-F v / v² at the measured velocity or into the level of the request between the
measured soft and hard forces, a level into c_min + λ (c_max - c_min) or an MR voltage
λ v_max, ...), and the damper projects it onto its admissible set.

Output-feedback laws (skyhook, groundhook, hybrid, ADD) read only measured signals of
the plant (:attr:`Plant.measurement_names`): the relative velocity ``damper_vel``, the
absolute velocities ``sprung_vel`` and ``unsprung_vel`` and the acceleration
``sprung_acc`` of the points the damper joins. :class:`ClippedLQR` asks for the full
state and the road level under the wheels (a full-information design).

Sign conventions: v = ``damper_vel`` > 0 in extension; F is the force on the body, so a
dissipative damper has F v <= 0, and F = -c v.

References
----------
Karnopp D, Crosby MJ, Harwood RA (1974), Vibration control using semi-active force
generators, ASME J. Eng. Industry 96:619-626 (skyhook).
Valášek M, Novák M, Šika Z, Vaculín O (1997), Extended ground-hook - new concept of
semi-active control of truck's suspension, Vehicle System Dynamics 27:289-303.
Ahmadian M, Pare CA (2000), A quarter-car experimental analysis of alternative
semiactive control methods, J. Intell. Mater. Syst. Struct. 11:604-612 (hybrid).
Savaresi SM, Silani E, Bittanti S (2005), Acceleration-driven-damper (ADD): an optimal
control algorithm for comfort-oriented semiactive suspensions, ASME J. Dyn. Syst.
Meas. Control 127:218-229.
Tseng HE, Hedrick JK (1994), Semi-active control laws - optimal and sub-optimal,
Vehicle System Dynamics 23:545-569 (clipped optimal control).
Morselli R, Zanasi R (2008), Control of port Hamiltonian systems by dissipative devices
and its application to improve the semi-active suspension behaviour, Mechatronics
18:364-369 (power-driven damper).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.linalg

from .._validation import nonnegative, one_of, positive, real_scalar
from ..linear.statespace import discretize
from .cost import Weights
from .plant import Plant

__all__ = [
    "ADD",
    "ClippedLQR",
    "Controller",
    "Groundhook",
    "Hybrid",
    "Law",
    "Passive",
    "Policy",
    "PowerDriven",
    "Skyhook",
]

MODES = ("on_off", "continuous")
#: Default sample time of the classic laws [s]: 1 kHz, a usual damper-ECU rate.
DT_CLASSIC = 1e-3


class Policy:
    """A controller bound to a plant: called every ``dt`` seconds for one command per channel.

    Parameters
    ----------
    kind : {"coefficient", "force", "level", "input"}
        What the commands are (see Attributes).
    dt : float
        Sample time [s], > 0.
    fn : callable, optional
        The law, ``fn(t, y, x, w) -> commands`` with the arguments of :meth:`__call__`;
        subclasses that override :meth:`__call__` leave it None.

    Attributes
    ----------
    kind : {"coefficient", "force", "level", "input"}
        What the commands are: damping coefficients [N s/m], forces on the body [N],
        positions in the band (0 soft, 1 hard) or each damper's own input.
    dt : float
        Sample time [s].
    preview_steps : int
        How many future samples of the road (at ``dt``) the policy wants (0: none).
    fallbacks : int
        How many calls fell back to a safe command (solver failures; 0 for the laws).
    last_fallback : bool
        Whether the last call did.
    """

    preview_steps = 0

    def __init__(self, kind: str, dt: float, fn=None) -> None:
        self.kind = kind
        self.dt = dt
        self._fn = fn
        self.fallbacks = 0
        self.last_fallback = False

    def reset(self) -> None:
        """Forget any internal state (called before each closed-loop run)."""
        self.fallbacks = 0
        self.last_fallback = False

    def __call__(self, t: float, y: np.ndarray, x: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Commands, shape (n_channels,), from time [s], measurements, state and road.

        ``y`` is the measurement vector (:attr:`Plant.measurement_names`), ``x`` the
        plant state, ``w`` the road inputs now and ahead, shape (n_dist, 1 +
        preview_steps). Output-feedback laws use ``y`` only.
        """
        return self._fn(t, y, x, w)


@dataclass(frozen=True, eq=False)
class Law:
    """A memoryless law of the plant's signals, stated once as a CasADi Function.

    The one definition of a classic law: :meth:`policy` evaluates it in the closed loop,
    :func:`suspopt.export.controller` generates its C.

    Attributes
    ----------
    kind : {"coefficient", "force", "level"}
        What the commands are (:class:`Policy`).
    function : casadi.Function
        ``cmd = function(y, x, w)``: the measurement vector (:attr:`Plant.measurement_names`),
        the plant state and the road inputs at the sample, to one command per channel.
        An output-feedback law depends on ``y`` only.
    """

    kind: str
    function: ca.Function

    @classmethod
    def of(cls, kind: str, plant: Plant, expr: Callable[[ca.SX, ca.SX, ca.SX], ca.SX]) -> Law:
        """The law ``expr(y, x, w)`` of ``plant``'s symbols.

        Parameters
        ----------
        kind : {"coefficient", "force", "level"}
            What the commands are.
        plant : Plant
            The vehicle (sizes of ``y``, ``x`` and ``w``).
        expr : callable
            ``expr(y, x, w) -> casadi.SX`` with one entry per channel.

        Returns
        -------
        Law

        Raises
        ------
        ValueError
            ``expr`` does not give one command per channel.
        """
        m = plant.model
        y = ca.SX.sym("y", len(plant.measurement_names))
        x = ca.SX.sym("x", m.nx)
        w = ca.SX.sym("w", m.nw)
        cmd = ca.densify(ca.SX(expr(y, x, w)))
        if cmd.shape != (plant.n_channels, 1):
            raise ValueError(
                f"Law: the law gives {cmd.shape[0]} x {cmd.shape[1]} commands; the plant has "
                f"{plant.n_channels} semi-active dampers (one command each)."
            )
        return cls(kind, ca.Function("law", [y, x, w], [cmd], ["y", "x", "w"], ["cmd"]))

    def policy(self, dt: float) -> Policy:
        """The law as the policy the closed loop calls every ``dt`` seconds.

        Parameters
        ----------
        dt : float
            Sample time [s].

        Returns
        -------
        Policy
            ``policy(t, y, x, w)`` evaluates :attr:`function` at ``y``, ``x`` and the
            road now (``w[:, 0]``).
        """
        fn = self.function
        buf, trigger = fn.buffer()
        args = [np.zeros(fn.numel_in(i)) for i in range(3)]
        out = np.zeros(fn.numel_out(0))
        for i, a in enumerate(args):
            buf.set_arg(i, memoryview(a))
        buf.set_res(0, memoryview(out))
        yb, xb, wb = args
        ins = fn.sx_in()
        cmd = fn(*ins)
        ry, rx, rw = (ca.depends_on(cmd, a) for a in ins)  # what it reads

        def law(t, y, x, w, _keep=(fn, buf)):  # the buffer points into the Function
            if ry:
                yb[:] = y
            if rx:
                xb[:] = x
            if rw:
                wb[:] = w[:, 0]
            trigger()
            return out.copy()

        return Policy(self.kind, dt, law)


@dataclass(frozen=True, kw_only=True)
class Controller:
    """Base class of the controllers: settings only, validated, immutable.

    Subclasses define ``dt`` (sample time [s]) and :meth:`law` (a memoryless law) or
    :meth:`bind`.
    """

    _KIND = "force"

    @property
    def kind(self) -> str:
        """What the commands are: ``"coefficient"``, ``"force"``, ``"level"`` or ``"input"``."""
        return self._KIND

    @property
    def label(self) -> str:
        """A short name for tables and legends (the class name and its key setting)."""
        return type(self).__name__

    def law(self, plant: Plant) -> Law | None:
        """The controller as one memoryless law of the plant's signals, or None.

        The classic laws state themselves here, once: the closed loop evaluates the
        :class:`Law` and :func:`suspopt.export.controller` generates its C. A controller
        with memory or a solver (the MPC) returns None and defines :meth:`bind` (its C,
        if it has one, is :mod:`suspopt.export`'s).

        Parameters
        ----------
        plant : Plant
            The vehicle whose semi-active dampers the law commands.

        Returns
        -------
        Law or None
        """
        return None

    def bind(self, plant: Plant) -> Policy:
        """A policy for ``plant``: the :meth:`law` evaluated every ``dt`` seconds.

        Parameters
        ----------
        plant : Plant
            The vehicle whose semi-active dampers the policy commands.

        Returns
        -------
        Policy
            Commands of the kind :attr:`kind`, one per channel, every ``dt`` seconds.
        """
        law = self.law(plant)
        if law is None:
            raise NotImplementedError(f"{type(self).__name__} defines neither law nor bind.")
        return law.policy(self.dt)

    def _check_dt(self) -> None:
        object.__setattr__(self, "dt", positive(type(self).__name__, "dt", self.dt, unit="s"))


@dataclass(frozen=True, kw_only=True)
class Passive(Controller):
    """A constant damping coefficient: the semi-active damper used as a passive one.

    The request is -c v. On a coefficient-band damper c must lie in [c_min, c_max]
    (:meth:`law` raises otherwise); a measured-curve or MR damper realises the nearest
    force of its band (the request's position between the measured soft and hard forces).

    Parameters
    ----------
    c : float
        Damping coefficient [N s/m], >= 0.
    dt : float
        Sample time [s], > 0 (default 1 ms).

    Examples
    --------
    >>> Passive(c=1500.0).label
    'Passive(c=1500)'
    """

    c: float
    dt: float = DT_CLASSIC
    _KIND = "coefficient"

    def __post_init__(self) -> None:
        object.__setattr__(self, "c", nonnegative("Passive", "c", self.c, unit="N s/m"))
        self._check_dt()

    @property
    def label(self) -> str:
        """``Passive(c=...)``."""
        return f"Passive(c={self.c:g})"

    def law(self, plant: Plant) -> Law:
        """``c`` for every channel.

        Parameters
        ----------
        plant : Plant
            The vehicle whose semi-active dampers the policy commands.

        Returns
        -------
        Law
            Coefficient commands [N s/m], ``c`` for every channel.

        Raises
        ------
        ValueError
            ``c`` lies outside a coefficient-band damper's [c_min, c_max]: the damper
            cannot be set there, and clipping would run another car than the one asked for.
        """
        plant.check_coefficient("Passive", "c", self.c)
        cmd = ca.DM(np.full(plant.n_channels, self.c))
        return Law.of(self.kind, plant, lambda y, x, w: cmd)


def _velocity_law(where: str, plant: Plant, *bases: str) -> tuple[list[int], ...]:
    idx = [plant.signal(b, where=where).tolist() for b in bases]
    return (plant.velocity_index.tolist(), *idx)


def _on(condition: ca.SX) -> ca.SX:
    """1 (hard) where ``condition`` holds, else 0 (soft)."""
    return ca.if_else(condition, 1.0, 0.0)


@dataclass(frozen=True, kw_only=True)
class Skyhook(Controller):
    """Skyhook: damp the body's absolute velocity, as a damper hooked to the sky would.

    The ideal force on the body is -c_sky v_s (v_s = ``sprung_vel``); a semi-active
    damper can give it only while v_s v > 0.

    ``mode="on_off"`` (Karnopp): the hard setting (c_max) when v_s v > 0, else the soft
    one (a level command, 1 or 0). ``mode="continuous"`` (clipped): request F = -c_sky v_s
    (a force command); its projection is -c_sky v_s clipped to the band when v_s v > 0,
    and the soft force -c_min v otherwise.

    Parameters
    ----------
    c_sky : float
        Skyhook coefficient [N s/m], >= 0 (used by ``"continuous"``).
    mode : {"on_off", "continuous"}
        Switching or clipped-continuous law (default ``"continuous"``).
    dt : float
        Sample time [s], > 0 (default 1 ms).

    Examples
    --------
    >>> Skyhook(c_sky=4000.0, mode="on_off").kind
    'level'
    """

    c_sky: float = 4000.0  # N s/m: the hard end of a passenger-car damper (issue 8)
    mode: str = "continuous"
    dt: float = DT_CLASSIC

    def __post_init__(self) -> None:
        object.__setattr__(self, "c_sky", nonnegative("Skyhook", "c_sky", self.c_sky, unit="N s/m"))
        object.__setattr__(self, "mode", one_of("Skyhook", "mode", self.mode, MODES))
        self._check_dt()

    @property
    def kind(self) -> str:
        """``"level"`` for on-off, ``"force"`` for the continuous law."""
        return "level" if self.mode == "on_off" else "force"

    @property
    def label(self) -> str:
        """``Skyhook on-off`` or ``Skyhook(c_sky=...)``."""
        return "Skyhook on-off" if self.mode == "on_off" else f"Skyhook(c_sky={self.c_sky:g})"

    def law(self, plant: Plant) -> Law:
        """The law of ``damper_vel`` and ``sprung_vel``.

        Parameters
        ----------
        plant : Plant
            The vehicle whose semi-active dampers the policy commands; it must measure
            ``sprung_vel`` at every damper (:attr:`Plant.measurement_names`).

        Returns
        -------
        Law
            Levels (0 soft, 1 hard) for ``"on_off"``, force requests [N] for
            ``"continuous"``.

        Raises
        ------
        ValueError
            The plant does not measure a signal the law reads.
        """
        iv, isv = _velocity_law("Skyhook", plant, "sprung_vel")
        c = self.c_sky
        if self.mode == "on_off":
            return Law.of("level", plant, lambda y, x, w: _on(y[isv] * y[iv] > 0))
        return Law.of("force", plant, lambda y, x, w: -c * y[isv])


@dataclass(frozen=True, kw_only=True)
class Groundhook(Controller):
    """Groundhook: damp the wheel's absolute velocity (road holding).

    The ideal force on the wheel is -c_ground v_u (v_u = ``unsprung_vel``), i.e.
    F = c_ground v_u on the body, possible while v_u v < 0. ``"on_off"``: the hard setting when
    v_u v < 0, else the soft one; ``"continuous"``: request F = c_ground v_u, projected.

    Parameters
    ----------
    c_ground : float
        Groundhook coefficient [N s/m], >= 0.
    mode : {"on_off", "continuous"}
        Default ``"continuous"``.
    dt : float
        Sample time [s], > 0 (default 1 ms).

    Examples
    --------
    >>> Groundhook(c_ground=2000.0).label
    'Groundhook(c_ground=2000)'
    """

    c_ground: float = 2000.0  # N s/m: illustrative, half the skyhook default
    mode: str = "continuous"
    dt: float = DT_CLASSIC

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "c_ground", nonnegative("Groundhook", "c_ground", self.c_ground, unit="N s/m")
        )
        object.__setattr__(self, "mode", one_of("Groundhook", "mode", self.mode, MODES))
        self._check_dt()

    @property
    def kind(self) -> str:
        """``"level"`` for on-off, ``"force"`` for the continuous law."""
        return "level" if self.mode == "on_off" else "force"

    @property
    def label(self) -> str:
        """``Groundhook on-off`` or ``Groundhook(c_ground=...)``."""
        if self.mode == "on_off":
            return "Groundhook on-off"
        return f"Groundhook(c_ground={self.c_ground:g})"

    def law(self, plant: Plant) -> Law:
        """The law of ``damper_vel`` and ``unsprung_vel``.

        Parameters
        ----------
        plant : Plant
            The vehicle whose semi-active dampers the policy commands; it must measure
            ``unsprung_vel`` at every damper (:attr:`Plant.measurement_names`).

        Returns
        -------
        Law
            Levels (0 soft, 1 hard) for ``"on_off"``, force requests [N] for
            ``"continuous"``.

        Raises
        ------
        ValueError
            The plant does not measure a signal the law reads.
        """
        iv, iuv = _velocity_law("Groundhook", plant, "unsprung_vel")
        c = self.c_ground
        if self.mode == "on_off":
            return Law.of("level", plant, lambda y, x, w: _on(y[iuv] * y[iv] < 0))
        return Law.of("force", plant, lambda y, x, w: c * y[iuv])


@dataclass(frozen=True, kw_only=True)
class Hybrid(Controller):
    """Hybrid skyhook-groundhook: alpha of skyhook and 1 - alpha of groundhook.

    F = alpha F_sky + (1 - alpha) F_ground with F_sky = -c_sky v_s while v_s v > 0 (else
    0) and F_ground = c_ground v_u while v_u v < 0 (else 0); requested as a force and
    projected (the soft force when both parts are off). alpha = 1 is the clipped skyhook
    (apart from the soft force), alpha = 0 the clipped groundhook.

    Parameters
    ----------
    c_sky, c_ground : float
        Skyhook and groundhook coefficients [N s/m], >= 0.
    alpha : float
        Share of skyhook, in [0, 1] (default 0.7).
    dt : float
        Sample time [s], > 0 (default 1 ms).

    Examples
    --------
    >>> Hybrid(alpha=0.5).label
    'Hybrid(alpha=0.5)'
    """

    c_sky: float = 4000.0  # N s/m, as Skyhook
    c_ground: float = 2000.0  # N s/m, as Groundhook
    alpha: float = 0.7  # comfort-leaning mix (illustrative, not tuned)
    dt: float = DT_CLASSIC

    def __post_init__(self) -> None:
        w = "Hybrid"
        object.__setattr__(self, "c_sky", nonnegative(w, "c_sky", self.c_sky, unit="N s/m"))
        object.__setattr__(
            self, "c_ground", nonnegative(w, "c_ground", self.c_ground, unit="N s/m")
        )
        a = real_scalar(w, "alpha", self.alpha, unit="-", rule="in [0, 1] [-]")
        if not 0.0 <= a <= 1.0:
            raise ValueError(f"{w}: alpha must be in [0, 1] [-]; got {a!r}.")
        object.__setattr__(self, "alpha", a)
        self._check_dt()

    @property
    def label(self) -> str:
        """``Hybrid(alpha=...)``."""
        return f"Hybrid(alpha={self.alpha:g})"

    def law(self, plant: Plant) -> Law:
        """The law of ``damper_vel``, ``sprung_vel`` and ``unsprung_vel``.

        Parameters
        ----------
        plant : Plant
            The vehicle whose semi-active dampers the policy commands; it must measure
            ``sprung_vel`` and ``unsprung_vel`` at every damper.

        Returns
        -------
        Law
            Force requests [N].

        Raises
        ------
        ValueError
            The plant does not measure a signal the law reads.
        """
        iv, isv, iuv = _velocity_law("Hybrid", plant, "sprung_vel", "unsprung_vel")
        a, cs, cg = self.alpha, self.c_sky, self.c_ground

        def law(y, x, w):
            v, vs, vu = y[iv], y[isv], y[iuv]
            sky = ca.if_else(vs * v > 0, -cs * vs, 0.0)
            ground = ca.if_else(vu * v < 0, cg * vu, 0.0)
            return a * sky + (1.0 - a) * ground

        return Law.of("force", plant, law)


@dataclass(frozen=True, kw_only=True)
class ADD(Controller):
    """Acceleration-driven damper (Savaresi et al. 2005): hard when a_s v > 0, else soft.

    a_s = ``sprung_acc`` is the body acceleration at the damper's top mount, measured at
    the sample instant (with the command then in force). With F = -c v the damper
    reduces |a_s| exactly when a_s and v have the same sign; the law is the optimal
    switching law for comfort when the road is unknown.

    Parameters
    ----------
    dt : float
        Sample time [s], > 0 (default 1 ms).

    Examples
    --------
    >>> ADD().kind
    'level'
    """

    dt: float = DT_CLASSIC
    _KIND = "level"

    def __post_init__(self) -> None:
        self._check_dt()

    def law(self, plant: Plant) -> Law:
        """The law of ``damper_vel`` and ``sprung_acc``.

        Parameters
        ----------
        plant : Plant
            The vehicle whose semi-active dampers the policy commands; it must measure
            ``sprung_acc`` at every damper (:attr:`Plant.measurement_names`).

        Returns
        -------
        Law
            Levels: 1 (hard) when a_s v > 0, else 0 (soft).

        Raises
        ------
        ValueError
            The plant does not measure a signal the law reads.
        """
        iv, ia = _velocity_law("ADD", plant, "sprung_acc")
        return Law.of("level", plant, lambda y, x, w: _on(y[ia] * y[iv] > 0))


#: The suspension-spring parameter at each corner, by builder: quarter car, half and full
#: car (front k1, rear k2), half truck (kf, kr, kt). A corner not listed needs ``k``.
SPRING_PARAMS = {
    None: ("ks",),
    "front": ("k1", "kf"),
    "rear": ("k2", "kr"),
    "FL": ("k1",),
    "FR": ("k1",),
    "RL": ("k2",),
    "RR": ("k2",),
    "trailer": ("kt",),
}


@dataclass(frozen=True, kw_only=True)
class PowerDriven(Controller):
    """Power-driven damper (PDD, Morselli & Zanasi 2008): the damper cancels the spring.

    The law requests the force that cancels the suspension spring's force on the body,
    F = k x (x = ``susp_defl``, the spring pushing -k x), projected onto the band: in the
    coefficient form of the paper, c = c_min when k x v + c_min v² >= 0, c_max when
    k x v + c_max v² <= 0 and c = -k x / v otherwise (v = ``damper_vel``). Morselli and
    Zanasi derive it from the power flow of the port-Hamiltonian model: it is the
    realisable damper force that minimises the power the suspension feeds into the body.

    Parameters
    ----------
    k : float or sequence of float, optional
        Stiffness of the suspension spring beside each damper [N/m], > 0 (one value for
        every channel, or one per channel). Default: the model's spring parameter at
        each corner (``ks``; ``k1``/``k2`` front/rear of the half and full car; ``kf``,
        ``kr``, ``kt`` of the half truck).
    dt : float
        Sample time [s], > 0 (default 1 ms).

    Examples
    --------
    >>> PowerDriven().label
    'Power-driven damper'
    """

    k: float | tuple[float, ...] | None = None
    dt: float = DT_CLASSIC

    def __post_init__(self) -> None:
        w = "PowerDriven"
        if self.k is not None:
            ks = np.atleast_1d(np.asarray(self.k, dtype=float))
            if ks.ndim != 1 or not np.all(np.isfinite(ks)) or np.any(ks <= 0):
                raise ValueError(
                    f"{w}: k must be a finite stiffness > 0 [N/m] or one per damper; got "
                    f"{self.k!r}."
                )
            object.__setattr__(self, "k", tuple(float(v) for v in ks))
        self._check_dt()

    @property
    def label(self) -> str:
        """``Power-driven damper``."""
        return "Power-driven damper"

    def stiffness(self, plant: Plant) -> np.ndarray:
        """The spring stiffness beside each damper [N/m], shape (n_channels,).

        Parameters
        ----------
        plant : Plant
            The vehicle; without ``k`` the stiffness is read from its parameter values
            (``SPRING_PARAMS`` by corner).

        Returns
        -------
        ndarray
            Shape (n_channels,) [N/m].

        Raises
        ------
        ValueError
            ``k`` has neither one value nor one per damper, or the model has no spring
            parameter at a damper's corner.
        """
        n = plant.n_channels
        if self.k is not None:
            if len(self.k) not in (1, n):
                raise ValueError(
                    f"PowerDriven: k has {len(self.k)} values; the plant has {n} semi-active "
                    "dampers (give one value or one per damper)."
                )
            return np.resize(np.array(self.k), n)
        out = np.empty(n)
        for i, ch in enumerate(plant.channels):
            names = [
                f"{b}[{ch.corner}]" if ch.corner else b for b in SPRING_PARAMS.get(ch.corner, ())
            ]
            names += list(SPRING_PARAMS.get(ch.corner, ()))
            hit = next((nm for nm in names if nm in plant.values), None)
            if hit is None:
                raise ValueError(
                    f"PowerDriven: cannot tell the spring stiffness beside {ch.input!r} in "
                    f"{plant.model.name}; give k=... [N/m]."
                )
            out[i] = plant.values[hit]
        return out

    def law(self, plant: Plant) -> Law:
        """The law of ``susp_defl``: the spring-cancelling force.

        Parameters
        ----------
        plant : Plant
            The vehicle whose semi-active dampers the policy commands; it must measure
            ``susp_defl`` at every damper.

        Returns
        -------
        Law
            Force requests F = k x [N].

        Raises
        ------
        ValueError
            The plant does not measure a signal the law reads.
        ValueError
            No stiffness for a damper (see :meth:`stiffness`).
        """
        k = ca.DM(self.stiffness(plant))
        idx = plant.signal("susp_defl", where="PowerDriven").tolist()
        return Law.of("force", plant, lambda y, x, w: k * y[idx])


def lqr_design(plant: Plant, weights: Weights, dt: float, *, model=None):
    """Discrete LQR of the force-input model at sample time ``dt`` for the stage cost.

    The stage cost is that of ``weights`` at the samples, z^T W z + r |F|^2 with the
    outputs z = C x + D F; the state is measured from the rest state of the current
    road level, x - S zr (:meth:`Plant.road_static_gain`), where the design is
    independent of the absolute road height.

    Parameters
    ----------
    plant : Plant
        The vehicle with its semi-active dampers (:meth:`Plant.force_model`).
    weights : Weights
        Stage cost.
    dt : float
        Sample time [s], > 0 (zero-order hold on the forces).
    model : StateSpace, optional
        The force-input model to design on (default :meth:`Plant.force_model`; also
        :meth:`Plant.lagged_force_model`).

    Returns
    -------
    K : ndarray
        Gain, F = -K (x_mech - S zr), shape (n_channels, n_mech).
    P : ndarray
        The cost-to-go matrix, shape (n_mech, n_mech).

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> K, P = lqr_design(Plant(car), Weights(), 0.005)
    >>> K.shape
    (1, 4)
    """
    ss = plant.force_model() if model is None else model
    nd = ss.n_control
    Wv = weights.vector(ss.output_names, where="ClippedLQR")
    C, D = ss.C, ss.D[:, :nd]
    Phi, Gam, _, _ = discretize(ss.A, ss.B[:, :nd], ss.B[:, nd:], dt)
    Q = C.T @ (Wv[:, None] * C)
    N = C.T @ (Wv[:, None] * D)
    R = D.T @ (Wv[:, None] * D) + weights.force * np.eye(nd)
    R = R + 1e-12 * max(1.0, float(np.trace(R))) * np.eye(nd)
    P = scipy.linalg.solve_discrete_are(Phi, Gam, Q, R, s=N)
    K = np.linalg.solve(R + Gam.T @ P @ Gam, Gam.T @ P @ Phi + N.T)
    return K, P


@dataclass(frozen=True, kw_only=True)
class ClippedLQR(Controller):
    """Clipped optimal control: the LQR of the active suspension, projected by the damper.

    The gain is the discrete LQR (:func:`lqr_design`) of the force-input model for the
    stage cost ``weights`` at the sample time ``dt``; the requested force F = -K (x - S zr)
    is what an ideal actuator would apply; the semi-active damper realises its projection
    (Tseng & Hedrick 1994). The law asks for the plant's mechanical state and the road
    level under each wheel (full information).

    Parameters
    ----------
    weights : Weights
        Stage cost (default :class:`Weights`).
    dt : float
        Sample time [s], > 0 (default 1 ms).

    Examples
    --------
    >>> ClippedLQR().label
    'Clipped LQR'
    """

    weights: Weights = field(default_factory=Weights)
    dt: float = DT_CLASSIC

    def __post_init__(self) -> None:
        if not isinstance(self.weights, Weights):
            raise TypeError(
                f"ClippedLQR: weights must be a suspopt.control.Weights; got "
                f"{type(self.weights).__name__}."
            )
        self._check_dt()

    @property
    def label(self) -> str:
        """``Clipped LQR``."""
        return "Clipped LQR"

    def law(self, plant: Plant) -> Law:
        """The law with the gain of :func:`lqr_design`.

        Parameters
        ----------
        plant : Plant
            The vehicle whose semi-active dampers the policy commands; the law reads its mechanical
            state and the road level under each wheel (full information).

        Returns
        -------
        Law
            Force requests F = -K (x - S zr) [N].
        """
        K, _ = lqr_design(plant, self.weights, self.dt)
        S = plant.road_static_gain()
        keep = [plant.model.state_names.index(s) for s in plant.mechanical_states]
        izr = [i for i, _ in plant.road_pairs()]
        K_, KS = ca.DM(K), ca.DM(K @ S)
        return Law.of("force", plant, lambda y, x, w: -K_ @ x[keep] + KS @ w[izr])

"""A controller behind a Kalman filter: :class:`Observed` and the damper laws it linearises.

:class:`Observed` wraps any controller: each sample its policy updates the filter of a
:class:`~suspopt.control.KalmanObserver` with the noisy sensors and hands the inner
policy the estimates instead of the true state and ideal measurements.

The damper force
----------------
The filter models each damper force as F = f - c v with v the *true* relative velocity
(:mod:`.kalman`). A semi-active damper's realised force -c v depends on the state, and is
not measured; treating it as a number (the command projected at the *estimated*
velocity) leaves the filter with the wrong sensor model wherever a sensor reads the force
(body acceleration reads F / ms), and the loop diverges for a hard setting.
:class:`Observed` therefore runs the time-varying filter (``filter(time_varying=True)``):
each interval it linearises the damper's declared law (its channel's ``force_law``) at
the estimated velocity, rebuilds the discrete model for the coefficient the command sets
and propagates the covariance (the Riccati recursion), exact for a coefficient-commanded
damper without lag.

References
----------
Anderson B D O, Moore J B (1979), Optimal Filtering, Prentice-Hall, ch. 3 (the
time-varying filter).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..models.channels import VELOCITY
from .commands import COMMAND_KINDS
from .kalman import ObserverDesign
from .laws import Controller, Policy
from .observer import KalmanObserver
from .plant import Plant

__all__ = ["Observed"]


#: Relative velocity [m/s] at which the soft coefficient of the filter's initial
#: covariance is read off the band's soft end, c = -F_soft(v) / v.
_V_SOFT = 0.1


class _ChannelLaws:
    """The dampers' laws as the filter models them, compiled over all channels.

    ``law(v, u, s) -> (F, dF/dv, lag target)`` and ``band(v) -> (F_soft, F_hard)`` at
    relative velocities v, inputs u and lag states s (one entry per channel; s unused
    without a lag), the parameters bound. Raises ``ValueError`` for a damper whose force
    or band depends on anything else (an MR damper's hysteretic states).
    """

    def __init__(self, plant: Plant) -> None:
        m = plant.model
        chans = plant.channels
        n = len(chans)
        v, u, s = (ca.SX.sym(nm, n) for nm in ("v", "u", "s"))
        p = ca.SX(ca.DM(plant.p))
        allowed = {x.name() for x in ca.symvar(ca.vertcat(v, u, s))}
        law, dlaw, target, soft, hard = [], [], [], [], []
        for k, ch in enumerate(chans):
            old, new = [VELOCITY, ch.symbol], [v[k], u[k]]
            if ch.lag is not None:
                old.append(ch.lag.state)
                new.append(s[k])
            exprs = [ch.force_law, ch.soft_law, ch.hard_law]
            exprs.append(ch.lag.target if ch.lag is not None else ca.SX(0.0))
            exprs = ca.substitute(ca.substitute(exprs, old, new), [m.p], [p])
            free = sorted({x.name() for e in exprs for x in ca.symvar(e)} - allowed)
            if free:
                raise ValueError(
                    f"Observed: the force of the damper {ch.input!r} depends on "
                    f"{', '.join(free)}, which the filter does not estimate; it models "
                    "dampers whose force is a law of the relative velocity, the command "
                    "and the valve state."
                )
            F, Fs, Fh, tgt = exprs
            law.append(F)
            dlaw.append(ca.jacobian(F, v[k]))
            target.append(tgt)
            soft.append(Fs)
            hard.append(Fh)
        self.law = ca.Function(
            "obs_law", [v, u, s], [ca.vertcat(*law), ca.vertcat(*dlaw), ca.vertcat(*target)]
        )
        self.band = ca.Function("obs_band", [v], [ca.vertcat(*soft), ca.vertcat(*hard)])

    def soft_coefficient(self) -> np.ndarray:
        """-F_soft(v) / v at v = 0.1 m/s of each damper [N s/m] (c_min for a band)."""
        n = self.band.size1_in(0)
        soft, _ = self.band(np.full(n, _V_SOFT))
        return np.maximum(-np.asarray(soft, dtype=float).ravel() / _V_SOFT, 0.0)


def _inner_dt(ctrl) -> float:
    dt = getattr(ctrl, "dt", None)
    if dt is None:
        dt = getattr(getattr(ctrl, "config", None), "dt", None)
    return float(dt)


@dataclass(frozen=True)
class Observed(Controller):
    """A controller fed by a Kalman filter instead of the true state and ideal sensors.

    Each sample the policy takes the (noisy) measurement vector, updates the
    time-varying filter (:class:`KalmanFilter`) with the sensors of ``observer``, builds

    - x_hat: the mechanical states e_hat + S zr_hat; valve-lag states, if any, propagated
      open-loop (the exact first-order response to the command at the estimated velocity);
    - w_hat: the estimated road now, zr_hat (0 for wheels whose level no sensor sees: the
      estimate is then referred to that level) and road velocity 0 (its mean in the
      white-noise model). For an inner controller with preview the given road now and
      ahead is passed through unchanged (a preview sensor measures it) and x_hat is placed
      on its current level;
    - y_hat: ``plant.measure(x_hat, u_last, w_hat)``, the noise-free measurement vector
      of the estimate with the last input,

    calls the inner policy with (t, y_hat, x_hat, w_hat), turns its command into each
    damper's input at the estimated velocity and band (:mod:`suspopt.control.commands`)
    and predicts with the damper setting that input makes. The realised force is not
    measured; the filter models it as the damper's declared law (its channel's
    ``force_law``) linearised in the *true* velocity (a state of the model) at the
    estimated one, F = f - c v: for a coefficient band -c v with the clipped coefficient
    (exact without a valve lag); for a force request, the request itself when it lies in
    the admissible band at the estimated velocity and -c v with the band edge it is
    clipped to otherwise; with a valve lag, the law at the interval mean of the lag
    state (the exact first-order response to the command at the estimated velocity).
    When no damper takes a force request natively and the inner law requests forces,
    the policy hands out the inputs themselves (kind ``"input"``: a coefficient
    -F v_hat / v_hat² at the estimated velocity, a level or a field at the estimated
    band), so the command does not depend on a noisy ``damper_vel``; otherwise it has
    the inner kind. The filter's covariance starts from the steady state of the soft
    setting (c = -F_soft(v) / v at 0.1 m/s: c_min for a band) at the inner controller's
    sample time. A damper whose force depends on states the filter does not estimate
    (an MR damper's hysteresis) is refused.

    Parameters
    ----------
    controller : Controller
        The inner controller (a law of :mod:`suspopt.control.laws`, ``SemiActiveMPC``).
    observer : KalmanObserver
        The filter's settings; it is designed at the inner controller's sample time.

    Examples
    --------
    >>> from suspopt.control import ClippedLQR
    >>> obs = KalmanObserver({"body_acc": 0.05, "susp_defl": 5e-4}, speed_mps=20.0)
    >>> Observed(ClippedLQR(), obs).label
    'Clipped LQR + KF'
    """

    controller: Controller
    observer: KalmanObserver

    def __post_init__(self) -> None:
        if not hasattr(self.controller, "bind") or isinstance(self.controller, Observed):
            raise TypeError(
                "Observed: controller must be a suspopt controller (not already Observed); "
                f"got {type(self.controller).__name__}."
            )
        if not isinstance(self.observer, KalmanObserver):
            raise TypeError(
                f"Observed: observer must be a KalmanObserver; got {type(self.observer).__name__}."
            )

    @property
    def dt(self) -> float:
        """Sample time [s]: the inner controller's."""
        return _inner_dt(self.controller)

    @property
    def kind(self) -> str:
        """The inner controller's kind (the bound policy may convert, see above)."""
        return self.controller.kind

    @property
    def label(self) -> str:
        """``<inner label> + KF``."""
        return f"{self.controller.label} + KF"

    def bind(self, plant: Plant) -> Policy:
        """A policy running the filter in front of the inner policy.

        Parameters
        ----------
        plant : Plant
            The vehicle; every damper's force must be a law of its relative velocity, its
            command and its lag state (every shipped semi-active damper but the MR damper,
            whose force also depends on its hysteresis states).

        Returns
        -------
        Policy
            The inner policy's commands with the filter's estimates as its measurements.

        Raises
        ------
        ValueError
            A damper whose force depends on states the filter does not estimate, or an
            inner policy whose commands are of a kind no channel can take.
        """
        laws = _ChannelLaws(plant)
        inner = self.controller.bind(plant)
        if inner.kind not in COMMAND_KINDS:
            raise ValueError(
                f"Observed: the inner controller's commands are {inner.kind!r}; supported: "
                f"{', '.join(COMMAND_KINDS)}."
            )
        design = self.observer.design(plant, inner.dt, damping=laws.soft_coefficient())
        return _ObservedPolicy(inner, design, plant, laws)


class _ObservedPolicy(Policy):
    def __init__(
        self, inner: Policy, design: ObserverDesign, plant: Plant, laws: _ChannelLaws
    ) -> None:
        native_force = any(c.command == "force" for c in plant.channels)
        self.convert = inner.kind == "force" and not native_force
        super().__init__("input" if self.convert else inner.kind, inner.dt)
        self.inner = inner
        self.design = design
        self.plant = plant
        self.laws = laws
        self.preview_steps = inner.preview_steps
        m = plant.model
        self.keep = np.array([m.state_names.index(s) for s in plant.mechanical_states], dtype=int)
        self.isens = plant.index(design.sensor_names, where="Observed")
        self.izr = np.array([i for i, _ in plant.road_pairs()], dtype=int)
        self.in_idx = np.array([m.input_names.index(c.input) for c in plant.channels], dtype=int)
        self.lagged = np.array([c.lag is not None for c in plant.channels], dtype=bool)
        self.lag_idx = np.array(
            [m.state_names.index(c.lag_state) for c in plant.channels if c.lag is not None],
            dtype=int,
        )
        tau = []
        for c in plant.channels:
            if c.lag is not None:
                f = ca.Function("tau", [m.p], [c.lag.tau])
                tau.append(float(f(plant.p)))
        self.tau = np.array(tau)
        self.kf = design.filter(time_varying=True)
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.inner.reset()
        self.kf.reset()
        m = self.plant.model
        self.f_prev = np.zeros(self.plant.n_channels)
        self.c_prev = self.design.damping.copy()
        self.u_prev = np.zeros(m.nu)
        self.x_hat = np.zeros(m.nx)

    def _to_input(self, kind: str, cmd: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Each damper's input from the inner command, at the estimated velocity and band."""
        if kind == "input":
            return cmd
        soft, hard = (np.asarray(a, dtype=float).ravel() for a in self.laws.band(v))
        return self.plant.commands(kind, cmd, v, soft, hard)

    def _setting(self, u: np.ndarray, v: np.ndarray, x_hat: np.ndarray):
        """(f, c) of each damper over the next interval; advances the lag states.

        The damper's law linearised in the true velocity at the estimated one,
        F = f - c v with c = -dF/dv and f = F(v_hat) + c v_hat; a lagged damper's at the
        interval mean of its lag state, which follows its target exactly (first order,
        the target held at v_hat).
        """
        s = np.zeros(v.size)
        if self.lag_idx.size:
            _, _, target = self.laws.law(v, u, s)
            target = np.asarray(target, dtype=float).ravel()[self.lagged]
            a = np.exp(-self.dt / self.tau)
            s0 = x_hat[self.lag_idx]
            s[self.lagged] = target + (s0 - target) * (1.0 - a) * self.tau / self.dt
            x_hat[self.lag_idx] = target + (s0 - target) * a
        F, dF, _ = (np.asarray(r, dtype=float).ravel() for r in self.laws.law(v, u, s))
        c = np.maximum(-dF, 0.0)
        return F + c * v, c

    def __call__(self, t, y, x, w):
        plant, m, kf = self.plant, self.plant.model, self.kf
        kf.update(np.asarray(y, dtype=float)[self.isens], self.f_prev, self.c_prev)
        e = kf.relative_state
        if self.preview_steps > 0:
            w_hat = np.asarray(w, dtype=float)
            zr = w_hat[self.izr, 0]
        else:
            zr = kf.road
            w_hat = np.zeros((m.nw, 1))
            w_hat[self.izr, 0] = zr
        x_hat = self.x_hat
        x_hat[self.keep] = e + self.design.S @ zr
        y_hat = np.asarray(
            plant.measure(x_hat, self.u_prev, w_hat[:, 0], plant.p), dtype=float
        ).ravel()
        cmd = np.asarray(self.inner(t, y_hat, x_hat.copy(), w_hat), dtype=float).reshape(-1)
        self.fallbacks = self.inner.fallbacks
        self.last_fallback = self.inner.last_fallback
        v = self.design.Cv @ kf.state
        u = self._to_input(self.inner.kind, cmd, v)
        f, c = self._setting(u, v, x_hat)
        self.f_prev, self.c_prev = f, c
        self.u_prev[self.in_idx] = u
        kf.predict(f, c)
        return u if self.convert else cmd

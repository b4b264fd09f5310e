"""Damper loops under imposed harmonic motion, dissipated energy and the loss function.

A damper component is driven through a tiny internal model, ``imposed_motion``: the
motion generator q'' = -omega² q (states ``q``, ``q_dot``, so the motion is an exact sine
and the relative acceleration is known to acceleration-dependent laws), the component
attached across q, and a state ``work`` that integrates the power absorbed by the
component. The model is simulated with :func:`suspopt.simulate`; no law is re-derived.

Sign convention: ``F`` is the force that has to be applied to the device to impose q,
positive in the direction of q (a test rig's load cell, tension positive in extension):
minus the ``damper_force`` a vehicle model reports on its body. With it a dissipative
device draws a clockwise loop in the (q, F) plane and E = ∮F dq > 0 (eq. 2.4).

References
----------
Reference chapter, §2.2, eq. 2.4 (energy per cycle) and eq. 2.5 (loss function);
§2.3, Fig. 2.8-2.14 (loops under q = q0 sin(2π f t)).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from .._validation import positive
from ..models.builder import ModelBuilder
from ..models.component import Component
from ..models.core import Model, ParamInfo
from ..simulate import simulate

__all__ = ["HysteresisLoop", "energy_per_cycle", "loop", "loss_function", "nrmse"]


@dataclass(frozen=True, eq=False)
class HysteresisLoop:
    """One steady-state cycle of a damper under imposed motion q = q0 sin(2π f t).

    Attributes
    ----------
    t : ndarray
        Time [s], shape (n,), the last cycle including both of its ends.
    q : ndarray
        Imposed displacement [m], shape (n,).
    v : ndarray
        Imposed velocity q' [m/s], shape (n,).
    a : ndarray
        Imposed acceleration q'' [m/s²], shape (n,).
    F : ndarray
        Force applied to the device to impose q [N], shape (n,) (minus the force the
        damper exerts on a body; see the module docstring).
    states : Mapping[str, ndarray]
        The component's own states by name (``{"z_bw": ...}`` for a Bouc-Wen damper),
        each of shape (n,).
    q0 : float
        Amplitude [m].
    f_hz : float
        Frequency [Hz].
    work : float
        Energy absorbed over the cycle [J], integrated in time along the simulation
        (the time integral of F q'; equals :attr:`energy` up to the quadrature error).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    F: np.ndarray
    states: Mapping[str, np.ndarray]
    q0: float
    f_hz: float
    work: float

    def __post_init__(self) -> None:
        for name in ("t", "q", "v", "a", "F"):
            getattr(self, name).setflags(write=False)
        for arr in self.states.values():
            arr.setflags(write=False)
        object.__setattr__(self, "states", MappingProxyType(dict(self.states)))

    @property
    def energy(self) -> float:
        """Energy dissipated over the cycle, ∮F dq [J] (eq. 2.4)."""
        return energy_per_cycle(self.q, self.F)

    @property
    def loss(self) -> float:
        """Mean power absorbed over the cycle, (1/T)∫F q' dt [W] (eq. 2.5)."""
        return loss_function(self.t, self.F, self.v)


# ------------------------------------------------------------------ the rig model
def imposed_motion_model(damper: Component) -> Model:
    """The component driven by the motion generator q'' = -omega² q (see the module doc).

    States ``q, q_dot, work`` and the component's own; parameter ``omega_motion``
    [rad/s] and the component's; outputs ``force`` [N] (rig convention), ``damper_force``
    [N] (on the body), ``q``, ``q_dot``, ``q_ddot`` and the component's extra outputs.
    """
    if not isinstance(damper, Component):
        raise TypeError(
            "hysteresis: damper must be a damper component (suspopt.models.dampers); "
            f"got {type(damper).__name__}."
        )
    b = ModelBuilder("imposed_motion")
    omega = b.param("omega_motion", 1.0, ParamInfo("rad/s", "angular frequency of the motion"))
    q, qd, _work = b.state("q"), b.state("q_dot"), b.state("work")
    qdd = -(omega**2) * q
    att = b.attach(damper, q, qd, lambda n: n)

    def dynamics(smooth: bool):
        f_body = att.force_smooth if (smooth and att.force_smooth is not None) else att.force
        outs = {"force": -f_body, "damper_force": f_body, "q": q, "q_dot": qd, "q_ddot": qdd}
        return [qd, qdd, -f_body * qd], outs

    return b.build(dynamics)


def loop(
    damper: Component,
    q0: float,
    f_hz: float,
    cycles: int = 4,
    *,
    samples_per_cycle: int = 1000,
    substeps: int = 8,
    params: Mapping[str, float] | None = None,
) -> HysteresisLoop:
    """The steady-state loop of a damper under imposed motion q = q0 sin(2π f t).

    The component starts from rest (its own states zero) at t = 0 and is driven for
    ``cycles`` cycles; the last one is returned, sampled ``samples_per_cycle`` times
    plus its end point. Integration: fixed-step RK4 of :func:`suspopt.simulate` with
    ``substeps`` steps per sample, on the component's exact law.

    Parameters
    ----------
    damper : Component
        Any damper component (``dampers.Linear``, ``Coulomb``, ``BoucWen``, ``Custom``...).
    q0 : float
        Displacement amplitude [m], > 0.
    f_hz : float
        Frequency [Hz], > 0.
    cycles : int
        Number of cycles simulated, >= 1 (default 4); the last is returned, so more
        cycles bring a slowly settling hysteretic state closer to its periodic loop.
    samples_per_cycle : int
        Samples per cycle, >= 16 (default 1000).
    substeps : int
        RK4 steps per sample, >= 1 (default 8: the kinks of a law at z = 0 or v = 0 cut
        RK4's order where they are crossed; with the defaults a Bouc-Wen loop is within
        about 1e-7 of its peak of a variable-step reference).
    params : dict, optional
        Component parameter values overriding the component's (by local name, e.g.
        ``{"gamma": 0.5}``).

    Returns
    -------
    HysteresisLoop
        ``.t, .q, .v, .a, .F`` of the last cycle [s, m, m/s, m/s², N], the component's
        states, ``.energy`` (eq. 2.4) and ``.loss`` (eq. 2.5).

    Raises
    ------
    ValueError
        A non-positive amplitude or frequency, too few cycles or samples, or unknown
        parameters.
    SolverError
        The integration diverged (e.g. a hardening Bouc-Wen law escaping to infinity).

    Examples
    --------
    >>> from suspopt.models import dampers
    >>> lp = loop(dampers.Linear(c=1000.0), q0=0.02, f_hz=2.0)
    >>> round(lp.energy, 3)  # π c ω X² = π · 1000 · 4π · 0.02² = 15.791
    15.791
    """
    where = "hysteresis.loop"
    q0 = positive(where, "q0", q0, unit="m")
    f_hz = positive(where, "f_hz", f_hz, unit="Hz")
    for name, v, low in (
        ("cycles", cycles, 1),
        ("samples_per_cycle", samples_per_cycle, 16),
        ("substeps", substeps, 1),
    ):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
            raise ValueError(f"{where}: {name} must be an integer >= {low}; got {v!r}.")
    model = imposed_motion_model(damper)
    omega = 2.0 * math.pi * f_hz
    if params:
        bad = [k for k in params if k == "omega_motion" or k not in model.param_names]
        if bad:
            allowed = [n for n in model.param_names if n != "omega_motion"]
            raise ValueError(
                f"{where}: unknown parameter {', '.join(map(repr, bad))}; available: "
                f"{', '.join(allowed) or '(none)'}."
            )
    pp = {**dict(params or {}), "omega_motion": omega}
    n_total = int(cycles) * int(samples_per_cycle)
    t = np.arange(n_total + 1) / (samples_per_cycle * f_hz)
    traj = simulate(
        model,
        t,
        x0={"q_dot": q0 * omega},
        params=pp,
        method="rk4",
        substeps=int(substeps),
    )
    last = slice(n_total - int(samples_per_cycle), n_total + 1)
    own = model.state_names[3:]
    work = traj["work"][last]
    return HysteresisLoop(
        t=traj.t[last].copy(),
        q=traj["q"][last].copy(),
        v=traj["q_dot"][last].copy(),
        a=traj["q_ddot"][last].copy(),
        F=traj["force"][last].copy(),
        states={s: traj[s][last].copy() for s in own},
        q0=q0,
        f_hz=f_hz,
        work=float(work[-1] - work[0]),
    )


# ------------------------------------------------------------ energy and loss
def _series(where: str, **arrays) -> list[np.ndarray]:
    out, n = [], None
    for name, value in arrays.items():
        arr = np.asarray(value, dtype=float)
        if arr.ndim != 1:
            raise ValueError(f"{where}: {name} must be 1-D; got shape {arr.shape}.")
        if n is None:
            n = arr.size
        elif arr.size != n:
            lengths = ", ".join(f"{k} {np.size(v)}" for k, v in arrays.items())
            raise ValueError(f"{where}: the arrays must have equal lengths; got {lengths}.")
        if not np.all(np.isfinite(arr)):
            k = int(np.argmin(np.isfinite(arr)))
            raise ValueError(f"{where}: {name} must be finite; got {float(arr[k])!r} at index {k}.")
        out.append(arr)
    if n is not None and n < 3:
        raise ValueError(f"{where}: need at least 3 samples of a cycle; got {n}.")
    return out


def energy_per_cycle(q, F) -> float:
    """Energy dissipated over one closed cycle, E = ∮F dq [J] (eq. 2.4).

    The contour integral by the trapezoidal rule along the samples, closed by the
    segment from the last sample back to the first (of zero length when the record
    includes its end point). With F the force applied to the device (the convention of
    :func:`loop`), E > 0 for a dissipative device: E is the area of its loop.

    Parameters
    ----------
    q : array_like
        Displacement over one cycle [m], shape (n,), n >= 3.
    F : array_like
        Force applied to the device [N], shape (n,).

    Returns
    -------
    float
        E [J]; for several cycles, their total.

    Raises
    ------
    ValueError
        Arrays of different lengths, not 1-D, shorter than 3 or not finite.

    Examples
    --------
    >>> import numpy as np
    >>> th = np.linspace(0.0, 2 * np.pi, 2001)
    >>> round(energy_per_cycle(0.01 * np.sin(th), 100.0 * np.cos(th)), 4)  # π · 0.01 · 100
    3.1416
    """
    q, F = _series("hysteresis.energy_per_cycle", q=q, F=F)
    qc = np.append(q, q[0])
    Fc = np.append(F, F[0])
    return float(np.sum(0.5 * (Fc[1:] + Fc[:-1]) * np.diff(qc)))


def loss_function(t, F, v) -> float:
    """The loss function L(E) = (1/T)∫F q' dt [W] over a record of one cycle (eq. 2.5).

    The mean power absorbed by the device over the record, by the trapezoidal rule,
    with T = t[-1] - t[0]; over one cycle of a periodic loop it equals E / T.

    Parameters
    ----------
    t : array_like
        Time [s], strictly increasing, shape (n,), n >= 3.
    F : array_like
        Force applied to the device [N], shape (n,).
    v : array_like
        Velocity q' [m/s], shape (n,).

    Returns
    -------
    float
        L [W].

    Raises
    ------
    ValueError
        Arrays of different lengths, non-finite values or a time that does not increase.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 1.0, 1001)
    >>> v = 0.1 * np.cos(2 * np.pi * t)
    >>> round(loss_function(t, 500.0 * v, v), 6)  # c V² / 2
    2.5
    """
    where = "hysteresis.loss_function"
    t, F, v = _series(where, t=t, F=F, v=v)
    if np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0))
        raise ValueError(
            f"{where}: t must be strictly increasing [s]; t[{k}]={t[k]!r} >= t[{k + 1}]="
            f"{t[k + 1]!r}."
        )
    p = F * v
    return float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(t)) / (t[-1] - t[0]))


def nrmse(predicted, reference) -> float:
    """Normalised RMS error, RMS(predicted - reference) / std(reference) [-].

    Parameters
    ----------
    predicted, reference : array_like
        Equal-length 1-D arrays (e.g. a fitted and a measured force [N]).

    Returns
    -------
    float
        0 for a perfect fit; 1 for a prediction no better than the mean.

    Raises
    ------
    ValueError
        Arrays of different lengths, non-finite values or a constant reference.

    Examples
    --------
    >>> round(nrmse([1.0, 2.0, 3.0], [1.0, 2.0, 3.5]), 4)
    0.281
    """
    where = "hysteresis.nrmse"
    p, r = _series(where, predicted=predicted, reference=reference)
    s = float(np.std(r))
    if s == 0.0:
        raise ValueError(f"{where}: the reference must not be constant; got all {r[0]!r}.")
    return float(np.sqrt(np.mean((p - r) ** 2)) / s)

"""State estimation for semi-active controllers: Kalman filters on the force model.

Full-state laws (:class:`~suspopt.control.ClippedLQR`, the MPC) read the true plant state,
and output-feedback laws read ideal absolute velocities; a car has accelerometers and
deflection sensors, with noise. :class:`KalmanObserver` designs the Kalman filter of the
force-input model (:meth:`Plant.force_model`) for a chosen set of sensors, and
:class:`Observed` puts it in front of any controller.

The model behind the filter
---------------------------
The road under each wheel is unknown to the observer and modelled as integrated white
noise, zr' = ξ with E[ξ(t) ξ(s)] = q δ(t - s). For an ISO 8608 road of waviness 2 at
speed V this is exact: the temporal displacement PSD is Gd(f/V)/V = Gd(n0) n0² V / f²
(one-sided, :mod:`suspopt.road.spectral`), so the road velocity has the white one-sided
PSD S = (2π n0)² Gd(n0) V [m²/s² per Hz], and q = S / 2 [m²/s³]
(:func:`iso8608_velocity_psd`). Different wheels get independent noises: the wheel-to-
wheel correlation (the same track met later by the rear wheel, the coherence of the left
and right tracks) is ignored.

A rigid lift of the car together with the road changes no relative signal (accelerations,
deflections, tyre loads, velocities), so the absolute road level is unobservable from
such sensors, and a filter on the state (x, zr) would carry an undetectable random walk.
The filter therefore estimates e = x - S zr, the mechanical state measured from the rest
state on the current road level (S = :meth:`Plant.road_static_gain`), which is all that
every relative signal and the clipped LQR depend on:

    e' = A e + B_F F + (B_ż - S) ξ,     y = C e + D_F F + D_ż ξ + noise,

where B_ż, D_ż are the columns of the road-velocity inputs ``zr_dot`` (zero when the tyre
has no damping): the road velocity *is* the process noise. The combinations of road
levels that the chosen sensors do see (the row space of C S + D_zr) are added to the
filter state: those of an absolute position such as ``body_pos`` or ``wheel_pos``, and the
warp of the road under a car on four springs (statically indeterminate: lifting one wheel
changes the static deflections); the others are reported as 0, the level the estimate
is referred to. A sensor with a road-velocity
feedthrough D_ż (a tyre force with tyre damping) would sample white noise; it is modelled
as extra measurement noise of covariance D_ż (q / dt) D_żᵀ, the variance of the road
velocity averaged over one sample, and its correlation with the process noise is ignored.

The damper force
----------------
The force input F is split as F = f - c v: a known force f and a known coefficient c times
the *true* relative velocity v = C_v e across the damper, which the model carries as a
state. :meth:`KalmanObserver.design` takes a fixed c (``damping``, default 0: the force
fully known) and returns the steady-state filter (discrete algebraic Riccati equation).
A semi-active damper's realised force -c v depends on the state, and is not measured;
treating it as a number (the command projected at the *estimated* velocity) leaves the
filter with the wrong sensor model wherever a sensor reads the force (body acceleration
reads F / ms), and the loop diverges for a hard setting. :class:`Observed` therefore
runs the time-varying filter (``filter(time_varying=True)``): each interval it rebuilds
the discrete model for the coefficient the command sets and propagates the covariance
(the Riccati recursion), exact for a coefficient-commanded damper without lag.

Everything is discretised at the controller's sample time with a zero-order hold on f
(exact) and Van Loan's exact integral for the noise covariance.

References
----------
Van Loan C F (1978), Computing integrals involving the matrix exponential, IEEE Trans.
Automatic Control 23(3):395-404. Anderson B D O, Moore J B (1979), Optimal Filtering,
Prentice-Hall, ch. 3-4 (the time-varying and the time-invariant filter, the Riccati
equation). ISO 8608:2016, Mechanical vibration - Road surface profiles - Reporting of
measured data.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import KW_ONLY, dataclass
from types import MappingProxyType

import casadi as ca
import numpy as np
import scipy.linalg

from .._numeric import dominant_index, sign_normalised
from .._validation import positive, real_scalar
from ..linear.statespace import discretize
from ..models.channels import VELOCITY
from ..road.spectral import ISO8608_CLASSES, N0, iso8608_psd
from .commands import COMMAND_KINDS
from .laws import Controller, Policy
from .plant import Plant

__all__ = [
    "KalmanFilter",
    "KalmanObserver",
    "Observed",
    "ObserverDesign",
    "admissible_sensors",
    "iso8608_velocity_psd",
]

#: Discrete models kept per time-varying filter (one per distinct damper setting).
_CACHE_SIZE = 4096


def iso8608_velocity_psd(road_class: str = "C", speed_mps: float = 20.0, *, level: str = "mean"):
    """One-sided PSD of the road velocity in time of an ISO 8608 road of waviness 2.

    With Gd(n) = Gd(n0) (n0/n)² and f = n V, the temporal displacement PSD is
    Gd(f/V)/V = Gd(n0) n0² V / f², so the velocity PSD (2π f)² Gd(f/V)/V is white:
    S = (2π n0)² Gd(n0) V. The matching white-noise intensity (E[ξ(t) ξ(s)] = q δ(t - s))
    is q = S / 2.

    Parameters
    ----------
    road_class : str
        ISO 8608 class ``"A"`` ... ``"H"`` (default ``"C"``).
    speed_mps : float
        Forward speed V [m/s], > 0 (default 20).
    level : {"mean", "lower", "upper"}
        Which Gd(n0) of the class (default its geometric mean).

    Returns
    -------
    float
        S [m²/s² per Hz], one-sided.

    References
    ----------
    ISO 8608:2016, Table 1 (Gd(n0) of the classes, n0 = 0.1 cycle/m).

    Examples
    --------
    >>> round(iso8608_velocity_psd("C", 20.0), 9)  # (2π 0.1)² 256e-6 20
    0.002021295
    """
    V = positive("iso8608_velocity_psd", "speed_mps", speed_mps, unit="m/s")
    key = str(road_class).upper()
    if key not in ISO8608_CLASSES:
        raise ValueError(
            f"iso8608_velocity_psd: unknown road_class {road_class!r}; available: "
            f"{', '.join(ISO8608_CLASSES)}."
        )
    gd0 = float(iso8608_psd(N0, key, level=level))
    return (2.0 * math.pi * N0) ** 2 * gd0 * V


def resolve_signals(where: str, what: str, given: Mapping[str, float], names: Sequence[str]):
    """``{index in names: value}`` from a mapping by full name or by name without corner.

    A name without a corner (``"sprung_acc"``) applies to every ``sprung_acc[<c>]``; a full
    name given as well wins over it. Values must be finite and >= 0 (``what`` names them
    in messages); an unknown name raises ``ValueError`` listing the available ones.
    """
    if not isinstance(given, Mapping):
        raise TypeError(
            f"{where}: {what} must be a dict of signal name to standard deviation; got "
            f"{type(given).__name__}."
        )
    names = list(names)
    bases: dict[str, list[int]] = {}
    for i, n in enumerate(names):
        base, bracket, _ = n.partition("[")
        if bracket:
            bases.setdefault(base, []).append(i)
    out: dict[int, float] = {}
    exact: dict[int, float] = {}
    for key, value in given.items():
        if not isinstance(key, str):
            raise TypeError(f"{where}: {what} keys must be signal names (str); got {key!r}.")
        v = real_scalar(where, f"{what}[{key!r}]", value, rule="finite and >= 0")
        if not v >= 0.0:
            raise ValueError(
                f"{where}: {what}[{key!r}] must be a standard deviation >= 0 (in the signal's "
                f"unit); got {v!r}."
            )
        if key in names:
            exact[names.index(key)] = v
        elif key in bases:
            for i in bases[key]:
                out[i] = v
        else:
            raise ValueError(
                f"{where}: unknown {what} signal {key!r}; available: {', '.join(names)} "
                f"(or a name without its corner: {', '.join(bases) or 'none'})."
            )
    out.update(exact)
    return dict(sorted(out.items()))


# ------------------------------------------------------------------------------ design
def _van_loan_noise(A: np.ndarray, GQG: np.ndarray, dt: float) -> np.ndarray:
    """∫_0^dt e^{A τ} GQG e^{Aᵀ τ} dτ by one matrix exponential (Van Loan 1978)."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A * dt
    M[:n, n:] = GQG * dt
    M[n:, n:] = A.T * dt
    E = scipy.linalg.expm(M)
    Phi = E[n:, n:].T
    Qd = Phi @ E[:n, n:]
    return 0.5 * (Qd + Qd.T)


def _observable_basis(M: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Orthonormal basis of the row space of M (the road combinations sensors see).

    Singular values below 1e-9 of the size of the terms that cancel in M count as zero;
    each column is signed so that its largest entry (the first of near ties) is positive.
    """
    nwh = M.shape[1]
    if M.size == 0:
        return np.zeros((nwh, 0))
    _, sv, Vt = np.linalg.svd(M)
    ref = max(float(np.max(scale)), 1e-300)
    r = int(np.count_nonzero(sv > 1e-9 * ref))
    N = Vt[:r].T.copy()
    for k in range(r):
        N[:, k] = sign_normalised(N[:, k])
    return N


def _discrete(A, B, GQG, Cv, c, dt):
    """(Phi, Gamma, Q) of e' = (A - B c Cv) e + B f + noise, f held over dt."""
    Ac = A - B @ (c[:, None] * Cv)
    Phi, Gam, _, _ = discretize(Ac, B, np.zeros((A.shape[0], 0)), dt)
    return Phi, Gam, _van_loan_noise(Ac, GQG, dt)


@dataclass(frozen=True, eq=False)
class ObserverDesign:
    """A Kalman filter of one plant at one sample time: the model and its steady state.

    The filter state is s = [e; ρ]: e = x_mech - S zr (the mechanical state from the
    rest state on the current road level) and ρ = Nᵀ zr, the combinations of the road
    levels that the sensors see (N = ``road_basis``; none for relative sensors on one
    corner). The damper forces are F = f - c v with v = Cv s the relative
    velocities. Continuous model: s' = A s + B F + G ξ (E ξξᵀ = q I δ), y = C s + D F +
    noise (Cov R at the samples). The discrete model at the design coefficients ``damping``
    between samples k and k+1 is s_{k+1} = Phi s_k + Gamma f_k + v_k (Cov v = Q) with f_k
    held, and the sample is y_k = H s_k + D f + n_k, with f, c those in effect at the
    sample.

    Attributes
    ----------
    state_names : tuple of str
        Filter states: the mechanical states (relative to the road rest state), then the
        estimated road levels ``zr...``.
    sensor_names : tuple of str
        The measured signals, in the order of ``y``.
    sensor_std : ndarray
        Noise standard deviation of each sensor [its unit], shape (n_sens,).
    dt : float
        Sample time [s].
    road_intensity : float
        Intensity q of the road-velocity white noise per wheel [m²/s³].
    damping : ndarray
        Coefficients c of the design model [N s/m], shape (n_channels,).
    A, B, G : ndarray
        Continuous state, force and road-velocity-noise matrices, shapes (n_s, n_s),
        (n_s, n_channels), (n_s, n_wheels).
    C, D, Cv : ndarray
        Sensor matrix and force feedthrough (n_sens, n_s), (n_sens, n_channels), and the
        damper velocities (n_channels, n_s).
    Phi, Gamma, Q : ndarray
        Discrete state, force-input and process-noise matrices at ``damping``.
    H : ndarray
        Sensor matrix at ``damping``, C - D diag(damping) Cv, shape (n_sens, n_s).
    R : ndarray
        Measurement-noise covariance at the samples, shape (n_sens, n_sens).
    gain : ndarray
        Steady-state measurement-update gain L: s_post = s_prior + L (y - H s_prior - D f),
        shape (n_s, n_sens).
    P_prior, P_post : ndarray
        Steady-state error covariance before and after the update [state units²],
        shape (n_s, n_s).
    S : ndarray
        Road static gain (x_mech at rest = S zr), shape (n_mech, n_wheels).
    road_basis : ndarray
        Orthonormal basis N of the observable road-level combinations, shape (n_wheels,
        n_road): the estimate is zr_hat = N ρ_hat, the unseen combinations are 0.
    """

    state_names: tuple[str, ...]
    sensor_names: tuple[str, ...]
    sensor_std: np.ndarray
    dt: float
    road_intensity: float
    damping: np.ndarray
    A: np.ndarray
    B: np.ndarray
    G: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Cv: np.ndarray
    Phi: np.ndarray
    Gamma: np.ndarray
    Q: np.ndarray
    H: np.ndarray
    R: np.ndarray
    gain: np.ndarray
    P_prior: np.ndarray
    P_post: np.ndarray
    S: np.ndarray
    road_basis: np.ndarray

    @property
    def n_mech(self) -> int:
        """Number of mechanical states."""
        return self.S.shape[0]

    def filter(self, *, time_varying: bool = False) -> KalmanFilter:
        """A runtime filter at the rest state on road level 0 (see :class:`KalmanFilter`).

        Parameters
        ----------
        time_varying : bool
            False (default): the steady-state gain of this design. True: the Kalman
            filter of the time-varying model, rebuilt for each interval's damper
            coefficients, propagating the error covariance from ``P_prior``.

        Returns
        -------
        KalmanFilter
        """
        return KalmanFilter(self, time_varying=time_varying)


class KalmanFilter:
    """The runtime filter of an :class:`ObserverDesign`: update with a sample, predict.

    Per controller sample: :meth:`update` with the sensors' values (taken with the
    previous damper setting in effect), read the estimate, then :meth:`predict` with the
    setting applied until the next sample. A setting is a known force f [N] and a
    coefficient c [N s/m] per damper: the damper exerts F = f - c v at the true velocity.

    Parameters
    ----------
    design : ObserverDesign
        Model, gain and steady state.
    time_varying : bool
        False (default): the steady-state gain with the design's coefficients (``damping``
        must be None or equal them). True: the Kalman filter of the time-varying model,
        rebuilt for each interval's coefficients, propagating the error covariance
        :attr:`P` from the design's ``P_prior``.

    Attributes
    ----------
    state : ndarray
        The filter state s [SI], shape (n_s,).
    P : ndarray
        Error covariance of ``state`` (the design's steady state when not time-varying).
    innovation : ndarray
        Last y - H s_prior - D f [sensor units], shape (n_sens,).

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> obs = KalmanObserver({"body_acc": 0.05, "susp_defl": 5e-4}, speed_mps=20.0)
    >>> kf = obs.design(Plant(car), 1e-3).filter()
    >>> s = kf.update([0.0, 0.0], [0.0]); s = kf.predict([0.0])
    >>> kf.mechanical_state().tolist()
    [0.0, 0.0, 0.0, 0.0]
    """

    def __init__(self, design: ObserverDesign, *, time_varying: bool = False) -> None:
        if not isinstance(design, ObserverDesign):
            raise TypeError(
                f"KalmanFilter: design must be an ObserverDesign; got {type(design).__name__}."
            )
        self.design = d = design
        self.time_varying = bool(time_varying)
        self._n_s = d.Phi.shape[0]
        self._n_sens = d.C.shape[0]
        self._nd = d.B.shape[1]
        self._GQG = d.road_intensity * d.G @ d.G.T
        self._cache: dict[bytes, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.reset()

    def reset(self, state=None) -> None:
        """Start again from ``state``; the covariance restarts from the design's ``P_prior``.

        Parameters
        ----------
        state : array_like, optional
            The filter state s [SI], shape (n_s,), in the order of the design's
            ``state_names``; default 0 (rest on road level 0).

        Raises
        ------
        ValueError
            ``state`` has the wrong shape or is not finite.
        """
        d = self.design
        self.P = d.P_prior.copy()
        self.innovation = np.zeros(self._n_sens)
        self._prior = True
        if state is None:
            self.state = np.zeros(self._n_s)
            return
        s = np.asarray(state, dtype=float).reshape(-1)
        if s.shape != (self._n_s,) or not np.all(np.isfinite(s)):
            raise ValueError(
                f"KalmanFilter.reset: state must be {self._n_s} finite numbers "
                f"({', '.join(d.state_names)}); got shape {s.shape}."
            )
        self.state = s.copy()

    def _vec(self, where: str, name: str, value, n: int, unit: str) -> np.ndarray:
        a = np.asarray(value, dtype=float).reshape(-1)
        if a.shape != (n,) or not np.all(np.isfinite(a)):
            raise ValueError(
                f"KalmanFilter.{where}: {name} must be {n} finite numbers [{unit}]; got "
                f"shape {a.shape}."
            )
        return a

    def _damping(self, where: str, damping) -> np.ndarray:
        d = self.design
        if damping is None:
            return d.damping
        c = self._vec(where, "damping", damping, self._nd, "N s/m")
        if not self.time_varying and not np.array_equal(c, d.damping):
            raise ValueError(
                f"KalmanFilter.{where}: the steady-state filter is designed for damping "
                f"{d.damping.tolist()} N s/m; got {c.tolist()}: use "
                "design.filter(time_varying=True) for a changing damper setting."
            )
        return c

    def _model(self, c: np.ndarray):
        d = self.design
        if not self.time_varying or np.array_equal(c, d.damping):
            return d.Phi, d.Gamma, d.Q
        key = c.tobytes()
        hit = self._cache.get(key)
        if hit is None:
            if len(self._cache) >= _CACHE_SIZE:
                self._cache.clear()
            hit = self._cache[key] = _discrete(d.A, d.B, self._GQG, d.Cv, c, d.dt)
        return hit

    def update(self, y, force, damping=None) -> np.ndarray:
        """Measurement update with the sensors' sample ``y`` and the setting then in effect.

        Parameters
        ----------
        y : array_like
            The sensors' values [their units], shape (n_sens,), in ``sensor_names`` order.
        force : array_like
            Known part f of each damper force when ``y`` was taken [N], shape (n_channels,).
        damping : array_like, optional
            Coefficient c of each damper then [N s/m], shape (n_channels,) (default the
            design's).

        Returns
        -------
        ndarray
            The updated filter state, shape (n_s,).
        """
        d = self.design
        yy = self._vec("update", "y", y, self._n_sens, "sensor units")
        f = self._vec("update", "force", force, self._nd, "N")
        c = self._damping("update", damping)
        if self.time_varying:
            H = d.H if np.array_equal(c, d.damping) else d.C - d.D @ (c[:, None] * d.Cv)
            P = self.P
            Sy = H @ P @ H.T + d.R
            L = np.linalg.solve(Sy, H @ P).T
            IKH = np.eye(self._n_s) - L @ H
            P = IKH @ P @ IKH.T + L @ d.R @ L.T
            self.P = 0.5 * (P + P.T)
        else:
            H, L = d.H, d.gain
            self.P = d.P_post
        self.innovation = yy - H @ self.state - d.D @ f
        self.state = self.state + L @ self.innovation
        return self.state.copy()

    def predict(self, force, damping=None) -> np.ndarray:
        """Time update over one sample with the setting held.

        Parameters
        ----------
        force : array_like
            Known part f of each damper force [N], shape (n_channels,).
        damping : array_like, optional
            Coefficient c of each damper [N s/m], shape (n_channels,) (default the
            design's).

        Returns
        -------
        ndarray
            The predicted filter state at the next sample, shape (n_s,).
        """
        f = self._vec("predict", "force", force, self._nd, "N")
        c = self._damping("predict", damping)
        Phi, Gam, Q = self._model(c)
        self.state = Phi @ self.state + Gam @ f
        if self.time_varying:
            P = Phi @ self.P @ Phi.T + Q
            self.P = 0.5 * (P + P.T)
        else:
            self.P = self.design.P_prior
        return self.state.copy()

    @property
    def relative_state(self) -> np.ndarray:
        """e: the mechanical state from the rest state on the road level [SI], (n_mech,)."""
        return self.state[: self.design.n_mech].copy()

    @property
    def road(self) -> np.ndarray:
        """Estimated road level of each wheel [m], (n_wheels,).

        N ρ_hat: 0 for what no sensor sees.
        """
        d = self.design
        return d.road_basis @ self.state[d.n_mech :]

    def mechanical_state(self, road=None) -> np.ndarray:
        """The mechanical state e + S zr on road levels ``road``.

        Parameters
        ----------
        road : array_like, optional
            Road level under each wheel [m], shape (n_wheels,); default the filter's
            estimate :attr:`road`.

        Returns
        -------
        ndarray
            The plant's mechanical states [SI], shape (n_mech,)
            (:attr:`Plant.mechanical_states`).

        Raises
        ------
        ValueError
            ``road`` has the wrong shape or is not finite.
        """
        nwh = self.design.S.shape[1]
        zr = self.road if road is None else self._vec("mechanical_state", "road", road, nwh, "m")
        return self.relative_state + self.design.S @ zr


def _state_only_rows(plant: Plant):
    """Jacobian of the measurement vector on the mechanical states at rest.

    Also which entries depend on the states alone (structurally: no command, road or
    valve state).
    """
    cache = plant.__dict__.get("_observer_state_rows")
    if cache is None:
        m = plant.model
        expr = plant.measure(m.x, m.u, m.w, m.p)
        lag = [m.x[m.state_names.index(c.lag_state)] for c in plant.channels if c.lag_state]
        others = ca.vertcat(m.u, m.w, *lag)
        only = np.array(
            [not ca.depends_on(expr[i], others) for i in range(expr.numel())], dtype=bool
        )
        fn = ca.Function("meas_jac", [m.x, m.u, m.w, m.p], [ca.densify(ca.jacobian(expr, m.x))])
        n = len(plant.measurement_names)
        Jx = np.array(
            fn(np.zeros(m.nx), np.zeros(m.nu), np.zeros(m.nw), plant.p), dtype=float
        ).reshape(n, m.nx)
        keep = [m.state_names.index(s) for s in plant.mechanical_states]
        cache = (Jx[:, keep], only)
        object.__setattr__(plant, "_observer_state_rows", cache)
    return cache


def _sensor_row(plant: Plant, name: str):
    """((C row, D row), "") of a measured signal in the force model's coordinates.

    Or (None, reason) when it has none.
    """
    ss = plant.force_model()
    forces = {c.force for c in plant.channels} | {c.requested for c in plant.channels}
    if name in forces:
        return None, "it measures the damper force, the filter's input, not the state"
    if name in ss.output_names:
        i = ss.output_names.index(name)
        return (ss.C[i], ss.D[i]), ""
    Jx, only = _state_only_rows(plant)
    i = plant.measurement_names.index(name)
    if only[i]:  # a state-only sensor (sprung_vel, unsprung_vel), linearised at rest
        return (Jx[i], np.zeros(ss.B.shape[1])), ""
    base, bracket, rest = name.partition("[")
    if base == "sprung_acc":  # the rate of sprung_vel along the force model
        row, why = _sensor_row(plant, "sprung_vel" + bracket + rest)
        if row is not None:
            c_v = row[0]
            return (c_v @ ss.A, c_v @ ss.B), ""
        return None, why
    return None, "it depends on the command or the road and is not a force-model output"


def admissible_sensors(plant: Plant) -> tuple[str, ...]:
    """Measured signals a :class:`KalmanObserver` can use on ``plant`` (linear in x, F, w).

    Parameters
    ----------
    plant : Plant
        The vehicle with its semi-active dampers.

    Returns
    -------
    tuple of str
        Names from :attr:`Plant.measurement_names`: the force model's outputs except the
        damper forces, the state-only derived sensors (``sprung_vel``, ``unsprung_vel``)
        and ``sprung_acc`` (the rate of ``sprung_vel`` along the force model).

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> "sprung_acc" in admissible_sensors(Plant(car))
    True
    """
    return tuple(n for n in plant.measurement_names if _sensor_row(plant, n)[0] is not None)


@dataclass(frozen=True)
class KalmanObserver:
    """Settings of a Kalman filter for semi-active controllers.

    See the module notes for the model (road as integrated white noise per wheel, the
    state relative to the road level, the damper force as f - c v, exact discretisation).

    Parameters
    ----------
    sensors : dict of str to float
        Measured signal name (:attr:`Plant.measurement_names`, or a name without its
        corner for every corner) to its noise standard deviation [the signal's unit],
        > 0. Admissible: the signals linear in the force model's state, forces and road
        (:func:`admissible_sensors`): e.g. ``body_acc``, ``susp_defl``, ``damper_vel``,
        ``tyre_force``, ``sprung_vel``, ``sprung_acc[FL]``; not ``damper_force``.
    road_class : str
        ISO 8608 class ``"A"`` ... ``"H"`` of the road the filter expects (default
        ``"C"``, the usual design case for a passenger car).
    speed_mps : float, optional
        Forward speed [m/s], > 0; with ``road_class`` it sets the road-velocity PSD
        (:func:`iso8608_velocity_psd`). Required unless ``road_velocity_psd`` is given.
    road_velocity_psd : float, optional
        One-sided road-velocity PSD per wheel [m²/s² per Hz], > 0, overriding
        ``road_class`` and ``speed_mps``.

    Examples
    --------
    >>> obs = KalmanObserver({"body_acc": 0.05, "susp_defl": 5e-4}, speed_mps=20.0)
    >>> round(obs.road_velocity_intensity, 10)  # q = S / 2 [m²/s³]
    0.0010106475
    """

    sensors: Mapping[str, float]
    _: KW_ONLY
    road_class: str = "C"
    speed_mps: float | None = None
    road_velocity_psd: float | None = None

    def __post_init__(self) -> None:
        w = "KalmanObserver"
        if not isinstance(self.sensors, Mapping) or not self.sensors:
            raise ValueError(
                f"{w}: sensors must be a non-empty dict of signal name to noise standard "
                f"deviation (e.g. {{'body_acc': 0.05, 'susp_defl': 5e-4}}); got {self.sensors!r}."
            )
        clean = {}
        for k, v in self.sensors.items():
            if not isinstance(k, str):
                raise TypeError(f"{w}: sensor names must be str; got {k!r}.")
            clean[k] = positive(w, f"sensors[{k!r}]", v, unit="signal unit")
        object.__setattr__(self, "sensors", MappingProxyType(clean))
        key = str(self.road_class).upper()
        if key not in ISO8608_CLASSES:
            raise ValueError(
                f"{w}: unknown road_class {self.road_class!r}; available: "
                f"{', '.join(ISO8608_CLASSES)}."
            )
        object.__setattr__(self, "road_class", key)
        if self.speed_mps is not None:
            object.__setattr__(
                self, "speed_mps", positive(w, "speed_mps", self.speed_mps, unit="m/s")
            )
        if self.road_velocity_psd is not None:
            object.__setattr__(
                self,
                "road_velocity_psd",
                positive(w, "road_velocity_psd", self.road_velocity_psd, unit="m²/s² per Hz"),
            )
        elif self.speed_mps is None:
            raise ValueError(
                f"{w}: give speed_mps [m/s] (with road_class) or road_velocity_psd "
                "[m²/s² per Hz]; got neither."
            )

    @property
    def road_velocity_spectrum(self) -> float:
        """One-sided road-velocity PSD per wheel [m²/s² per Hz]."""
        if self.road_velocity_psd is not None:
            return self.road_velocity_psd
        return iso8608_velocity_psd(self.road_class, self.speed_mps)

    @property
    def road_velocity_intensity(self) -> float:
        """White-noise intensity q of the road velocity [m²/s³]: half the one-sided PSD."""
        return 0.5 * self.road_velocity_spectrum

    def design(self, plant: Plant, dt: float, *, damping=None) -> ObserverDesign:
        """The filter for ``plant`` sampled every ``dt`` seconds, and its steady state.

        Parameters
        ----------
        plant : Plant
            The vehicle with its semi-active dampers (:meth:`Plant.force_model`).
        dt : float
            Sample time [s], > 0 (zero-order hold on the known force).
        damping : float or array_like, optional
            Coefficient c of each damper in the design model [N s/m], >= 0, a scalar for
            all or one per channel: the force input is then the force beyond -c v.
            Default 0 (the whole force known).

        Returns
        -------
        ObserverDesign

        Raises
        ------
        ValueError
            A sensor the plant lacks or the filter cannot use, a bad ``dt`` or
            ``damping``, or sensors that leave part of the state undetectable (no
            stabilising Riccati solution).

        Examples
        --------
        >>> from suspopt.models import quarter_car
        >>> from suspopt.models.semiactive import SemiActive
        >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
        ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
        >>> obs = KalmanObserver({"body_acc": 0.05, "susp_defl": 5e-4}, speed_mps=20.0)
        >>> obs.design(Plant(car), 1e-3).gain.shape
        (4, 2)
        """
        where = "KalmanObserver.design"
        if not isinstance(plant, Plant):
            raise TypeError(f"{where}: plant must be a suspopt Plant; got {type(plant).__name__}.")
        h = positive(where, "dt", dt, unit="s")
        nd = plant.n_channels
        c = np.zeros(nd)
        if damping is not None:
            cc = np.asarray(damping, dtype=float).reshape(-1)
            ok = cc.size in (1, nd) and bool(np.all(np.isfinite(cc)) and np.all(cc >= 0))
            if ok:
                c[:] = cc
            else:
                raise ValueError(
                    f"{where}: damping must be a coefficient >= 0 [N s/m], one or one per "
                    f"channel ({nd}); got {damping!r}."
                )
        picked = resolve_signals(where, "sensors", self.sensors, plant.measurement_names)
        names = tuple(plant.measurement_names[i] for i in picked)
        std = np.array(list(picked.values()))
        rows = []
        for n in names:
            row, why = _sensor_row(plant, n)
            if row is None:
                raise ValueError(
                    f"{where}: cannot use the sensor {n!r}: {why}; admissible: "
                    f"{', '.join(admissible_sensors(plant))}."
                )
            rows.append(row)
        ss = plant.force_model()
        n = ss.A.shape[0]
        Cs = np.array([r[0] for r in rows])
        Ds = np.array([r[1] for r in rows])
        pairs = plant.road_pairs()
        nwh = len(pairs)
        S = plant.road_static_gain()
        Bw = ss.B[:, nd:]
        Brate = np.zeros((n, nwh))
        Dzr = np.zeros((len(names), nwh))
        Drate = np.zeros((len(names), nwh))
        for j, (iz, ir) in enumerate(pairs):
            Dzr[:, j] = Ds[:, nd + iz]
            if ir is not None:
                Brate[:, j] = Bw[:, ir]
                Drate[:, j] = Ds[:, nd + ir]
        # how the sensors see road levels: 0 for relative signals on one corner; a
        # statically indeterminate car (four springs) sees the warp of the road plane
        M = Cs @ S + Dzr
        N = _observable_basis(
            M / std[:, None], (np.abs(Cs) @ np.abs(S) + np.abs(Dzr)) / std[:, None]
        )
        nr = N.shape[1]
        ns = n + nr
        A = np.zeros((ns, ns))
        A[:n, :n] = ss.A
        B = np.zeros((ns, nd))
        B[:n] = ss.B[:, :nd]
        G = np.vstack([Brate - S, N.T])
        C = np.hstack([Cs, M @ N])
        D = Ds[:, :nd]
        v_rows = [ss.output_names.index(ch.velocity) for ch in plant.channels]
        Cv = np.hstack([ss.C[v_rows], np.zeros((nd, nr))])
        q = self.road_velocity_intensity
        Phi, Gam, Qd = _discrete(A, B, q * G @ G.T, Cv, c, h)
        H = C - D @ (c[:, None] * Cv)
        R = np.diag(std**2) + (q / h) * Drate @ Drate.T
        try:
            P = scipy.linalg.solve_discrete_are(Phi.T, H.T, Qd, R)
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise ValueError(
                f"{where}: no steady-state filter for the sensors {', '.join(names)} at dt = "
                f"{h:g} s ({exc}); they leave part of the state undetectable: add a sensor "
                "(e.g. susp_defl or body_acc)."
            ) from None
        P = 0.5 * (P + P.T)
        L = np.linalg.solve(H @ P @ H.T + R, H @ P).T
        IKH = np.eye(ns) - L @ H
        P_post = IKH @ P @ IKH.T + L @ R @ L.T
        rho = float(np.max(np.abs(np.linalg.eigvals(Phi @ IKH))))
        if not np.all(np.isfinite(P)) or rho >= 1.0:
            raise ValueError(
                f"{where}: the filter for the sensors {', '.join(names)} is not stable "
                f"(spectral radius {rho:.6g}); add a sensor (e.g. susp_defl or body_acc)."
            )
        zr_names = [plant.model.disturbance_names[i] for i, _ in pairs]
        road_names = []
        for r in range(nr):
            j = dominant_index(N[:, r])
            single = abs(abs(N[j, r]) - 1.0) < 1e-9
            road_names.append(zr_names[j] if single else f"road_mode[{r}]")
        state_names = plant.mechanical_states + tuple(road_names)
        return ObserverDesign(
            state_names=state_names,
            sensor_names=names,
            sensor_std=std,
            dt=h,
            road_intensity=q,
            damping=c,
            A=A,
            B=B,
            G=G,
            C=C,
            D=D,
            Cv=Cv,
            Phi=Phi,
            Gamma=Gam,
            Q=Qd,
            H=H,
            R=R,
            gain=L,
            P_prior=P,
            P_post=0.5 * (P_post + P_post.T),
            S=S,
            road_basis=N,
        )

    def gain(self, plant: Plant, dt: float, *, damping=None) -> np.ndarray:
        """The steady-state measurement-update gain L (``design(...).gain``).

        Parameters
        ----------
        plant : Plant
            The vehicle.
        dt : float
            Sample time [s], > 0.
        damping : float or array_like, optional
            Damper coefficients of the design model [N s/m] (see :meth:`design`).

        Returns
        -------
        ndarray
            Shape (n_s, n_sens).
        """
        return self.design(plant, dt, damping=damping).gain

    def covariance(
        self, plant: Plant, dt: float, *, damping=None, which: str = "posterior"
    ) -> np.ndarray:
        """The steady-state estimation-error covariance [state units²].

        Parameters
        ----------
        plant : Plant
            The vehicle.
        dt : float
            Sample time [s], > 0.
        damping : float or array_like, optional
            Damper coefficients of the design model [N s/m] (see :meth:`design`).
        which : {"posterior", "prior"}
            After the measurement update (default) or before it (the predicted one).

        Returns
        -------
        ndarray
            Shape (n_s, n_s).
        """
        if which not in ("posterior", "prior"):
            raise ValueError(
                f"KalmanObserver.covariance: unknown which {which!r}; available: posterior, prior."
            )
        d = self.design(plant, dt, damping=damping)
        return d.P_post if which == "posterior" else d.P_prior


# ------------------------------------------------------------------------------ wrapper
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

"""Kalman algebra: exact discretisation, the filter's design record and the runtime filter.

Generic linear estimation with a damper-force input; nothing here knows the vehicle
(:mod:`.observer` builds the model of a :class:`~suspopt.control.Plant` and solves for
the steady state, :mod:`.observed` runs the filter in a closed loop).

The model
---------
The filter state s follows s' = A s + B F + G ξ (white noise, E[ξ(t) ξ(s)] = q I δ(t - s))
and is sampled as y = C s + D F + noise. Its first entries are the mechanical state e
measured from the rest state on the current road level, the others the road-level
combinations the sensors see (:class:`ObserverDesign`).

The damper force
----------------
The force input F is split as F = f - c v: a known force f and a known coefficient c times
the *true* relative velocity v = Cv s across the damper, which the model carries as a
state. The steady-state filter (the gain and the covariances of an
:class:`ObserverDesign`) is that of a fixed c; :class:`KalmanFilter` with
``time_varying=True`` rebuilds the discrete model for each interval's c and propagates the
error covariance (the Riccati recursion).

Everything is discretised at the sample time with a zero-order hold on f (exact) and
Van Loan's exact integral for the noise covariance (:func:`discrete_model`).

References
----------
Van Loan C F (1978), Computing integrals involving the matrix exponential, IEEE Trans.
Automatic Control 23(3):395-404. Anderson B D O, Moore J B (1979), Optimal Filtering,
Prentice-Hall, ch. 3-4 (the time-varying and the time-invariant filter, the Riccati
equation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..linear.statespace import discretize

__all__ = ["KalmanFilter", "ObserverDesign", "discrete_model"]

#: Discrete models kept per time-varying filter (one per distinct damper setting).
_CACHE_SIZE = 4096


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


def discrete_model(A, B, noise, Cv, damping, dt):
    """The sampled model of s' = (A - B c Cv) s + B f + noise, f held over ``dt``.

    Exact: the state and force matrices of the zero-order hold, and the covariance of
    the noise accumulated over one sample by Van Loan's integral
    Q = ∫_0^dt e^{Ac τ} W e^{Acᵀ τ} dτ with Ac = A - B diag(c) Cv.

    Parameters
    ----------
    A : ndarray
        Continuous state matrix, shape (n, n).
    B : ndarray
        Force input matrix, shape (n, n_channels).
    noise : ndarray
        Intensity W = G q Gᵀ of the continuous white process noise, shape (n, n)
        [state units² per s].
    Cv : ndarray
        Damper velocities v = Cv s, shape (n_channels, n).
    damping : ndarray
        Coefficient c of each damper [N s/m], shape (n_channels,): the force is f - c v.
    dt : float
        Sample time [s], > 0.

    Returns
    -------
    Phi, Gamma, Q : ndarray
        s_{k+1} = Phi s_k + Gamma f_k + v_k with Cov v_k = Q; shapes (n, n),
        (n, n_channels), (n, n).

    Examples
    --------
    One state s' = -c s + f + ξ: Phi = e^{-c dt}, Gamma = (1 - e^{-c dt}) / c and
    Q = q (1 - e^{-2 c dt}) / (2 c).

    >>> import numpy as np
    >>> Phi, Gamma, Q = discrete_model(np.zeros((1, 1)), np.ones((1, 1)), np.ones((1, 1)),
    ...                                np.ones((1, 1)), np.array([2.0]), 0.5)
    >>> [round(float(m[0, 0]), 6) for m in (Phi, Gamma, Q)]
    [0.367879, 0.31606, 0.216166]
    """
    Ac = A - B @ (damping[:, None] * Cv)
    Phi, Gam, _, _ = discretize(Ac, B, np.zeros((A.shape[0], 0)), dt)
    return Phi, Gam, _van_loan_noise(Ac, noise, dt)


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
    >>> from suspopt.control import KalmanObserver, Plant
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
            hit = self._cache[key] = discrete_model(d.A, d.B, self._GQG, d.Cv, c, d.dt)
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
            (:attr:`~suspopt.control.Plant.mechanical_states`).

        Raises
        ------
        ValueError
            ``road`` has the wrong shape or is not finite.
        """
        nwh = self.design.S.shape[1]
        zr = self.road if road is None else self._vec("mechanical_state", "road", road, nwh, "m")
        return self.relative_state + self.design.S @ zr

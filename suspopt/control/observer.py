"""State estimation for semi-active controllers: the Kalman observer of a vehicle.

Full-state laws (:class:`~suspopt.control.ClippedLQR`, the MPC) read the true plant state,
and output-feedback laws read ideal absolute velocities; a car has accelerometers and
deflection sensors, with noise. :class:`KalmanObserver` designs the Kalman filter of the
force-input model (:meth:`Plant.force_model`) for a chosen set of sensors
(:func:`admissible_sensors`); the filter's algebra is in :mod:`.kalman`, and
:class:`~suspopt.control.Observed` (:mod:`.observed`) puts it in front of any controller.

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
The force input F is split as F = f - c v (:mod:`.kalman`): a known force f and a known
coefficient c times the true relative velocity v across the damper.
:meth:`KalmanObserver.design` takes a fixed c (``damping``, default 0: the force fully
known), discretises the model exactly at the controller's sample time
(:func:`~suspopt.control.kalman.discrete_model`) and returns the steady-state filter
(discrete algebraic Riccati equation).

References
----------
Anderson B D O, Moore J B (1979), Optimal Filtering, Prentice-Hall, ch. 4 (the
time-invariant filter, the algebraic Riccati equation). ISO 8608:2016, Mechanical
vibration - Road surface profiles - Reporting of measured data.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import KW_ONLY, dataclass
from types import MappingProxyType

import numpy as np
import scipy.linalg

from .._numeric import dominant_index, sign_normalised
from .._validation import positive, real_scalar
from ..road.spectral import ISO8608_CLASSES, N0, iso8608_psd
from .kalman import KalmanFilter, ObserverDesign, discrete_model
from .plant import Plant

__all__ = [
    "KalmanFilter",
    "KalmanObserver",
    "ObserverDesign",
    "admissible_sensors",
    "iso8608_velocity_psd",
]
# KalmanFilter and ObserverDesign live in .kalman; they stay importable from here.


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
    Jx, only = plant.measurement_state_rows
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
        Phi, Gam, Qd = discrete_model(A, B, q * G @ G.T, Cv, c, h)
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

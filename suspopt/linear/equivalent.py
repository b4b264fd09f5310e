"""Equivalent (statistical) linearisation of a nonlinear damper on a random road.

A memoryless damper law F(v) (Coulomb, asymmetric, any smooth law of the relative
velocity) is replaced by the viscous coefficient that minimises the mean square error
E[(F(v) + c v)²] for the Gaussian relative velocity it actually sees:

    c_eq = -E[F(v) v] / σ_v²       (= -E[F'(v)] for Gaussian v, Stein's lemma),

and σ_v comes from the linear model with that c_eq, so the two are iterated to a fixed
point (Roberts and Spanos, Random Vibration and Statistical Linearization, 1990). The
expectation is a Gauss-Hermite quadrature of the component's own law (no re-derivation).
A constant mean force (for an asymmetric law) shifts the static position only and is not
part of the RMS.

A Bouc-Wen damper (:class:`suspopt.models.dampers.BoucWen`, n = 1) has a memory, its
state z, so its rate law, not its force, is linearised: for jointly Gaussian, zero-mean
(q', z) the law z' = f(q', z) = -gamma |q'| z - nu q' |z| + A q' is replaced by
z' = -Ce q' - Ke z with Ce = -E[∂f/∂q'], Ke = -E[∂f/∂z] (Stein's lemma again), which have
the closed forms of Wen (1980), Roberts and Spanos (1990, §6.5):

    Ce = sqrt(2/π) [gamma E(q' z)/σ_q' + nu σ_z] - A,
    Ke = sqrt(2/π) [gamma σ_q' + nu E(q' z)/σ_z].

The second moments come from the stationary covariance of the equivalent linear quarter
car (state z added, force -(alpha z + c0 q' + k0 q)), and Ce, Ke are iterated to a
fixed point.

References
----------
Roberts J B, Spanos P D (1990) Random Vibration and Statistical Linearization. Wiley.

Wen Y K (1980) Equivalent linearization for hysteretic systems under random excitation.
J. Appl. Mech. 47(1), 150-154.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .._validation import nonnegative, real_scalar
from ..models import dampers
from ..models.core import Attachment, Component, ComponentContext, Model, ParamInfo
from ..models.quarter_car import quarter_car
from ..road.spectral import DEFAULT_BAND
from .spectra import _stationary_covariance, rms, wheel_layout

__all__ = [
    "BoucWenEquivalent",
    "EquivalentLinearisation",
    "bouc_wen_coefficients",
    "equivalent_damping",
    "equivalent_linearisation",
]

_SQRT_2_PI = math.sqrt(2.0 / math.pi)


@dataclass(frozen=True)
class BoucWenEquivalent:
    """The linearised Bouc-Wen rate law z' = -Ce q' - Ke z at the fixed point.

    Attributes
    ----------
    Ce : float
        Velocity coefficient [N/m for alpha = 1; unit of z per m]; about -A.
    Ke : float
        Decay rate of z [1/s], > 0 for a stable equivalent model.
    sigma_z : float
        RMS of the hysteretic variable z [N for alpha = 1].
    cov_vz : float
        E(q' z), the covariance of the relative velocity and z [m/s x unit of z].
    """

    Ce: float
    Ke: float
    sigma_z: float
    cov_vz: float


@dataclass(frozen=True)
class EquivalentLinearisation:
    """Result of :func:`equivalent_linearisation`.

    Attributes
    ----------
    c_eq : float
        Equivalent viscous damping [N s/m].
    sigma_v : float
        RMS relative velocity of the damper at the fixed point [m/s].
    rms : dict
        RMS of every output of the equivalent linear model (SI units).
    model : Model
        The equivalent linear quarter car.
    iterations : int
        Fixed-point iterations used.
    bouc_wen : BoucWenEquivalent or None
        For a Bouc-Wen damper, its linearised rate law and moments; None otherwise. Its
        ``c_eq`` is then the least-squares viscous equivalent of the whole damper force,
        -E[F q'] / σ_q'² = c0 + alpha E(q' z) / σ_q'² [N s/m].
    """

    c_eq: float
    sigma_v: float
    rms: Mapping[str, float]
    model: Model
    iterations: int
    bouc_wen: BoucWenEquivalent | None = None


@dataclass(frozen=True)
class _LinearisedBoucWen(Component):
    """The equivalent linear Bouc-Wen element: z' = -Ce q' - Ke z, F = -(alpha z + c0 q' + k0 q).

    Parameters: Ce [N/m] (any sign), Ke [1/s] >= 0, alpha [-], c0 [N s/m], k0 [N/m] >= 0.
    """

    Ce: float
    Ke: float
    alpha: float
    c0: float
    k0: float

    def __post_init__(self) -> None:
        w = "equivalent._LinearisedBoucWen"
        object.__setattr__(self, "Ce", real_scalar(w, "Ce", self.Ce, unit="N/m"))
        object.__setattr__(self, "Ke", nonnegative(w, "Ke", self.Ke, unit="1/s"))
        object.__setattr__(self, "alpha", nonnegative(w, "alpha", self.alpha, unit="-"))
        object.__setattr__(self, "c0", nonnegative(w, "c0", self.c0, unit="N s/m"))
        object.__setattr__(self, "k0", nonnegative(w, "k0", self.k0, unit="N/m"))

    def attach(self, defl: ca.SX, vel: ca.SX, ctx: ComponentContext) -> Attachment:
        """Declare ``z_bw`` and build the linear rate law and force."""
        free = -math.inf
        Ce = ctx.param(
            "Ce", self.Ce, ParamInfo("N/m", "equivalent velocity coefficient", free, False)
        )
        Ke = ctx.param("Ke", self.Ke, ParamInfo("1/s", "equivalent decay rate of z", 0.0, False))
        alpha = ctx.param("alpha", self.alpha, ParamInfo("-", "weight of z in the force", 0, False))
        c0 = ctx.param("c0", self.c0, ParamInfo("N s/m", "parallel viscous coefficient", 0, False))
        k0 = ctx.param("k0", self.k0, ParamInfo("N/m", "parallel stiffness", 0.0, False))
        z = ctx.state("z_bw")
        return Attachment(
            force=-(alpha * z + c0 * vel + k0 * defl), state_rhs=(-Ce * vel - Ke * z,)
        )


def bouc_wen_coefficients(
    sigma_v: float, sigma_z: float, cov_vz: float, gamma: float, nu: float, A: float
) -> tuple[float, float]:
    """Wen's equivalent linear coefficients (Ce, Ke) of the n = 1 Bouc-Wen law.

    For jointly Gaussian, zero-mean (q', z), z' = -gamma |q'| z - nu q' |z| + A q' is
    replaced by z' = -Ce q' - Ke z with
    Ce = sqrt(2/π) (gamma E(q' z)/σ_q' + nu σ_z) - A and
    Ke = sqrt(2/π) (gamma σ_q' + nu E(q' z)/σ_z) (Wen 1980).

    Parameters
    ----------
    sigma_v : float
        RMS relative velocity σ_q' [m/s], > 0.
    sigma_z : float
        RMS of z [N for alpha = 1], > 0.
    cov_vz : float
        E(q' z) [m/s x unit of z], with |cov_vz| <= sigma_v sigma_z.
    gamma, nu : float
        Bouc-Wen shape coefficients [1/m] (n = 1), finite.
    A : float
        Bouc-Wen initial stiffness [N/m], finite.

    Returns
    -------
    (float, float)
        Ce [N/m] and Ke [1/s].

    Examples
    --------
    >>> Ce, Ke = bouc_wen_coefficients(0.3, 150.0, 0.0, gamma=30.0, nu=20.0, A=2e4)
    >>> round(Ce + 2e4, 1), round(Ke, 3)  # sqrt(2/pi) * 20 * 150, sqrt(2/pi) * 30 * 0.3
    (2393.7, 7.181)
    """
    where = "bouc_wen_coefficients"
    sv = real_scalar(where, "sigma_v", sigma_v, unit="m/s")
    sz = real_scalar(where, "sigma_z", sigma_z, unit="unit of z")
    if not sv > 0:
        raise ValueError(f"{where}: sigma_v must be finite and > 0 [m/s]; got {sigma_v!r}.")
    if not sz > 0:
        raise ValueError(f"{where}: sigma_z must be finite and > 0 [unit of z]; got {sigma_z!r}.")
    c = real_scalar(where, "cov_vz", cov_vz, unit="m/s x unit of z")
    if abs(c) > sv * sz * (1 + 1e-9):
        raise ValueError(
            f"{where}: cov_vz must satisfy |cov_vz| <= sigma_v sigma_z [m/s x unit of z] "
            f"(= {sv * sz:g}); got {cov_vz!r}."
        )
    g = real_scalar(where, "gamma", gamma, unit="1/m")
    n_ = real_scalar(where, "nu", nu, unit="1/m")
    a = real_scalar(where, "A", A, unit="N/m")
    Ce = _SQRT_2_PI * (g * c / sv + n_ * sz) - a
    Ke = _SQRT_2_PI * (g * sv + n_ * c / sz)
    return float(Ce), float(Ke)


def _law(model: Model):
    """Damper force as a function of the relative velocity, vectorised (CasADi map)."""
    v = ca.SX.sym("v")
    x = ca.vertcat(0, v, 0, 0, *([0] * (model.nx - 4)))
    y = model.out(x, ca.DM.zeros(model.nu), ca.DM.zeros(model.nw), model.param_values())
    f = ca.Function("law", [v], [y[model.output_names.index("damper_force")]])
    return lambda vs: np.asarray(f.map(len(vs))(np.asarray(vs)[None, :])).ravel()


def equivalent_damping(model: Model, sigma_v: float, *, n_nodes: int = 80) -> float:
    """Statistically linearised damping -E[F(v) v] / σ_v² of a quarter car's damper.

    Parameters
    ----------
    model : Model
        A quarter car whose damper law depends on the relative velocity only.
    sigma_v : float
        RMS relative velocity [m/s], > 0.
    n_nodes : int
        Gauss-Hermite nodes, >= 10.

    Returns
    -------
    float
        c_eq [N s/m].

    Examples
    --------
    >>> from suspopt.models import quarter_car, dampers
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=dampers.Asymmetric(c_bump=1000.0, c_rebound=3000.0))
    >>> round(equivalent_damping(car, 0.2), 6)
    2000.0
    """
    s = float(sigma_v)
    if not (math.isfinite(s) and s > 0):
        raise ValueError(
            f"equivalent_damping: sigma_v must be finite and > 0 [m/s]; got {sigma_v!r}."
        )
    x, w = np.polynomial.hermite_e.hermegauss(int(n_nodes))
    F = _law(model)(s * x)
    return float(-np.sum(w * F * s * x) / math.sqrt(2 * math.pi) / s**2)


def equivalent_linearisation(
    model: Model,
    road_class: str | None = "C",
    speed_mps: float = 20.0,
    *,
    weighting: Mapping[str, str] | None = None,
    tol: float = 1e-8,
    max_iter: int = 100,
    **road,
) -> EquivalentLinearisation:
    """Statistical linearisation of a quarter car's nonlinear damper on an ISO 8608 road.

    Parameters
    ----------
    model : Model
        A quarter car (:func:`suspopt.models.quarter_car`) with a damper law of the relative
        velocity (``Coulomb``, ``Asymmetric``, a smooth custom law), or with a
        ``BoucWen`` damper of exponent n = 1 (Wen's closed form; the result then has
        ``bouc_wen`` set and its model the state ``z_bw``).
    road_class : str, optional
        ISO 8608 class (or give ``Gd0=``).
    speed_mps : float
        Forward speed [m/s], > 0.
    weighting : dict, optional
        ISO 2631-1 weightings for the RMS, e.g. ``{"body_acc": "Wk"}``.
    tol : float
        Relative change of c_eq (of Ce and Ke for Bouc-Wen) that ends the iteration, > 0.
    max_iter : int
        Most iterations, >= 1.
    **road
        Further road arguments of :func:`suspopt.linear.rms` (``level``, ``Gd0``...).

    Returns
    -------
    EquivalentLinearisation

    Raises
    ------
    SolverError
        The fixed-point iteration did not converge.
    ValueError
        A Bouc-Wen damper with n != 1 (only n = 1 has the closed form).

    Examples
    --------
    >>> from suspopt.models import quarter_car, dampers
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Coulomb(F0=200.0))
    >>> eq = equivalent_linearisation(car, "C", 20.0)
    >>> round(eq.c_eq * eq.sigma_v / 200.0, 2)  # ~ sqrt(2/pi) for a sharp Coulomb law
    0.8
    >>> bw = dampers.BoucWen(gamma=60.0, nu=40.0, A=4e4, n=1.0, c0=500.0)
    >>> eq = equivalent_linearisation(quarter_car(250.0, 35.0, 16e3, 160e3, bw), "C", 20.0)
    >>> b = eq.bouc_wen
    >>> Ce, Ke = bouc_wen_coefficients(eq.sigma_v, b.sigma_z, b.cov_vz, 60.0, 40.0, 4e4)
    >>> abs(Ce / b.Ce - 1) < 1e-6 and abs(Ke / b.Ke - 1) < 1e-6  # a fixed point
    True
    """
    from ..errors import SolverError

    if model.name != "quarter_car":
        raise ValueError(
            f"equivalent_linearisation: needs a quarter car (one damper); got {model.name!r}."
        )
    base = {k: model.params[k] for k in ("ms", "mu", "ks", "kt", "ct", "g")}
    if "z_bw" in model.state_names:
        return _bouc_wen_linearisation(
            model, base, road_class, speed_mps, weighting, tol, max_iter, road
        )

    def linear(c: float) -> Model:
        return quarter_car(
            base["ms"],
            base["mu"],
            base["ks"],
            base["kt"],
            dampers.Linear(c=c),
            ct=base["ct"],
            g=base["g"],
        )

    A0 = np.array(
        model.jacobians(
            np.zeros(model.nx), np.zeros(model.nu), np.zeros(model.nw), model.param_values()
        )[0]
    )
    c = max(float(-A0[1, 1] * base["ms"]), 1.0)  # the slope at rest, as a start
    for it in range(1, max_iter + 1):
        r = rms(linear(c), road_class, speed_mps, outputs=["damper_vel"], **road)
        sigma = r["damper_vel"]
        c_new = equivalent_damping(model, sigma)
        if abs(c_new - c) <= tol * max(c, 1.0):
            lin = linear(c_new)
            full = rms(lin, road_class, speed_mps, weighting=weighting, **road)
            return EquivalentLinearisation(c_new, full["damper_vel"], full, lin, it)
        c = 0.5 * (c + c_new)  # damped update: the map can overshoot for dry friction
    raise SolverError(
        f"equivalent_linearisation: no fixed point after {max_iter} iterations "
        f"(last c_eq = {c:g} N s/m)."
    )


def _bouc_wen_linearisation(model, base, road_class, speed_mps, weighting, tol, max_iter, road):
    """Wen's equivalent linearisation of a quarter car with an n = 1 Bouc-Wen damper."""
    from ..errors import SolverError

    where = "equivalent_linearisation"
    p = model.params
    gamma, nu, A, n = (float(p[k]) for k in ("gamma", "nu", "A", "n"))
    alpha, c0, k0 = (float(p[k]) for k in ("alpha", "c0", "k0"))
    if n != 1.0:
        raise ValueError(
            f"{where}: the Bouc-Wen exponent n must be 1 [-] (only n = 1 has the closed "
            f"form of Wen 1980); got n = {n!r}."
        )
    if gamma == 0.0 and nu == 0.0:
        raise ValueError(
            f"{where}: the Bouc-Wen law needs gamma or nu != 0 [1/m] (with both zero z = A q "
            "is a spring, no hysteresis to linearise); got gamma = nu = 0.0."
        )
    cov_road = {
        "level": road.get("level", "mean"),
        "Gd0": road.get("Gd0"),
        "w": road.get("w", 2.0),
        "band": road.get("band", DEFAULT_BAND),
    }

    def linear(Ce: float, Ke: float) -> Model:
        return quarter_car(
            base["ms"],
            base["mu"],
            base["ks"],
            base["kt"],
            _LinearisedBoucWen(Ce, Ke, alpha, c0, k0),
            ct=base["ct"],
            g=base["g"],
        )

    def moments(lin: Model):
        ss = lin.linearize()
        band = tuple(float(b) for b in cov_road["band"])
        lay = wheel_layout(lin)
        level, Gd0, w = cov_road["level"], cov_road["Gd0"], cov_road["w"]
        P, _ = _stationary_covariance(ss, lay, road_class, level, Gd0, w, speed_mps, band, None)
        names = lin.state_names
        ev = np.zeros(P.shape[0])
        ev[names.index("zs_dot")], ev[names.index("zu_dot")] = 1.0, -1.0
        ex = np.zeros(P.shape[0])
        ex[names.index("zs")], ex[names.index("zu")] = 1.0, -1.0
        iz = names.index("z_bw")
        return float(ev @ P @ ev), float(P[iz, iz]), float(ev @ P[:, iz]), float(ev @ P @ ex)

    # a start only: the velocity RMS of a viscous car with c0 + 1000 N s/m, z uncorrelated
    start = quarter_car(
        base["ms"],
        base["mu"],
        base["ks"],
        base["kt"],
        dampers.Linear(c=c0 + 1000.0),
        ct=base["ct"],
        g=base["g"],
    )
    sv0 = rms(start, road_class, speed_mps, outputs=["damper_vel"], **cov_road)["damper_vel"]
    Ce, Ke = -A, _SQRT_2_PI * (abs(gamma) + abs(nu)) * sv0
    for it in range(1, max_iter + 1):
        sv2, sz2, cvz, _ = moments(linear(Ce, Ke))
        Ce_new, Ke_new = bouc_wen_coefficients(math.sqrt(sv2), math.sqrt(sz2), cvz, gamma, nu, A)
        if not Ke_new > 0:
            raise SolverError(
                f"{where}: the equivalent decay rate Ke = {Ke_new:g} 1/s is not > 0, so the "
                "equivalent linear model has no stationary response (gamma >= |nu| avoids it)."
            )
        if abs(Ce_new - Ce) <= tol * abs(Ce_new) + 1e-300 and abs(Ke_new - Ke) <= tol * Ke_new:
            lin = linear(Ce_new, Ke_new)
            sv2, sz2, cvz, cvx = moments(lin)
            full = rms(lin, road_class, speed_mps, weighting=weighting, method="covariance", **road)
            c_eq = c0 + (alpha * cvz + k0 * cvx) / sv2  # -E[F q'] / σ_q'²
            bw = BoucWenEquivalent(Ce_new, Ke_new, math.sqrt(sz2), cvz)
            return EquivalentLinearisation(c_eq, math.sqrt(sv2), full, lin, it, bw)
        Ce, Ke = 0.5 * (Ce + Ce_new), 0.5 * (Ke + Ke_new)  # damped, as for the viscous case
    raise SolverError(
        f"{where}: no Bouc-Wen fixed point after {max_iter} iterations "
        f"(last Ce = {Ce:g} N/m, Ke = {Ke:g} 1/s)."
    )

"""Equivalent (statistical) linearisation of a vehicle's nonlinear dampers on a random road.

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

The second moments come from the stationary covariance of the equivalent linear vehicle
(state z kept, force -(alpha z + c0 q' + k0 q)), and Ce, Ke are iterated to a fixed point.

Every damper a vehicle declares (:attr:`suspopt.models.Model.dampers`) is linearised at
its own place, all coefficients iterated together: the equivalent vehicle is the model's
dynamics with free damper forces (``DamperFacts.free``) with each equivalent law
substituted, and its state covariance on the road (wheelbase delays and the two tracks'
coherence included, :func:`suspopt.linear.state_covariance`) gives every damper's moments.

References
----------
Roberts J B, Spanos P D (1990) Random Vibration and Statistical Linearization. Wiley.

Wen Y K (1980) Equivalent linearization for hysteretic systems under random excitation.
J. Appl. Mech. 47(1), 150-154.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .._validation import nonnegative, real_scalar
from ..models import dampers
from ..models.component import Attachment, Component, ComponentContext
from ..models.core import Model, ParamInfo
from ..models.facts import DamperFacts
from .spectra import rms, state_covariance, wheel_layout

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
    c_eq : float or dict
        Equivalent viscous damping, -E[F v] / σ_v² of the equivalent force [N s/m]; for a
        model with several dampers a dict by damper label (``"FL"``, ``"fifth_wheel"``).
    sigma_v : float or dict
        RMS relative velocity of the damper at the fixed point [m/s] (a dict likewise).
    rms : dict
        RMS of every output of the equivalent linear model (SI units).
    model : Model
        The equivalent linear vehicle: the model with each damper's equivalent law in its
        place (parameters ``c_eq[<label>]``, ``Ce[<label>]``, ``Ke[<label>]`` added).
    iterations : int
        Fixed-point iterations used.
    bouc_wen : BoucWenEquivalent or None or dict
        For a Bouc-Wen damper, its linearised rate law and moments; None otherwise (with
        several dampers: a dict of the Bouc-Wen ones by label). Its ``c_eq`` is then the
        least-squares viscous equivalent of the whole damper force,
        -E[F q'] / σ_q'² = c0 + alpha E(q' z) / σ_q'² [N s/m].
    """

    c_eq: float | Mapping[str | None, float]
    sigma_v: float | Mapping[str | None, float]
    rms: Mapping[str, float]
    model: Model
    iterations: int
    bouc_wen: BoucWenEquivalent | None | Mapping[str | None, BoucWenEquivalent] = None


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


# ---------------------------------------------------------------------------------------
# The dampers of a vehicle and what becomes of each
# ---------------------------------------------------------------------------------------
_WHERE = "equivalent_linearisation"


def _suffix(label: str | None) -> str:
    return "" if label is None else f"[{label}]"


def _kind(model: Model, label: str | None, facts: DamperFacts, where: str = _WHERE) -> str:
    """What becomes of a damper: ``"viscous"``, ``"bouc_wen"`` or ``"kept"``.

    Viscous: a memoryless law; kept: a linear law with states (Maxwell). A semi-active
    damper, a law of the acceleration or a velocity fed by the road is refused.
    """
    name = type(facts.component).__name__
    at = "" if label is None else f" at {label}"
    if facts.input is not None:
        raise ValueError(
            f"{where}: the {name} damper{at} of {model.name!r} is semi-active (input "
            f"{facts.input!r}); it has no passive law to linearise: fix its setting first."
        )
    if model.nw and ca.depends_on(facts.vel, model.w):
        raise ValueError(
            f"{where}: the relative velocity of the {name} damper{at} of {model.name!r} "
            "follows the road velocity directly (a damper on the road, as in a base-excited "
            "single_dof), so its RMS on the ISO road, which has no upper limit, is infinite; "
            "put a tyre between the road and the damper (quarter_car)."
        )
    if isinstance(facts.component, dampers.Custom) and facts.component.uses_acceleration:
        raise ValueError(
            f"{where}: the {name} damper{at} of {model.name!r} takes the relative "
            "acceleration; its law is not one of the relative velocity to linearise."
        )
    if isinstance(facts.component, dampers.BoucWen):
        return "bouc_wen"
    return "kept" if facts.states else "viscous"


def _only_damper(model: Model, damper, where: str) -> tuple[str | None, DamperFacts]:
    if not model.dampers:
        raise ValueError(
            f"{where}: model {model.name!r} declares no dampers (a vehicle of one's own "
            "attaches them with ModelBuilder.damper)."
        )
    labels = list(model.dampers)
    if damper is None and len(labels) == 1:
        return labels[0], model.dampers[labels[0]]
    if damper not in model.dampers:
        raise ValueError(
            f"{where}: damper must name one of the dampers of {model.name!r} "
            f"({', '.join(map(repr, labels))}); got {damper!r}."
        )
    return damper, model.dampers[damper]


def _velocity_law(model: Model, facts: DamperFacts, where: str) -> ca.Function:
    """F(v, p): the damper's force at relative velocity v, deflection and own states zero.

    The state is the least-norm one with that velocity (the damper's relative velocity is
    linear in the states in every vehicle; the deflection is then zero as positions are).
    """
    Jv = ca.jacobian(facts.vel, model.x)
    Jd = ca.jacobian(facts.defl, model.x)
    cross = ca.Function("cross", [model.p], [Jd @ Jv.T])(model.param_values())
    if ca.depends_on(ca.vertcat(Jv.T, Jd.T), model.x) or float(ca.norm_inf(cross)) > 0.0:
        raise ValueError(
            f"{where}: the damper's relative displacement and velocity must be linear in "
            "separate states (positions and velocities) for its law of the velocity."
        )
    v = ca.SX.sym("v")
    x_v = Jv.T * v / (Jv @ Jv.T)
    uw = ca.vertcat(model.u, model.w)
    F = ca.substitute(
        facts.force, ca.vertcat(model.x, uw), ca.densify(ca.vertcat(x_v, ca.SX(uw.numel(), 1)))
    )
    return ca.Function("law", [v, model.p], [F, ca.jacobian(F, v)])


def equivalent_damping(
    model: Model, sigma_v: float, *, n_nodes: int = 80, damper: str | None = None
) -> float:
    """Statistically linearised damping -E[F(v) v] / σ_v² of a vehicle's damper.

    Parameters
    ----------
    model : Model
        A vehicle whose damper (:attr:`Model.dampers`) has a law of the relative velocity.
    sigma_v : float
        RMS relative velocity [m/s], > 0.
    n_nodes : int
        Gauss-Hermite nodes, >= 10.
    damper : str, optional
        Which damper (its label, e.g. ``"FL"``); needed when the model has several.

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
    where = "equivalent_damping"
    s = float(sigma_v)
    if not (math.isfinite(s) and s > 0):
        raise ValueError(f"{where}: sigma_v must be finite and > 0 [m/s]; got {sigma_v!r}.")
    if isinstance(n_nodes, bool) or not isinstance(n_nodes, int) or n_nodes < 10:
        raise ValueError(f"{where}: n_nodes must be an integer >= 10; got {n_nodes!r}.")
    _, facts = _only_damper(model, damper, where)
    law = _velocity_law(model, facts, where)
    nodes = np.polynomial.hermite_e.hermegauss(n_nodes)
    return _gauss_damping(law.map(n_nodes), model.param_values(), s, nodes)


def _gauss_damping(law: ca.Function, p: np.ndarray, sigma: float, nodes) -> float:
    """-E[F(v) v] / σ² for v ~ N(0, σ²): Gauss-Hermite with ``nodes`` (x, w), ``law`` mapped."""
    x, w = nodes
    F = np.asarray(law(sigma * x[None, :], p)[0]).ravel()
    return float(-np.sum(w * F * sigma * x) / math.sqrt(2 * math.pi) / sigma**2)


def _free(unit: str, doc: str, lower: float = -math.inf) -> ParamInfo:
    return ParamInfo(unit, doc, lower, False)


def _equivalent_model(model: Model, kinds: Mapping) -> tuple[Model, dict]:
    """The vehicle with each damper's law replaced by its equivalent linear one.

    Viscous: the force becomes -c_eq v (parameter ``c_eq[<label>]``), put in the damper's
    place in the model's dynamics with free damper forces (:class:`FreeForces`). Bouc-Wen:
    the rate law of z becomes z' = -Ce q' - Ke z (parameters ``Ce[<label>]``,
    ``Ke[<label>]``); its force is linear already. Returns the model and, by label, the
    names of its new parameters.
    """
    new_p, names, info, values = [], {}, {}, {}
    free = next(iter(model.dampers.values())).free
    syms, exact, smooth = [], [], []
    rows = {}
    facts_new = {}
    for label, f in model.dampers.items():
        sfx = _suffix(label)
        syms.append(free.symbols[label])
        kind = kinds[label]
        if kind == "viscous":
            n = f"c_eq{sfx}"
            c = ca.SX.sym(n)
            new_p.append(c)
            names[label] = {"c": n}
            info[n] = _free("N s/m", "equivalent viscous damping coefficient")
            values[n] = 1.0
            F_new = -c * f.vel
            exact.append(F_new)
            smooth.append(F_new)
            facts_new[label] = dataclasses.replace(
                f,
                component=dampers.Linear(c=1.0),
                force=F_new,
                force_smooth=F_new,
                params={"c": n},
            )
            continue
        exact.append(f.force)
        smooth.append(f.force_smooth)
        facts_new[label] = f
        if kind == "bouc_wen":
            nC, nK = f"Ce{sfx}", f"Ke{sfx}"
            Ce, Ke = ca.SX.sym(nC), ca.SX.sym(nK)
            new_p += [Ce, Ke]
            names[label] = {"Ce": nC, "Ke": nK}
            info[nC] = _free("N/m", "equivalent velocity coefficient of z")
            info[nK] = _free("1/s", "equivalent decay rate of z", 0.0)
            values[nC], values[nK] = 0.0, 1.0
            iz = model.state_names.index(f.states["z_bw"])
            rows[iz] = -Ce * f.vel - Ke * model.x[iz]
            kp = {k: float(model.params[f.params[k]]) for k in ("alpha", "c0", "k0")}
            facts_new[label] = dataclasses.replace(
                f,
                component=_LinearisedBoucWen(0.0, 1.0, kp["alpha"], kp["c0"], kp["k0"]),
                params={**{k: f.params[k] for k in ("alpha", "c0", "k0")}, "Ce": nC, "Ke": nK},
            )
    clash = [n for n in info if n in model.param_names]
    if clash:
        raise ValueError(
            f"{_WHERE}: {model.name!r} already has parameters {', '.join(clash)}, the names "
            "of the equivalent coefficients."
        )
    S = ca.vertcat(*syms)
    xdot, y = ca.substitute([free.xdot, free.y], [S], [ca.vertcat(*exact)])
    xdot_s = y_s = None
    if model.xdot_smooth is not None and free.xdot_smooth is not None:
        xdot_s, y_s = ca.substitute([free.xdot_smooth, free.y_smooth], [S], [ca.vertcat(*smooth)])
    if rows:
        xdot = ca.vertcat(*[rows.get(i, xdot[i]) for i in range(model.nx)])
        if xdot_s is not None:
            xdot_s = ca.vertcat(*[rows.get(i, xdot_s[i]) for i in range(model.nx)])
    free_new = free
    if rows:  # the Bouc-Wen rows replaced in the free form too
        fx = ca.vertcat(*[rows.get(i, free.xdot[i]) for i in range(model.nx)])
        fxs = free.xdot_smooth
        if fxs is not None:
            fxs = ca.vertcat(*[rows.get(i, fxs[i]) for i in range(model.nx)])
        free_new = dataclasses.replace(free, xdot=fx, xdot_smooth=fxs)
    facts_new = {k: dataclasses.replace(f, free=free_new) for k, f in facts_new.items()}
    corners = {
        k: dataclasses.replace(c, damper=facts_new.get(k) if c.damper is not None else None)
        for k, c in model.corner_table.items()
    }
    eq = dataclasses.replace(
        model,
        p=ca.vertcat(model.p, *new_p),
        xdot=xdot,
        y=y,
        xdot_smooth=xdot_s,
        y_smooth=y_s,
        smoothing=model.smoothing if xdot_s is not None else "",
        param_names=(*model.param_names, *info),
        params={**model.params, **values},
        param_info={**model.param_info, **info},
        dampers=facts_new,
        corner_table=corners,
    )
    return eq, names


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
    """Statistical linearisation of a vehicle's nonlinear dampers on an ISO 8608 road.

    Every damper the vehicle declares (:attr:`Model.dampers`: each corner's, the half
    truck's fifth wheel) is replaced by its equivalent linear law for the response at its
    own place: a law of the relative velocity (``Coulomb``, ``Asymmetric``, ``Custom``, a
    component of one's own without states) by the viscous c_eq = -E[F(v) v] / σ_v², a
    ``BoucWen`` damper of exponent n = 1 by Wen's linear rate law (the model keeps its
    state ``z_bw``); a linear law with states (``Maxwell``) is kept. All coefficients are
    iterated together to the fixed point where each σ_v (and each Bouc-Wen moment) is that
    of the equivalent linear vehicle on the road, wheelbase delays and tracks included.

    Parameters
    ----------
    model : Model
        A vehicle whose dampers are passive (quarter, half, full car, half truck, or one's
        own built with :class:`~suspopt.models.builder.ModelBuilder` that declares its dampers and
        wheel layout).
    road_class : str, optional
        ISO 8608 class (or give ``Gd0=``).
    speed_mps : float
        Forward speed [m/s], > 0.
    weighting : dict, optional
        ISO 2631-1 weightings for the RMS, e.g. ``{"body_acc": "Wk"}``.
    tol : float
        Relative change of every coefficient that ends the iteration, > 0.
    max_iter : int
        Most iterations, >= 1.
    **road
        Further arguments of :func:`suspopt.linear.rms` (``level``, ``Gd0``, ``w``,
        ``band``, ``n_freq``, ``layout``, ``params``...).

    Returns
    -------
    EquivalentLinearisation
        For a model with one damper ``c_eq``, ``sigma_v`` and ``bouc_wen`` are that
        damper's; with several they are dicts by damper label (``bouc_wen``: of the
        Bouc-Wen dampers only).

    Raises
    ------
    SolverError
        The fixed-point iteration did not converge.
    ValueError
        A Bouc-Wen damper with n != 1 (only n = 1 has the closed form), a semi-active
        damper, a model that declares no dampers.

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

    where = _WHERE
    tol = real_scalar(where, "tol", tol, unit="-")
    if not tol > 0:
        raise ValueError(f"{where}: tol must be finite and > 0 [-]; got {tol!r}.")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise ValueError(f"{where}: max_iter must be an integer >= 1; got {max_iter!r}.")
    road = dict(road)
    if road.get("params"):
        model = model.with_params(**road.pop("params"))
    road.pop("params", None)
    if not model.dampers:
        _only_damper(model, None, where)
    kinds = {label: _kind(model, label, f) for label, f in model.dampers.items()}
    p0 = model.param_values()
    laws, bw = {}, {}
    for label, kind in kinds.items():
        f = model.dampers[label]
        if kind == "viscous":
            laws[label] = _velocity_law(model, f, where)
        elif kind == "bouc_wen":
            bw[label] = _bouc_wen_params(model, label, f)
    nodes = np.polynomial.hermite_e.hermegauss(80)
    mapped = {label: law.map(80) for label, law in laws.items()}
    eq_model, names = _equivalent_model(model, kinds)
    layout = road.pop("layout", None) or wheel_layout(model)
    cov_keys = ("level", "Gd0", "w", "band", "n_freq")
    cov_road = {k: road[k] for k in cov_keys if k in road}
    motion = ca.Function(
        "motion",
        [eq_model.p],
        [
            ca.vertcat(*[ca.jacobian(f.vel, eq_model.x) for f in eq_model.dampers.values()]),
            ca.vertcat(*[ca.jacobian(f.force, eq_model.x) for f in eq_model.dampers.values()]),
        ],
    )
    labels = list(eq_model.dampers)

    def moments(values):
        pp = eq_model.param_values(values, where=where)
        ss = eq_model.linearize(params=values)
        P = state_covariance(ss, road_class, speed_mps, layout=layout, **cov_road)
        Jv, Jf = (np.asarray(m, dtype=float) for m in motion(pp))
        return P, Jv, Jf

    # starting values: the slope of each law at rest; Bouc-Wen as a viscous c0 + 1000 N s/m
    values = {}
    for label, law in laws.items():
        slope = -float(law(0.0, p0)[1])
        values[names[label]["c"]] = max(slope, 1.0)
    for label, b in bw.items():
        values[names[label]["Ce"]] = -b["A"]
        values[names[label]["Ke"]] = b["alpha"] * b["A"] / 1000.0 if b["alpha"] > 0 else 1.0
    if bw:
        P, Jv, _ = moments(values)
        for label, b in bw.items():
            i = labels.index(label)
            sv0 = math.sqrt(max(Jv[i] @ P @ Jv[i], 1e-30))
            values[names[label]["Ke"]] = _SQRT_2_PI * (abs(b["gamma"]) + abs(b["nu"])) * sv0
    for it in range(1, max_iter + 1):
        P, Jv, _ = moments(values)
        new, done = {}, True
        for label in laws:
            i = labels.index(label)
            sigma = math.sqrt(max(Jv[i] @ P @ Jv[i], 0.0))
            if not sigma > 0:
                raise SolverError(f"{where}: the damper at {label!r} does not move on this road.")
            n = names[label]["c"]
            new[n] = _gauss_damping(mapped[label], p0, sigma, nodes)
            done &= abs(new[n] - values[n]) <= tol * max(abs(values[n]), 1.0)
        for label, b in bw.items():
            i = labels.index(label)
            iz = eq_model.state_names.index(eq_model.dampers[label].states["z_bw"])
            sv2, sz2, cvz = Jv[i] @ P @ Jv[i], P[iz, iz], Jv[i] @ P[:, iz]
            Ce_new, Ke_new = bouc_wen_coefficients(
                math.sqrt(sv2), math.sqrt(sz2), cvz, b["gamma"], b["nu"], b["A"]
            )
            if not Ke_new > 0:
                raise SolverError(
                    f"{where}: the equivalent decay rate Ke = {Ke_new:g} 1/s is not > 0, so "
                    "the equivalent linear model has no stationary response (gamma >= |nu| "
                    "avoids it)."
                )
            nC, nK = names[label]["Ce"], names[label]["Ke"]
            done &= abs(Ce_new - values[nC]) <= tol * abs(Ce_new) + 1e-300
            done &= abs(Ke_new - values[nK]) <= tol * Ke_new
            new[nC], new[nK] = Ce_new, Ke_new
        if done:
            lin = eq_model.with_params(**new)
            return _result(
                lin,
                new,
                it,
                bw,
                labels,
                road_class,
                speed_mps,
                weighting,
                road,
                layout,
                cov_road,
                moments,
                len(model.dampers) == 1,
            )
        values = {k: 0.5 * (values[k] + new[k]) for k in new}  # damped: dry friction overshoots
    last = ", ".join(f"{k} = {v:g}" for k, v in values.items())
    raise SolverError(f"{where}: no fixed point after {max_iter} iterations (last {last}).")


def _bouc_wen_params(model: Model, label, facts: DamperFacts) -> dict:
    """The n = 1 Bouc-Wen law's coefficients at a damper, checked."""
    p = {k: float(model.params[v]) for k, v in facts.params.items()}
    at = "" if label is None else f" at {label}"
    if p["n"] != 1.0:
        raise ValueError(
            f"{_WHERE}: the Bouc-Wen exponent n{at} must be 1 [-] (only n = 1 has the closed "
            f"form of Wen 1980); got n = {p['n']!r}."
        )
    if p["gamma"] == 0.0 and p["nu"] == 0.0:
        raise ValueError(
            f"{_WHERE}: the Bouc-Wen law{at} needs gamma or nu != 0 [1/m] (with both zero "
            "z = A q is a spring, no hysteresis to linearise); got gamma = nu = 0.0."
        )
    return p


def _result(
    lin,
    values,
    it,
    bw,
    labels,
    road_class,
    speed_mps,
    weighting,
    road,
    layout,
    cov_road,
    moments,
    single,
):
    """The EquivalentLinearisation of the converged equivalent model ``lin``."""
    full = rms(lin, road_class, speed_mps, weighting=weighting, layout=layout, **road)
    P, Jv, Jf = moments(values)
    c_eq, sigma_v, bouc = {}, {}, {}
    for i, label in enumerate(labels):
        sv2 = float(Jv[i] @ P @ Jv[i])
        sigma_v[label] = math.sqrt(sv2)
        c_eq[label] = -float(Jf[i] @ P @ Jv[i]) / sv2 if sv2 > 0 else math.nan
        if label in bw:
            f = lin.dampers[label]
            iz = lin.state_names.index(f.states["z_bw"])
            bouc[label] = BoucWenEquivalent(
                float(lin.params[f.params["Ce"]]),
                float(lin.params[f.params["Ke"]]),
                math.sqrt(P[iz, iz]),
                float(Jv[i] @ P[:, iz]),
            )
    if single:
        (label,) = labels
        return EquivalentLinearisation(c_eq[label], sigma_v[label], full, lin, it, bouc.get(label))
    return EquivalentLinearisation(c_eq, sigma_v, full, lin, it, bouc)

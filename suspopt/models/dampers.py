"""Damper components: force laws between a body point and a wheel point.

Every damper receives the relative displacement ``defl`` (body minus wheel, positive in
extension, the seed's x = x1 - x2) and its rate ``vel``, and returns the force it exerts
on the body, positive upwards. A dissipative damper therefore returns a force of the
opposite sign to ``vel``. Parameter names are local (``c``); a vehicle builder renames
them for the model (the quarter car's ``Linear.c`` is ``cs``).

References
----------
Reference chapter "Dampers and Vehicle Modelling", §2.1, eq. 2.1-2.3 (force laws
F = f(x'), f(x, x'), f(x, x', x'')) and Fig. 2.1-2.2 (viscous and Coulomb damping);
§2.3, eq. 2.6b (the Bouc-Wen hysteresis law, :class:`BoucWen`).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import casadi as ca

from .._validation import nonnegative, positive, real_scalar
from .component import Attachment, Component, ComponentContext
from .core import ParamInfo

__all__ = [
    "Linear",
    "Coulomb",
    "Asymmetric",
    "Maxwell",
    "BoucWen",
    "Custom",
    "SemiActive",
    "SemiActiveCurves",
    "MRDamper",
]

_C = "N s/m"


@dataclass(frozen=True)
class Linear(Component):
    """Linear viscous damper, F = -c v.

    Parameters
    ----------
    c : float
        Damping coefficient [N s/m], >= 0. In the quarter car this is the seed's
        2ξω1 of eq. 2.7 (model parameter ``cs``).

    Examples
    --------
    >>> Linear(c=1500.0)
    Linear(c=1500.0)
    """

    c: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "c", nonnegative("dampers.Linear", "c", self.c, unit=_C))

    def attach(self, defl: ca.SX, vel: ca.SX, ctx: ComponentContext) -> Attachment:
        """Build ``F = -c v``.

        Parameters
        ----------
        defl : casadi.SX
            Relative displacement across the component, upper point minus lower point,
            positive in extension [m]. Unused: the force depends on the velocity only.
        vel : casadi.SX
            Its rate [m/s].
        ctx : ComponentContext
            Declares the parameters, states and inputs under their model names.

        Returns
        -------
        Attachment
            The force on the upper body, positive upwards [N], and what else the component
            contributes.
        """
        c = ctx.param("c", self.c, ParamInfo(_C, "damping coefficient", 0.0, strict=False))
        return Attachment(force=-c * vel)


@dataclass(frozen=True)
class Coulomb(Component):
    """Dry-friction (Coulomb) damper, F = -F0 sgn(v), with a smooth sign.

    With ``v_eps > 0`` the sign is the smooth ``tanh(v / v_eps)``: the force reaches 76 %
    of F0 at v = v_eps and 99.9 % at v = 4 v_eps; the law is smooth, so every integrator
    and the linearisation (slope F0 / v_eps at rest) take it as it is. With ``v_eps = 0``
    the ideal discontinuous sign is used on the fixed-step path; variable-step
    integrators (CVODES), which stall on the jump, get ``tanh(v / v_smooth)`` instead.

    Parameters
    ----------
    F0 : float
        Friction force level [N], >= 0.
    v_eps : float
        Regularisation velocity of the smooth sign [m/s], >= 0 (default 0.01 m/s).
        A model parameter when > 0.
    v_smooth : float
        Regularisation velocity used only by variable-step integrators when
        ``v_eps = 0`` [m/s], > 0 (default 1e-3 m/s).

    Examples
    --------
    >>> Coulomb(F0=100.0)
    Coulomb(F0=100.0, v_eps=0.01, v_smooth=0.001)
    """

    F0: float
    v_eps: float = 0.01
    v_smooth: float = 1e-3

    def __post_init__(self) -> None:
        w = "dampers.Coulomb"
        object.__setattr__(self, "F0", nonnegative(w, "F0", self.F0, unit="N"))
        object.__setattr__(self, "v_eps", nonnegative(w, "v_eps", self.v_eps, unit="m/s"))
        object.__setattr__(self, "v_smooth", positive(w, "v_smooth", self.v_smooth, unit="m/s"))

    def attach(self, defl: ca.SX, vel: ca.SX, ctx: ComponentContext) -> Attachment:
        """Build ``F = -F0 tanh(v / v_eps)`` (or ``-F0 sign(v)`` for ``v_eps = 0``).

        Parameters
        ----------
        defl : casadi.SX
            Relative displacement across the component, upper point minus lower point,
            positive in extension [m]. Unused: the force depends on the velocity only.
        vel : casadi.SX
            Its rate [m/s].
        ctx : ComponentContext
            Declares the parameters, states and inputs under their model names.

        Returns
        -------
        Attachment
            The force on the upper body, positive upwards [N], and what else the component
            contributes.
        """
        F0 = ctx.param("F0", self.F0, ParamInfo("N", "Coulomb friction force", 0.0, strict=False))
        if self.v_eps > 0.0:
            v_eps = ctx.param(
                "v_eps", self.v_eps, ParamInfo("m/s", "smooth-sign regularisation velocity")
            )
            return Attachment(force=-F0 * ca.tanh(vel / v_eps))
        return Attachment(
            force=-F0 * ca.sign(vel),
            force_smooth=-F0 * ca.tanh(vel / self.v_smooth),
            smoothing=f"{ctx.name('F0')}: sign(v) -> tanh(v / {self.v_smooth:g} m/s)",
        )


@dataclass(frozen=True)
class Asymmetric(Component):
    """Bilinear asymmetric damper: one coefficient in bump, another in rebound.

    F = -c_rebound v for v > 0 (extension, rebound) and F = -c_bump v for v <= 0
    (compression, bump). Real dampers are typically two to three times stiffer in
    rebound than in bump. The law is continuous with a kink at v = 0: the fixed-step path
    takes it as it is; variable-step integrators (CVODES) get the blend
    ``-(v (c_b + c_r)/2 + v (c_r - c_b)/2 tanh(v / v_smooth))``, which differs from the
    bilinear law only for |v| of a few ``v_smooth``. The linearisation at rest uses the
    bump coefficient (the branch v <= 0).

    Parameters
    ----------
    c_bump : float
        Damping coefficient in compression [N s/m], >= 0.
    c_rebound : float
        Damping coefficient in extension [N s/m], >= 0.
    v_smooth : float
        Regularisation velocity for variable-step integrators [m/s], > 0
        (default 1e-3 m/s).

    Examples
    --------
    >>> Asymmetric(c_bump=1000.0, c_rebound=2500.0)
    Asymmetric(c_bump=1000.0, c_rebound=2500.0, v_smooth=0.001)
    """

    c_bump: float
    c_rebound: float
    v_smooth: float = 1e-3

    def __post_init__(self) -> None:
        w = "dampers.Asymmetric"
        object.__setattr__(self, "c_bump", nonnegative(w, "c_bump", self.c_bump, unit=_C))
        object.__setattr__(self, "c_rebound", nonnegative(w, "c_rebound", self.c_rebound, unit=_C))
        object.__setattr__(self, "v_smooth", positive(w, "v_smooth", self.v_smooth, unit="m/s"))

    def attach(self, defl: ca.SX, vel: ca.SX, ctx: ComponentContext) -> Attachment:
        """Build the bilinear law and its smooth blend.

        Parameters
        ----------
        defl : casadi.SX
            Relative displacement across the component, upper point minus lower point,
            positive in extension [m]. Unused: the force depends on the velocity only.
        vel : casadi.SX
            Its rate [m/s]. Its sign selects the coefficient: negative in bump
            (compression), positive in rebound.
        ctx : ComponentContext
            Declares the parameters, states and inputs under their model names.

        Returns
        -------
        Attachment
            The force on the upper body, positive upwards [N], and what else the component
            contributes.
        """
        cb = ctx.param(
            "c_bump", self.c_bump, ParamInfo(_C, "damping in bump (compression)", 0.0, False)
        )
        cr = ctx.param(
            "c_rebound", self.c_rebound, ParamInfo(_C, "damping in rebound (extension)", 0.0, False)
        )
        blend = 0.5 * (cb + cr) + 0.5 * (cr - cb) * ca.tanh(vel / self.v_smooth)
        return Attachment(
            force=-ca.if_else(vel > 0, cr, cb) * vel,
            force_smooth=-blend * vel,
            smoothing=(
                f"{ctx.name('c_bump')}/{ctx.name('c_rebound')}: bilinear switch -> "
                f"tanh blend over {self.v_smooth:g} m/s"
            ),
        )


@dataclass(frozen=True)
class Maxwell(Component):
    """A viscous damper in series with a spring (a Maxwell element).

    A damper on a compliant top mount or bush.
    The dashpot's own stroke s is an internal state: the chain carries one force,
    k (x - s) = c s', so s' = k (x - s) / c and the force on the body is -k (x - s).
    Its dynamic stiffness is k c jω / (k + c jω): a damper at low frequency, a spring
    of stiffness k at high frequency.

    Parameters
    ----------
    c : float
        Damping coefficient of the dashpot [N s/m], > 0.
    k : float
        Stiffness of the series spring [N/m], > 0.

    Examples
    --------
    >>> Maxwell(c=1500.0, k=2e5)
    Maxwell(c=1500.0, k=200000.0)
    """

    c: float
    k: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "c", positive("dampers.Maxwell", "c", self.c, unit=_C))
        object.__setattr__(self, "k", positive("dampers.Maxwell", "k", self.k, unit="N/m"))

    def attach(self, defl: ca.SX, vel: ca.SX, ctx: ComponentContext) -> Attachment:
        """Declare the dashpot stroke ``s`` as a state and build ``F = -k (x - s)``.

        Parameters
        ----------
        defl : casadi.SX
            Relative displacement across the component, upper point minus lower point,
            positive in extension [m]. ``x`` of the law: the spring in series with the
            dashpot is stretched by ``defl - s``.
        vel : casadi.SX
            Its rate [m/s]. Unused: the dashpot velocity is the state derivative ``k (x - s)
            / c``.
        ctx : ComponentContext
            Declares the parameters, states and inputs under their model names.

        Returns
        -------
        Attachment
            The force on the upper body, positive upwards [N], and what else the component
            contributes.
        """
        c = ctx.param("c", self.c, ParamInfo(_C, "dashpot damping coefficient"))
        k = ctx.param("k_series", self.k, ParamInfo("N/m", "series (mount) stiffness"))
        s = ctx.state("s_damper")
        return Attachment(force=-k * (defl - s), state_rhs=(k * (defl - s) / c,))


def _signed_power(z: ca.SX, n: ca.SX) -> tuple[ca.SX, ca.SX]:
    """``(z |z|^(n-1), |z|^n)``, finite and once differentiable at z = 0 for every n >= 1.

    The factor |z|^(n-1) is evaluated on a guarded argument (1 where z = 0), so neither
    its value nor its derivatives with respect to z or n produce 0·∞ or NaN; at z = 0 it
    takes its limit, 1 for n = 1 and 0 for n > 1, which makes d(z |z|^(n-1))/dz = n
    |z|^(n-1) exact there as well. For n = 1 the first expression is z itself.
    """
    az = ca.fabs(z)
    nonzero = az > 0
    safe = ca.if_else(nonzero, az, 1.0)
    factor = ca.if_else(nonzero, safe ** (n - 1), ca.if_else(n <= 1, 1.0, 0.0))
    return z * factor, az * factor


@dataclass(frozen=True)
class BoucWen(Component):
    """Bouc-Wen hysteretic damper (eq. 2.6b), with an optional parallel viscous and elastic part.

    The hysteretic variable z is a state of the component (``z_bw``; ``z_bw[FL]`` in a
    multi-corner model), driven by the relative displacement q = ``defl`` and its rate
    q' = ``vel``:

        z' = -gamma |q'| z |z|^(n-1) - nu q' |z|^n + A q',

    and the force on the body is ``-(alpha z + c0 q' + k0 q)``: the element resists the
    motion it is given, as a damper does, and ``alpha z + c0 q' + k0 q`` is the force a
    test rig has to apply to impose q (the sign of :mod:`suspopt.hysteresis`). With the
    seed's alpha = 1, c0 = k0 = 0, z is the hysteretic restoring force itself [N]. For
    A, alpha >= 0 the work done on the element over a closed cycle is >= 0 whenever the
    loop is traversed as a hysteresis loop (gamma >= |nu| is sufficient).

    When gamma + nu > 0, |z| never exceeds (A / (gamma + nu))^(1/n) once it is inside that
    bound (the loop's asymptote); gamma + nu = 0 gives a linear, gamma + nu < 0 a
    hardening loop without a finite bound. The law is written so that it is finite and
    differentiable at z = 0 for every n >= 1 (no 0·∞ or NaN in the exact Jacobians);
    the |q'| kink is kept as it is (it is continuous, so every integrator takes it).

    Parameters
    ----------
    gamma : float
        Loop-shape coefficient gamma [N^(1-n)/m] (with alpha = 1), finite, any sign.
    nu : float
        Loop-shape coefficient nu [N^(1-n)/m], finite, any sign (the seed's ν: 0 linear,
        < 0 hardening, > 0 softening for gamma = 0.9, A = 1, n = 1).
    A : float
        Initial stiffness of the hysteretic part, dz/dq at z = 0 [N/m], >= 0.
    n : float
        Smoothness exponent of the transition [-], >= 1 (larger: sharper yield).
    c0 : float
        Parallel viscous coefficient [N s/m], >= 0 (default 0).
    k0 : float
        Parallel stiffness [N/m], >= 0 (default 0).
    alpha : float
        Weight of z in the force [-], >= 0 (default 1, the seed's case). z and A scale
        together with alpha (alpha z is unchanged under z -> s z, alpha -> alpha / s,
        A -> s A, gamma -> gamma / s^(n-1), nu -> nu / s^(n-1)), so only one of alpha
        and A can be identified from force measurements
        (:func:`suspopt.hysteresis.identify_bouc_wen` fixes alpha).

    Notes
    -----
    Model parameters keep these local names (``gamma, nu, A, n, c0, k0, alpha``;
    ``gamma[FL]`` ... in a multi-corner model); all seven are symbolic parameters, so
    designs and identification differentiate with respect to them.

    References
    ----------
    Reference chapter, §2.3, eq. 2.6b and Fig. 2.8-2.14 (Bouc 1971, Wen 1976, in the form
    of Sain et al. 1997); the noise-free bound follows from z' = 0 on the loading branch.

    Examples
    --------
    >>> BoucWen(gamma=0.75, nu=0.25, A=1.0, n=1.0)
    BoucWen(gamma=0.75, nu=0.25, A=1.0, n=1.0, c0=0.0, k0=0.0, alpha=1.0)
    >>> from suspopt.models import quarter_car
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=BoucWen(gamma=2e-3, nu=1e-3, A=2e4, n=1.0))
    >>> car.state_names[-1], car.params["A"]
    ('z_bw', 20000.0)
    """

    gamma: float
    nu: float
    A: float
    n: float
    c0: float = 0.0
    k0: float = 0.0
    alpha: float = 1.0

    def __post_init__(self) -> None:
        w = "dampers.BoucWen"
        for name, unit in (("gamma", "N^(1-n)/m"), ("nu", "N^(1-n)/m")):
            object.__setattr__(self, name, real_scalar(w, name, getattr(self, name), unit=unit))
        n = real_scalar(w, "n", self.n, unit="-", rule="finite and >= 1 [-]")
        if not n >= 1.0:
            raise ValueError(
                f"{w}: n must be finite and >= 1 [-] (|z|^(n-1) is singular at z = 0 for "
                f"n < 1); got {n!r}."
            )
        object.__setattr__(self, "n", n)
        object.__setattr__(self, "A", nonnegative(w, "A", self.A, unit="N/m"))
        object.__setattr__(self, "c0", nonnegative(w, "c0", self.c0, unit="N s/m"))
        object.__setattr__(self, "k0", nonnegative(w, "k0", self.k0, unit="N/m"))
        object.__setattr__(self, "alpha", nonnegative(w, "alpha", self.alpha, unit="-"))

    @property
    def z_bound(self) -> float:
        """The bound (A / (gamma + nu))^(1/n) of |z| [N for alpha = 1]; inf if gamma + nu <= 0."""
        s = self.gamma + self.nu
        return (self.A / s) ** (1.0 / self.n) if s > 0 else math.inf

    def attach(self, defl: ca.SX, vel: ca.SX, ctx: ComponentContext) -> Attachment:
        """Declare the hysteretic state ``z_bw`` and build eq. 2.6b and its force.

        Parameters
        ----------
        defl : casadi.SX
            Relative displacement across the component, upper point minus lower point,
            positive in extension [m]: ``x`` of eq. 2.6 (the stiffness term ``k0 x``).
        vel : casadi.SX
            Its rate [m/s]. ``v`` of eq. 2.6, driving the hysteretic state.
        ctx : ComponentContext
            Declares the parameters, states and inputs under their model names.

        Returns
        -------
        Attachment
            The force on the upper body, positive upwards [N], and what else the component
            contributes.
        """
        shape = "N^(1-n)/m"
        free = -math.inf
        gamma = ctx.param("gamma", self.gamma, ParamInfo(shape, "Bouc-Wen gamma", free, False))
        nu = ctx.param("nu", self.nu, ParamInfo(shape, "Bouc-Wen nu", free, False))
        A = ctx.param("A", self.A, ParamInfo("N/m", "Bouc-Wen initial stiffness A", 0.0, False))
        n = ctx.param("n", self.n, ParamInfo("-", "Bouc-Wen smoothness exponent n", 1.0, False))
        c0 = ctx.param("c0", self.c0, ParamInfo("N s/m", "parallel viscous coefficient", 0, False))
        k0 = ctx.param("k0", self.k0, ParamInfo("N/m", "parallel stiffness", 0.0, False))
        alpha = ctx.param("alpha", self.alpha, ParamInfo("-", "weight of z in the force", 0, False))
        z = ctx.state("z_bw")
        z_pow, abs_pow = _signed_power(z, n)
        zdot = -gamma * ca.fabs(vel) * z_pow - nu * vel * abs_pow + A * vel
        return Attachment(force=-(alpha * z + c0 * vel + k0 * defl), state_rhs=(zdot,))


def _law_arity(where: str, law: Callable, param_names: tuple[str, ...]) -> int:
    """How many motion arguments (x, v[, a]) ``law`` takes: 2 or 3."""
    try:
        sig = inspect.signature(law)
    except (TypeError, ValueError):
        raise TypeError(f"{where}: law must be a Python callable with a signature.") from None
    positional = [
        p.name
        for p in sig.parameters.values()
        if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
        and p.default is p.empty
        and p.name not in param_names
    ]
    if len(positional) not in (2, 3):
        raise ValueError(
            f"{where}: law must take the motion as law(x, v) or law(x, v, a) (plus its "
            f"parameters by name); got {len(positional)} positional arguments "
            f"({', '.join(positional) or 'none'})."
        )
    missing = [
        k
        for k in param_names
        if k not in sig.parameters
        and not any(p.kind == p.VAR_KEYWORD for p in sig.parameters.values())
    ]
    if missing:
        raise ValueError(
            f"{where}: law does not accept the parameter(s) {', '.join(map(repr, missing))} "
            "given in params (they are passed by name)."
        )
    return len(positional)


@dataclass(frozen=True)
class Custom(Component):
    """A damper with any force law: F = f(x'), f(x, x') or f(x, x', x'') (eq. 2.1-2.3).

    ``law(x, v)`` or ``law(x, v, a)`` receives the relative displacement x = ``defl``
    [m], its rate v [m/s] and, when it takes a third argument, the relative acceleration
    a = v' [m/s²], as CasADi symbols, plus the entries of ``params`` by name as symbolic
    model parameters, and returns the force the damper exerts on the body [N] (a
    dissipative law returns a force of the opposite sign to v, like ``-c * v``). Write it
    with CasADi operations (``ca.tanh``, ``ca.if_else``, ``ca.fabs`` ...).

    An acceleration-dependent law is implicit: a depends on the damper's own force
    through the masses. The model builder resolves it exactly (see
    :meth:`suspopt.models.ComponentContext.relative_acceleration`): the relative
    acceleration becomes the root of ``a - d(vel)/dt (a) = 0``, found by Newton's method
    inside the model's expressions (one step, exact, when the law is affine in a; an
    inerter ``-b a`` is). Such a damper needs both its points on bodies of the model, not
    on a road input.

    Parameters
    ----------
    law : callable
        ``law(x, v, **params)`` or ``law(x, v, a, **params)`` -> scalar CasADi
        expression [N].
    params : mapping of str to float, optional
        Parameters of the law by local name (values in the law's SI units); they become
        model parameters (``c_law`` in a quarter car, ``c_law[FL]`` per corner), so
        design optimisation differentiates with respect to them.

    Examples
    --------
    >>> import casadi as ca
    >>> d = Custom(lambda x, v, c_law: -c_law * v * (1 + 0.5 * ca.tanh(v / 0.1)),
    ...            params={"c_law": 1500.0})
    >>> from suspopt.models import quarter_car
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=d)
    >>> car.params["c_law"]
    1500.0
    >>> inerter = Custom(lambda x, v, a, b: -b * a - 1000.0 * v, params={"b": 20.0})
    >>> quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=inerter).params["b"]
    20.0
    """

    law: Callable
    params: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        w = "dampers.Custom"
        if not callable(self.law):
            raise TypeError(
                f"{w}: law must be callable, law(x, v) or law(x, v, a); got "
                f"{type(self.law).__name__}."
            )
        if not isinstance(self.params, Mapping):
            raise TypeError(
                f"{w}: params must be a mapping of name to value; got {type(self.params).__name__}."
            )
        clean = {}
        for k, v in self.params.items():
            if not isinstance(k, str) or not k.isidentifier():
                raise ValueError(f"{w}: parameter names must be Python identifiers; got {k!r}.")
            clean[k] = real_scalar(w, f"params[{k!r}]", v)
        object.__setattr__(self, "params", MappingProxyType(clean))
        arity = _law_arity(w, self.law, tuple(clean))
        # Evaluate once on symbols: a law that fails or returns a non-scalar fails here,
        # and so does one that is not finite at rest (a float() of a symbol gives NaN).
        args = [ca.SX.sym(s) for s in ("x", "v", "a")[:arity]]
        syms = {k: ca.SX.sym(k) for k in clean}
        expr = self._evaluate(w, args, syms)
        at_rest = ca.Function("law", [*args, *syms.values()], [expr])
        value = float(at_rest(*([0.0] * arity), *clean.values()))
        if not math.isfinite(value):
            names = ", ".join(f"{s}=0" for s in ("x", "v", "a")[:arity])
            raise ValueError(
                f"{w}: law({names}) must be finite [N]; got {value!r} (a float() or numpy "
                "call on a CasADi symbol gives NaN: use CasADi operations)."
            )

    @property
    def uses_acceleration(self) -> bool:
        """Whether the law takes the relative acceleration (eq. 2.3)."""
        return _law_arity("dampers.Custom", self.law, tuple(self.params)) == 3

    def _evaluate(self, where: str, args: list, syms: Mapping[str, ca.SX]) -> ca.SX:
        try:
            out = self.law(*args, **syms)
        except Exception as exc:  # noqa: BLE001 - the user's law, reported with its cause
            raise ValueError(
                f"{where}: calling law with CasADi symbols failed ({type(exc).__name__}: "
                f"{exc}); write it with CasADi operations (ca.tanh, ca.if_else, ...)."
            ) from None
        try:
            expr = ca.SX(out)
        except (NotImplementedError, TypeError, RuntimeError):
            raise ValueError(
                f"{where}: law must return a scalar CasADi expression; got {type(out).__name__}."
            ) from None
        if expr.shape != (1, 1):
            raise ValueError(
                f"{where}: law must return a scalar expression; got shape {expr.shape}."
            )
        return expr

    def attach(self, defl: ca.SX, vel: ca.SX, ctx: ComponentContext) -> Attachment:
        """Build ``F = law(x, v[, a])`` with its parameters as model parameters.

        Parameters
        ----------
        defl : casadi.SX
            Relative displacement across the component, upper point minus lower point,
            positive in extension [m]. ``x``, the law's first argument.
        vel : casadi.SX
            Its rate [m/s]. ``v``, the law's second argument.
        ctx : ComponentContext
            Declares the parameters, states and inputs under their model names.

        Returns
        -------
        Attachment
            The force on the upper body, positive upwards [N], and what else the component
            contributes.
        """
        syms = {
            k: ctx.param(k, v, ParamInfo("", "parameter of a Custom damper law", -math.inf, False))
            for k, v in self.params.items()
        }
        args = [defl, vel]
        outputs = {}
        if self.uses_acceleration:
            a = ctx.relative_acceleration()
            args.append(a)
            outputs["damper_acc"] = a
        force = self._evaluate("dampers.Custom", args, syms)
        return Attachment(force=force, outputs=outputs)


from .mr import MRDamper  # noqa: E402  (semi-active laws live in their own modules)
from .semiactive import SemiActive, SemiActiveCurves  # noqa: E402

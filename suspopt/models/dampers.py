"""Damper components: force laws between a body point and a wheel point.

Every damper receives the relative displacement ``defl`` (body minus wheel, positive in
extension, the seed's x = x1 - x2) and its rate ``vel``, and returns the force it exerts
on the body, positive upwards. A dissipative damper therefore returns a force of the
opposite sign to ``vel``. Parameter names are local (``c``); a vehicle builder renames
them for the model (the quarter car's ``Linear.c`` is ``cs``).

References
----------
Reference chapter "Dampers and Vehicle Modelling", §2.1, eq. 2.1-2.3 (force laws
F = f(x'), f(x, x'), f(x, x', x'')) and Fig. 2.1-2.2 (viscous and Coulomb damping).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .._validation import nonnegative, positive
from .core import Attachment, Component, ComponentContext, ParamInfo

__all__ = ["Linear", "Coulomb", "Asymmetric", "Maxwell"]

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
        """Build ``F = -c v``."""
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
        """Build ``F = -F0 tanh(v / v_eps)`` (or ``-F0 sign(v)`` for ``v_eps = 0``)."""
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
        """Build the bilinear law and its smooth blend."""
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
        """Declare the dashpot stroke ``s`` as a state and build ``F = -k (x - s)``."""
        c = ctx.param("c", self.c, ParamInfo(_C, "dashpot damping coefficient"))
        k = ctx.param("k_series", self.k, ParamInfo("N/m", "series (mount) stiffness"))
        s = ctx.state("s_damper")
        return Attachment(force=-k * (defl - s), state_rhs=(k * (defl - s) / c,))

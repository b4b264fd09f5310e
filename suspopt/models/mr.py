"""Magnetorheological (MR) damper: Spencer's phenomenological (modified Bouc-Wen) model.

An MR damper's force is set by the current in its coil, through the fluid's field-dependent
yield stress, and shows the hysteresis of a Bingham plastic with a smooth pre-yield roll-off
at low velocity. Spencer, Dyke, Sain & Carlson (1997) fit it with a Bouc-Wen element, a
dashpot c0 and a spring k0 in parallel between the piston (displacement x) and an internal
point y, a dashpot c1 from y to the cylinder and the accumulator spring k1 across the whole:

    F  = c1 y' + k1 (x - x0)
    y' = (alpha z + c0 x' + k0 (x - y)) / (c0 + c1)
    z' = -gamma |x' - y'| z |z|^(n-1) - beta (x' - y') |z|^n + A (x' - y')
    alpha = alpha_a + alpha_b u_f,   c1 = c1a + c1b u_f,   c0 = c0a + c0b u_f
    u_f' = -eta (u_f - V),

F being the force a test rig applies to impose x (positive in extension) and V the coil
voltage. :class:`MRDamper` is that law as a component: x is the suspension deflection
``defl``, and the force it returns on the body is -F, so it resists motion as
``dampers.Linear`` does (F = c x' there).

References
----------
Spencer BF Jr, Dyke SJ, Sain MK, Carlson JD (1997), Phenomenological model for
magnetorheological dampers, J. Eng. Mech. 123(3):230-238: the modified Bouc-Wen model
(the equations above), its fourteen identified parameters (their table, in cm units;
converted here to SI), the 0-2.25 V input range and the validation tests at 2.5 Hz,
1.5 cm amplitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from .._validation import nonnegative, positive, real_scalar
from .channels import HARD, REQUEST, SOFT, VELOCITY, ActuatorChannel, Lag
from .component import Attachment, Component, ComponentContext
from .core import ParamInfo

__all__ = ["MRDamper"]

_FREE = -math.inf

#: Local parameter name -> (unit, meaning, lower bound, strict); the admissible ranges.
_PARAMS: dict[str, tuple[str, str, float, bool]] = {
    "c0a": ("N s/m", "MR viscous coefficient c0 at 0 V (large-velocity damping)", 0.0, False),
    "c0b": ("N s/(m V)", "growth of c0 with the filtered voltage", 0.0, False),
    "k0": ("N/m", "stiffness k0 in parallel with c0 (large-velocity stiffness)", 0.0, False),
    "c1a": ("N s/m", "dashpot c1 at 0 V (the roll-off at low velocity)", 0.0, True),
    "c1b": ("N s/(m V)", "growth of c1 with the filtered voltage", 0.0, False),
    "k1": ("N/m", "accumulator stiffness k1", 0.0, False),
    "alpha_a": ("N/m", "Bouc-Wen weight alpha at 0 V", 0.0, False),
    "alpha_b": ("N/(m V)", "growth of alpha with the filtered voltage", 0.0, False),
    "gamma": ("1/m^n", "Bouc-Wen loop-shape coefficient gamma", _FREE, False),
    "beta": ("1/m^n", "Bouc-Wen loop-shape coefficient beta", _FREE, False),
    "A": ("-", "Bouc-Wen coefficient A (dz/d(x - y) at z = 0)", 0.0, False),
    "eta": ("1/s", "rate of the coil's first-order lag", 0.0, True),
    "v_max": ("V", "largest coil voltage (hard end of the command)", 0.0, True),
}
_X0 = ("m", "initial displacement of the accumulator spring k1", _FREE, False)


def _powers(z: ca.SX, n: float) -> tuple[ca.SX, ca.SX]:
    """``(z |z|^(n-1), |z|^n)`` for a fixed n >= 1, finite with finite derivatives at z = 0."""
    if n == 2.0:
        return z * ca.fabs(z), z * z
    if n == 1.0:
        return z, ca.fabs(z)
    az = ca.fabs(z)
    safe = ca.if_else(az > 0, az, 1.0)
    factor = ca.if_else(az > 0, safe ** (n - 1.0), 0.0)
    return z * factor, az * factor


@dataclass(frozen=True)
class MRDamper(Component):
    """MR damper, Spencer et al.'s phenomenological model, commanded by its coil voltage.

    With x = ``defl`` (body minus wheel, positive in extension) and x' = ``vel``:

        y' = (alpha z + c0 x' + k0 (x - y)) / (c0 + c1)
        z' = -gamma |x' - y'| z |z|^(n-1) - beta (x' - y') |z|^n + A (x' - y')
        u_f' = -eta (u_f - clip(V, 0, v_max))
        F = c1 y' + k1 x  (+ the accumulator preload -k1 x0, see ``accumulator``)

    with alpha = alpha_a + alpha_b u, c0 = c0a + c0b u, c1 = c1a + c1b u evaluated at
    u = clip(u_f, 0, v_max) (the filtered voltage, clipped so that the force stays in the
    admissible set for any state). F is the force a rig applies to impose x
    (Spencer's sign; :mod:`suspopt.hysteresis` uses the same); the component returns the
    force on the body, ``damper_force`` = -F, so it resists motion as
    ``dampers.Linear`` does: at rest with z = y = 0 it is -c0 c1 / (c0 + c1) x'.

    States (per corner like :class:`SemiActive`'s ``c_sa``): ``z_mr`` [m], the
    Bouc-Wen evolutionary variable; ``y_mr`` [m], the internal displacement y; ``uf_mr``
    [V], the filtered voltage u_f. The input is the commanded voltage V [V], named ``u``
    (``u[FL]`` at a corner) as for every semi-active damper; its admissible set enters
    ``Model.constraints`` as ``semi_active[<input>].voltage.lower`` (V >= 0) and
    ``.upper`` (v_max - V >= 0).

    Outputs, all forces on the body [N] at the current state, instantaneous (not
    waiting for the coil): ``damper_force_req``, the force at the commanded voltage,
    u = clip(V, 0, v_max) in place of u_f; ``damper_force_soft`` and
    ``damper_force_hard``, the two ends of the range of the force over u in
    [0, v_max], ``soft`` the end on the side of the force at u = 0 and ``hard`` the end
    on the side of the force at u = v_max. The realised force ``damper_force`` always
    lies between them. Where the force is monotone in u (almost everywhere) they are
    simply the force at 0 V and at v_max. It is not always: F is a ratio of a quadratic
    to a linear function of u, and where the Bouc-Wen and viscous parts nearly cancel in
    dF/du (alpha_b z + c0b x' small beside alpha_a z + c0a x' + k0 (x - y)) it has one
    interior extremum in (0, v_max), which the outputs include (found in closed form: dF/du
    = 0 is a quadratic in u whose only root in u >= 0 is taken). With Spencer's values,
    over states with |z| up to its plateau (A / (gamma + beta))^(1/n), |x'| <= 1.5 m/s and
    |x - y| <= 10 cm, that happens in about 0.07 % of them and the interior extremum
    exceeds the end values by at most about 0.3 N. Note also that the hard end is not
    always the larger force in magnitude: where z opposes the velocity (just after a
    reversal) more voltage lowers |F| (about a fifth of those states, but only some
    0.3 % of the samples of Spencer's steady 2.5 Hz loops).

    Parameters
    ----------
    c0a : float
        c0 at 0 V [N s/m], >= 0 (default 2100 = 21.0 N s/cm, Spencer et al.).
    c0b : float
        dc0/du [N s/(m V)], >= 0 (default 350 = 3.50 N s/(cm V)).
    k0 : float
        Stiffness k0 [N/m], >= 0 (default 4690 = 46.9 N/cm).
    c1a : float
        c1 at 0 V [N s/m], > 0 (default 28300 = 283 N s/cm).
    c1b : float
        dc1/du [N s/(m V)], >= 0 (default 295 = 2.95 N s/(cm V)).
    k1 : float
        Accumulator stiffness [N/m], >= 0 (default 500 = 5.00 N/cm).
    x0 : float
        Initial displacement of the accumulator spring [m], finite (default 0.143 =
        14.3 cm); a model parameter only with ``accumulator=True``.
    alpha_a : float
        alpha at 0 V [N/m], >= 0 (default 14000 = 140 N/cm).
    alpha_b : float
        d alpha/du [N/(m V)], >= 0 (default 69500 = 695 N/(cm V)).
    gamma, beta : float
        Loop-shape coefficients [1/m^n], finite (default 3.63e6 m⁻² = 363 cm⁻² each).
    A : float
        Bouc-Wen coefficient [-], >= 0 (default 301).
    n : float
        Bouc-Wen exponent [-], >= 1 (default 2); a fixed setting, not a model parameter
        (n = 2 is written exactly as z |z| and z²).
    eta : float
        Rate of the coil lag [1/s], > 0 (default 190).
    v_max : float
        Largest coil voltage [V], > 0 (default 2.25, the range of Spencer et al.'s tests);
        a model parameter (it bounds the command and clips the voltage).
    accumulator : bool
        Whether the accumulator's constant force k1 x0 acts (default False). The model's
        states are deviations from static equilibrium and a builder hands a damper no
        static load (``ComponentContext.preload`` is 0 for dampers: the springs carry the
        weight), so a constant damper force would move the rest state away from the
        origin. By default it is removed (the gas preload is taken as part of the static
        balance, as a real car's ride height is set with the damper fitted) and F = c1 y'
        + k1 x. With True the force carries Spencer's -k1 x0 (on a rig,
        :mod:`suspopt.hysteresis`, the force then has his offset; in a vehicle the
        origin is no longer at rest: :meth:`Model.equilibrium` finds a rest state, one
        of a line of them, since z and y only have to satisfy alpha z = k0 (y - x)).

    Notes
    -----
    Every coefficient except n is a model parameter with these local names (``c0a``,
    ..., ``v_max``; ``c0a[FL]`` or ``c0a[front]`` at a corner), so design and
    identification differentiate with respect to them. The |x' - y'| kink is kept as it
    is (continuous, like :class:`~suspopt.models.dampers.BoucWen`).

    The law is stiff-ish: off rest, along the loading branch, dz'/dz = -n (gamma + beta)
    |x' - y'| |z|^(n-1) reaches about -2e4 1/s at Spencer's test velocities (0.24 m/s)
    and about -1e5 1/s at 1 m/s, while the linearisation at rest (what
    :func:`suspopt.simulate` checks its step against) sees only about -A alpha / (c0 + c1)
    (-140 1/s at 0 V, -1600 1/s at 2.25 V). Fixed-step RK4 therefore needs steps of a few
    tens of microseconds (h |lambda| < 2.8; e.g. ``substeps`` so that h <= 2.5e-5 s for
    damper velocities up to 1 m/s). On Spencer's test, RK4 at h = 50 us matches a tight
    LSODA integration to about 1e-5 of the peak force, at 100 us to about 1e-3, and at
    200 us it is off by half the peak. ``method="cvodes"`` chooses its own steps and takes
    the law as it is (about 1e-4 of the peak at rtol 1e-8). The slow internal mode y
    relaxes with (c0 + c1) / k0 (about 6.5 s).

    References
    ----------
    Spencer BF Jr, Dyke SJ, Sain MK, Carlson JD (1997), Phenomenological model for
    magnetorheological dampers, J. Eng. Mech. 123(3):230-238.

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=MRDamper())
    >>> car.input_names, car.state_names[-3:], car.params["c1a"]
    (('u',), ('z_mr', 'y_mr', 'uf_mr'), 28300.0)
    >>> import numpy as np
    >>> y = car.out([0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0], np.zeros(2), car.param_values())
    >>> round(float(y[car.output_names.index("damper_force")]), 2)  # -c0 c1/(c0 + c1) x'
    -195.49
    """

    c0a: float = 2100.0
    c0b: float = 350.0
    k0: float = 4690.0
    c1a: float = 28300.0
    c1b: float = 295.0
    k1: float = 500.0
    x0: float = 0.143
    alpha_a: float = 14000.0
    alpha_b: float = 69500.0
    gamma: float = 3.63e6
    beta: float = 3.63e6
    A: float = 301.0
    n: float = 2.0
    eta: float = 190.0
    v_max: float = 2.25
    accumulator: bool = False

    def __post_init__(self) -> None:
        w = "dampers.MRDamper"
        for name, (unit, _doc, lower, strict) in _PARAMS.items():
            value = getattr(self, name)
            if lower == _FREE:
                value = real_scalar(w, name, value, unit=unit)
            elif strict:
                value = positive(w, name, value, unit=unit)
            else:
                value = nonnegative(w, name, value, unit=unit)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "x0", real_scalar(w, "x0", self.x0, unit="m"))
        n = real_scalar(w, "n", self.n, unit="-", rule="finite and >= 1 [-]")
        if not n >= 1.0:
            raise ValueError(
                f"{w}: n must be finite and >= 1 [-] (|z|^(n-1) is singular at z = 0 for "
                f"n < 1); got {n!r}."
            )
        object.__setattr__(self, "n", n)
        if not isinstance(self.accumulator, bool):
            raise TypeError(f"{w}: accumulator must be True or False; got {self.accumulator!r}.")

    def attach(self, defl: ca.SX, vel: ca.SX, ctx: ComponentContext) -> Attachment:
        """Declare the voltage input and the states ``z_mr, y_mr, uf_mr``; build the law.

        Parameters
        ----------
        defl : casadi.SX
            Relative displacement across the component, upper point minus lower point,
            positive in extension [m]. ``x`` of Spencer's model
            (in ``k1 x`` and ``k0 (x - y)``).
        vel : casadi.SX
            Its rate [m/s]. ``x'`` of Spencer's model.
        ctx : ComponentContext
            Declares the parameters, states and inputs under their model names.

        Returns
        -------
        Attachment
            The force on the upper body, positive upwards [N], and what else the component
            contributes.
        """
        p = {
            name: ctx.param(name, getattr(self, name), ParamInfo(*info))
            for name, info in _PARAMS.items()
        }
        offset: ca.SX | float = 0.0
        if self.accumulator:
            offset = p["k1"] * ctx.param("x0", self.x0, ParamInfo(*_X0))
        V = ctx.input("u")
        z, y, uf = ctx.state("z_mr"), ctx.state("y_mr"), ctx.state("uf_mr")
        v_max = p["v_max"]
        v = VELOCITY  # the laws in the channel's velocity symbol; the model's via ch.at

        def clip(u):
            return ca.fmin(ca.fmax(u, 0.0), v_max)

        def law(u):
            """(y', rig force F) at the effective voltage u."""
            c0 = p["c0a"] + p["c0b"] * u
            c1 = p["c1a"] + p["c1b"] * u
            alpha = p["alpha_a"] + p["alpha_b"] * u
            ydot = (alpha * z + c0 * v + p["k0"] * (defl - y)) / (c0 + c1)
            return ydot, c1 * ydot + p["k1"] * defl - offset

        ydot, F = law(clip(uf))
        r = v - ydot
        z_pow, abs_pow = _powers(z, self.n)
        zdot = -p["gamma"] * ca.fabs(r) * z_pow - p["beta"] * r * abs_pow + p["A"] * r
        ufdot = -p["eta"] * (uf - clip(V))

        f0, fm = -law(0.0)[1], -law(v_max)[1]
        fi = -law(self._interior_extremum(p, z, y, defl, v))[1]
        lo = ca.fmin(ca.fmin(f0, fm), fi)
        hi = ca.fmax(ca.fmax(f0, fm), fi)
        rising = f0 <= fm
        # a request's position between the measured soft and hard forces, as a voltage
        width = HARD - SOFT
        wide = ca.fabs(width) > 1e-9
        lam = ca.fmin(ca.fmax((REQUEST - SOFT) / ca.if_else(wide, width, 1.0), 0.0), 1.0)
        channel = ActuatorChannel(
            symbol=V,
            command="voltage",
            unit="V",
            vel=vel,
            force_law=-F,
            soft_law=ca.if_else(rising, lo, hi),
            hard_law=ca.if_else(rising, hi, lo),
            requested_law=-law(clip(V))[1],
            inverse={
                "force": ca.if_else(wide, lam, 0.0) * v_max,
                "level": ca.fmin(ca.fmax(REQUEST, 0.0), 1.0) * v_max,
            },
            lower=0.0,
            upper=v_max,
            lag=Lag(uf, clip(V), 1.0 / p["eta"]),
            roles={"v_max": v_max, "eta": p["eta"]},
        )
        rhs = tuple(channel.at(e) for e in (zdot, ydot, ufdot))
        return channel.attachment(state_rhs=rhs)

    @staticmethod
    def _interior_extremum(p, z, y, defl, vel) -> ca.SX:
        """The voltage in [0, v_max] where dF/du = 0, if any (else an end point) [V].

        F(u) = k1 x + c1(u) N(u) / S(u) with N = alpha z + c0 x' + k0 (x - y) = N0 + Nb u
        and S = c0 + c1 = Sa + Sb u. Its derivative has the sign of Nb q(u) with
        q(u) = c1b Sb u² + 2 c1b Sa u + (K N0 / Nb + c1a Sa), K = c1b c0a - c1a c0b,
        increasing for u >= 0: at most one root there, the larger one, written
        -2 q0 / (b1 + sqrt(b1² - 4 b2 q0)) without cancellation. The result is clipped to
        [0, v_max]; where there is no root it is an end point, which changes nothing.
        """
        N0 = p["alpha_a"] * z + p["c0a"] * vel + p["k0"] * (defl - y)
        Nb = p["alpha_b"] * z + p["c0b"] * vel
        Sa, Sb = p["c0a"] + p["c1a"], p["c0b"] + p["c1b"]
        K = p["c1b"] * p["c0a"] - p["c1a"] * p["c0b"]
        b2, b1 = p["c1b"] * Sb, 2.0 * p["c1b"] * Sa
        nz = Nb != 0
        q0 = ca.if_else(nz, K * N0 / ca.if_else(nz, Nb, 1.0), 0.0) + p["c1a"] * Sa
        den = b1 + ca.sqrt(ca.fmax(b1 * b1 - 4.0 * b2 * q0, 0.0))
        root = ca.if_else(den > 0, -2.0 * q0 / ca.if_else(den > 0, den, 1.0), 0.0)
        return ca.fmin(ca.fmax(root, 0.0), p["v_max"])

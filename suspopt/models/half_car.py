"""Half car, 4DOF: heave, pitch (or roll) and two wheel hops (eq. 2.9).

References
----------
Reference chapter "Dampers and Vehicle Modelling", §2.5.2, eq. 2.9 and Fig. 2.16.
"""

from __future__ import annotations

from .._validation import one_of
from ._corners import namer, per_corner
from .builder import ModelBuilder
from .component import Component
from .core import Model, ParamInfo
from .quarter_car import GRAVITY, G
from .tyres import PointContact

__all__ = ["half_car"]

_MODES = {
    # corners, rotation state, rotation output, sign of the first corner's lever arm
    "pitch": (("front", "rear"), "alpha", "pitch", -1.0),
    "roll": (("left", "right"), "beta", "roll", +1.0),
}


def half_car(
    m: float,
    J: float,
    m1: float,
    m2: float,
    a: float,
    b: float,
    k1: float,
    k2: float,
    k01: float,
    k02: float,
    damper_front: Component,
    damper_rear: Component,
    *,
    mode: str = "pitch",
    c01: float = 0.0,
    c02: float = 0.0,
    lift_off: bool = False,
    g: float = G,
) -> Model:
    """Half car: a rigid body on two suspensions and two wheels (eq. 2.9).

    Pitch mode (default): corners ``front`` and ``rear``, body points z - a α (front) and
    z + b α (rear). Roll mode: the seed's reuse of the same equations for roll, corners
    ``left`` and ``right``, a and b the left and right half-tracks, J the roll inertia,
    body points z + a β (left) and z - b β (right).

    Angles follow ISO 8855 (x forward, y left, z up): pitch α is positive nose down,
    roll β positive with the left side up. Eq. 2.9 measures α the other way (front at
    z + a α); apart from that sign the equations are eq. 2.9's, with any damper
    component at either corner and point-contact tyres.

    Parameters
    ----------
    m : float
        Sprung (body) mass [kg], > 0.
    J : float
        Pitch (or, in roll mode, roll) inertia of the body about its centre of gravity
        [kg m²], > 0.
    m1, m2 : float
        Front (left) and rear (right) unsprung masses [kg], > 0.
    a, b : float
        Distances of the front and rear axles from the centre of gravity (roll mode: the
        left and right half-tracks) [m], > 0.
    k1, k2 : float
        Front (left) and rear (right) suspension stiffnesses [N/m], > 0.
    k01, k02 : float
        Front (left) and rear (right) tyre stiffnesses [N/m], > 0.
    damper_front, damper_rear : Component
        Damper components at the two corners. A damper's coefficient ``c``
        (``dampers.Linear``, ``dampers.Maxwell``) becomes parameter ``c1`` (front) or
        ``c2`` (rear); any other parameter ``p`` becomes
        ``p[front]``/``p[rear]`` (``p[left]``/``p[right]`` in roll mode).
    mode : {"pitch", "roll"}
        Which rotation the model describes.
    c01, c02 : float
        Tyre damping coefficients [N s/m], >= 0 (default 0).
    lift_off : bool
        Tyres that cannot pull (``tyres.PointContact(lift_off=True)``); adds outputs
        ``airborne[<corner>]``.
    g : float
        Gravitational acceleration [m/s²], > 0 (default standard gravity); it sets the
        static tyre loads.

    Returns
    -------
    Model
        States ``z, z_dot, alpha, alpha_dot`` (``beta, beta_dot`` in roll mode),
        ``zu[<c>], zu_dot[<c>]`` per corner; disturbances ``zr[<c>], zr_dot[<c>]``;
        outputs ``body_acc``, ``pitch_acc`` (``roll_acc``), ``body_pos``, ``pitch``
        (``roll``) and per corner ``susp_defl``, ``tyre_force``, ``damper_force``,
        ``damper_vel``, ``wheel_pos``.

    Examples
    --------
    >>> from suspopt.models import dampers, half_car
    >>> car = half_car(m=1200.0, J=2000.0, m1=40.0, m2=40.0, a=1.2, b=1.5, k1=30e3, k2=25e3,
    ...                k01=200e3, k02=200e3, damper_front=dampers.Linear(c=2500.0),
    ...                damper_rear=dampers.Linear(c=2200.0))
    >>> car.corners, car.params["c1"], car.params["c2"]
    (('front', 'rear'), 2500.0, 2200.0)
    """
    one_of("half_car", "mode", mode, tuple(_MODES))
    corners, rot, rot_out, sign = _MODES[mode]
    comps = per_corner(
        "half_car", "damper", {corners[0]: damper_front, corners[1]: damper_rear}, corners
    )
    bld = ModelBuilder("half_car")
    length = "half-track" if mode == "roll" else "distance of the axle from the centre of gravity"
    m_ = bld.param("m", m, ParamInfo("kg", "sprung (body) mass"))
    J_ = bld.param("J", J, ParamInfo("kg m²", f"{rot_out} inertia of the body"))
    masses = (
        bld.param("m1", m1, ParamInfo("kg", f"{corners[0]} unsprung mass")),
        bld.param("m2", m2, ParamInfo("kg", f"{corners[1]} unsprung mass")),
    )
    a_ = bld.param("a", a, ParamInfo("m", f"{corners[0]} {length}"))
    b_ = bld.param("b", b, ParamInfo("m", f"{corners[1]} {length}"))
    springs = (
        bld.param("k1", k1, ParamInfo("N/m", f"{corners[0]} suspension stiffness")),
        bld.param("k2", k2, ParamInfo("N/m", f"{corners[1]} suspension stiffness")),
    )
    g_ = bld.param("g", g, GRAVITY)
    z, vz = bld.state("z"), bld.state("z_dot")
    th, vth = bld.state(rot), bld.state(f"{rot}_dot")
    arms = (sign * a_, -sign * b_)  # lever arm of each corner: body point = z + arm θ
    statics = (m_ * g_ * b_ / (a_ + b_) + masses[0] * g_, m_ * g_ * a_ / (a_ + b_) + masses[1] * g_)
    wheels, atts = [], []
    for i, c in enumerate(corners):
        zu, vu = bld.state(f"zu[{c}]"), bld.state(f"zu_dot[{c}]")
        zr, vr = bld.disturbance(f"zr[{c}]"), bld.disturbance(f"zr_dot[{c}]")
        defl, vel = z + arms[i] * th - zu, vz + arms[i] * vth - vu
        d = bld.damper(comps[c], defl, vel, namer(c, {"c": f"c{i + 1}"}), corner=c)
        tyre = PointContact(kt=(k01, k02)[i], ct=(c01, c02)[i], lift_off=lift_off)
        bld.static(f"tyre_force[{c}]", statics[i])
        t = bld.attach(
            tyre,
            zu - zr,
            vu - vr,
            {"kt": f"k0{i + 1}", "ct": f"c0{i + 1}"}.get,
            corner=c,
            preload=statics[i],
        )
        bld.corner(
            c,
            spring=f"k{i + 1}",
            tyre=f"k0{i + 1}",
            unsprung_mass=masses[i],
            static_load=f"tyre_force[{c}]",
        )
        wheels.append((zu, vu, defl, vel))
        atts.append((d, t))
    if mode == "roll":  # left and right on two tracks a + b apart
        bld.wheels(corners, (0.0, 0.0), (0, 1), a_ + b_)
    else:
        bld.wheels(corners, (0.0, a_ + b_))

    def dynamics(smooth: bool):
        force, moment = 0, 0
        rhs_w, outs_c = [], {}
        for i, c in enumerate(corners):
            zu, vu, defl, vel = wheels[i]
            d, t = atts[i]
            Fd = d.force_smooth if (smooth and d.force_smooth is not None) else d.force
            F = -springs[i] * defl + Fd  # on the body, upwards
            force += F
            moment += arms[i] * F
            acc_u = (t.force - F) / masses[i]
            rhs_w += [vu, acc_u]
            outs_c.update(
                {
                    f"susp_defl[{c}]": defl,
                    f"tyre_force[{c}]": t.force,
                    f"damper_force[{c}]": Fd,
                    f"damper_vel[{c}]": vel,
                    f"wheel_pos[{c}]": zu,
                }
            )
        acc, acc_th = force / m_, moment / J_
        outs = {"body_acc": acc, f"{rot_out}_acc": acc_th, "body_pos": z, rot_out: th}
        return [vz, acc, vth, acc_th, *rhs_w], {**outs, **outs_c}

    return bld.build(dynamics, corners=corners)

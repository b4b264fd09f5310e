"""Full car, 7DOF: heave, pitch and roll of the body and the wheels (eq. 2.10-2.30).

The generalised co-ordinates q and the vertical displacements z of the eight suspension
and wheel points are related by the geometry matrix P, z = P q (eq. 2.14-2.15). With the
forces f on those eight points (suspension springs and dampers, tyres, anti-roll bars),
Lagrange's equations give M q'' = Pᵀ f (eq. 2.29), which is eq. 2.30 once the forces of
linear springs and dampers are written out as -Pᵀ K P q - Pᵀ C P q' - Pᵀ K0 z0 ...;
here the damper forces come from any damper component at each corner.

References
----------
Reference chapter "Dampers and Vehicle Modelling", §2.5.3, eq. 2.10-2.30, Fig. 2.17
(Sireteanu et al., 1981).
"""

from __future__ import annotations

from collections.abc import Mapping

import casadi as ca

from .._validation import one_of
from ._corners import axle_namer, per_corner
from .builder import ModelBuilder
from .component import Component
from .core import Model, ParamInfo
from .quarter_car import GRAVITY, G
from .tyres import PointContact

__all__ = ["full_car", "AXLES", "CORNERS"]

CORNERS = ("FL", "FR", "RL", "RR")
#: The corners of each axle (axle parameters ``k1``, ``c1`` ... are the front's).
AXLES = {"front": ("FL", "FR"), "rear": ("RL", "RR")}
_AXLE_OF = {c: (name, corners) for name, corners in AXLES.items() for c in corners}


def full_car(
    m: float,
    m1: float,
    m2: float,
    J_alpha: float,
    J_beta: float,
    a: float,
    b: float,
    d1: float,
    d2: float,
    k1: float,
    k2: float,
    k01: float,
    k02: float,
    dampers: Component | Mapping[str, Component],
    *,
    rear: str = "rigid",
    J_beta2: float | None = None,
    E: float | None = None,
    c01: float = 0.0,
    c02: float = 0.0,
    k_arb1: float = 0.0,
    k_arb2: float = 0.0,
    lift_off: bool = False,
    g: float = G,
) -> Model:
    """Full car: body heave, pitch and roll on four suspensions (eq. 2.10-2.30).

    ``rear="rigid"`` is the seed's model: independent front wheels and a rigid rear axle
    with its own heave z'' and roll β' (q = [z, z5, z6, z'', α, β, β'], eq. 2.13), the
    rear springs and dampers acting between the body at ±d2 and the axle at ±E/2
    (eq. 2.15). ``rear="independent"`` gives four independent wheels
    (q = [z, zFL, zFR, zRL, zRR, α, β]), the modification the seed mentions.

    Angles follow ISO 8855 (x forward, y left, z up), as eq. 2.15 does: pitch α positive
    nose down (front points at z - a α), roll β positive with the left side up (left
    points at z + d β). Corners ``FL, FR, RL, RR`` are rows 1-4 of eq. 2.15. The centre
    of gravity lies on the centre line.

    Parameters
    ----------
    m : float
        Sprung (body) mass [kg], > 0.
    m1 : float
        Unsprung mass of each front wheel [kg], > 0.
    m2 : float
        Rigid rear: mass of the rear axle with its wheels; independent rear: unsprung mass
        of each rear wheel [kg], > 0.
    J_alpha, J_beta : float
        Pitch and roll inertias of the body [kg m²], > 0.
    a, b : float
        Distances of the front and rear axles from the centre of gravity [m], > 0.
    d1, d2 : float
        Front and rear half-tracks of the suspension points on the body (the seed's d' and
        d'') [m], > 0.
    k1, k2 : float
        Front and rear suspension stiffness per corner [N/m], > 0.
    k01, k02 : float
        Front and rear tyre stiffness [N/m], > 0.
    dampers : Component or dict
        One damper component for all corners, or a dict by corner (``FL, FR, RL, RR``).
        When both corners of an axle have equal components they share parameters:
        ``dampers.Linear(c)`` becomes ``c1`` (front) / ``c2`` (rear), another law's
        parameter ``p`` becomes ``p[front]`` / ``p[rear]``; otherwise each corner has its
        own (``c[FL]``, ``p[FL]``).
    rear : {"rigid", "independent"}
        Rear suspension layout.
    J_beta2 : float, optional
        Roll inertia of the rigid rear axle [kg m²], > 0; required for ``rear="rigid"``.
    E : float, optional
        Distance between the rear wheels (of the rigid axle) [m], > 0; required for
        ``rear="rigid"``.
    c01, c02 : float
        Front and rear tyre damping [N s/m], >= 0 (default 0).
    k_arb1, k_arb2 : float
        Torsional stiffness of the front and rear anti-roll bars [N m/rad], >= 0
        (default 0: none). The bar twists by (x_left - x_right) / (2 d) for the axle's
        suspension deflections x and half-track d.
    lift_off : bool
        Tyres that cannot pull (adds ``airborne[<corner>]`` outputs).
    g : float
        Gravitational acceleration [m/s²], > 0 (default standard gravity).

    Returns
    -------
    Model
        States ``z, z_dot, alpha, alpha_dot, beta, beta_dot``, ``zu[FL], zu_dot[FL]``,
        ``zu[FR], zu_dot[FR]``, then ``z_axle, z_axle_dot, beta_axle, beta_axle_dot``
        (rigid) or ``zu[RL], zu_dot[RL], zu[RR], zu_dot[RR]`` (independent);
        disturbances ``zr[<c>], zr_dot[<c>]``; outputs ``body_acc``, ``pitch_acc``,
        ``roll_acc``, ``body_pos``, ``pitch``, ``roll`` and per corner ``susp_defl``,
        ``tyre_force``, ``damper_force``, ``damper_vel``, ``wheel_pos``.

    Examples
    --------
    >>> from suspopt.models import dampers, full_car
    >>> car = full_car(m=1200.0, m1=40.0, m2=80.0, J_alpha=2000.0, J_beta=500.0, a=1.2,
    ...                b=1.5, d1=0.75, d2=0.75, k1=30e3, k2=25e3, k01=200e3, k02=200e3,
    ...                dampers=dampers.Linear(c=2500.0), J_beta2=50.0, E=1.5)
    >>> car.nx, car.params["c1"], round(sum(car.static_loads().values()) / 9.80665, 6)
    (14, 2500.0, 1360.0)
    """
    one_of("full_car", "rear", rear, ("rigid", "independent"))
    rigid = rear == "rigid"
    if rigid and (J_beta2 is None or E is None):
        raise ValueError(
            "full_car: rear='rigid' needs J_beta2 (roll inertia of the rear axle) [kg m²] and "
            f"E (distance between the rear wheels) [m]; got J_beta2={J_beta2!r}, E={E!r}."
        )
    if not rigid and (J_beta2 is not None or E is not None):
        raise ValueError(
            "full_car: J_beta2 and E describe the rigid rear axle; leave them out for "
            "rear='independent'."
        )
    comps = per_corner("full_car", "dampers", dampers, CORNERS)
    bld = ModelBuilder("full_car")
    P = {}  # name -> symbol
    for name, value, info in [
        ("m", m, ParamInfo("kg", "sprung (body) mass")),
        ("m1", m1, ParamInfo("kg", "unsprung mass of each front wheel")),
        ("m2", m2, ParamInfo("kg", "rear axle mass (rigid) or each rear wheel's")),
        ("J_alpha", J_alpha, ParamInfo("kg m²", "pitch inertia of the body")),
        ("J_beta", J_beta, ParamInfo("kg m²", "roll inertia of the body")),
        ("a", a, ParamInfo("m", "distance of the front axle from the centre of gravity")),
        ("b", b, ParamInfo("m", "distance of the rear axle from the centre of gravity")),
        ("d1", d1, ParamInfo("m", "front half-track (d')")),
        ("d2", d2, ParamInfo("m", "rear half-track of the body's suspension points (d'')")),
        ("k1", k1, ParamInfo("N/m", "front suspension stiffness")),
        ("k2", k2, ParamInfo("N/m", "rear suspension stiffness")),
        ("k_arb1", k_arb1, ParamInfo("N m/rad", "front anti-roll bar stiffness", 0.0, False)),
        ("k_arb2", k_arb2, ParamInfo("N m/rad", "rear anti-roll bar stiffness", 0.0, False)),
        ("g", g, GRAVITY),
    ]:
        P[name] = bld.param(name, value, info)
    if rigid:
        P["J_beta2"] = bld.param(
            "J_beta2", J_beta2, ParamInfo("kg m²", "roll inertia of the rear axle")
        )
        P["E"] = bld.param("E", E, ParamInfo("m", "distance between the rear wheels"))

    # generalised co-ordinates (ISO 8855 signs) and their masses
    z, vz = bld.state("z"), bld.state("z_dot")
    al, val = bld.state("alpha"), bld.state("alpha_dot")
    be, vbe = bld.state("beta"), bld.state("beta_dot")
    q = [(z, vz, P["m"]), (al, val, P["J_alpha"]), (be, vbe, P["J_beta"])]
    wheel = {}
    for c in ("FL", "FR"):
        s = (bld.state(f"zu[{c}]"), bld.state(f"zu_dot[{c}]"))
        q.append((*s, P["m1"]))
        wheel[c] = s
    if rigid:
        za, vza = bld.state("z_axle"), bld.state("z_axle_dot")
        ba, vba = bld.state("beta_axle"), bld.state("beta_axle_dot")
        q += [(za, vza, P["m2"]), (ba, vba, P["J_beta2"])]
        half_E = P["E"] / 2
        wheel["RL"] = (za + half_E * ba, vza + half_E * vba)
        wheel["RR"] = (za - half_E * ba, vza - half_E * vba)
    else:
        for c in ("RL", "RR"):
            s = (bld.state(f"zu[{c}]"), bld.state(f"zu_dot[{c}]"))
            q.append((*s, P["m2"]))
            wheel[c] = s
    lever = {
        "FL": (-P["a"], P["d1"]),
        "FR": (-P["a"], -P["d1"]),
        "RL": (P["b"], P["d2"]),
        "RR": (P["b"], -P["d2"]),
    }  # rows 1-4 of eq. 2.15
    body = {c: (z + x * al + y * be, vz + x * val + y * vbe) for c, (x, y) in lever.items()}
    mg = P["m"] * P["g"]
    wb = P["a"] + P["b"]
    m_rear = P["m2"] / 2 if rigid else P["m2"]
    static = {
        "FL": mg * P["b"] / (2 * wb) + P["m1"] * P["g"],
        "RL": mg * P["a"] / (2 * wb) + m_rear * P["g"],
    }
    static["FR"], static["RR"] = static["FL"], static["RL"]

    atts = {}
    for c in CORNERS:
        axle_name, axle = _AXLE_OF[c]
        i = 1 if axle_name == "front" else 2
        defl, vel = body[c][0] - wheel[c][0], body[c][1] - wheel[c][1]
        d = bld.damper(
            comps[c],
            defl,
            vel,
            axle_namer(comps, c, axle, axle_name, {"c": f"c{i}"}),
            corner=c,
            state_rename=lambda n, c=c: f"{n}[{c}]",
        )
        tyre = PointContact(kt=(k01, k02)[i - 1], ct=(c01, c02)[i - 1], lift_off=lift_off)
        zr, vr = bld.disturbance(f"zr[{c}]"), bld.disturbance(f"zr_dot[{c}]")
        bld.static(f"tyre_force[{c}]", static[c])
        t = bld.attach(
            tyre,
            wheel[c][0] - zr,
            wheel[c][1] - vr,
            {"kt": f"k0{i}", "ct": f"c0{i}"}.get,
            corner=c,
            preload=static[c],
        )
        bld.corner(
            c,
            spring=f"k{i}",
            tyre=f"k0{i}",
            unsprung_mass=P["m1"] if i == 1 else m_rear,
            static_load=f"tyre_force[{c}]",
        )
        atts[c] = (defl, vel, d, t)
    bld.wheels(CORNERS, (0.0, 0.0, wb, wb), (0, 1, 0, 1), 2 * P["d1"])
    springs = {"FL": P["k1"], "FR": P["k1"], "RL": P["k2"], "RR": P["k2"]}
    bars = {"front": (P["k_arb1"], P["d1"], "FL", "FR"), "rear": (P["k_arb2"], P["d2"], "RL", "RR")}
    coords = ca.vertcat(*[s for s, _, _ in q])

    def dynamics(smooth: bool):
        # forces on the eight points of eq. 2.11, upwards: body points, then wheel points
        f_body, f_wheel, outs_c = {}, {}, {}
        for c in CORNERS:
            defl, vel, d, t = atts[c]
            Fd = d.force_smooth if (smooth and d.force_smooth is not None) else d.force
            F = -springs[c] * defl + Fd
            f_body[c], f_wheel[c] = F, t.force - F
            outs_c.update(
                {
                    f"susp_defl[{c}]": defl,
                    f"tyre_force[{c}]": t.force,
                    f"damper_force[{c}]": Fd,
                    f"damper_vel[{c}]": vel,
                    f"wheel_pos[{c}]": wheel[c][0],
                }
            )
        for k_bar, half, left, right in bars.values():
            moment = k_bar * (atts[left][0] - atts[right][0]) / (2 * half)
            f_body[left] -= moment / (2 * half)
            f_body[right] += moment / (2 * half)
            f_wheel[left] += moment / (2 * half)
            f_wheel[right] -= moment / (2 * half)
        # generalised forces g = Pᵀ f (eq. 2.27), as the virtual work of f on dz = P dq
        points = [body[c][0] for c in CORNERS] + [wheel[c][0] for c in CORNERS]
        forces = [f_body[c] for c in CORNERS] + [f_wheel[c] for c in CORNERS]
        Pmat = ca.jacobian(ca.vertcat(*points), coords)
        gen = Pmat.T @ ca.vertcat(*forces)
        rhs, accs = [], []
        for k, (_, v, mass) in enumerate(q):
            acc = gen[k] / mass
            rhs += [v, acc]
            accs.append(acc)
        outs = {
            "body_acc": accs[0],
            "pitch_acc": accs[1],
            "roll_acc": accs[2],
            "body_pos": z,
            "pitch": al,
            "roll": be,
        }
        return rhs, {**outs, **outs_c}

    return bld.build(dynamics, corners=CORNERS)

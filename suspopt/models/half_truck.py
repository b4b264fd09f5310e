"""Half truck: a tractor and a semitrailer joined at the fifth wheel, 7DOF (eq. 2.31-2.32).

Two sprung bodies (tractor, trailer), each in heave and pitch, and three unsprung masses
(front and rear tractor axles, trailer axle) in heave. States are deviations from static
equilibrium (gravity balances the static spring, fifth-wheel and tyre preloads). Every
suspension and the fifth wheel take any damper component.

References
----------
Reference chapter "Dampers and Vehicle Modelling", §2.5.4, eq. 2.31-2.32 and Table 2.1;
Tsampardoukas G, Stammers CW, Guglielmino E (2007), Hybrid balance control of a
magnetorheological truck suspension, Journal of Sound and Vibration.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import casadi as ca

from .._validation import nonnegative, positive
from ._corners import namer, per_corner
from .builder import ModelBuilder
from .component import Attachment, Component
from .core import Model, ParamInfo
from .dampers import Linear
from .quarter_car import GRAVITY, G
from .tyres import PointContact

__all__ = ["half_truck"]

WHERE = "half_truck"
CORNERS = ("front", "rear", "trailer")
FIFTH_WHEEL = "fifth_wheel"
# The seed's names of a linear damper's coefficient and of the tyre parameters, per corner.
_SEED_C = {"front": "cf", "rear": "cr", "trailer": "ct", FIFTH_WHEEL: "c5"}
_SEED_KT = {"front": "ktf", "rear": "ktr", "trailer": "ktt"}
_SEED_CT = {"front": "ctf", "rear": "ctr", "trailer": "ctt"}


def _force(att: Attachment, smooth: bool) -> ca.SX:
    return att.force_smooth if (smooth and att.force_smooth is not None) else att.force


def _damper_namer(where: str):
    """Name a damper's parameters: ``c`` as the seed's (``cf``...), others ``p[<where>]``."""
    return namer(where, {"c": _SEED_C[where]})


def half_truck(
    mc: float,
    Jc: float,
    mt: float,
    Jt: float,
    mu1: float,
    mu2: float,
    mu3: float,
    kf: float,
    kr: float,
    kt: float,
    k5: float,
    ktf: float,
    ktr: float,
    ktt: float,
    l1: float,
    l2: float,
    l4: float,
    l5: float,
    l6: float,
    dampers: Component | Mapping[str, Component],
    *,
    fifth_wheel_damper: Component | None = None,
    c5: float = 0.0,
    ctf: float = 0.0,
    ctr: float = 0.0,
    ctt: float = 0.0,
    lift_off: bool = False,
    g: float = G,
) -> Model:
    """Half truck, 7DOF: tractor and semitrailer in heave and pitch, three axles (eq. 2.31).

    Positions along each body are measured from its centre of gravity, positive towards
    the rear; a point at s on a body moves by x + s θ (θ > 0 lifts the rear: nose down,
    ISO 8855, as in ``half_car``). The tractor
    carries its front axle at -l1, its rear axle at +l2 and the fifth wheel at +l4; the
    trailer carries the fifth wheel at -l5 and its axle at +l6. With F the force each
    element exerts on the body (suspension spring ``F_s = -k defl``, damper component
    ``F_d``, fifth wheel ``F_5 = F_s6 + F_d6`` on the trailer)::

        mc xc''  = F_sf + F_df + F_sr + F_dr - F_5
        Jc θc''  = -l1 (F_sf + F_df) + l2 (F_sr + F_dr) - l4 F_5
        mt xt''  = F_st + F_dt + F_5
        Jt θt''  = l6 (F_st + F_dt) - l5 F_5
        mu1 xwf'' = F_tf - F_sf - F_df      (and likewise rear with mu2, trailer with mu3)

    with F_sf = kf (xwf - xc + l1 θc), F_sr = kr (xwr - xc - l2 θc),
    F_st = kt (xwt - xt - l6 θt), F_s6 = k5 (xc + l4 θc - xt + l5 θt) and the tyre forces
    F_tX = ktX (zX - xwX) + ctX (zX' - xwX').

    Notes on the seed's equations, and how they are resolved here:

    * **The fifth-wheel lever l4.** Eq. 2.32 writes the fifth-wheel deflection with l2,
      F_s6 = k5 (xc + l2 θc - xt + l5 θt) (and F_d6 likewise), while eq. 2.31 applies its
      moment on the tractor with l4. A force acting at l4 but deflecting with the motion
      of l2 makes the stiffness (and damping) matrix unsymmetric unless l4 = l2: the
      model would not derive from a potential energy. Here the fifth wheel sits at l4 in
      both the deflection and the moment; with l4 = l2 this is the seed literally.
    * **The rear and trailer damper forces.** The tractor and trailer equations of
      eq. 2.31 carry the controlled forces F_c_rear and F_c_trailer, the wheel equations
      F_dr and F_dt (F_dr never appears in the tractor equations). They are one force
      each: the rear (trailer) damper component's force acts on the body, and its
      reaction on the wheel. With ``dampers.Linear`` they equal the seed's
      F_dr = cr (xwr' - xc' - l2 θc') and F_dt; any other component (semi-active,
      asymmetric, ...) may take their place, and the front damper F_df likewise.
    * **The sign of l6.** The trailer axle is behind the trailer's centre of gravity:
      F_st = kt (xwt - xt - l6 θt), the moment +l6 F_st and the seed's
      ``trailer_relative_velocity = xt' + l6 θt' - xwt'`` all place it at +l6, and so
      does this model (``damper_vel[trailer]`` is that relative velocity).

    Parameters
    ----------
    mc : float
        Tractor sprung mass [kg], > 0.
    Jc : float
        Tractor pitch moment of inertia about its centre of gravity [kg m²], > 0.
    mt : float
        Trailer sprung mass [kg], > 0.
    Jt : float
        Trailer pitch moment of inertia about its centre of gravity [kg m²], > 0.
    mu1 : float
        Unsprung mass of the front tractor axle [kg], > 0.
    mu2 : float
        Unsprung mass of the rear tractor axle [kg], > 0.
    mu3 : float
        Unsprung mass of the trailer axle [kg], > 0.
    kf : float
        Front tractor suspension spring stiffness [N/m], > 0.
    kr : float
        Rear tractor suspension spring stiffness [N/m], > 0.
    kt : float
        Trailer suspension spring stiffness [N/m], > 0 (the seed's k_t: a suspension
        spring, not a tyre; the tyres are ``ktf, ktr, ktt``).
    k5 : float
        Fifth-wheel vertical stiffness [N/m], > 0.
    ktf : float
        Front tractor tyre vertical stiffness [N/m], > 0.
    ktr : float
        Rear tractor tyre vertical stiffness [N/m], > 0.
    ktt : float
        Trailer tyre vertical stiffness [N/m], > 0.
    l1 : float
        Distance from the tractor's centre of gravity forward to its front axle [m], > 0.
    l2 : float
        Distance from the tractor's centre of gravity back to its rear axle [m], > 0.
    l4 : float
        Distance from the tractor's centre of gravity back to the fifth wheel [m]
        (same sense as l2; negative when the fifth wheel is ahead of the centre of
        gravity); -l1 < l4 <= l2: the fifth wheel sits on the tractor between its axles.
    l5 : float
        Distance from the trailer's centre of gravity forward to the fifth wheel [m], > 0.
    l6 : float
        Distance from the trailer's centre of gravity back to the trailer axle [m], > 0.
    dampers : Component or dict of Component
        One damper component for all three suspensions, or a dict with exactly the keys
        ``"front"``, ``"rear"``, ``"trailer"``. A damper's coefficient ``c``
        (``dampers.Linear``, ``dampers.Maxwell``) becomes parameter ``cf``, ``cr`` or
        ``ct`` (the seed's names, [N s/m]); any other parameter or state ``p`` becomes
        ``p[front]`` (``c_bump[rear]``,
        ``s_damper[trailer]``...). The rear and trailer components are the seed's
        controlled forces F_c_rear and F_c_trailer.
    fifth_wheel_damper : Component, optional
        The damper in parallel with k5 at the fifth wheel (default ``dampers.Linear(c5)``).
        A damper's coefficient ``c`` becomes parameter ``c5``; any other parameter
        ``p`` becomes ``p[fifth_wheel]``. Its ``defl`` is the trailer's fifth-wheel point
        minus the tractor's and its force acts on the trailer.
    c5 : float
        Fifth-wheel damping coefficient [N s/m], >= 0 (default 0), used when
        ``fifth_wheel_damper`` is not given.
    ctf, ctr, ctt : float
        Tyre damping coefficients, front, rear and trailer [N s/m], >= 0 (default 0, as
        in the seed; the c_t of eq. 2.7b).
    lift_off : bool
        Whether the tyres can leave the road (``tyres.PointContact(lift_off=True)``: each
        total tyre force stays >= 0 and outputs ``airborne[front]``, ``airborne[rear]``,
        ``airborne[trailer]`` are added). Default False: linear tyres that may pull.
        The fifth wheel is a coupling and always linear.
    g : float
        Gravitational acceleration [m/s²], > 0 (default 9.80665, standard gravity); it sets
        the static loads (:meth:`Model.static_loads`, lift-off).

    Returns
    -------
    Model
        Named ``"half_truck"``, corners ``front, rear, trailer``.
        States ``xc, xc_dot, theta_c, theta_c_dot, xt, xt_dot, theta_t, theta_t_dot,
        xwf, xwf_dot, xwr, xwr_dot, xwt, xwt_dot`` [m, m/s, rad, rad/s] (plus any
        component states). Disturbances ``zr[front], zr_dot[front], zr[rear],
        zr_dot[rear], zr[trailer], zr_dot[trailer]`` [m, m/s] (road under each wheel;
        the velocities act only through tyre damping). Outputs ``body_acc`` (tractor
        heave) [m/s²], ``pitch_acc`` (tractor) [rad/s²], ``trailer_acc`` [m/s²],
        ``trailer_pitch_acc`` [rad/s²], per corner c ``susp_defl[c]`` [m],
        ``tyre_force[c]`` (dynamic tyre load) [N], ``damper_force[c]`` [N],
        ``damper_vel[c]`` [m/s], then ``fifth_wheel_force`` (dynamic vertical force of
        the fifth wheel on the trailer) [N], ``body_pos`` [m], ``pitch`` [rad],
        ``trailer_pos`` [m], ``trailer_pitch`` [rad], ``wheel_pos[c]`` [m], and the
        components' extra outputs. Parameters: the arguments above by name, ``cf, cr,
        ct, c5`` for linear dampers, and the other components' parameters.

    Raises
    ------
    ValueError
        A parameter outside its range, l4 off the tractor, or a dampers dict without
        exactly the keys front, rear, trailer.
    TypeError
        A damper that is not a component.

    References
    ----------
    Reference chapter "Dampers and Vehicle Modelling", §2.5.4, eq. 2.31-2.32, Table 2.1
    (after Tsampardoukas, Stammers and Guglielmino, J. Sound Vib., 2007).

    Examples
    --------
    >>> from suspopt.models import dampers
    >>> from suspopt.models.half_truck import half_truck
    >>> truck = half_truck(
    ...     mc=4500.0, Jc=15e3, mt=30e3, Jt=4e5, mu1=550.0, mu2=1000.0, mu3=1000.0,
    ...     kf=4e5, kr=1e6, kt=1e6, k5=2e7, ktf=2e6, ktr=4e6, ktt=4e6,
    ...     l1=1.2, l2=2.6, l4=2.4, l5=5.5, l6=4.5,
    ...     dampers={"front": dampers.Linear(c=1e4), "rear": dampers.Linear(c=2e4),
    ...              "trailer": dampers.Linear(c=2e4)},
    ... )
    >>> truck.state_names[:4]
    ('xc', 'xc_dot', 'theta_c', 'theta_c_dot')
    >>> truck.params["cr"], truck.params["c5"]
    (20000.0, 0.0)
    >>> loads = truck.static_loads()
    >>> round(loads["tyre_force[trailer]"])
    171616
    >>> round(sum(loads.values()) / 9.80665)
    37050
    >>> truck.linearize().is_stable()
    True
    """
    b = ModelBuilder(WHERE)
    P = ParamInfo
    mc_ = b.param("mc", mc, P("kg", "tractor sprung mass"))
    Jc_ = b.param("Jc", Jc, P("kg m²", "tractor pitch inertia"))
    mt_ = b.param("mt", mt, P("kg", "trailer sprung mass"))
    Jt_ = b.param("Jt", Jt, P("kg m²", "trailer pitch inertia"))
    mu1_ = b.param("mu1", mu1, P("kg", "front tractor unsprung mass"))
    mu2_ = b.param("mu2", mu2, P("kg", "rear tractor unsprung mass"))
    mu3_ = b.param("mu3", mu3, P("kg", "trailer unsprung mass"))
    kf_ = b.param("kf", kf, P("N/m", "front tractor suspension stiffness"))
    kr_ = b.param("kr", kr, P("N/m", "rear tractor suspension stiffness"))
    kt_ = b.param("kt", kt, P("N/m", "trailer suspension stiffness"))
    k5_ = b.param("k5", k5, P("N/m", "fifth-wheel vertical stiffness"))
    l1_ = b.param("l1", l1, P("m", "tractor CG to front axle (forward)"))
    l2_ = b.param("l2", l2, P("m", "tractor CG to rear axle (rearward)"))
    l4_ = b.param("l4", l4, P("m", "tractor CG to fifth wheel (rearward)", -math.inf))
    l5_ = b.param("l5", l5, P("m", "trailer CG to fifth wheel (forward)"))
    l6_ = b.param("l6", l6, P("m", "trailer CG to trailer axle (rearward)"))
    g_ = b.param("g", g, GRAVITY)
    L1, L2, L4 = float(l1), float(l2), float(l4)  # validated finite reals by now
    if not (-L1 < L4 <= L2):
        raise ValueError(
            f"{WHERE}: l4 must satisfy -l1 < l4 <= l2 (the fifth wheel sits on the tractor "
            f"between its axles) [m]; got l4={L4!r} with l1={L1!r}, l2={L2!r}."
        )
    tyre_k = {
        c: positive(WHERE, _SEED_KT[c], v, unit="N/m")
        for c, v in zip(CORNERS, (ktf, ktr, ktt), strict=True)
    }
    tyre_c = {
        c: nonnegative(WHERE, _SEED_CT[c], v, unit="N s/m")
        for c, v in zip(CORNERS, (ctf, ctr, ctt), strict=True)
    }
    c5 = nonnegative(WHERE, "c5", c5, unit="N s/m")
    if fifth_wheel_damper is None:
        fifth_wheel_damper = Linear(c=c5)
    elif c5 != 0.0:
        raise ValueError(
            f"{WHERE}: give the fifth-wheel damping either as c5 or as fifth_wheel_damper, "
            f"not both; got c5={c5!r} and {fifth_wheel_damper!r}."
        )
    comps = per_corner(WHERE, "dampers", dampers, CORNERS)

    # --- states (about static equilibrium) and road inputs
    xc, vc = b.state("xc"), b.state("xc_dot")
    thc, wc = b.state("theta_c"), b.state("theta_c_dot")
    xt, vt = b.state("xt"), b.state("xt_dot")
    tht, wt = b.state("theta_t"), b.state("theta_t_dot")
    wheel = {}
    for c, nm in zip(CORNERS, ("xwf", "xwr", "xwt"), strict=True):
        wheel[c] = (b.state(nm), b.state(f"{nm}_dot"))
    road = {c: (b.disturbance(f"zr[{c}]"), b.disturbance(f"zr_dot[{c}]")) for c in CORNERS}

    # --- kinematics: body points above each wheel and at the fifth wheel
    body_point = {
        "front": (xc - l1_ * thc, vc - l1_ * wc),
        "rear": (xc + l2_ * thc, vc + l2_ * wc),
        "trailer": (xt + l6_ * tht, vt + l6_ * wt),
    }
    defl = {c: body_point[c][0] - wheel[c][0] for c in CORNERS}
    vel = {c: body_point[c][1] - wheel[c][1] for c in CORNERS}
    spring = {"front": kf_, "rear": kr_, "trailer": kt_}
    # fifth wheel: trailer point (upper, force on it) minus tractor point, both at l4 / -l5
    defl5 = (xt - l5_ * tht) - (xc + l4_ * thc)
    vel5 = (vt - l5_ * wt) - (vc + l4_ * wc)

    # --- static loads (moments about each body's CG) = tyre preloads
    F5_static = mt_ * g_ * l6_ / (l5_ + l6_)  # fifth-wheel load on the trailer
    static = {
        "front": (mc_ * g_ * l2_ + F5_static * (l2_ - l4_)) / (l1_ + l2_) + mu1_ * g_,
        "rear": (mc_ * g_ * l1_ + F5_static * (l1_ + l4_)) / (l1_ + l2_) + mu2_ * g_,
        "trailer": mt_ * g_ * l5_ / (l5_ + l6_) + mu3_ * g_,
    }
    for c in CORNERS:
        b.static(f"tyre_force[{c}]", static[c])

    # --- components
    damp = {c: b.damper(comps[c], defl[c], vel[c], _damper_namer(c), corner=c) for c in CORNERS}
    damp5 = b.damper(
        fifth_wheel_damper,
        defl5,
        vel5,
        _damper_namer(FIFTH_WHEEL),
        corner=FIFTH_WHEEL,
    )
    tyre = {}
    for c in CORNERS:
        xw, vw = wheel[c]
        zr, vr = road[c]
        comp = PointContact(kt=tyre_k[c], ct=tyre_c[c], lift_off=lift_off)
        rename = namer(c, {"kt": _SEED_KT[c], "ct": _SEED_CT[c]})
        tyre[c] = b.attach(comp, xw - zr, vw - vr, rename, corner=c, preload=static[c])
    mu = {"front": mu1_, "rear": mu2_, "trailer": mu3_}
    for c in CORNERS:
        b.corner(
            c,
            spring={"front": "kf", "rear": "kr", "trailer": "kt"}[c],
            tyre=_SEED_KT[c],
            unsprung_mass=mu[c],
            static_load=f"tyre_force[{c}]",
        )
    b.wheels(CORNERS, (0.0, l1_ + l2_, l1_ + l4_ + l5_ + l6_))

    def dynamics(smooth: bool):
        Fd = {c: _force(damp[c], smooth) for c in CORNERS}
        Fsusp = {c: -spring[c] * defl[c] + Fd[c] for c in CORNERS}  # on the body
        F5 = -k5_ * defl5 + _force(damp5, smooth)  # on the trailer (reaction on the tractor)
        Ft = {c: tyre[c].force for c in CORNERS}
        acc_c = (Fsusp["front"] + Fsusp["rear"] - F5) / mc_
        alpha_c = (-l1_ * Fsusp["front"] + l2_ * Fsusp["rear"] - l4_ * F5) / Jc_
        acc_t = (Fsusp["trailer"] + F5) / mt_
        alpha_t = (l6_ * Fsusp["trailer"] - l5_ * F5) / Jt_
        acc_w = {c: (Ft[c] - Fsusp[c]) / mu[c] for c in CORNERS}
        rhs = [vc, acc_c, wc, alpha_c, vt, acc_t, wt, alpha_t]
        for c in CORNERS:
            rhs += [wheel[c][1], acc_w[c]]
        outs = {
            "body_acc": acc_c,
            "pitch_acc": alpha_c,
            "trailer_acc": acc_t,
            "trailer_pitch_acc": alpha_t,
        }
        for name, val in (
            ("susp_defl", defl),
            ("tyre_force", Ft),
            ("damper_force", Fd),
            ("damper_vel", vel),
        ):
            outs.update({f"{name}[{c}]": val[c] for c in CORNERS})
        outs.update(
            {
                "fifth_wheel_force": F5,
                "body_pos": xc,
                "pitch": thc,
                "trailer_pos": xt,
                "trailer_pitch": tht,
            }
        )
        outs.update({f"wheel_pos[{c}]": wheel[c][0] for c in CORNERS})
        return rhs, outs

    return b.build(dynamics, corners=CORNERS)

"""Single-corner builders: the 1DOF model and the quarter car (eq. 2.7-2.8).

States are deviations from static equilibrium (gravity balances the static spring and
tyre preloads). Both builders accept any damper component.

References
----------
Reference chapter "Dampers and Vehicle Modelling", §2.5 (1DOF model) and §2.5.1,
eq. 2.7a-b and 2.8a-b (quarter car, with x = x1 - x2 and 2ξω1 the damping coefficient).
"""

from __future__ import annotations

import casadi as ca

from .._validation import one_of
from .builder import ModelBuilder
from .component import Component
from .core import Model, ParamInfo
from .tyres import PointContact

__all__ = ["quarter_car", "single_dof"]

G = 9.80665  # m/s², standard gravity (ISO 80000-3)
GRAVITY = ParamInfo("m/s²", "gravitational acceleration")


def _exact_or_smooth(att, smooth: bool) -> ca.SX:
    return att.force_smooth if (smooth and att.force_smooth is not None) else att.force


def quarter_car(
    ms: float,
    mu: float,
    ks: float,
    kt: float,
    damper: Component,
    ct: float = 0.0,
    *,
    lift_off: bool = False,
    g: float = G,
) -> Model:
    """Quarter car, 2DOF: sprung mass on a spring and damper, wheel on a tyre (eq. 2.7).

    ms zs'' = -ks x + Fd,  mu zu'' = ks x - Fd + kt (zr - zu) + ct (zr' - zu'),
    with x = zs - zu the suspension deflection and Fd the damper force on the body
    (``-cs x'`` for a linear damper: the seed's 2ξω1 is ``cs``).

    Parameters
    ----------
    ms : float
        Sprung (body) mass of the corner [kg], > 0 (the seed's m1).
    mu : float
        Unsprung (wheel) mass [kg], > 0 (the seed's m2).
    ks : float
        Suspension spring stiffness [N/m], > 0.
    kt : float
        Tyre vertical stiffness [N/m], > 0.
    damper : Component
        Any damper component; ``dampers.Linear(c)`` becomes parameter ``cs``; other laws
        keep their own parameter names (``c_bump``, ``F0``...).
    ct : float
        Tyre damping coefficient [N s/m], >= 0 (default 0).
    lift_off : bool
        Whether the tyre can leave the road (``tyres.PointContact(lift_off=True)``: the
        total tyre force stays >= 0 and an output ``airborne`` is added). Default False:
        a linear tyre that may pull.
    g : float
        Gravitational acceleration [m/s²], > 0 (default 9.80665, standard gravity); it sets
        the static tyre load (ms + mu) g (:meth:`Model.static_loads`, lift-off).

    Returns
    -------
    Model
        States ``zs, zs_dot, zu, zu_dot`` [m, m/s] (plus any damper states);
        disturbances ``zr, zr_dot`` [m, m/s]; outputs ``body_acc`` [m/s²],
        ``susp_defl`` [m], ``tyre_force`` [N], ``damper_force`` [N], ``damper_vel`` [m/s],
        ``body_pos`` [m], ``body_vel`` [m/s], ``wheel_pos`` [m], ``wheel_acc`` [m/s²];
        parameters ``ms, mu, ks, kt, ct, g`` and the damper's.

    Examples
    --------
    >>> from suspopt.models import quarter_car, dampers
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    >>> car.state_names
    ('zs', 'zs_dot', 'zu', 'zu_dot')
    >>> sorted(car.params)
    ['cs', 'ct', 'g', 'ks', 'kt', 'ms', 'mu']
    >>> round(car.static_loads()["tyre_force"], 1)
    2794.9
    """
    b = ModelBuilder("quarter_car")
    ms_ = b.param("ms", ms, ParamInfo("kg", "sprung (body) mass of the corner"))
    mu_ = b.param("mu", mu, ParamInfo("kg", "unsprung (wheel) mass"))
    ks_ = b.param("ks", ks, ParamInfo("N/m", "suspension spring stiffness"))
    zs, vs = b.state("zs"), b.state("zs_dot")
    zu, vu = b.state("zu"), b.state("zu_dot")
    zr, vr = b.disturbance("zr"), b.disturbance("zr_dot")
    defl, vel = zs - zu, vs - vu
    g_ = b.param("g", g, GRAVITY)
    d = b.damper(damper, defl, vel, lambda n: {"c": "cs"}.get(n, n))
    static = (ms_ + mu_) * g_
    b.static("tyre_force", static)
    tyre = PointContact(kt=kt, ct=ct, lift_off=lift_off)
    t = b.attach(tyre, zu - zr, vu - vr, lambda n: n, preload=static)
    b.wheels((None,), (0.0,))
    b.corner(None, spring="ks", tyre="kt", unsprung_mass=mu_, static_load="tyre_force")

    def dynamics(smooth: bool):
        Fd = _exact_or_smooth(d, smooth)
        Fs = -ks_ * defl
        Ft = t.force
        acc_s = (Fs + Fd) / ms_
        acc_u = (Ft - Fs - Fd) / mu_
        outs = {
            "body_acc": acc_s,
            "susp_defl": defl,
            "tyre_force": Ft,
            "damper_force": Fd,
            "damper_vel": vel,
            "body_pos": zs,
            "body_vel": vs,
            "wheel_pos": zu,
            "wheel_acc": acc_u,
        }
        return [vs, acc_s, vu, acc_u], outs

    return b.build(dynamics)


def single_dof(m: float, k: float, damper: Component, *, excitation: str = "base") -> Model:
    """One-degree-of-freedom model: a mass on a spring and a damper (seed §2.5).

    Base excitation: m z'' = -k (z - zr) + Fd; force excitation: m z'' = -k z + Fd + force.

    Parameters
    ----------
    m : float
        Suspended mass [kg], > 0.
    k : float
        Spring stiffness [N/m], > 0.
    damper : Component
        Any damper component (``dampers.Linear(c)`` keeps parameter name ``c``).
    excitation : {"base", "force"}
        ``"base"``: disturbances ``zr, zr_dot`` [m, m/s] move the base;
        ``"force"``: one disturbance ``force`` [N] acts on the mass, the base is fixed.

    Returns
    -------
    Model
        States ``z, z_dot``; outputs ``body_acc, susp_defl, damper_force, damper_vel,
        body_pos, body_vel``.

    Examples
    --------
    >>> from suspopt.models import single_dof, dampers
    >>> single_dof(m=100.0, k=1e4, damper=dampers.Linear(c=200.0)).disturbance_names
    ('zr', 'zr_dot')
    """
    one_of("single_dof", "excitation", excitation, ("base", "force"))
    b = ModelBuilder("single_dof")
    m_ = b.param("m", m, ParamInfo("kg", "suspended mass"))
    k_ = b.param("k", k, ParamInfo("N/m", "spring stiffness"))
    z, v = b.state("z"), b.state("z_dot")
    if excitation == "base":
        zr, vr = b.disturbance("zr"), b.disturbance("zr_dot")
        defl, vel, f_ext = z - zr, v - vr, 0
        b.wheels((None,), (0.0,))
    else:
        f_ext = b.disturbance("force")
        defl, vel = z, v
    d = b.damper(damper, defl, vel, lambda n: n)

    def dynamics(smooth: bool):
        Fd = _exact_or_smooth(d, smooth)
        acc = (-k_ * defl + Fd + f_ext) / m_
        outs = {
            "body_acc": acc,
            "susp_defl": defl,
            "damper_force": Fd,
            "damper_vel": vel,
            "body_pos": z,
            "body_vel": v,
        }
        return [v, acc], outs

    return b.build(dynamics)

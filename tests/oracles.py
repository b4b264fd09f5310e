"""Independent numpy constructions of the seed's equations (not using suspopt)."""

import numpy as np


def quarter_car_matrices(ms, mu, ks, cs, kt, ct=0.0):
    """Eq. 2.7 in first-order form, states [x1, x1', x2, x2'], inputs [z0, z0'].

    m1 x1'' = -cs (x1' - x2') - ks (x1 - x2)
    m2 x2'' =  cs (x1' - x2') + ks (x1 - x2) - kt (x2 - z0) - ct (x2' - z0')
    """
    A = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-ks / ms, -cs / ms, ks / ms, cs / ms],
            [0.0, 0.0, 0.0, 1.0],
            [ks / mu, cs / mu, -(ks + kt) / mu, -(cs + ct) / mu],
        ]
    )
    B = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [kt / mu, ct / mu]])
    return A, B


def quarter_car_tf(f_hz, ms, mu, ks, cs, kt, ct=0.0, damper_impedance=None):
    """Closed-form 2DOF transfer functions per unit road displacement z0 (z0' = s z0).

    ``damper_impedance(s)``, when given, replaces the viscous term cs s (the force per
    unit suspension deflection of the damper element).
    """
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    zd = cs * s if damper_impedance is None else damper_impedance(s)
    delta = (ms * s**2 + zd + ks) * (mu * s**2 + zd + ct * s + ks + kt) - (zd + ks) ** 2
    zs = (zd + ks) * (ct * s + kt) / delta
    zu = (ms * s**2 + zd + ks) * (ct * s + kt) / delta
    out = {
        "body_pos": zs,
        "wheel_pos": zu,
        "body_acc": s**2 * zs,
        "susp_defl": zs - zu,
        "damper_vel": s * (zs - zu),
        "damper_force": -zd * (zs - zu),
        "tyre_force": (kt + ct * s) * (1.0 - zu),
    }
    return out

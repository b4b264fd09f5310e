"""Commands to damper inputs (suspopt.control.commands) for every shipped damper.

Three independent views must agree: the numeric conversion the loop uses, the symbolic
one the nonlinear MPC plans with (evaluated inside the model, the band from the model's
own outputs), and closed forms written here (numpy; the curves by numpy.interp of the
tables). The input produced gives a force inside the damper's band, and the requested
force itself when the request is admissible and the damper's inverse is exact.
"""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspopt.control import Plant
from suspopt.control.commands import V_EPS, CommandMap, request, symbolic_input
from suspopt.models import quarter_car
from suspopt.models.dampers import MRDamper
from suspopt.models.semiactive import SemiActive

QC = {"ms": 250.0, "mu": 35.0, "ks": 16e3, "kt": 160e3}
C_MIN, C_MAX = 300.0, 4000.0
V_PTS = np.array([-1.0, -0.1, 0.0, 0.1, 1.0])
SOFT = (V_PTS, np.array([-300.0, -60.0, 0.0, 100.0, 500.0]))
HARD = (V_PTS, np.array([-2500.0, -400.0, 0.0, 600.0, 3500.0]))
DAMPERS = {
    "band-coefficient": SemiActive(c_min=C_MIN, c_max=C_MAX),
    "band-force": SemiActive(c_min=C_MIN, c_max=C_MAX, command="force"),
    "curves-level": SemiActive.from_curves(SOFT, HARD),
    "curves-force": SemiActive.from_curves(SOFT, HARD, command="force"),
    "mr": MRDamper(),
}
CARS = {k: quarter_car(**QC, damper=d) for k, d in DAMPERS.items()}


def f_table(table, v):
    x, f = table
    s0, s1 = (f[1] - f[0]) / (x[1] - x[0]), (f[-1] - f[-2]) / (x[-1] - x[-2])
    if v < x[0]:
        return f[0] + s0 * (v - x[0])
    if v > x[-1]:
        return f[-1] + s1 * (v - x[-1])
    return float(np.interp(v, x, f))


def state(car, v, z=0.0, y=0.0):
    """A state where the damper moves at v (body at rest, wheel at -v); MR: z, y."""
    x = np.zeros(car.nx)
    x[car.state_names.index("zu_dot")] = -v
    if "z_mr" in car.state_names:
        x[car.state_names.index("z_mr")] = z
        x[car.state_names.index("y_mr")] = y
    return x


def outputs(car, x, u):
    y = np.asarray(car.out(x, [u], np.zeros(car.nw), car.param_values())).ravel()
    return dict(zip(car.output_names, y, strict=True))


def closed_form(name, kind, cmd, v, soft, hard):
    """The input each damper should get, written out (independent of the library)."""
    lam = min(max(cmd, 0.0), 1.0)
    F = {"force": cmd, "coefficient": -cmd * v, "level": soft + lam * (hard - soft)}[kind]
    pos = min(max((F - soft) / (hard - soft), 0.0), 1.0) if abs(hard - soft) > 1e-9 else 0.0
    if name == "band-coefficient":
        return {
            "coefficient": cmd,
            "level": C_MIN + lam * (C_MAX - C_MIN),
            "force": -cmd * v / max(v * v, V_EPS**2),
        }[kind]
    if name in ("band-force", "curves-force"):
        return F
    if name == "curves-level":
        return lam if kind == "level" else pos
    return 2.25 * (lam if kind == "level" else pos)  # MR: a voltage in [0, v_max]


KIND_RANGE = {"coefficient": (0.0, 5000.0), "force": (-3000.0, 3000.0), "level": (-0.2, 1.2)}


@settings(max_examples=60, deadline=None)
@given(
    name=st.sampled_from(sorted(DAMPERS)),
    kind=st.sampled_from(sorted(KIND_RANGE)),
    v=st.floats(-1.5, 1.5) | st.floats(-2e-4, 2e-4),
    frac=st.floats(0.0, 1.0),
    z=st.floats(-5e-3, 5e-3),
)
def test_numeric_symbolic_and_closed_form_agree_and_stay_in_the_band(name, kind, v, frac, z):
    car = CARS[name]
    (ch,) = car.channels
    lo, hi = KIND_RANGE[kind]
    cmd = lo + frac * (hi - lo)
    x = state(car, v, z=z, y=0.5 * z)
    y0 = outputs(car, x, 0.0)
    soft, hard = y0[ch.soft], y0[ch.hard]
    if name.startswith("curves"):  # the band is the tables' (numpy.interp)
        assert soft == pytest.approx(-f_table(SOFT, v), abs=1e-9)
        assert hard == pytest.approx(-f_table(HARD, v), abs=1e-9)
    u_num = CommandMap(car.channels, car.p, car.param_values())(kind, [cmd], [v], [soft], [hard])[0]
    # symbolic, inside the model: velocity and band are the model's expressions of x
    c = ca.SX.sym("c")
    ys = {n: car.y[i] for i, n in enumerate(car.output_names)}
    e = symbolic_input(ch, kind, c, ys[ch.velocity], ys[ch.soft], ys[ch.hard])
    u_sym = float(ca.Function("u", [car.x, c, car.u, car.w, car.p], [e])(
        x, cmd, 0.0, np.zeros(car.nw), car.param_values()
    ))  # fmt: skip
    scale = 1.0 + abs(u_num)
    assert u_num == pytest.approx(u_sym, abs=1e-12 * scale)
    assert u_num == pytest.approx(closed_form(name, kind, cmd, v, soft, hard), abs=1e-9 * scale)
    # the force the input gives lies in the band; the request itself when admissible
    F = outputs(car, x, u_num)[ch.force]
    b_lo, b_hi = min(soft, hard), max(soft, hard)
    assert b_lo - 1e-9 <= F <= b_hi + 1e-9
    req = float(request(kind, cmd, v, soft, hard)) if kind != "force" else cmd
    inside = b_lo + 1e-6 < req < b_hi - 1e-6 and abs(v) > V_EPS
    if inside and name != "mr":  # the MR's force is not linear in the voltage
        assert F == pytest.approx(req, abs=1e-7 * (1.0 + abs(req)))


def test_plant_commands_use_the_declared_inverse_of_each_damper():
    plant = Plant(CARS["band-coefficient"])
    # a level on a coefficient band is its own coefficient, also at rest
    np.testing.assert_allclose(plant.commands("level", [0.5], [0.0], [0.0], [0.0]), [2150.0])
    # a force request at rest is guarded by V_EPS, never a division by zero
    assert np.isfinite(plant.commands("force", [100.0], [0.0], [0.0], [0.0])).all()
    with pytest.raises(ValueError, match="unknown command kind 'torque'"):
        plant.commands("torque", [1.0], [0.0], [0.0], [0.0])

"""The plant seen by controllers: force-input model, derived sensors, road static gain."""

import numpy as np
import pytest

from suspopt.control import Plant
from suspopt.models import dampers, full_car, quarter_car
from suspopt.models.semiactive import SemiActive
from tests.models.test_vehicles import CAR as FULL

MS, MU, KS, KT = 250.0, 35.0, 16e3, 160e3


def qc(**kw):
    return quarter_car(
        ms=MS, mu=MU, ks=KS, kt=KT, damper=SemiActive(c_min=300.0, c_max=4000.0, **kw)
    )


@pytest.mark.parametrize(
    "kw", [{}, {"tau": 0.01}, {"command": "force"}, {"command": "force", "tau": 0.02}]
)
def test_quarter_car_force_model_is_eq_2_7_with_an_ideal_actuator(kw):
    """X = [zs, zs', zu, zu']: ms zs'' = -ks (zs - zu) + F, mu zu'' = ks (zs - zu) - F +
    kt (zr - zu) (eq. 2.7 with the damper replaced by the force F), whatever the command
    and the lag.
    """
    ss = Plant(qc(**kw)).force_model()
    A = np.array(
        [[0, 1, 0, 0], [-KS / MS, 0, KS / MS, 0], [0, 0, 0, 1], [KS / MU, 0, -(KS + KT) / MU, 0]]
    )
    B = np.array([[0, 0, 0], [1 / MS, 0, 0], [0, 0, 0], [-1 / MU, KT / MU, 0]])
    assert ss.state_names == ("zs", "zs_dot", "zu", "zu_dot")
    assert ss.input_names == ("damper_force", "zr", "zr_dot")
    np.testing.assert_allclose(ss.A, A, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(ss.B, B, rtol=1e-12, atol=1e-12)
    i = ss.output_names.index("body_acc")
    np.testing.assert_allclose(ss.C[i], A[1], atol=1e-9)
    assert ss.D[i, 0] == pytest.approx(1 / MS)


def test_full_car_force_columns_follow_the_geometry():
    """A force F at FL acts on the body at (x, y) = (-a, d1) (rows 1 of eq. 2.15):
    z'' = F/m, alpha'' = -a F / J_alpha, beta'' = d1 F / J_beta, and -F on the wheel.
    """
    car = full_car(
        **FULL, m2=40.0, rear="independent", dampers=SemiActive(c_min=300.0, c_max=4000.0)
    )
    ss = Plant(car).force_model()
    col = dict(zip(ss.state_names, ss.B[:, 0], strict=True))
    assert col["z_dot"] == pytest.approx(1 / FULL["m"])
    assert col["alpha_dot"] == pytest.approx(-FULL["a"] / FULL["J_alpha"])
    assert col["beta_dot"] == pytest.approx(FULL["d1"] / FULL["J_beta"])
    assert col["zu_dot[FL]"] == pytest.approx(-1 / FULL["m1"])
    # with the forces held, the dynamics are those of the car without dampers
    bare = full_car(**FULL, m2=40.0, rear="independent", dampers=dampers.Linear(c=0.0))
    np.testing.assert_allclose(ss.A, bare.linearize().A, atol=1e-9)


def test_sensors_are_the_absolute_velocities_and_acceleration():
    car = full_car(
        **FULL, m2=40.0, rear="independent", dampers=SemiActive(c_min=300.0, c_max=4000.0)
    )
    pl = Plant(car)
    rng = np.random.default_rng(3)
    x = rng.standard_normal(car.nx) * 0.1
    u = np.full(car.nu, 1500.0)
    meas = dict(
        zip(
            pl.measurement_names,
            np.array(pl.measure(x, u, np.zeros(car.nw), pl.p)).ravel(),
            strict=True,
        )
    )
    s = dict(zip(car.state_names, x, strict=True))
    a, d1 = FULL["a"], FULL["d1"]
    assert meas["sprung_vel[FL]"] == pytest.approx(
        s["z_dot"] - a * s["alpha_dot"] + d1 * s["beta_dot"]
    )
    assert meas["unsprung_vel[FL]"] == pytest.approx(s["zu_dot[FL]"])
    xdot = np.array(car.ode(x, u, np.zeros(car.nw), pl.p)).ravel()
    d = dict(zip(car.state_names, xdot, strict=True))
    assert meas["sprung_acc[FL]"] == pytest.approx(
        d["z_dot"] - a * d["alpha_dot"] + d1 * d["beta_dot"]
    )


def test_quarter_car_sensors_and_static_gain():
    pl = Plant(qc())
    x = np.array([0.01, 0.3, -0.02, -0.4])
    y = dict(
        zip(
            pl.measurement_names,
            np.array(pl.measure(x, [2000.0], [0.0, 0.0], pl.p)).ravel(),
            strict=True,
        )
    )
    assert y["sprung_vel"] == pytest.approx(0.3) and y["unsprung_vel"] == pytest.approx(-0.4)
    assert y["sprung_acc"] == pytest.approx(y["body_acc"])
    # a constant road level moves body and wheel by the same amount
    np.testing.assert_allclose(pl.road_static_gain().ravel(), [1.0, 0.0, 1.0, 0.0], atol=1e-12)


def test_plant_refuses_passive_models():
    with pytest.raises(ValueError, match="no semi-active damper"):
        Plant(quarter_car(ms=MS, mu=MU, ks=KS, kt=KT, damper=dampers.Linear(c=1.0)))
    with pytest.raises(ValueError, match="c_max"):
        Plant(qc(), params={"c_max": 100.0})


def test_measurement_state_rows_are_the_quarter_car_sensor_rows():
    """Rows of eq. 2.7's signals on (zs, zs', zu, zu'); state-only where no command or road
    enters (the valve lag state counts as a command)."""
    ct = 120.0
    car = quarter_car(
        ms=MS, mu=MU, ks=KS, kt=KT, ct=ct, damper=SemiActive(c_min=300.0, c_max=4000.0, tau=0.01)
    )
    pl = Plant(car)
    J, state_only = pl.measurement_state_rows
    assert J.shape == (len(pl.measurement_names), 4) and state_only.shape == (J.shape[0],)
    rows = dict(zip(pl.measurement_names, J, strict=True))
    only = dict(zip(pl.measurement_names, state_only, strict=True))
    expected = {
        "susp_defl": ([1.0, 0.0, -1.0, 0.0], True),
        "damper_vel": ([0.0, 1.0, 0.0, -1.0], True),
        "body_pos": ([1.0, 0.0, 0.0, 0.0], True),
        "wheel_pos": ([0.0, 0.0, 1.0, 0.0], True),
        "sprung_vel": ([0.0, 1.0, 0.0, 0.0], True),
        "unsprung_vel": ([0.0, 0.0, 0.0, 1.0], True),
        "tyre_force": ([0.0, 0.0, -KT, -ct], False),  # the road enters
    }
    for name, (row, alone) in expected.items():
        np.testing.assert_allclose(rows[name], row, atol=1e-9 * KT, err_msg=name)
        assert only[name] == alone, name
    for name in ("body_acc", "damper_force", "sprung_acc"):  # through the valve state
        assert not only[name], name
    with pytest.raises(ValueError, match="read-only"):
        J[0, 0] = 1.0

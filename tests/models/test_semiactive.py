"""The semi-active damper component: naming in every vehicle, projection, lag, admissibility."""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import suspopt as so
from suspopt.models import dampers, full_car, half_car, quarter_car, single_dof
from suspopt.models.half_truck import half_truck
from suspopt.models.semiactive import (
    SemiActive,
    admissibility_violation,
    band,
    band_distance,
    semi_active_channels,
)
from tests.models.test_half_truck import TRUCK
from tests.models.test_vehicles import CAR as FULL

QC = dict(ms=250.0, mu=35.0, ks=16e3, kt=160e3)
C_MIN, C_MAX = 300.0, 4000.0


def qc(**kw):
    return quarter_car(**QC, damper=SemiActive(c_min=C_MIN, c_max=C_MAX, **kw))


def outputs(model, x, u, w=None):
    w = np.zeros(model.nw) if w is None else w
    y = np.array(model.out(x, u, w, model.param_values())).ravel()
    return dict(zip(model.output_names, y, strict=True))


# --------------------------------------------------------------------------- naming
def test_quarter_car_names():
    m = qc(tau=0.01)
    assert m.input_names == ("u",)
    assert m.state_names[-1] == "c_sa"
    assert {"c_min", "c_max", "tau"} <= set(m.params)
    assert "damper_force_req" in m.output_names
    (ch,) = semi_active_channels(m)
    assert (ch.input, ch.c_min, ch.c_max, ch.tau, ch.lag_state, ch.corner) == (
        "u",
        "c_min",
        "c_max",
        "tau",
        "c_sa",
        None,
    )


def test_full_car_commands_are_per_corner_even_when_an_axle_shares_parameters():
    sa = SemiActive(c_min=C_MIN, c_max=C_MAX, tau=0.01)
    car = full_car(**FULL, m2=80.0, J_beta2=60.0, E=1.5, dampers=sa)
    assert car.input_names == ("u[FL]", "u[FR]", "u[RL]", "u[RR]")
    assert [n for n in car.state_names if n.startswith("c_sa")] == [
        "c_sa[FL]",
        "c_sa[FR]",
        "c_sa[RL]",
        "c_sa[RR]",
    ]
    chans = semi_active_channels(car)
    assert [c.c_min for c in chans] == ["c_min[front]"] * 2 + ["c_min[rear]"] * 2
    assert [c.force for c in chans] == [f"damper_force[{c}]" for c in ("FL", "FR", "RL", "RR")]


def test_full_car_mixed_dampers_by_corner():
    d = {
        "FL": SemiActive(c_min=200.0, c_max=3000.0),
        "FR": SemiActive(c_min=300.0, c_max=4000.0, command="force"),
        "RL": dampers.Linear(c=2000.0),
        "RR": dampers.Linear(c=2000.0),
    }
    car = full_car(**FULL, m2=40.0, dampers=d, rear="independent")
    assert car.input_names == ("u[FL]", "u[FR]")
    chans = semi_active_channels(car)
    assert [(c.c_max, c.command) for c in chans] == [
        ("c_max[FL]", "coefficient"),
        ("c_max[FR]", "force"),
    ]
    assert car.params["c_max[FL]"] == 3000.0 and car.params["c2"] == 2000.0


def test_half_car_and_half_truck_names():
    sa = SemiActive(c_min=C_MIN, c_max=C_MAX)
    hc = half_car(
        m=1200.0,
        J=2000.0,
        m1=40.0,
        m2=40.0,
        a=1.2,
        b=1.5,
        k1=30e3,
        k2=25e3,
        k01=200e3,
        k02=200e3,
        damper_front=sa,
        damper_rear=sa,
    )
    assert hc.input_names == ("u[front]", "u[rear]")
    truck = half_truck(
        **TRUCK,
        dampers={
            "front": dampers.Linear(c=1e4),
            "rear": SemiActive(c_min=5e3, c_max=5e4),
            "trailer": SemiActive(c_min=5e3, c_max=5e4),
        },
    )
    assert truck.input_names == ("u[rear]", "u[trailer]")
    assert [c.velocity for c in semi_active_channels(truck)] == [
        "damper_vel[rear]",
        "damper_vel[trailer]",
    ]


def test_fifth_wheel_semi_active_is_refused_by_the_channel_reader():
    truck = half_truck(
        **TRUCK, dampers=dampers.Linear(c=1e4), fifth_wheel_damper=SemiActive(c_min=1e3, c_max=1e4)
    )
    with pytest.raises(ValueError, match="fifth_wheel"):
        semi_active_channels(truck)


def test_passive_models_have_no_channels():
    assert semi_active_channels(quarter_car(**QC, damper=dampers.Linear(c=1500.0))) == ()


# ------------------------------------------------------------------------ force law
@pytest.mark.parametrize(
    "u, v, expect",
    [
        (9000.0, 0.5, -C_MAX * 0.5),  # clipped to c_max
        (100.0, 0.5, -C_MIN * 0.5),  # clipped to c_min
        (1000.0, -0.2, 200.0),  # -c v
        (1000.0, 0.0, 0.0),
    ],
)
def test_coefficient_command(u, v, expect):
    y = outputs(qc(), [0.0, v, 0.0, 0.0], [u])
    assert y["damper_force"] == pytest.approx(expect, abs=1e-12)
    assert y["damper_force_req"] == pytest.approx(-u * v, abs=1e-12)


@pytest.mark.parametrize(
    "F_req, v, expect",
    [
        (-200.0, 0.1, -200.0),  # inside the band [-400, -30]
        (100.0, 0.1, -30.0),  # pushing: the soft end
        (-1000.0, 0.1, -400.0),  # beyond the hard end
        (300.0, -0.1, 300.0),  # band [30, 400]
        (-50.0, -0.1, 30.0),
        (500.0, 0.0, 0.0),  # no force without motion
    ],
)
def test_force_command_is_projected(F_req, v, expect):
    y = outputs(qc(command="force"), [0.0, v, 0.0, 0.0], [F_req])
    assert y["damper_force"] == pytest.approx(expect, abs=1e-12)
    assert y["damper_force_req"] == F_req


@pytest.mark.parametrize("command", ["coefficient", "force"])
@pytest.mark.parametrize("v", [-0.4, 0.0, 0.25])
def test_soft_and_hard_outputs_are_the_band_ends(command, v):
    """damper_force_soft = -c_min v, damper_force_hard = -c_max v (closed form)."""
    y = outputs(qc(command=command), [0.0, v, 0.0, 0.0], [1234.0])
    assert y["damper_force_soft"] == pytest.approx(-C_MIN * v, abs=1e-12)
    assert y["damper_force_hard"] == pytest.approx(-C_MAX * v, abs=1e-12)
    lo, hi = band(v, C_MIN, C_MAX)
    assert min(y["damper_force_soft"], y["damper_force_hard"]) == pytest.approx(lo, abs=1e-12)
    assert max(y["damper_force_soft"], y["damper_force_hard"]) == pytest.approx(hi, abs=1e-12)


def test_channel_names_the_band_outputs():
    sa = SemiActive(c_min=C_MIN, c_max=C_MAX)
    car = full_car(**FULL, m2=80.0, J_beta2=60.0, E=1.5, dampers=sa)
    chans = semi_active_channels(car)
    assert [(c.coefficient_band, c.soft, c.hard) for c in chans[:1]] == [
        (True, "damper_force_soft[FL]", "damper_force_hard[FL]")
    ]
    assert dict(chans[0].params) == {"c_min": "c_min[front]", "c_max": "c_max[front]"}
    assert {c.soft for c in chans} <= set(car.output_names)
    assert chans[0].bounds(car.params) == (C_MIN, C_MAX)


@given(
    c_min=st.floats(0.0, 2e3),
    span=st.floats(1.0, 8e3),
    v=st.floats(-2.0, 2.0),
    u=st.floats(-1e5, 1e5),
    s=st.floats(-1e4, 1e4),
    command=st.sampled_from(["coefficient", "force"]),
    tau=st.sampled_from([0.0, 0.01]),
)
def test_every_realised_force_is_admissible(c_min, span, v, u, s, command, tau):
    """For any command and any valve state, F lies between -c_max v and -c_min v."""
    c_max = c_min + span
    m = quarter_car(**QC, damper=SemiActive(c_min=c_min, c_max=c_max, tau=tau, command=command))
    x = [0.0, v, 0.0, 0.0] + ([s] if tau else [])
    y = outputs(m, x, [u])
    F = y["damper_force"]
    lo = min(y["damper_force_soft"], y["damper_force_hard"])
    hi = max(y["damper_force_soft"], y["damper_force_hard"])
    assert lo - 1e-9 * (1 + abs(lo)) <= F <= hi + 1e-9 * (1 + abs(hi))
    assert band_distance(F, v, c_min, c_max) <= 1e-9 * (1 + c_max * abs(v))
    assert admissibility_violation(F, v, c_min, c_max) <= 1e-9 * (1 + c_max * v * v)
    assert F * v <= 1e-9


def test_lag_state_is_a_first_order_response():
    """Tau c' = c_cmd - c: after a step command to c_max the realised coefficient is
    c_max - (c_max - c_min) exp(-t / tau) (closed form); the valve state is decoupled
    from the motion, so a simulation of the whole car shows it.
    """
    tau = 0.015
    m = qc(tau=tau)
    t = np.arange(0.0, 0.1, 1e-4)
    traj = so.simulate(m, t, u={"u": np.full(t.size, 6000.0)}, method="rk4")
    c = C_MIN + traj["c_sa"]
    np.testing.assert_allclose(c, C_MAX - (C_MAX - C_MIN) * np.exp(-t / tau), rtol=1e-9)


def test_force_command_with_lag_tracks_the_requested_coefficient():
    m = qc(tau=0.01, command="force")
    f = m.ode([0.0, 0.2, 0.0, 0.0, 0.0], [-400.0], [0.0, 0.0], m.param_values())
    # requested coefficient -F/v = 2000 N s/m: c_sa' = (2000 - 300 - 0) / 0.01
    assert float(f[-1]) == pytest.approx((2000.0 - C_MIN) / 0.01)
    # at a velocity below v_eps the request is turned into a smaller coefficient
    f = m.ode([0.0, 1e-4, 0.0, 0.0, 0.0], [-0.2], [0.0, 0.0], m.param_values())
    assert float(f[-1]) == pytest.approx((max(0.2 * 1e-4 / 1e-6, C_MIN) - C_MIN) / 0.01)


def test_constant_command_equals_the_linear_damper():
    """A coefficient command c held constant is the passive damper Linear(c)."""
    t = np.arange(0.0, 2.0, 1e-3)
    zr = 0.02 * np.sin(2 * np.pi * 1.5 * t) + 0.005 * np.sin(2 * np.pi * 11 * t)
    sa = so.simulate(qc(), t, w={"zr": zr}, u={"u": 1500.0}, method="rk4")
    lin = so.simulate(
        quarter_car(**QC, damper=dampers.Linear(c=1500.0)), t, w={"zr": zr}, method="rk4"
    )
    np.testing.assert_allclose(sa.y[: lin.y.shape[0]], lin.y, rtol=1e-12, atol=1e-12)


def test_linearisation_at_rest_is_the_soft_damper():
    soft = quarter_car(**QC, damper=dampers.Linear(c=C_MIN)).linearize()
    ss = qc().linearize()
    np.testing.assert_allclose(ss.A, soft.A, atol=1e-12)
    assert not qc().is_linear


# ---------------------------------------------------------------------- constraints
def _constraint_values(model, x, u):
    expr = ca.vertcat(*[c.expr for c in model.constraints])
    f = ca.Function("g", [model.x, model.u, model.w, model.p], [expr])
    return np.array(f(x, u, np.zeros(model.nw), model.param_values())).ravel()


def test_constraints_state_the_admissible_command():
    m = qc()
    names = [c.name for c in m.constraints]
    assert names == ["semi_active[u].coefficient.lower", "semi_active[u].coefficient.upper"]
    assert all(c.lower == 0.0 and c.upper == math.inf for c in m.constraints)
    np.testing.assert_allclose(_constraint_values(m, [0, 0.3, 0, 0], [1000.0]), [700.0, 3000.0])
    mf = qc(command="force")
    # v = 0.1: band [-400, -30]; a request of -100 is inside, +50 is not
    np.testing.assert_allclose(_constraint_values(mf, [0, 0.1, 0, 0], [-100.0]), [300.0, 70.0])
    assert _constraint_values(mf, [0, 0.1, 0, 0], [50.0]).min() < 0


# ------------------------------------------------------------------------- helpers
def test_band_and_violation_numbers():
    lo, hi = band([0.1, -0.1, 0.0], C_MIN, C_MAX)
    np.testing.assert_allclose(lo, [-400.0, 30.0, 0.0])
    np.testing.assert_allclose(hi, [-30.0, 400.0, 0.0])
    np.testing.assert_allclose(
        band_distance([-500.0, 0.0, 3.0], [0.1, 0.1, 0.0], C_MIN, C_MAX), [100.0, 30.0, 3.0]
    )
    # F v = 10 W > 0 and -F v = -10 W below c_min v² = 3 W: the larger excess, 13 W
    assert admissibility_violation(100.0, 0.1, C_MIN, C_MAX) == pytest.approx(13.0)
    assert admissibility_violation(-200.0, 0.1, C_MIN, C_MAX) == 0.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(c_min=500.0, c_max=400.0), "c_max must be > c_min"),
        (dict(c_min=-1.0, c_max=400.0), "c_min must be finite and >= 0"),
        (dict(c_min=1.0, c_max=400.0, tau=-0.1), "tau must be finite and >= 0"),
        (dict(c_min=1.0, c_max=400.0, command="current"), "unknown command"),
        (dict(c_min=1.0, c_max=400.0, v_eps=0.0), "v_eps must be finite and > 0"),
    ],
)
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SemiActive(**kwargs)


def test_single_dof_takes_it_too():
    m = single_dof(m=100.0, k=1e4, damper=SemiActive(c_min=50.0, c_max=500.0))
    assert m.input_names == ("u",) and semi_active_channels(m)[0].velocity == "damper_vel"

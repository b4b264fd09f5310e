"""Whole vehicles on the PSD objective: full car per axle (with anti-roll bars), half truck
with the road-damage objective; against suspopt.linear.rms / road_damage (numpy PSD
integral on the same grid), closed-form statics and finite differences at the optimum."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspopt import design
from suspopt.linear import rms, road_damage
from suspopt.models import dampers, full_car, half_truck

G = 9.80665
CAR = dict(
    m=1200.0,
    m1=40.0,
    m2=80.0,
    J_alpha=2000.0,
    J_beta=500.0,
    J_beta2=60.0,
    a=1.2,
    b=1.5,
    d1=0.75,
    d2=0.70,
    E=1.5,
    k1=30e3,
    k2=25e3,
    k01=200e3,
    k02=220e3,
)
AXLE_DAMPERS = {
    "FL": dampers.Linear(c=2500.0),
    "FR": dampers.Linear(c=2500.0),
    "RL": dampers.Linear(c=2200.0),
    "RR": dampers.Linear(c=2200.0),
}
PER_AXLE = {"k1": (15e3, 60e3), "k2": (15e3, 60e3), "c1": (500.0, 8000.0), "c2": (500.0, 8000.0)}
TRUCK = dict(
    mc=4500.0,
    Jc=15e3,
    mt=30e3,
    Jt=4e5,
    mu1=550.0,
    mu2=1000.0,
    mu3=1000.0,
    kf=4e5,
    kr=1e6,
    kt=1e6,
    k5=2e7,
    ktf=2e6,
    ktr=4e6,
    ktt=4e6,
    l1=1.2,
    l2=2.6,
    l4=2.4,
    l5=5.5,
    l6=4.5,
)  # the seed's Table 2.1 order of magnitude (Tsampardoukas et al. 2007)


def make_car(**kw):
    return full_car(**{**CAR, **kw}, dampers=AXLE_DAMPERS)


def make_truck():
    return half_truck(
        **TRUCK,
        dampers={
            "front": dampers.Linear(c=1e4),
            "rear": dampers.Linear(c=2e4),
            "trailer": dampers.Linear(c=2e4),
        },
    )


@settings(max_examples=6)
@given(
    k1=st.floats(15e3, 60e3),
    c2=st.floats(500.0, 8000.0),
    arb=st.floats(0.0, 3e4),
    speed=st.floats(8.0, 35.0),
)
def test_symbolic_psd_rms_equals_linear_rms(k1, c2, arb, speed):
    model = make_car(k_arb1=arb)
    prob = design.DesignProblem(
        model,
        {"k1": (1e4, 1e5), "c2": (100.0, 1e4), "k_arb1": (0.0, 5e4)},
        {"body_acc_w": 1.0, "roll_acc_w": 1.0},
        {"susp_defl": 1.0, "tyre_force/static": 9.0},
        road=("C", speed),
    )
    x = {"k1": k1, "c2": c2, "k_arb1": arb}
    q = prob.evaluate(x)
    ref = rms(
        model,
        "C",
        speed,
        method="psd",
        n_freq=400,
        weighting={"body_acc": "Wk", "roll_acc": "We"},
        params=x,
    )
    loads = model.static_loads(x)
    for name in ("body_acc_w", "roll_acc_w", "susp_defl[FL]", "susp_defl[RR]"):
        assert q[name] == pytest.approx(ref[name], rel=1e-9), name
    assert q["tyre_force[RL]/static"] == pytest.approx(
        ref["tyre_force[RL]"] / loads["tyre_force[RL]"], rel=1e-9
    )


def test_psd_grid_is_converged_to_a_fine_integral():
    """400 log-spaced frequencies: within 0.1 % of a 20000-point integral."""
    model = make_car()
    q = design.DesignProblem(
        model, {"c1": (500.0, 8e3)}, "body_acc_w", report=("susp_defl", "tyre_force")
    ).evaluate()
    fine = rms(model, "C", 20.0, method="psd", n_freq=20000, weighting={"body_acc": "Wk"})
    for name in ("body_acc_w", "susp_defl[FL]", "tyre_force[RR]"):
        assert q[name] == pytest.approx(fine[name], rel=1e-3), name


def test_full_car_static_quantities_closed_forms():
    model = make_car()
    q = design.DesignProblem(
        model,
        {"k1": (1e4, 1e5)},
        "static_deflection[FL]",
        report=("static_deflection", "ride_frequency_hz"),
    ).evaluate()
    L = CAR["a"] + CAR["b"]
    front = CAR["m"] * G * CAR["b"] / (2 * L)  # static spring load per front corner [N]
    rear = CAR["m"] * G * CAR["a"] / (2 * L)
    assert q["static_deflection[FL]"] == pytest.approx(front / CAR["k1"], rel=1e-12)
    assert q["static_deflection[RR]"] == pytest.approx(rear / CAR["k2"], rel=1e-12)
    K = CAR["k1"] * CAR["k01"] / (CAR["k1"] + CAR["k01"])
    assert q["ride_frequency_hz[FR]"] == pytest.approx(
        np.sqrt(K / (front / G)) / (2 * np.pi), rel=1e-12
    )


def test_geometry_cannot_be_a_decision_variable_on_the_psd_path():
    with pytest.raises(ValueError, match="set the wheelbase delays"):
        design.DesignProblem(make_car(), {"a": (1.0, 1.4)})
    with pytest.raises(ValueError, match="method='covariance' needs one road input"):
        design.DesignProblem(
            make_car(), {"k1": (1e4, 1e5)}, config=design.DesignConfig(method="covariance")
        )


def _free_gradient_check(prob, res, rel_step=1e-4):
    """Central differences of the independent reference at the optimum: along every free
    direction that keeps the active constraints, the objective does not decrease."""
    x = dict(res.params)
    f0 = prob.objective_value(prob.reference_quantities(x))
    for k, v in x.items():
        lo, hi = prob.lower[prob.names.index(k)], prob.upper[prob.names.index(k)]
        if not (lo < v < hi):
            continue
        h = rel_step * v
        for s in (+1, -1):
            q = prob.reference_quantities({**x, k: v + s * h})
            ok = all(q[c.name] <= c.limit * (1 + 1e-6) for c in res.constraints if c.op == "<=")
            if ok:
                assert prob.objective_value(q) >= f0 * (1 - 1e-9), (k, s)


@pytest.mark.slow
def test_full_car_per_axle_design():
    """Per-axle ks and cs of the full car, comfort subject to travel and DLC limits."""
    model = make_car()
    prob = design.DesignProblem(
        model,
        PER_AXLE,
        "body_acc_w",
        {"susp_defl": 0.012, "tyre_force/static": 0.3},
        config=design.DesignConfig(n_starts=1),
    )
    res = prob.optimize()
    assert res.status == "Solve_Succeeded"
    assert all(c.satisfied for c in res.constraints)
    assert res.objective < prob.evaluate()["body_acc_w"]  # better than the car as built
    # symmetric car: left and right corners are equal
    q = res.quantities
    assert q["susp_defl[FL]"] == pytest.approx(q["susp_defl[FR]"], rel=1e-9)
    _free_gradient_check(prob, res)


@pytest.mark.slow
def test_half_truck_road_damage_design():
    truck = make_truck()
    prob = design.DesignProblem(
        truck,
        {"cf": (2e3, 1e5), "cr": (2e3, 2e5), "ct": (2e3, 2e5)},
        "road_damage",
        report=("tyre_force/static",),
        config=design.DesignConfig(n_starts=1),
    )
    # the objective is the fourth-power damage of suspopt.linear.road_damage
    rd = road_damage(truck, "C", 20.0, method="psd", n_freq=400)
    P4 = np.array([v["static_load_N"] ** 4 for v in rd.values()])
    dam = np.array([v["damage_factor"] for v in rd.values()])
    q0 = prob.evaluate()
    assert q0["road_damage"] == pytest.approx(float(P4 @ dam / P4.sum()), rel=1e-9)
    assert q0["tyre_force[rear]/static"] == pytest.approx(rd["tyre_force[rear]"]["dlc"], rel=1e-9)
    res = prob.optimize()
    assert res.objective < q0["road_damage"]
    assert all(abs(g) * 1e3 <= res.objective for g in res.gradient.values())  # interior optimum
    _free_gradient_check(prob, res)

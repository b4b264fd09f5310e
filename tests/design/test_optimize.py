"""suspopt.design.optimize on the quarter car: exact symbolic RMS, optimum, KKT, errors.

Oracles: an independent numpy/scipy covariance of eq. 2.7 (tests/design/oracle.py),
dense brute-force grids, scipy.optimize on that independent formula, central finite
differences, closed-form static quantities.
"""

import math

import numpy as np
import pytest
import scipy.optimize
from hypothesis import given, settings
from hypothesis import strategies as st

from suspopt import SolverError, design
from suspopt.linear import rms
from suspopt.models import dampers, quarter_car

from .oracle import G, batch_unweighted, quarter_car_rms

CAR = {"ms": 250.0, "mu": 35.0, "ks": 16e3, "kt": 160e3}  # the project's acceptance corner
BOX = {"ks": (10e3, 40e3), "cs": (300.0, 6000.0)}
LIMIT = 0.012  # m RMS suspension travel: active on class C at 20 m/s


def car(cs=1500.0, **kw):
    return quarter_car(**{**CAR, **kw}, damper=dampers.Linear(c=cs))


@settings(max_examples=15)
@given(
    ms=st.floats(150.0, 600.0),
    mu=st.floats(20.0, 80.0),
    ks=st.floats(8e3, 60e3),
    cs=st.floats(200.0, 8000.0),
    kt=st.floats(1e5, 4e5),
    speed=st.floats(5.0, 40.0),
)
def test_symbolic_rms_equals_scipy_lyapunov(ms, mu, ks, cs, kt, speed):
    """The NLP's covariance RMS = suspopt.linear.rms(method='covariance') = independent numpy."""
    model = quarter_car(ms=ms, mu=mu, ks=ks, kt=kt, damper=dampers.Linear(c=cs))
    prob = design.DesignProblem(
        model,
        {"cs": (100.0, 1e4)},
        "body_acc_w",
        {"body_acc": 1e3, "susp_defl": 1.0, "tyre_force": 1e6, "tyre_force/static": 9.0},
        road=("C", speed),
    )
    q = prob.evaluate()
    ref = rms(model, "C", speed, weighting={"body_acc": "Wk"}, method="covariance")
    indep = quarter_car_rms(ms, mu, ks, cs, kt, speed=speed, weighted=True)
    indep_u = quarter_car_rms(ms, mu, ks, cs, kt, speed=speed)
    static = (ms + mu) * G
    for name, value in (
        ("body_acc_w", indep["body_acc"]),
        ("body_acc", indep_u["body_acc"]),
        ("susp_defl", indep_u["susp_defl"]),
        ("tyre_force", indep_u["tyre_force"]),
        ("tyre_force/static", indep_u["tyre_force"] / static),
    ):
        assert q[name] == pytest.approx(value, rel=1e-7), name
    for name in ("body_acc_w", "body_acc", "susp_defl", "tyre_force"):
        assert q[name] == pytest.approx(ref[name], rel=1e-9), name


def test_optimum_matches_dense_brute_force_grid():
    """Acceptance: min RMS body_acc s.t. RMS susp_defl <= limit, class C at 20 m/s, equals
    the best point of a 250 x 250 grid of the independent formula to 0.5 %."""
    res = design.optimize(car(), BOX, "body_acc", {"susp_defl": LIMIT}, road=("C", 20.0))
    ks, cs = np.meshgrid(np.linspace(*BOX["ks"], 250), np.geomspace(*BOX["cs"], 250))
    acc, defl = batch_unweighted(CAR["ms"], CAR["mu"], ks, cs, CAR["kt"])
    grid_best = acc[defl <= LIMIT].min()
    assert res.objective <= grid_best * (1 + 1e-9)  # the optimum is at least as good
    assert res.objective == pytest.approx(grid_best, rel=5e-3)
    (con,) = res.constraints
    assert con.satisfied and con.active and con.multiplier > 0
    # and the reported numbers are those of the independent formula
    indep = quarter_car_rms(CAR["ms"], CAR["mu"], res.params["ks"], res.params["cs"], CAR["kt"])
    assert res.objective == pytest.approx(indep["body_acc"], rel=1e-8)
    assert con.value == pytest.approx(indep["susp_defl"], rel=1e-8)
    assert res.converged and res.status == "Solve_Succeeded"
    assert res.iterations < 40


def test_weighted_optimum_matches_scipy_on_the_independent_formula():
    """KKT by an independent solver: SLSQP on the numpy/scipy covariance finds the same point."""
    res = design.optimize(car(), BOX, "body_acc_w", {"susp_defl": LIMIT})

    def f(v):
        return quarter_car_rms(
            CAR["ms"], CAR["mu"], v[0] * 1e4, v[1] * 1e3, CAR["kt"], weighted=True
        )["body_acc"]

    def g(v):
        return (
            LIMIT
            - quarter_car_rms(CAR["ms"], CAR["mu"], v[0] * 1e4, v[1] * 1e3, CAR["kt"])["susp_defl"]
        )

    ref = scipy.optimize.minimize(
        f,
        [2.0, 2.0],
        method="SLSQP",
        bounds=[(1.0, 4.0), (0.3, 6.0)],
        constraints=[{"type": "ineq", "fun": g}],
        options={"ftol": 1e-12, "maxiter": 200},
    )
    assert ref.success
    assert res.objective == pytest.approx(ref.fun, rel=1e-6)
    assert res.objective <= ref.fun * (1 + 1e-9)
    assert res.params["ks"] == pytest.approx(ref.x[0] * 1e4, rel=1e-3)
    assert res.params["cs"] == pytest.approx(ref.x[1] * 1e3, rel=1e-3)


def test_gradient_matches_central_differences_and_kkt_holds():
    """The NLP's exact gradient vs central differences (1e-6 relative), and at the optimum
    ∇f + λ ∇g = 0 on the free parameters with the reported multiplier."""
    model = car()
    prob = design.DesignProblem(model, BOX, "body_acc_w", {"susp_defl": LIMIT})
    x = {"ks": 21e3, "cs": 1800.0}
    grad = prob.gradient(x)
    for k in x:
        h = 1e-4 * x[k]
        up = prob.evaluate({**x, k: x[k] + h})["body_acc_w"]
        dn = prob.evaluate({**x, k: x[k] - h})["body_acc_w"]
        assert grad[k] == pytest.approx((up - dn) / (2 * h), rel=1e-6), k
    # the independent formula's finite differences agree too
    for k in x:
        h = 1e-4 * x[k]
        kw = {"ks": x["ks"], "cs": x["cs"]}

        def fw(v, k=k, kw=kw):
            kk = {**kw, k: v}
            return quarter_car_rms(
                CAR["ms"], CAR["mu"], kk["ks"], kk["cs"], CAR["kt"], weighted=True
            )["body_acc"]

        fd = (fw(x[k] + h) - fw(x[k] - h)) / (2 * h)
        assert grad[k] == pytest.approx(fd, rel=1e-6), k
    res = prob.optimize()
    (con,) = res.constraints
    gg = prob.gradient(res.params, quantity="susp_defl")
    for k in res.params:
        lo, hi = BOX[k]
        if lo < res.params[k] < hi:
            scale = abs(res.gradient[k]) + abs(con.multiplier * gg[k])
            assert abs(res.gradient[k] + con.multiplier * gg[k]) <= 1e-6 * scale, k


def test_multiplier_is_the_sensitivity_of_the_optimum_to_the_limit():
    """-λ = d f*/d limit: re-optimising with the limit moved by ±0.5 % confirms it."""
    res = design.optimize(car(), BOX, "body_acc_w", {"susp_defl": LIMIT})
    lam = res.constraints[0].multiplier
    d = 0.005 * LIMIT
    up = design.optimize(car(), BOX, "body_acc_w", {"susp_defl": LIMIT + d}).objective
    dn = design.optimize(car(), BOX, "body_acc_w", {"susp_defl": LIMIT - d}).objective
    assert -(up - dn) / (2 * d) == pytest.approx(lam, rel=1e-3)


def test_comfort_optimal_damping_is_below_road_holding_optimal_damping():
    """The classic passive quarter-car result, each optimum against a 1-D scipy search."""
    box = {"cs": (100.0, 10000.0)}
    comfort = design.optimize(car(), box, "body_acc_w")
    holding = design.optimize(car(), box, "tyre_force/static")
    assert comfort.params["cs"] < holding.params["cs"]
    for res, key, weighted in ((comfort, "body_acc", True), (holding, "tyre_force", False)):
        ref = scipy.optimize.minimize_scalar(
            lambda c, key=key, weighted=weighted: quarter_car_rms(
                CAR["ms"], CAR["mu"], CAR["ks"], c, CAR["kt"], weighted=weighted
            )[key],
            bounds=box["cs"],
            method="bounded",
            options={"xatol": 1e-6},
        )
        assert res.params["cs"] == pytest.approx(ref.x, rel=1e-3)
        assert res.gradient["cs"] == pytest.approx(0.0, abs=1e-8 * res.objective)


def test_static_quantities_closed_forms():
    """Static deflection ms g / ks; ride frequency sqrt(ks kt / (ks + kt) / ms) / 2π."""
    prob = design.DesignProblem(
        car(), {"ks": (10e3, 40e3)}, "static_deflection", {"ride_frequency_hz": (">=", 0.5)}
    )
    for ks in (12e3, 30e3):
        q = prob.evaluate({"ks": ks})
        assert q["static_deflection"] == pytest.approx(CAR["ms"] * G / ks, rel=1e-12)
        K = ks * CAR["kt"] / (ks + CAR["kt"])
        assert q["ride_frequency_hz"] == pytest.approx(
            math.sqrt(K / CAR["ms"]) / (2 * math.pi), rel=1e-12
        )
    # a ride frequency bound is a smooth lower limit: ks is as soft as 1.1 Hz allows
    res = design.optimize(car(), BOX, "body_acc_w", {"ride_frequency_hz": (">=", 1.1)})
    (con,) = res.constraints
    assert con.active and con.multiplier < 0 and con.value == pytest.approx(1.1, rel=1e-6)


def test_infeasible_constraint_is_named_with_its_best_achievable_value():
    with pytest.raises(design.InfeasibleDesign, match="susp_defl <= 0.002") as info:
        design.optimize(
            car(), BOX, "body_acc_w", {"susp_defl": 0.002}, config=design.DesignConfig(n_starts=2)
        )
    err = info.value
    assert isinstance(err, SolverError)
    ks, cs = np.meshgrid(np.linspace(*BOX["ks"], 60), np.linspace(*BOX["cs"], 60))
    _, defl = batch_unweighted(CAR["ms"], CAR["mu"], ks, cs, CAR["kt"])
    assert err.best_achievable["susp_defl"] == pytest.approx(defl.min(), rel=1e-3)
    assert "best achievable value" in str(err)


def test_a_failed_solve_raises_solver_error_with_ipopt_status():
    cfg = design.DesignConfig(n_starts=1, solver_options={"max_iter": 1})
    with pytest.raises(SolverError, match="Maximum_Iterations_Exceeded"):
        design.optimize(car(), BOX, "body_acc_w", {"susp_defl": LIMIT}, config=cfg)


def test_multistart_reports_every_start_and_the_best():
    res = design.optimize(
        car(),
        BOX,
        "body_acc_w",
        {"susp_defl": LIMIT},
        config=design.DesignConfig(n_starts=4, seed=3),
    )
    assert len(res.starts) == 4
    assert len({tuple(s.x0.values()) for s in res.starts}) == 4
    assert res.objective <= min(s.objective for s in res.starts if s.success) * (1 + 1e-9)
    for s in res.starts:
        for k, (lo, hi) in BOX.items():
            assert lo <= s.x0[k] <= hi


def test_bad_input_is_refused_with_clear_messages():
    m = car()
    with pytest.raises(ValueError, match="unknown parameter 'kss' in over; available"):
        design.optimize(m, {"kss": (1.0, 2.0)})
    with pytest.raises(ValueError, match=r"over\['ks'\] must have lower < upper \[N/m\]"):
        design.optimize(m, {"ks": (4e4, 1e4)})
    with pytest.raises(ValueError, match=r"over\['ks'\] bounds must be finite and > 0 \[N/m\]"):
        design.optimize(m, {"ks": (-1.0, 1e4)})
    with pytest.raises(ValueError, match="unknown quantity 'body_jerk'"):
        design.optimize(m, BOX, "body_jerk")
    with pytest.raises(ValueError, match="operator must be '<=' or '>='"):
        design.optimize(m, BOX, subject_to={"susp_defl": ("<", 0.01)})
    with pytest.raises(ValueError, match="unknown or ill-typed IPOPT option 'tolerance'"):
        design.DesignConfig(solver_options={"tolerance": 1e-6})
    with pytest.raises(ValueError, match="n_starts must be an integer >= 1"):
        design.DesignConfig(n_starts=0)
    with pytest.raises(ValueError, match="unknown method 'exact'"):
        design.DesignConfig(method="exact")
    with pytest.raises(TypeError):
        design.DesignConfig(n_start=2)
    with pytest.raises(ValueError, match="Road: speed_mps must be finite and > 0"):
        design.Road("C", -1.0)
    with pytest.raises(ValueError, match="unknown road class|road_class"):
        design.Road("Z", 20.0)
    with pytest.raises(ValueError, match="not linear"):
        nl = quarter_car(**CAR, damper=dampers.Asymmetric(c_bump=1e3, c_rebound=3e3))
        design.optimize(nl, {"ks": (1e4, 4e4)})
    with pytest.raises(ValueError, match="tyre damping ct > 0"):
        design.optimize(car(ct=200.0), BOX, "tyre_force/static")
    with pytest.raises(ValueError, match="needs a weighting for 'susp_defl'"):
        design.optimize(m, BOX, "susp_defl_w")
    with pytest.raises(ValueError, match="is not a decision parameter"):
        design.DesignProblem(m, BOX).evaluate({"kt": 1e5})

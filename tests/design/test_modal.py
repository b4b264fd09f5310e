"""The modal evaluator of the design problems (suspopt.design.modal): values, exact
gradients, the defective-A fallback, the frequency grid and the optimum.

Oracles: suspopt.linear.rms (scipy Lyapunov, or its own numpy PSD integral) and central
finite differences of it; the independent numpy/scipy covariance of eq. 2.7
(tests/design/oracle.py); scipy SLSQP with finite differences on linear.rms; a dense
frequency grid; the symbolic CasADi transcription (design._analysis) for the values.
"""

import contextlib

import numpy as np
import pytest
import scipy.optimize
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from suspopt import design
from suspopt.design import modal
from suspopt.linear import rms
from suspopt.models import dampers, quarter_car, single_dof
from tests.oracles import quarter_car_matrices

from .oracle import quarter_car_rms
from .test_vehicles import PER_AXLE, make_car

QCAR = {"ms": 250.0, "mu": 35.0, "ks": 16e3, "kt": 160e3}
QBOX = {"ks": (10e3, 40e3), "cs": (300.0, 6000.0)}
W = {"body_acc": "Wk"}
AXLE_LIMITS = {
    "susp_defl[FL]": 0.012,
    "susp_defl[RL]": 0.012,
    "tyre_force[FL]/static": 0.3,
    "tyre_force[RL]/static": 0.3,
}


def central(fun, x: dict, k: str, rel=1e-4):
    """Central difference of fun(params) by x[k]."""
    h = rel * x[k]
    return (fun({**x, k: x[k] + h}) - fun({**x, k: x[k] - h})) / (2 * h)


def assert_gradient(grad: dict, fd: dict, value: float, x: dict, rel=1e-6):
    for k in grad:
        tol = rel * (abs(fd[k]) + abs(value) / x[k])  # relative to the quantity's scale
        assert abs(grad[k] - fd[k]) <= tol, (k, grad[k], fd[k])


@settings(max_examples=5, deadline=None)
@given(
    k1=st.floats(15e3, 60e3),
    k2=st.floats(15e3, 60e3),
    c1=st.floats(500.0, 8000.0),
    c2=st.floats(500.0, 8000.0),
    arb=st.floats(0.0, 3e4),
)
def test_psd_gradient_equals_central_differences_of_linear_rms(k1, k2, c1, c2, arb):
    """Full car (wheelbase delay, two tracks): every quantity and its exact gradient by the
    decision parameters against linear.rms(method='psd') and its central differences."""
    model = make_car(k_arb1=arb)
    box = {**PER_AXLE, "k_arb1": (0.0, 5e4)}
    prob = design.DesignProblem(model, box, "body_acc_w", {"susp_defl": 1.0})
    x = {"k1": k1, "k2": k2, "c1": c1, "c2": c2, "k_arb1": arb + 1e3}
    kw = dict(method="psd", n_freq=400, weighting=W)
    ref = rms(model, "C", 20.0, params=x, **kw)
    q = prob.evaluate(x)
    for name in ("body_acc_w", "susp_defl[FL]", "susp_defl[RR]"):
        assert q[name] == pytest.approx(ref[name], rel=1e-9), name
    assert prob._modal.last_path == "modal"
    for name in ("body_acc_w", "susp_defl[RL]"):
        grad = prob.gradient(x, quantity=name)
        fd = {
            k: central(lambda p, n=name: rms(model, "C", 20.0, params=p, **kw)[n], x, k) for k in x
        }
        assert_gradient(grad, fd, ref[name], x)


@contextlib.contextmanager
def covariance_path(path: str):
    """Force the covariance path: "kronecker" (the default at these sizes) or "modal"."""
    saved = modal.KRONECKER_MAX_STATES
    modal.KRONECKER_MAX_STATES = 10**6 if path == "kronecker" else 0
    try:
        yield
    finally:
        modal.KRONECKER_MAX_STATES = saved


@pytest.mark.parametrize("path", ["kronecker", "modal"])
@settings(max_examples=15, deadline=None)
@given(
    ms=st.floats(150.0, 600.0),
    ks=st.floats(8e3, 60e3),
    cs=st.floats(200.0, 8000.0),
    kt=st.floats(1e5, 4e5),
    speed=st.floats(5.0, 40.0),
)
def test_covariance_gradient_equals_central_differences_of_the_independent_formula(
    path, ms, ks, cs, kt, speed
):
    """Quarter car, Lyapunov path (one LU on the symmetric unknowns, and the modal basis):
    RMS and d RMS / d(ks, cs, kt) against the independent numpy/scipy covariance of eq. 2.7
    (Wk weighting built from its polynomials) and its central differences."""
    model = quarter_car(ms=ms, mu=35.0, ks=ks, kt=kt, damper=dampers.Linear(c=cs))
    box = {"ks": (1e3, 1e5), "cs": (50.0, 1e4), "kt": (5e4, 5e5)}
    with covariance_path(path):
        prob = design.DesignProblem(
            model, box, "body_acc_w", {"susp_defl": 1.0, "tyre_force": 1e6}, road=("C", speed)
        )
        x = {"ks": ks, "cs": cs, "kt": kt}

        def indep(p, key, weighted):
            return quarter_car_rms(
                ms, 35.0, p["ks"], p["cs"], p["kt"], speed=speed, weighted=weighted
            )[key]

        q = prob.evaluate(x)
        for name, key, weighted in (
            ("body_acc_w", "body_acc", True),
            ("susp_defl", "susp_defl", False),
            ("tyre_force", "tyre_force", False),
        ):
            assert q[name] == pytest.approx(indep(x, key, weighted), rel=1e-9), name
            grad = prob.gradient(x, quantity=name)
            fd = {k: central(lambda p, a=key, b=weighted: indep(p, a, b), x, k) for k in x}
            assert_gradient(grad, fd, indep(x, key, weighted), x)
        assert prob._modal.last_path == path


@pytest.mark.parametrize("path", ["kronecker", "modal"])
@settings(max_examples=30, deadline=None)
@given(ks=st.floats(-3e4, 6e4), cs=st.floats(-3000.0, 6000.0))
def test_covariance_path_returns_nan_exactly_where_the_car_is_unstable(path, ks, cs):
    """Either covariance path gives NaN (and says "unstable") exactly where the quarter
    car of eq. 2.7 has an eigenvalue with a real part >= 0 (numpy's eigenvalues of the
    independent matrices), and finite variances elsewhere."""
    A, _ = quarter_car_matrices(250.0, 35.0, ks, cs, 160e3)
    top = float(np.max(np.linalg.eigvals(A).real))
    assume(abs(top) > 1e-3)  # away from the stability boundary
    model = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    with covariance_path(path):
        prob = design.DesignProblem(model, QBOX, "body_acc_w", {"susp_defl": 1.0})
        p = model.param_values()
        p[model.param_names.index("ks")] = ks
        p[model.param_names.index("cs")] = cs
        var, grad = prob._modal(p, True)
    if top >= 0:
        assert np.isnan(var).all() and np.isnan(grad).all()
        assert prob._modal.last_path == "unstable"
    else:
        assert np.isfinite(var).all() and np.isfinite(grad).all() and (var > 0).all()
        assert prob._modal.last_path == path


@pytest.mark.parametrize("method", ["covariance", "psd"])
def test_defective_a_falls_back_to_direct_solves_with_the_right_gradient(method):
    """A critically damped 1DOF (c = 2 sqrt(k m)) has a double eigenvalue with one
    eigenvector: the modal formulas do not apply; the evaluator must notice and solve
    directly, with values and gradients against linear.rms (covariance) and its central
    differences."""
    m, k = 100.0, 1e4
    c = 2.0 * np.sqrt(k * m)
    model = single_dof(m=m, k=k, damper=dampers.Linear(c=c))
    prob = design.DesignProblem(
        model,
        {"c": (200.0, 5000.0), "k": (5e3, 2e4)},
        "susp_defl",
        report=("body_pos",),
        config=design.DesignConfig(method=method),
    )
    x = {"c": c, "k": k}

    def ref(p, name):
        return rms(model, "C", 20.0, method="covariance", params=p)[name]

    tol = 1e-9 if method == "covariance" else 1e-5  # the PSD grid against the exact value
    # covariance: the modal basis (forced) falls back to the direct solves; the default
    # one LU on the symmetric unknowns needs no eigenvectors and takes A as it is
    for path in ("modal", "kronecker") if method == "covariance" else ("modal",):
        with covariance_path(path):
            prob._cache.clear()
            q = prob.evaluate(x)
            assert prob._modal.last_path == ("direct" if path == "modal" else "kronecker")
            for name in ("susp_defl", "body_pos"):
                assert q[name] == pytest.approx(ref(x, name), rel=tol), name
                grad = prob.gradient(x, quantity=name)
                fd = {key: central(lambda p, n=name: ref(p, n), x, key) for key in x}
                rel = 1e-6 if method == "covariance" else 1e-4
                assert_gradient(grad, fd, ref(x, name), x, rel=rel)
    # away from the defective point the modal path is taken and agrees with the direct one
    x2 = {"c": 1.3 * c, "k": k}
    with covariance_path("modal"):
        prob._cache.clear()
        g_modal = prob.gradient(x2)
        assert prob._modal.last_path == "modal"
        prob._cache.clear()
        saved = modal.MAX_CONDITION
        try:
            modal.MAX_CONDITION = 0.0  # force the direct solves
            g_direct = prob.gradient(x2)
            assert prob._modal.last_path == "direct"
        finally:
            modal.MAX_CONDITION = saved
    for key in x2:
        assert g_modal[key] == pytest.approx(g_direct[key], rel=1e-8), key


def test_the_default_grid_is_accurate_where_the_car_is_least_damped():
    """n_freq = 400 (the default) against a 40000-frequency integral at the least damped
    corner of the per-axle box (c = 500 N s/m, k = 60 kN/m: wheel-hop damping ratio about
    0.08), and a quarter car's PSD path against its exact covariance: within 1e-5."""
    model = make_car()
    x = {"k1": 60e3, "k2": 60e3, "c1": 500.0, "c2": 500.0}
    prob = design.DesignProblem(
        model, PER_AXLE, "body_acc_w", {"susp_defl": 1.0, "tyre_force/static": 9.0}
    )
    q = prob.evaluate(x)
    fine = rms(model, "C", 20.0, method="psd", n_freq=40000, weighting=W, params=x)
    loads = model.static_loads(x)
    for name in ("body_acc_w", "susp_defl[FL]", "susp_defl[RR]"):
        assert q[name] == pytest.approx(fine[name], rel=1e-5), name
    assert q["tyre_force[RL]/static"] == pytest.approx(
        fine["tyre_force[RL]"] / loads["tyre_force[RL]"], rel=1e-5
    )
    car = quarter_car(**QCAR, damper=dampers.Linear(c=300.0))
    psd = design.DesignProblem(
        car,
        {"cs": (300.0, 6e3)},
        "body_acc_w",
        {"susp_defl": 1.0},
        config=design.DesignConfig(method="psd"),
    ).evaluate()
    exact_w = quarter_car_rms(QCAR["ms"], QCAR["mu"], QCAR["ks"], 300.0, QCAR["kt"], weighted=True)
    exact = quarter_car_rms(QCAR["ms"], QCAR["mu"], QCAR["ks"], 300.0, QCAR["kt"])
    assert psd["body_acc_w"] == pytest.approx(exact_w["body_acc"], rel=1e-5)
    assert psd["susp_defl"] == pytest.approx(exact["susp_defl"], rel=1e-5)


def slsqp_fd(model, box, limits, method, n_freq=400):
    """What a user would write: SLSQP with finite differences on linear.rms, scaled box."""
    names = list(box)
    lo = np.array([box[k][0] for k in names])
    hi = np.array([box[k][1] for k in names])

    def ev(z):
        p = dict(zip(names, lo + (hi - lo) * z, strict=True))
        kw = {"method": method} if method == "covariance" else {"method": "psd", "n_freq": n_freq}
        return rms(model, "C", 20.0, weighting=W, params=p, **kw), model.static_loads(p)

    f0 = ev(np.full(len(names), 0.5))[0]["body_acc_w"]

    def g(z):
        r, loads = ev(z)
        out = []
        for name, lim in limits.items():
            key = name.removesuffix("/static")
            v = r[key] / loads[key] if name.endswith("/static") else r[key]
            out.append(1.0 - v / lim)
        return np.array(out)

    z0 = np.clip((np.array([model.params[k] for k in names]) - lo) / (hi - lo), 0, 1)
    res = scipy.optimize.minimize(
        lambda z: ev(z)[0]["body_acc_w"] / f0,
        z0,
        method="SLSQP",
        bounds=[(0, 1)] * len(names),
        constraints=[{"type": "ineq", "fun": g}],
        options={"ftol": 1e-12, "maxiter": 200},
    )
    assert res.success, res.message
    return res.fun * f0, dict(zip(names, lo + (hi - lo) * res.x, strict=True))


def test_quarter_car_optimum_equals_slsqp_with_finite_differences():
    car = quarter_car(**QCAR, damper=dampers.Linear(c=1500.0))
    res = design.optimize(car, QBOX, "body_acc_w", {"susp_defl": 0.012})
    f_ref, x_ref = slsqp_fd(car, QBOX, {"susp_defl": 0.012}, "covariance")
    assert res.status == "Solve_Succeeded" and res.method == "covariance"
    assert res.objective == pytest.approx(f_ref, rel=1e-5)
    for k in QBOX:
        assert res.params[k] == pytest.approx(x_ref[k], rel=1e-4), k


@pytest.mark.slow
def test_full_car_per_axle_optimum_equals_slsqp_with_finite_differences():
    """The benchmark problem (default settings: four starts, modal gradients, SLSQP)."""
    model = make_car()
    res = design.optimize(model, PER_AXLE, "body_acc_w", AXLE_LIMITS)
    f_ref, x_ref = slsqp_fd(model, PER_AXLE, AXLE_LIMITS, "psd")
    assert res.status == "Solve_Succeeded" and res.method == "psd"
    assert res.objective == pytest.approx(f_ref, rel=1e-5)
    for k in PER_AXLE:
        assert res.params[k] == pytest.approx(x_ref[k], rel=1e-3), k
    # and the symbolic transcription with IPOPT's exact Hessian finds the same optimum
    sym = design.optimize(
        model,
        PER_AXLE,
        "body_acc_w",
        AXLE_LIMITS,
        config=design.DesignConfig(
            n_starts=1, derivatives="symbolic", solver_options={"max_iter": 100}
        ),
    )
    assert sym.objective == pytest.approx(res.objective, rel=1e-6)


def test_the_solvers_agree_and_the_options_are_checked():
    """SLSQP (default), IPOPT on the modal evaluator (limited-memory Hessian) and IPOPT on the
    symbolic graph (exact Hessian): one optimum, one active constraint with one multiplier."""
    car = quarter_car(**QCAR, damper=dampers.Linear(c=1500.0))
    runs = {
        (d, s): design.optimize(
            car,
            QBOX,
            "body_acc_w",
            {"susp_defl": 0.012},
            config=design.DesignConfig(n_starts=2, derivatives=d, solver=s),
        )
        for d, s in (("modal", "auto"), ("modal", "ipopt"), ("symbolic", "auto"))
    }
    base = runs[("modal", "auto")]
    for r in runs.values():
        assert r.status == "Solve_Succeeded"
        assert r.objective == pytest.approx(base.objective, rel=1e-7)
        assert r.constraints[0].multiplier == pytest.approx(
            base.constraints[0].multiplier, rel=1e-4
        )
    with pytest.raises(ValueError, match="'mu_strategy' apply to IPOPT only"):
        design.DesignConfig(solver_options={"mu_strategy": "adaptive"})
    with pytest.raises(ValueError, match="hessian_approximation='exact' needs"):
        design.DesignConfig(solver="ipopt", solver_options={"hessian_approximation": "exact"})
    with pytest.raises(ValueError, match="unknown derivatives 'fd'"):
        design.DesignConfig(derivatives="fd")
    with pytest.raises(ValueError, match="unknown solver 'nlopt'"):
        design.DesignConfig(solver="nlopt")


def test_multistart_stops_once_two_starts_reach_the_same_optimum():
    """DesignConfig.stop_after_same (default 2): the starts after two that converged to the
    same design are skipped and recorded; the optimum is the one SLSQP with finite
    differences on linear.rms finds, and the one every start gives when all are solved."""
    car = quarter_car(**QCAR, damper=dampers.Linear(c=1500.0))
    f_ref, x_ref = slsqp_fd(car, QBOX, {"susp_defl": 0.012}, "covariance")
    res = design.optimize(car, QBOX, "body_acc_w", {"susp_defl": 0.012})
    assert len(res.starts) == 4
    solved, skipped = res.starts[:2], res.starts[2:]
    assert all(s.success and s.iterations > 0 for s in solved)
    for s in skipped:
        assert s.status == "Skipped: the same optimum was reached by 2 starts"
        assert not s.success and s.iterations == 0 and s.x == s.x0
    every = design.optimize(
        car, QBOX, "body_acc_w", {"susp_defl": 0.012}, config=design.DesignConfig(stop_after_same=0)
    )
    assert all(s.success for s in every.starts)
    for r in (res, every):
        assert r.objective == pytest.approx(f_ref, rel=1e-6)
        for k in QBOX:
            assert r.params[k] == pytest.approx(x_ref[k], rel=1e-4), k
    assert res.objective == pytest.approx(every.objective, rel=1e-8)
    with pytest.raises(ValueError, match="stop_after_same must be an integer >= 0; got -1"):
        design.DesignConfig(stop_after_same=-1)


@settings(max_examples=8, deadline=None)
@given(n_starts=st.integers(1, 5), same=st.integers(0, 5))
def test_the_number_of_starts_solved_follows_the_rule(n_starts, same):
    """On the quarter car every start converges to the one optimum: min(n_starts, same)
    starts are solved (all of them for same = 0), the rest skipped."""
    car = quarter_car(**QCAR, damper=dampers.Linear(c=1500.0))
    cfg = design.DesignConfig(n_starts=n_starts, stop_after_same=same)
    res = design.optimize(car, QBOX, "body_acc_w", {"susp_defl": 0.012}, config=cfg)
    n_solved = n_starts if same == 0 else min(n_starts, same)
    assert [s.iterations > 0 for s in res.starts] == [True] * n_solved + [False] * (
        n_starts - n_solved
    )
    assert sum(s.status.startswith("Skipped") for s in res.starts) == n_starts - n_solved


def test_dense_call_equals_the_casadi_call_and_refuses_sparse_outputs():
    import casadi as ca

    x = ca.SX.sym("x", 3)
    y = ca.SX.sym("y", 2, 2)
    f = ca.Function(
        "f", [x, y], [ca.densify(ca.vertcat(x[0] * y[0, 1], ca.sin(x[2]))), ca.densify(y @ y.T)]
    )
    call = modal.DenseCall(f)
    rng = np.random.default_rng(1)
    for _ in range(3):
        xv, yv = rng.normal(size=3), rng.normal(size=(2, 2))
        got = call(xv, yv)
        for g, want in zip(got, f(xv, yv), strict=True):
            assert g.shape == want.shape
            np.testing.assert_allclose(g, np.asarray(want), rtol=1e-15, atol=0)
        np.testing.assert_allclose(got[1], yv @ yv.T, rtol=1e-14)
        # the buffers themselves: the same numbers, column-major, in the outputs' shapes
        views = call.views(xv, yv)
        for v, g in zip(views, got, strict=True):
            assert v.shape == g.shape and v.flags.f_contiguous
            np.testing.assert_array_equal(v, g)
    sparse = ca.Function("s", [x], [ca.jacobian(x[0] * x[1], x)])
    with pytest.raises(ValueError, match="output 0 of 's' is sparse; densify it"):
        modal.DenseCall(sparse)


@pytest.mark.parametrize("close", [0.0, np.inf], ids=["partial-fractions", "direct-sums"])
def test_psd_double_sums_by_partial_fractions_and_directly_give_the_gradient(monkeypatch, close):
    """The PSD gradient's double sums over frequencies, every mode pair by partial fractions
    (_CLOSE = 0) or every pair summed directly (_CLOSE = inf, the path of close or repeated
    eigenvalues), against central differences of linear.rms on the full car."""
    monkeypatch.setattr(modal, "_CLOSE", close)
    model = make_car()
    prob = design.DesignProblem(model, PER_AXLE, "body_acc_w", AXLE_LIMITS)
    x = {"k1": 21e3, "k2": 33e3, "c1": 1900.0, "c2": 2600.0}
    kw = dict(method="psd", n_freq=400, weighting=W)
    ref = rms(model, "C", 20.0, params=x, **kw)
    assert prob.evaluate(x)["body_acc_w"] == pytest.approx(ref["body_acc_w"], rel=1e-9)
    assert prob._modal.last_path == "modal"
    for name in ("body_acc_w", "susp_defl[FL]", "tyre_force[RL]/static"):
        grad = prob.gradient(x, quantity=name)
        key = name.removesuffix("/static")
        scale = model.static_loads(x)[key] if name.endswith("/static") else 1.0
        fd = {
            k: central(lambda p, n=key: rms(model, "C", 20.0, params=p, **kw)[n], x, k) / scale
            for k in x
        }
        assert_gradient(grad, fd, ref[key] / scale, x)


def test_the_applied_design_carries_the_optimum_and_its_quantities():
    """DesignResult.apply (the one apply of the design results): the model it returns has
    the optimal parameters as defaults, the others untouched, and there the independent
    covariance of eq. 2.7 gives the result's quantities."""
    car = quarter_car(**QCAR, damper=dampers.Linear(c=1500.0))
    res = design.optimize(
        car, QBOX, "body_acc_w", {"susp_defl": 0.012}, config=design.DesignConfig(n_starts=1)
    )
    tuned = res.apply(car)
    for k, v in car.params.items():
        assert tuned.params[k] == (res.params[k] if k in res.params else v), k
    p = tuned.params
    indep = quarter_car_rms(p["ms"], p["mu"], p["ks"], p["cs"], p["kt"], weighted=True)
    assert res.quantities["body_acc_w"] == pytest.approx(indep["body_acc"], rel=1e-9)
    assert res.quantities["susp_defl"] == pytest.approx(indep["susp_defl"], rel=1e-9)

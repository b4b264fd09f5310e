"""The integration kernel (suspopt._integrators) against closed forms and scipy.

RK4's order and its stability polynomial, the exact step against scipy's matrix
exponential and lsim, Radau IIA's order, stability function and L-stability, the
substep choice and the stability checks at rest and along a run.
"""

import ast
import math
import re
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from suspopt import _integrators as K
from suspopt.errors import SolverError, SuspoptWarning
from suspopt.models import dampers, single_dof

ROOT = Path(__file__).resolve().parents[1]


def scalar_rhs(expr_of):
    """A casadi Function f(x, u, w, p) of scalars (w of any size) from ``expr_of``."""
    x, u, p = ca.SX.sym("x"), ca.SX.sym("u", 0), ca.SX.sym("p")
    w = ca.SX.sym("w", 2)
    return ca.Function("f", [x, u, w, p], [expr_of(x, w, p)])


def num(e) -> float:
    """The value of a constant CasADi expression (SX or DM)."""
    return float(ca.evalf(ca.SX(e)))


def base_dof(c=40.0, k=400.0, m=1.0):
    return single_dof(m=m, k=k, damper=dampers.Linear(c=c))


def run_steps(step, x0, W, h, p):
    """Apply a step Function over the columns of W (sample k to k+1), return all states."""
    N = W.shape[1] - 1
    Xs = np.array(step.mapaccum("sim", N)(x0, np.zeros((0, N)), W[:, :-1], W[:, 1:], h, p))
    return np.hstack([np.asarray(x0, float)[:, None], Xs.reshape(len(x0), N)])


# ------------------------------------------------------------------------- RK4
def test_rk4_is_fourth_order_on_a_linear_oscillator_against_its_closed_form():
    """z'' = -ω² z from z = 1, z' = 0: z(t) = cos ωt. Halving the step (or doubling the
    substeps on the same grid) divides the error at T by 2⁴ = 16 (T off the peaks, where
    the phase error shows)."""
    om = 2.0 * math.pi
    car = single_dof(m=1.0, k=om**2, damper=dampers.Linear(c=0.0), excitation="force")
    p = car.param_values(None)
    T = 1.3

    def error(h, substeps):
        N = round(T / h)
        X = run_steps(K.rk4_step(car, substeps), np.array([1.0, 0.0]), np.zeros((1, N + 1)), h, p)
        return abs(X[0, -1] - math.cos(om * T))

    e1, e2, e4 = error(0.02, 1), error(0.01, 1), error(0.005, 1)
    assert 15.0 < e1 / e2 < 17.0
    assert 15.5 < e2 / e4 < 16.5
    assert 15.0 < error(0.02, 1) / error(0.02, 2) < 17.0


def test_rk4_with_substeps_on_a_sampled_road_converges_at_fourth_order_to_lsim():
    """A damped base-excited mass on a road linear between samples: scipy's lsim (first-
    order hold) is exact for that input; the RK4 error falls 16-fold per doubling of the
    substeps, so the road is interpolated linearly inside every substep."""
    car = base_dof()
    p = car.param_values(None)
    h = 0.01
    t = np.arange(0.0, 1.0 + h / 2, h)
    rng = np.random.default_rng(3)
    zr = np.cumsum(rng.normal(0.0, 1e-3, t.size))
    zr_dot = np.gradient(zr, t)
    W = np.vstack([zr, zr_dot])
    A = np.array([[0.0, 1.0], [-400.0, -40.0]])
    B = np.array([[0.0, 0.0], [400.0, 40.0]])
    _, _, ref = scipy.signal.lsim((A, B, np.eye(2), np.zeros((2, 2))), W.T, t, interp=True)
    errs = [
        np.max(np.abs(run_steps(K.rk4_step(car, s), np.zeros(2), W, h, p) - ref.T))
        for s in (2, 4, 8)
    ]
    assert 15.0 < errs[0] / errs[1] < 17.5
    assert 15.0 < errs[1] / errs[2] < 17.5


@given(
    x0=st.floats(-10, 10),
    w0=st.floats(-10, 10),
    w1=st.floats(-10, 10),
    h=st.floats(1e-4, 10.0),
    substeps=st.integers(1, 5),
)
@settings(max_examples=50, deadline=None)
def test_rk4_integrates_a_road_linear_in_time_exactly(x0, w0, w1, h, substeps):
    """x' = w with w linear over the interval: x(h) = x0 + h (w0 + w1) / 2; with a rate
    pair the velocity is the displacement's difference quotient: x(h) = x0 + q1 - q0."""
    f = scalar_rhs(lambda x, w, p: w[0])
    x1 = num(K.rk4_advance(f, x0, ca.SX(0, 1), ca.DM([w0, 0]), ca.DM([w1, 0]), h, 0.0, substeps))
    assert x1 == pytest.approx(x0 + h * (w0 + w1) / 2, rel=1e-12, abs=1e-12 * (1 + abs(h * w1)))
    g = scalar_rhs(lambda x, w, p: w[1])  # x' = the velocity row, taken from the displacement
    x2 = K.rk4_advance(
        g, x0, ca.SX(0, 1), ca.DM([w0, 123.0]), ca.DM([w1, -7.0]), h, 0.0, substeps, rate=((1, 0),)
    )
    assert num(x2) == pytest.approx(x0 + w1 - w0, rel=1e-12, abs=1e-11)


def rk4_stability_polynomial(z):
    return 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24


def test_rk4_limit_lies_inside_the_stability_polynomials_real_axis_root():
    """R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 returns to 1 on the negative real axis at
    z = -2.785 (the real root of (R(z) - 1) / z): the refusal limit 2.5 is inside it,
    and one RK4 step of x' = λx multiplies x by R(λh) (less than 1 in magnitude just
    inside the root, more just outside)."""
    roots = np.roots([1 / 24, 1 / 6, 1 / 2, 1.0])  # (R(z) - 1) / z = 0
    real = roots[np.abs(roots.imag) < 1e-9].real
    assert real.size == 1 and 2.785 < -real[0] < 2.786
    assert K.RK4_LIMIT < -real[0] < 1.15 * K.RK4_LIMIT
    f = scalar_rhs(lambda x, w, p: p * x)
    for z in (-0.5, -K.RK4_LIMIT, -2.78, -2.79, -4.0):
        amp = num(K.rk4_advance(f, 1.0, ca.SX(0, 1), ca.DM.zeros(2), ca.DM.zeros(2), 1.0, z, 1))
        assert amp == pytest.approx(rk4_stability_polynomial(z), rel=1e-12)
        assert (abs(amp) < 1.0) == (z > real[0])


# ----------------------------------------------------------------- exact step
def test_exact_step_against_scipy_expm_zoh_and_lsim():
    """Φ = expm(A h); Γ0, the response to w held at w0, is scipy's zero-order-hold input
    matrix; the whole step with w linear from w0 to w1 is lsim's first-order hold."""
    c, k, m, h = 40.0, 400.0, 2.0, 0.03
    car = base_dof(c=c, k=k, m=m)
    A = np.array([[0.0, 1.0], [-k / m, -c / m]])
    B = np.array([[0.0, 0.0], [k / m, c / m]])
    theta = K.linear_theta(car, car.param_values(None), h)
    Phi, G0 = theta[:4].reshape(2, 2, order="F"), theta[4:8].reshape(2, 2, order="F")
    np.testing.assert_allclose(Phi, scipy.linalg.expm(A * h), rtol=1e-12, atol=1e-14)
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, np.eye(2), np.zeros((2, 2))), h, "zoh")
    np.testing.assert_allclose(Phi, Ad, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(G0, Bd, rtol=1e-10, atol=1e-14)
    rng = np.random.default_rng(7)
    for _ in range(5):
        x0, w0, w1 = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
        x1 = np.array(K.linear_step(car)(x0, np.zeros(0), w0, w1, h, theta)).ravel()
        sys = (A, B, np.eye(2), np.zeros((2, 2)))
        _, _, ref = scipy.signal.lsim(sys, np.vstack([w0, w1]), [0.0, h], X0=x0, interp=True)
        np.testing.assert_allclose(x1, ref[-1], rtol=1e-10, atol=1e-12)


# ---------------------------------------------------------------------- Radau
def radau_step(f, x0, w0, w1, h, p):
    """One Radau IIA step of a scalar f linear in x: its two stage equations solved."""
    xc, x1 = ca.SX.sym("xc"), ca.SX.sym("x1")
    r = ca.vertcat(*K.radau_residuals(f, x0, xc, x1, ca.SX(0, 1), w0, w1, h, p))
    z = ca.vertcat(xc, x1)
    J, r0 = ca.Function("J", [z], [ca.jacobian(r, z), r])(ca.DM.zeros(2))
    return np.linalg.solve(np.array(J), -np.array(r0).ravel())  # exact: r is affine in z


def radau_stability_function(z):
    """Two-stage Radau IIA: R(z) = (1 + z/3) / (1 - 2z/3 + z²/6) (Hairer & Wanner II)."""
    return (1 + z / 3) / (1 - 2 * z / 3 + z**2 / 6)


def test_radau_tableau_is_the_two_stage_radau_iia():
    """Nodes 1/3, 1 (the right Radau points); A = [[5/12, -1/12], [3/4, 1/4]]; row sums
    equal the nodes; b = A's last row (stiffly accurate)."""
    A = np.array(K.RADAU_A)
    np.testing.assert_allclose(A, [[5 / 12, -1 / 12], [3 / 4, 1 / 4]], rtol=1e-15)
    np.testing.assert_allclose(A.sum(axis=1), K.RADAU_C, rtol=1e-15)
    np.testing.assert_allclose(K.RADAU_B, A[1], rtol=0)
    # the Radau right points of s = 2: roots of d/dx [x² (x - 1)] ... = P2(2x-1) - P1(2x-1)
    np.testing.assert_allclose(sorted(np.roots([3.0, -4.0, 1.0])), K.RADAU_C, rtol=1e-14)


def test_radau_is_third_order_against_the_closed_form():
    """y' = λy: one step is R(λh) of the closed-form stability function; over [0, 1]
    the error against e^λ falls 2³ = 8-fold per halving of the step."""
    lam = -2.0
    f = scalar_rhs(lambda x, w, p: p * x)
    for z in (-0.1, -1.0, -3.0):
        xc, x1 = radau_step(f, 1.0, ca.DM.zeros(2), ca.DM.zeros(2), 1.0, z)
        assert x1 == pytest.approx(radau_stability_function(z), rel=1e-12)

    def error(n):
        x = 1.0
        for _ in range(n):
            x = radau_step(f, x, ca.DM.zeros(2), ca.DM.zeros(2), 1.0 / n, lam)[1]
        return abs(x - math.exp(lam))

    e = [error(n) for n in (8, 16, 32)]
    assert 7.0 < e[0] / e[1] < 9.0
    assert 7.5 < e[1] / e[2] < 8.5


def test_radau_is_l_stable_where_rk4_explodes():
    """Stiff y' = λy with λh from -1e2 to -1e6: the true solution is ~0; Radau's R(z) ->
    0 like 2/z (L-stable), RK4's stability polynomial grows like z⁴/24."""
    f = scalar_rhs(lambda x, w, p: p * x)
    for z in (-1e2, -1e4, -1e6):
        x1 = radau_step(f, 1.0, ca.DM.zeros(2), ca.DM.zeros(2), 1.0, z)[1]
        assert abs(x1) <= 2.1 / abs(z)
        assert x1 == pytest.approx(radau_stability_function(z), rel=1e-9)
        rk4 = num(K.rk4_advance(f, 1.0, ca.SX(0, 1), ca.DM.zeros(2), ca.DM.zeros(2), 1.0, z, 1))
        assert abs(rk4) > z**4 / 25


def test_radau_uses_the_road_at_its_nodes():
    """x' = w with w linear: the collocation polynomial (degree 2) is exact, at the end
    and at the inner node h/3: x(h/3) = x0 + h/3 w0 + (h/3)² (w1 - w0) / (2h)."""
    f = scalar_rhs(lambda x, w, p: w[0])
    x0, w0, w1, h = 0.3, 2.0, -5.0, 0.7
    xc, x1 = radau_step(f, x0, ca.DM([w0, 0]), ca.DM([w1, 0]), h, 0.0)
    assert x1 == pytest.approx(x0 + h * (w0 + w1) / 2, rel=1e-12)
    assert xc == pytest.approx(x0 + h / 3 * w0 + (h / 3) ** 2 * (w1 - w0) / (2 * h), rel=1e-12)


# ----------------------------------------------------------- stability checks
def fastest_closed_form(m, k, c):
    """Largest |λ| of m z'' + c z' + k z = 0."""
    disc = c**2 - 4 * m * k
    if disc >= 0:
        return (c + math.sqrt(disc)) / (2 * m)
    return math.sqrt(k / m)  # complex pair on the circle of radius sqrt(k/m)


DOF = base_dof()


@given(
    c=st.floats(0.0, 1e5),
    k=st.floats(1.0, 1e6),
    h=st.floats(1e-5, 1e-1),
    substeps=st.integers(1, 50),
)
@settings(max_examples=60, deadline=None)
def test_the_checks_refuse_exactly_past_the_limit_and_name_the_substeps_that_suffice(
    c, k, h, substeps
):
    """At rest (a linear model: SolverError) and along a run, a step is refused iff
    |λ| h / substeps > 2.5 for the closed-form fastest mode; the substeps named are the
    fewest that reach |λ| h <= 2.5 (at rest) or <= 1 (along the run)."""
    lam = fastest_closed_form(1.0, k, c)
    ratio = lam * h / substeps
    assume(abs(ratio - K.RK4_LIMIT) > 1e-6 * K.RK4_LIMIT)
    p = DOF.param_values({"k": k, "c": c})
    assert K.fastest_mode_at_rest(DOF, p) == pytest.approx(lam, rel=1e-9)
    H = np.full(3, h)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SuspoptWarning)  # a step long for the inputs
        if ratio > K.RK4_LIMIT:
            with pytest.raises(SolverError, match="beyond its stability limit") as err:
                K.check_at_rest("where", DOF, p, H, substeps, "rk4")
            n = int(re.search(r"substeps >= (\d+)", str(err.value)).group(1))
            assert lam * h / n <= K.RK4_LIMIT * (1 + 1e-12)
            assert n == 1 or lam * h / (n - 1) > K.RK4_LIMIT
        else:
            K.check_at_rest("where", DOF, p, H, substeps, "rk4")
    X, U, W = np.zeros((2, 4)), np.zeros((0, 4)), np.zeros((2, 4))
    if ratio > K.RK4_LIMIT:
        with pytest.raises(SolverError, match=r"where: so it reached a mode .* too fast") as err:
            K.check_along("where", "so it reached", DOF, p, X, U, W, h, substeps)
        n = int(re.search(r"substeps >= (\d+)", str(err.value)).group(1))
        assert lam * h / n <= 1.0 + 1e-12 and (n == 1 or lam * h / (n - 1) > 1.0)
    else:
        K.check_along("where", "so it reached", DOF, p, X, U, W, h, substeps)


@given(c=st.floats(0.0, 1e7), h=st.floats(1e-5, 1e-2))
@settings(max_examples=40, deadline=None)
def test_the_substep_choice_reaches_lambda_h_one_and_refuses_past_the_cap(c, h):
    lam = fastest_closed_form(1.0, 400.0, c)
    p = DOF.param_values({"c": c})
    need = lam * h
    assume(abs(need - round(need)) > 1e-6 * max(need, 1.0))
    if math.ceil(need) > K.MAX_SUBSTEPS:
        with pytest.raises(ValueError, match=r"where: .* needs \d+ RK4 steps per dt = "):
            K.choose_substeps("where", DOF, p, h, step="dt")
        return
    n = K.choose_substeps("where", DOF, p, h, step="dt")
    assert n >= 1 and lam * h / n <= 1.0 and (n == 1 or lam * h / (n - 1) > 1.0)


def test_a_nonlinear_model_past_the_limit_at_rest_is_warned_not_refused():
    car = single_dof(m=1.0, k=400.0, damper=dampers.Asymmetric(c_bump=1e4, c_rebound=2e4))
    p = car.param_values(None)
    with pytest.warns(SuspoptWarning, match=r"too fast for the RK4 step .* may not be valid"):
        K.check_at_rest("where", car, p, np.full(2, 1e-3), 1, "rk4")


# --------------------------------------------------------------- grid and inputs
def test_grid_and_signal_errors_name_the_entry_point():
    with pytest.raises(ValueError, match=r"^f: t must be strictly increasing \[s\]; t\[1\]"):
        K.time_grid([0.0, 1.0, 1.0], "f")
    t = np.linspace(0.0, 1.0, 5)
    with pytest.raises(ValueError, match=r"^f: unknown w name 'zz'; available: zr, zr_dot"):
        K.signals("w", ("zr", "zr_dot"), {"zz": 1.0}, t, "f")
    got = K.signals("w", ("zr", "zr_dot"), {"zr": 3.0 * t}, t)
    np.testing.assert_allclose(got[1], 3.0)  # the velocity of a ramp


def test_no_module_imports_a_private_name_of_the_integration_kernel_or_simulate():
    bad = []
    for path in (ROOT / "suspopt").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").rsplit(".", 1)[-1] in (
                "simulate",
                "_integrators",
            ):
                bad += [f"{path.name}: {a.name}" for a in node.names if a.name.startswith("_")]
    assert bad == []

"""The semi-active MPC's QP against an independent formulation, preview, fallback, back ends."""

import cvxpy as cp
import numpy as np
import pytest
import scipy.linalg

from suspopt.control import Plant, Skyhook, Weights, evaluate
from suspopt.models import quarter_car
from suspopt.models.semiactive import SemiActive, band
from suspopt.mpc import MPCConfig, SemiActiveMPC
from suspopt.road import bump, iso8608

MS, MU, KS, KT = 250.0, 35.0, 16e3, 160e3
C_MIN, C_MAX = 300.0, 4000.0
CAR = quarter_car(ms=MS, mu=MU, ks=KS, kt=KT, damper=SemiActive(c_min=C_MIN, c_max=C_MAX))
TIGHT = {"eps_abs": 1e-8, "eps_rel": 1e-8, "max_iter": 200000, "polishing": True}
X_MOVING = np.array([0.01, 0.25, -0.004, -0.3])


def bump_preview(N, start, dt=0.005, speed=20.0, length=1.0, height=0.03):
    """Road samples at the N + 1 stages: a half-sine bump reached at stage ``start``."""
    s = speed * dt * (np.arange(N + 1) - start)
    inside = (s >= 0) & (s <= length)
    zr = np.where(inside, height * np.sin(np.pi * s / length), 0.0)
    zr_dot = np.where(inside, height * np.pi / length * speed * np.cos(np.pi * s / length), 0.0)
    return np.vstack([zr, zr_dot])


def oracle_plan(x0, W, *, dt, N, weights, travel_max, travel_weight):
    """The MPC problem written out with states as variables (not condensed), from the
    matrices of eq. 2.7 with an ideal force, Van Loan discretisation and scipy's DARE.
    """
    A = np.array(
        [[0, 1, 0, 0], [-KS / MS, 0, KS / MS, 0], [0, 0, 0, 1], [KS / MU, 0, -(KS + KT) / MU, 0]]
    )
    B = np.array([[0.0], [1 / MS], [0], [-1 / MU]])
    Bw = np.array([[0.0, 0.0], [0, 0], [0, 0], [KT / MU, 0]])
    n, m = 4, 3
    M = np.zeros((n + m + 2, n + m + 2))
    M[:n, :n], M[:n, n : n + 1], M[:n, n + 1 : n + 3] = A * dt, B * dt, Bw * dt
    M[n + 1 : n + 3, n + 3 : n + 5] = np.eye(2)
    E = scipy.linalg.expm(M)
    Phi, Gam, G0, G1 = E[:n, :n], E[:n, n : n + 1], E[:n, n + 1 : n + 3], E[:n, n + 3 : n + 5]
    w_acc, w_defl = weights.outputs["body_acc"], weights.outputs["susp_defl"]
    Cz = np.vstack([A[1], [1, 0, -1, 0]])
    Dz = np.array([[1 / MS], [0.0]])
    Wz = np.diag([w_acc, w_defl])
    Q, Nx, R = Cz.T @ Wz @ Cz, Cz.T @ Wz @ Dz, Dz.T @ Wz @ Dz + weights.force
    R = R + 1e-12 * R
    P = scipy.linalg.solve_discrete_are(Phi, Gam, Q, R, s=Nx)
    # free response (zero forces): the velocities that set the band of each stage
    xf = [x0]
    for k in range(N):
        xf.append(Phi @ xf[-1] + G0 @ W[:, k] + G1 @ (W[:, k + 1] - W[:, k]))
    v_hat = np.array([x[1] - x[3] for x in xf[:N]])
    lo, hi = band(v_hat, C_MIN, C_MAX)
    x = cp.Variable((n, N + 1))
    F = cp.Variable(N)
    s = cp.Variable(N, nonneg=True)
    cons = [x[:, 0] == x0]
    cost = 0
    for k in range(N):
        cons.append(
            x[:, k + 1]
            == Phi @ x[:, k] + Gam[:, 0] * F[k] + G0 @ W[:, k] + G1 @ (W[:, k + 1] - W[:, k])
        )
        acc = (-KS * (x[0, k] - x[2, k]) + F[k]) / MS
        cost += w_acc * acc**2 + w_defl * (x[0, k] - x[2, k]) ** 2 + weights.force * F[k] ** 2
        cons += [F[k] >= lo[k], F[k] <= hi[k]]
        d = x[0, k + 1] - x[2, k + 1]
        cons += [d <= travel_max + s[k], d >= -travel_max - s[k]]
    xt = x[:, N] - np.array([1.0, 0, 1.0, 0]) * W[0, N]
    cost += cp.quad_form(xt, P) + travel_weight * (cp.sum(s) + cp.sum_squares(s) / travel_max)
    cp.Problem(cp.Minimize(cost), cons).solve(solver=cp.CLARABEL)
    return F.value


@pytest.mark.parametrize("start", [5, 12])
def test_plan_equals_the_uncondensed_problem(start):
    weights = Weights(outputs={"body_acc": 1.0, "susp_defl": 3e3}, force=1e-8)
    cfg = MPCConfig(
        horizon=20, weights=weights, travel_max=0.006, travel_weight=1e3, solver_options=TIGHT
    )
    W = bump_preview(20, start)
    plan = SemiActiveMPC(CAR, config=cfg).plan(x=X_MOVING, w_ahead=W)
    ref = oracle_plan(
        X_MOVING, W, dt=0.005, N=20, weights=weights, travel_max=0.006, travel_weight=1e3
    )
    scale = np.abs(ref).max()
    np.testing.assert_allclose(plan.forces[0], ref, atol=1e-4 * scale)
    # the applied force lies in the exact band at the measured velocity
    lo, hi = band(X_MOVING[1] - X_MOVING[3], C_MIN, C_MAX)
    assert lo - 1e-6 <= plan.forces[0, 0] <= hi + 1e-6


def test_previewed_bump_changes_the_plan_along_the_horizon():
    mpc = SemiActiveMPC(CAR, config=MPCConfig(solver_options=TIGHT))
    flat = mpc.plan(x=X_MOVING, w_ahead=np.zeros((2, 21))).forces[0]
    near = mpc.plan(x=X_MOVING, w_ahead=bump_preview(20, 5)).forces[0]
    far = mpc.plan(x=X_MOVING, w_ahead=bump_preview(20, 15)).forces[0]
    # the first force (applied now, before the wheel meets the bump) already differs
    assert abs(near[0] - flat[0]) > 1.0 and abs(far[0] - flat[0]) > 0.1
    assert abs(near[0] - far[0]) > 0.1  # where the bump is along the horizon matters
    # without preview the road ahead is level: the bump in the preview is ignored
    blind = SemiActiveMPC(CAR, config=MPCConfig(preview=False, solver_options=TIGHT))
    np.testing.assert_allclose(
        blind.plan(x=X_MOVING, w_ahead=bump_preview(20, 5)).forces,
        blind.plan(x=X_MOVING, w_ahead=np.zeros((2, 21))).forces,
        atol=1e-6,
    )


def test_closed_loop_reacts_to_a_bump_before_the_wheel_reaches_it():
    """Same road with and without a bump at 20 m (the wheel, starting at 0 m, reaches it
    at t = 1 s at 20 m/s): the preview MPC's forces split from the bump-free run when the
    bump enters its 100 ms horizon, before the wheel reaches it; without preview only
    once the wheel is on it.
    """
    base = iso8608("C", 60.0, 0.05, seed=3)
    bumpy = base.with_event(20.0, bump(1.0, 0.03))
    t_bump = 1.0
    first = {}
    for preview in (True, False):
        mpc = SemiActiveMPC(CAR, config=MPCConfig(preview=preview))
        a, b = (
            evaluate(CAR, mpc, road=r, speed_mps=20.0, duration_s=1.2).runs[0]
            for r in (base, bumpy)
        )
        split = np.abs(b.realised[0] - a.realised[0]) > 1e-6
        assert split.any()
        first[preview] = a.trajectory.t[np.argmax(split)]
    assert t_bump - 0.1 - 0.006 <= first[True] < t_bump - 0.02
    assert first[False] >= t_bump - 0.006


def test_fallback_is_counted_and_passive():
    mpc = SemiActiveMPC(
        CAR,
        config=MPCConfig(backend="osqp", solver_options={"max_iter": 1, "check_termination": 1}),
    )
    ev = evaluate(CAR, mpc, road=iso8608("C", 40.0, 0.05, seed=1), speed_mps=20.0, duration_s=0.2)
    run = ev.runs[0]
    assert run.fallbacks == 40 and ev.table[0]["fallbacks"] == 40
    c_mid = 0.5 * (C_MIN + C_MAX)
    v0 = run.velocity[0, ::5][:40]
    np.testing.assert_allclose(run.commands[0], -c_mid * v0, atol=1e-9)
    assert run.metrics["max_band_distance_N"] <= 1e-9


@pytest.mark.parametrize("backend", ["daqp", "osqp"])
def test_fallback_uses_the_previous_plan_shifted(backend):
    pol = SemiActiveMPC(CAR, config=MPCConfig(backend=backend)).policy()
    plant = pol.mpc.plant
    y = np.asarray(plant.measure(X_MOVING, [C_MIN], [0.0, 0.0], plant.p), dtype=float).ravel()
    iv = plant.velocity_index[0]
    W = np.zeros((2, 21))
    pol(0.0, y, X_MOVING, W)
    plan = pol.F_plan.copy()
    if pol._fast is not None:  # the compiled step reports daqp's iteration limit
        pol._fast = (lambda x, w, y, have_plan: -4, pol._fast[1])
        status = "iteration limit"
    else:
        pol.backend.step = lambda theta, F_nom, z: (None, False, "forced failure", 0.0)
        status = "forced failure"
    F = pol(0.005, y, X_MOVING, W)
    lo, hi = band(y[iv], C_MIN, C_MAX)
    assert F[0] == pytest.approx(np.clip(plan[1], lo, hi))
    assert pol.fallbacks == 1 and pol.last_fallback and pol.last_status == status


class _Recorder:
    """Proxy of the OSQP extension object that records which methods are called."""

    def __init__(self, core):
        self.core, self.calls = core, []

    def __getattr__(self, name):
        self.calls.append(name)
        return getattr(self.core, name)


def test_real_time_path_updates_only_vectors():
    pol = SemiActiveMPC(CAR, config=MPCConfig(backend="osqp")).policy()
    rec = _Recorder(pol.backend._core)
    pol.backend._core = rec
    plant = pol.mpc.plant
    y = np.zeros(len(plant.measurement_names))
    rng = np.random.default_rng(0)
    for k in range(10):
        x = X_MOVING * (1 + 0.1 * rng.standard_normal(4))
        pol(0.005 * k, y, x, np.zeros((2, 21)))
    assert set(rec.calls) <= {"update_data_vec", "warm_start", "solve", "info", "solution"}
    assert rec.calls.count("update_data_vec") == 10 and rec.calls.count("warm_start") == 9


def test_cvxpy_back_end_is_the_same_qp():
    cfg = dict(solver_options={"eps_abs": 1e-7, "eps_rel": 1e-7, "max_iter": 100000})
    W = bump_preview(20, 8)
    a = SemiActiveMPC(CAR, config=MPCConfig(**cfg)).plan(x=X_MOVING, w_ahead=W)
    b = SemiActiveMPC(CAR, config=MPCConfig(backend="cvxpy", **cfg)).plan(x=X_MOVING, w_ahead=W)
    np.testing.assert_allclose(b.forces, a.forces, atol=1e-3 * np.abs(a.forces).max())
    pol = SemiActiveMPC(CAR, config=MPCConfig(backend="cvxpy")).policy()
    assert pol.backend.problem.is_dpp()


def test_affine_band_keeps_the_plan_in_the_band_of_its_own_velocity():
    cfg = MPCConfig(band="affine", solver_options=TIGHT)
    plan = SemiActiveMPC(CAR, config=cfg).plan(x=X_MOVING, w_ahead=bump_preview(20, 5))
    lo, hi = band(plan.velocity[0], C_MIN, C_MAX)
    scale = np.abs(plan.forces).max()
    # the planned forces are admissible for the planned velocities (slacks unused here)
    assert np.all(plan.forces[0] >= lo - 1e-4 * scale) and np.all(
        plan.forces[0] <= hi + 1e-4 * scale
    )


def test_mpc_on_a_force_commanded_damper_with_lag():
    car = quarter_car(
        ms=MS,
        mu=MU,
        ks=KS,
        kt=KT,
        damper=SemiActive(c_min=C_MIN, c_max=C_MAX, tau=0.01, command="force"),
    )
    ev = evaluate(
        car,
        [SemiActiveMPC(car), Skyhook()],
        road=iso8608("C", 40.0, 0.05, seed=2),
        speed_mps=20.0,
        duration_s=0.5,
    )
    assert all(r["max_band_distance_N"] <= 1e-9 and r["fallbacks"] == 0 for r in ev.table)


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(solver_options={"eps": 1e-3}), TypeError, "unknown solver option 'eps'"),
        (dict(horizon=0), ValueError, "horizon must be an integer >= 1"),
        (dict(horizon=2.5), TypeError, "horizon must be an integer"),
        (dict(backend="qpoases"), ValueError, "unknown backend"),
        (dict(band="exact"), ValueError, "unknown band"),
        (dict(dt=-0.005), ValueError, "dt must be finite and > 0"),
        (dict(travel_max=0.0), ValueError, "travel_max must be finite and > 0"),
    ],
)
def test_bad_config(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        MPCConfig(**kwargs)


def test_bad_plan_input_and_plant_mismatch():
    mpc = SemiActiveMPC(CAR)
    with pytest.raises(ValueError, match="w_ahead must have shape"):
        mpc.plan(w_ahead=np.zeros((2, 3)))
    other = quarter_car(
        ms=MS, mu=MU, ks=KS, kt=KT, damper=SemiActive(c_min=C_MIN, c_max=C_MAX, tau=0.01)
    )
    assert mpc.bind(Plant(other)).ix.tolist() == [0, 1, 2, 3]  # the lag state is ignored
    with pytest.raises(TypeError, match="model must be a suspopt Model"):
        SemiActiveMPC("car")


def test_lagged_force_model_is_the_quarter_car_with_a_first_order_force():
    """tau F' = F_req - F beside eq. 2.7 with an ideal force: written out by hand."""
    tau = 0.015
    car = quarter_car(
        ms=MS, mu=MU, ks=KS, kt=KT, damper=SemiActive(c_min=C_MIN, c_max=C_MAX, tau=tau)
    )
    ss = Plant(car).lagged_force_model()
    A = np.array(
        [
            [0, 1, 0, 0, 0],
            [-KS / MS, 0, KS / MS, 0, 1 / MS],
            [0, 0, 0, 1, 0],
            [KS / MU, 0, -(KS + KT) / MU, 0, -1 / MU],
            [0, 0, 0, 0, -1 / tau],
        ]
    )
    np.testing.assert_allclose(ss.A, A, atol=1e-9)
    np.testing.assert_allclose(ss.B[:, 0], [0, 0, 0, 0, 1 / tau], atol=1e-12)
    i = ss.output_names.index("body_acc")
    np.testing.assert_allclose(ss.C[i], A[1], atol=1e-9)  # the realised force, not the request
    assert ss.D[i, 0] == 0.0 and ss.state_names[-1] == "F_lag"


def test_predicting_the_lag_lowers_the_cost_on_a_lagging_damper():
    car = quarter_car(
        ms=MS, mu=MU, ks=KS, kt=KT, damper=SemiActive(c_min=C_MIN, c_max=C_MAX, tau=0.015)
    )
    ev = evaluate(
        car,
        {
            "blind": SemiActiveMPC(car, config=MPCConfig(lag=False)),
            "lag": SemiActiveMPC(car, config=MPCConfig(lag=True)),
        },
        road=iso8608("C", 20.0 * 3 + 60.0, 0.05, seed=1),
        speed_mps=20.0,
        duration_s=3.0,
        weights=MPCConfig().weights,
    )
    cost = {r["controller"]: r["cost"] for r in ev.table}
    assert cost["lag"] < cost["blind"]
    assert all(r["max_band_distance_N"] < 1e-9 for r in ev.table)


def test_the_public_osqp_interface_gives_the_same_commands_as_the_fast_path(monkeypatch):
    """The MPC calls OSQP's extension object directly when it can; an osqp release without
    it falls back to the public API (update, warm_start, solve), which must act the same."""
    from suspopt.control import evaluate
    from suspopt.models import quarter_car
    from suspopt.models.semiactive import SemiActive
    from suspopt.mpc import MPCConfig, SemiActiveMPC
    from suspopt.mpc.backends import OSQPBackend as _OSQPBackend
    from suspopt.road import iso8608

    car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=SemiActive(300.0, 4000.0))
    road = iso8608("C", 40.0, 0.05, seed=2)

    def run():
        mpc = SemiActiveMPC(car, config=MPCConfig(horizon=10, backend="osqp"))
        ev = evaluate(car, mpc, road=road, speed_mps=20.0, duration_s=0.3)
        return ev.runs[0].commands

    fast = run()
    monkeypatch.setattr(_OSQPBackend, "PRIVATE_FAST_PATH", False)
    seen = []
    original = _OSQPBackend.reset

    def reset(self):
        original(self)
        seen.append(self._core)

    monkeypatch.setattr(_OSQPBackend, "reset", reset)
    public = run()
    assert seen and all(core is None for core in seen)
    np.testing.assert_allclose(public, fast, rtol=1e-9, atol=1e-9 * np.abs(fast).max())

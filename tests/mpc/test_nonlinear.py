"""The nonlinear MPC against an independent single-shooting formulation, preview, valve
lag in the prediction, fallback, admissibility on every vehicle.

The oracle writes the quarter car of eq. 2.7 with the bilinear damper F = -c v in numpy,
integrates it with its own RK4, takes the terminal weight from scipy's DARE of the
force-input model and minimises over the coefficients with SLSQP.
"""

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
from hypothesis import given, settings
from hypothesis import strategies as st

from suspopt.control import Passive, Plant, Weights, evaluate
from suspopt.errors import SolverError
from suspopt.models import full_car, half_truck, quarter_car
from suspopt.models.dampers import Linear
from suspopt.models.presets import MIDSIZE_CAR, TRACTOR_SEMITRAILER
from suspopt.models.semiactive import SemiActive, band_distance
from suspopt.mpc import MPCConfig, NMPCConfig, NonlinearMPC, SemiActiveMPC
from suspopt.road import bump, iso8608, two_tracks

MS, MU, KS, KT = 250.0, 35.0, 16e3, 160e3
C_MIN, C_MAX = 300.0, 4000.0
DT = 0.005
CAR = quarter_car(ms=MS, mu=MU, ks=KS, kt=KT, damper=SemiActive(c_min=C_MIN, c_max=C_MAX))
X_MOVING = np.array([0.01, 0.25, -0.004, -0.3])
WEIGHTS = Weights(outputs={"body_acc": 1.0, "susp_defl": 3e3})


def _rhs(x, c, zr):
    zs, vs, zu, vu = x
    F = -c * (vs - vu)
    fs = -KS * (zs - zu) + F
    return np.array([vs, fs / MS, vu, (-fs + KT * (zr - zu)) / MU]), fs / MS


def _rk4(x, c, zr0, zr1, h):
    k1, _ = _rhs(x, c, zr0)
    k2, _ = _rhs(x + h / 2 * k1, c, 0.5 * (zr0 + zr1))
    k3, _ = _rhs(x + h / 2 * k2, c, 0.5 * (zr0 + zr1))
    k4, _ = _rhs(x + h * k3, c, zr1)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _terminal_weight():
    A = np.array(
        [[0, 1, 0, 0], [-KS / MS, 0, KS / MS, 0], [0, 0, 0, 1], [KS / MU, 0, -(KS + KT) / MU, 0]]
    )
    B = np.array([[0.0], [1 / MS], [0], [-1 / MU]])
    M = np.zeros((5, 5))
    M[:4, :4], M[:4, 4:] = A * DT, B * DT
    E = scipy.linalg.expm(M)
    Phi, Gam = E[:4, :4], E[:4, 4:]
    Cz = np.vstack([A[1], [1, 0, -1, 0]])
    Dz = np.array([[1 / MS], [0.0]])
    Wz = np.diag([1.0, 3e3])
    Q, Nx, R = Cz.T @ Wz @ Cz, Cz.T @ Wz @ Dz, Dz.T @ Wz @ Dz
    return scipy.linalg.solve_discrete_are(Phi, Gam, Q, R * (1 + 1e-12), s=Nx)


def oracle_plan(x0, zr, N):
    """Coefficients c_0..c_{N-1} minimising the NMPC cost (travel limit inactive)."""
    P = _terminal_weight()

    def cost(c):
        x, J = np.array(x0, float), 0.0
        for k in range(N):
            _, acc = _rhs(x, c[k], zr[k])
            J += acc**2 + 3e3 * (x[0] - x[2]) ** 2
            x = _rk4(x, c[k], zr[k], zr[k + 1], DT)
        e = x - np.array([1.0, 0.0, 1.0, 0.0]) * zr[N]
        return J + e @ P @ e

    bounds = [(C_MIN, C_MAX)] * N
    res = scipy.optimize.minimize(
        cost,
        np.full(N, 0.5 * (C_MIN + C_MAX)),
        method="SLSQP",
        bounds=bounds,
        options={"ftol": 1e-14, "maxiter": 500},
    )
    assert res.success
    # The cost is flat along some commands (a few N s/m change it by 1e-5 of itself), and
    # SLSQP's stop there depends on rounding (BLAS threads): polish with L-BFGS-B.
    polished = scipy.optimize.minimize(
        cost, res.x, method="L-BFGS-B", bounds=bounds, options={"ftol": 1e-15, "gtol": 1e-12}
    )
    best = polished if polished.fun < res.fun else res
    return best.x, best.fun


def bump_preview(N, start, speed=20.0, length=1.0, height=0.03):
    s = speed * DT * (np.arange(N + 1) - start)
    inside = (s >= 0) & (s <= length)
    zr = np.where(inside, height * np.sin(np.pi * s / length), 0.0)
    zr_dot = np.where(inside, height * np.pi / length * speed * np.cos(np.pi * s / length), 0.0)
    return np.vstack([zr, zr_dot])


def _cfg(**kw):
    base = dict(horizon=8, weights=WEIGHTS, travel_max=0.5)
    base.update(kw)
    return NMPCConfig(**base)


@pytest.mark.parametrize(
    "cfg",
    [
        _cfg(method="ipopt", solver_options={"ipopt.tol": 1e-8}),
        _cfg(method="rti", rti_iterations=30, qp_solver="qrqp"),
        _cfg(method="rti", rti_iterations=30, qp_solver="qpoases"),
        _cfg(method="rti", rti_iterations=30, qp_solver="daqp"),
    ],
    ids=["ipopt", "sqp-qrqp", "sqp-qpoases", "sqp-daqp-condensed"],
)
@pytest.mark.parametrize("start", [2, 6])
def test_plan_equals_the_single_shooting_oracle(cfg, start):
    W = bump_preview(8, start)
    ref, ref_cost = oracle_plan(X_MOVING, W[0], 8)
    plan = NonlinearMPC(CAR, config=cfg).plan(x=X_MOVING, w_ahead=W)
    at_bound = (ref < C_MIN + 1.0) | (ref > C_MAX - 1.0)
    assert np.any(at_bound) and not np.all(at_bound)  # some bounds active, some stages free
    np.testing.assert_allclose(plan.commands[0], ref, atol=2e-3 * C_MAX)
    # predicted forces: the bilinear law along the predicted states
    v = plan.states[1, :-1] - plan.states[3, :-1]
    np.testing.assert_allclose(plan.forces[0], -plan.commands[0] * v, rtol=1e-6, atol=1e-9)


def test_previewed_bump_changes_the_first_command():
    mpc = NonlinearMPC(CAR, config=NMPCConfig(method="ipopt"))
    x = np.array([0.0, 0.05, 0.0, -0.05])
    flat = mpc.plan(x=x, w_ahead=np.zeros((2, 21))).commands[0]
    near = mpc.plan(x=x, w_ahead=bump_preview(20, 8)).commands[0]
    far = mpc.plan(x=x, w_ahead=bump_preview(20, 16)).commands[0]
    # the command applied now, before the wheel meets the bump, already differs
    assert abs(near[0] - flat[0]) > 10.0 and abs(near[0] - far[0]) > 1.0
    blind = NonlinearMPC(CAR, config=NMPCConfig(method="ipopt", preview=False))
    np.testing.assert_allclose(
        blind.plan(x=x, w_ahead=bump_preview(20, 8)).commands,
        blind.plan(x=x, w_ahead=np.zeros((2, 21))).commands,
        atol=1e-6,
    )


def test_valve_lag_is_predicted():
    """With tau > 0 the realised coefficient is the lag state, F_k = -(c_min + c_sa_k) v_k.

    c_sa follows the exact first-order response of the commands it receives.
    """
    tau = 0.015
    car = quarter_car(
        ms=MS, mu=MU, ks=KS, kt=KT, damper=SemiActive(c_min=C_MIN, c_max=C_MAX, tau=tau)
    )
    plan = NonlinearMPC(car, config=NMPCConfig(method="ipopt", horizon=10)).plan(
        x=np.append(X_MOVING, 0.0)
    )
    X, U = plan.states, plan.commands[0]
    i = car.state_names.index("c_sa")
    v = X[1, :-1] - X[3, :-1]
    np.testing.assert_allclose(plan.forces[0], -(C_MIN + X[i, :-1]) * v, rtol=1e-9)
    assert abs(plan.forces[0, 0]) < 1e-9 + C_MIN * abs(v[0]) * 1.0000001  # valve at rest
    # the lag state is (to RK4 accuracy) the exact response to the held command
    a = np.exp(-DT / tau)
    expect = a * X[i, :-1] + (1 - a) * (U - C_MIN)
    np.testing.assert_allclose(X[i, 1:], expect, atol=1e-3 * (C_MAX - C_MIN))


def test_lag_aware_nmpc_beats_the_lag_blind_qp_on_a_lagging_damper():
    car = quarter_car(
        ms=MS, mu=MU, ks=KS, kt=KT, damper=SemiActive(c_min=C_MIN, c_max=C_MAX, tau=0.015)
    )
    road = iso8608("C", 60.0 + 40.0, 0.05, seed=4)
    ev = evaluate(
        car,
        {
            "qp": SemiActiveMPC(car, config=MPCConfig()),
            "nmpc": NonlinearMPC(car, config=NMPCConfig()),
        },
        road=road,
        speed_mps=20.0,
        duration_s=1.5,
        weights=NMPCConfig().weights,
    )
    row = {r["controller"]: r for r in ev.table}
    assert row["nmpc"]["cost"] < 0.9 * row["qp"]["cost"]
    assert row["nmpc"]["fallbacks"] == 0
    assert row["nmpc"]["max_band_distance_N"] < 1e-9


@settings(max_examples=4)
@given(
    seed=st.integers(0, 1000),
    c_min=st.floats(100.0, 800.0),
    ratio=st.floats(3.0, 15.0),
    road_class=st.sampled_from(["B", "C", "D"]),
)
def test_realised_forces_are_admissible(seed, c_min, ratio, road_class):
    c_max = c_min * ratio
    car = quarter_car(ms=MS, mu=MU, ks=KS, kt=KT, damper=SemiActive(c_min=c_min, c_max=c_max))
    road = iso8608(road_class, 40.0, 0.05, seed=seed)
    ev = evaluate(
        car,
        NonlinearMPC(car, config=NMPCConfig(horizon=10)),
        road=road,
        speed_mps=20.0,
        duration_s=0.5,
    )
    run = ev.runs[0]
    F, v = run.realised, run.velocity
    eps = 1e-9 * (1.0 + c_max * v**2)
    assert np.all(F * v <= 1e-9)
    assert np.all((c_min * v**2 - eps <= -F * v) & (-F * v <= c_max * v**2 + eps))
    assert np.all(run.commands >= c_min) and np.all(run.commands <= c_max)


def test_failed_solves_fall_back_and_stay_admissible():
    mpc = NonlinearMPC(CAR, config=NMPCConfig(method="ipopt", solver_options={"ipopt.max_iter": 1}))
    with pytest.raises(SolverError, match="failed"):
        mpc.plan(x=X_MOVING)
    ev = evaluate(CAR, mpc, road=iso8608("C", 30.0, 0.05, seed=2), speed_mps=20.0, duration_s=0.2)
    run = ev.runs[0]
    assert run.fallbacks == run.t_control.size  # every step failed
    # previous plan while it lasts, then the passive command (the middle of the range)
    np.testing.assert_allclose(run.commands, 0.5 * (C_MIN + C_MAX))
    assert ev.table[0]["max_band_distance_N"] < 1e-9


def test_force_commanded_dampers_get_force_requests():
    car = quarter_car(
        ms=MS, mu=MU, ks=KS, kt=KT, damper=SemiActive(c_min=C_MIN, c_max=C_MAX, command="force")
    )
    mpc = NonlinearMPC(car, config=NMPCConfig(method="ipopt", horizon=10))
    plan = mpc.plan(x=X_MOVING)
    ref = NonlinearMPC(CAR, config=NMPCConfig(method="ipopt", horizon=10)).plan(x=X_MOVING)
    # planned by coefficient through the request -c v: the same plan as the coefficient damper
    np.testing.assert_allclose(plan.commands, ref.commands, rtol=1e-4, atol=1e-2)
    v = plan.states[1, :-1] - plan.states[3, :-1]
    assert np.all(band_distance(plan.forces[0], v, C_MIN, C_MAX) < 1e-6)
    ev = evaluate(car, mpc, road=iso8608("C", 30.0, 0.05, seed=2), speed_mps=20.0, duration_s=0.2)
    assert ev.table[0]["fallbacks"] == 0 and ev.table[0]["max_band_distance_N"] < 1e-9


@pytest.mark.slow
def test_full_car_and_truck_run_with_all_dampers():
    car = full_car(**MIDSIZE_CAR, dampers=SemiActive(c_min=300.0, c_max=4000.0))
    road = two_tracks("C", 80.0, 0.05, seed=1)
    ev = evaluate(
        car,
        [Passive(c=1500.0, dt=DT), NonlinearMPC(car, config=NMPCConfig(horizon=10))],
        road=road,
        speed_mps=20.0,
        duration_s=0.3,
    )
    nm = ev.table[1]
    assert nm["fallbacks"] == 0 and nm["max_band_distance_N"] < 1e-9
    assert Plant(car).n_channels == 4
    sa = SemiActive(c_min=2e3, c_max=3e4)
    truck = half_truck(
        **TRACTOR_SEMITRAILER, dampers={"front": Linear(c=1e4), "rear": sa, "trailer": sa}
    )
    road = iso8608("C", 120.0, 0.05, seed=1).with_event(30.0, bump(1.0, 0.03))
    ev = evaluate(
        truck,
        NonlinearMPC(truck, config=NMPCConfig(horizon=10)),
        road=road,
        speed_mps=20.0,
        duration_s=0.3,
    )
    assert ev.table[0]["fallbacks"] == 0 and ev.table[0]["max_band_distance_N"] < 1e-9


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"horizon": 0}, "horizon"),
        ({"method": "newton"}, "method"),
        ({"qp_solver": "gurobi"}, "qp_solver"),
        ({"rti_iterations": 0}, "rti_iterations"),
        ({"substeps": 1.5}, "substeps"),
        ({"integrator": "euler"}, "integrator"),
        ({"integrator": "radau", "qp_solver": "daqp"}, "qp_solver"),
        ({"dt": -1.0}, "dt"),
        ({"travel_max": 0.0}, "travel_max"),
    ],
)
def test_bad_settings_are_rejected(kw, match):
    with pytest.raises(ValueError, match=match):
        NMPCConfig(**kw)


def test_unknown_solver_option_is_a_clear_error():
    mpc = NonlinearMPC(CAR, config=NMPCConfig(method="ipopt", solver_options={"ipopt.nope": 1}))
    with pytest.raises(ValueError, match="IPOPT options"):
        mpc.policy()


def test_radau_prediction_follows_the_true_motion_under_its_plan():
    """The Radau IIA prediction against scipy's solve_ivp of eq. 2.7 with F = -c v.

    Under the planned piecewise-constant coefficients; order 3 at |λ| dt = 0.36 (wheel
    hop): within 0.3 % of each state's range over the 100 ms horizon.
    """
    import scipy.integrate

    x0 = X_MOVING
    W = bump_preview(20, 5)
    plan = NonlinearMPC(CAR, config=NMPCConfig(integrator="radau", method="ipopt")).plan(
        x=x0, w_ahead=W
    )
    t_k = DT * np.arange(21)

    def rhs(t, x):
        k = min(int(t / DT), 19)
        s = (t - t_k[k]) / DT
        zr = W[0, k] + s * (W[0, k + 1] - W[0, k])
        return _rhs(x, plan.commands[0, k], zr)[0]

    sol = scipy.integrate.solve_ivp(
        rhs, (0.0, t_k[-1]), x0, t_eval=t_k, rtol=1e-10, atol=1e-12, max_step=DT / 20
    )
    scale = np.abs(sol.y).max(axis=1, keepdims=True)
    np.testing.assert_allclose(plan.states / scale, sol.y / scale, atol=3e-3)


def test_mr_damper_voltage_planned_on_the_stiff_model():
    """Radau makes the stiff MR damper plannable; voltages stay in [0, v_max] and the
    realised force in its band (the MR plan's quality is not asserted: see the note)."""
    from suspopt.models.dampers import MRDamper

    car = quarter_car(ms=MS, mu=MU, ks=KS, kt=KT, damper=MRDamper())
    mpc = NonlinearMPC(car, config=NMPCConfig(horizon=10, integrator="radau"))
    ev = evaluate(
        car,
        mpc,
        road=iso8608("C", 30.0, 0.05, seed=1),
        speed_mps=20.0,
        duration_s=0.2,
        substeps=50,
    )
    run = ev.runs[0]
    V = run.trajectory.u[0]
    assert np.all((V >= 0.0) & (V <= car.params["v_max"]))
    lo, hi = np.minimum(run.soft, run.hard), np.maximum(run.soft, run.hard)
    assert np.all((run.realised >= lo - 1e-6) & (run.realised <= hi + 1e-6))


def test_nonlinear_mpc_behind_a_kalman_filter_with_noisy_sensors():
    """Observed hands the NMPC an estimated full state; the plan stays admissible."""
    from suspopt.control import KalmanObserver, Observed

    noise = {"body_acc": 0.3, "susp_defl": 2e-3}
    obs = KalmanObserver(noise, speed_mps=20.0)
    ev = evaluate(
        CAR,
        {"passive": Passive(c=1500.0, dt=DT), "nmpc+kf": Observed(NonlinearMPC(CAR), obs)},
        road=iso8608("C", 60.0, 0.05, seed=1),
        speed_mps=20.0,
        duration_s=1.0,
        sensor_noise=noise,
    )
    row = {r["controller"]: r for r in ev.table}
    assert row["nmpc+kf"]["fallbacks"] == 0 and row["nmpc+kf"]["max_band_distance_N"] < 1e-9
    assert row["nmpc+kf"]["body_acc_rms"] < row["passive"]["body_acc_rms"]

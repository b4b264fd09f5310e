"""The daqp back end solves the MPC's QP exactly (targets 2 and 3 of issue 15).

The reference is an interior-point solve of the same QP by another solver (Clarabel
through cvxpy, tight tolerances), from the QP's matrices and the vectors of
:meth:`CondensedQP.vectors` (numpy; the compiled step computes its own in C). The
applied first force must equal the reference's to 1e-6 relative, at every step of a
short closed loop on an ISO road (the compiled whole-step path), and for random states
and roads (the plan path).
"""

import cvxpy as cp
import numpy as np
import osqp
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspopt.control import Plant, evaluate
from suspopt.models import full_car, quarter_car
from suspopt.models.presets import MIDSIZE_CAR
from suspopt.models.semiactive import SemiActive, SemiActiveCurves
from suspopt.mpc import QP_BACKENDS, MPCConfig, SemiActiveMPC
from suspopt.mpc.backends import DaqpBackend
from suspopt.mpc.qp import nominal_forces
from suspopt.road import iso8608, two_tracks

SA = SemiActive(c_min=300.0, c_max=4000.0)
QUARTER = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=SA)
FULL = full_car(**MIDSIZE_CAR, dampers=SA)
_V = np.array([-2.0, -0.5, -0.1, 0.0, 0.1, 0.5, 2.0])
# measured characteristics (resisting force, digressive): soft and hard
CURVES = SemiActiveCurves(
    soft=(_V, np.array([-500.0, -180.0, -50.0, 0.0, 60.0, 220.0, 600.0])),
    hard=(_V, np.array([-3000.0, -1500.0, -400.0, 0.0, 500.0, 2000.0, 4200.0])),
    command="level",
)
CURVE_CAR = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=CURVES)
REL = 1e-6


def reference(qp, q, lo, up):
    """The QP's solution by another solver, tight: Clarabel (an interior point), then, where
    OSQP's polishing (the KKT system of the active set Clarabel's solution shows) succeeds
    at 1e-10 within 4000 iterations from it, its polished solution (Clarabel alone stops
    about 1e-6 N off the optimum). P goes to cvxpy sparse (dense, canonicalising it took
    3 s a call on the full car's sparse QP)."""
    z = cp.Variable(qp.n_z)
    P = cp.psd_wrap(qp.P)
    A = qp.A.tocsr()
    has_lo, has_up = lo > -1e29, up < 1e29  # only the finite sides (1e30: no bound)
    cons = [A[has_lo] @ z >= lo[has_lo], A[has_up] @ z <= up[has_up]]
    prob = cp.Problem(cp.Minimize(0.5 * cp.quad_form(z, P) + q @ z), cons)
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    assert prob.status == cp.OPTIMAL, prob.status
    s = osqp.OSQP()
    s.setup(
        qp.P,
        q,
        qp.A,
        lo,
        up,
        eps_abs=1e-10,
        eps_rel=1e-10,
        max_iter=4000,  # from the interior point's answer: polished soon or not at all
        polishing=True,
        verbose=False,
    )
    s.warm_start(x=z.value)
    res = s.solve(raise_error=False)
    if res.info.status_polish == 1:  # polished: the exact optimum of that active set
        return res.x
    return z.value


class _Recorder:
    """Wraps a policy: records the QP's vectors (numpy) and the plan of every step."""

    def __init__(self, pol):
        self.pol, self.steps = pol, []
        self.kind, self.dt, self.preview_steps = pol.kind, pol.dt, pol.preview_steps
        self.fallbacks, self.last_fallback = 0, False

    def reset(self):
        self.pol.reset()

    def __call__(self, t, y, x, w):
        pol, qp = self.pol, self.pol.qp
        theta = pol._theta(pol._x_pred(x, w[:, 0]), w)
        nd = qp.nd
        F_nom = nominal_forces(pol.F_plan, qp.N, nd)
        cmd = pol(t, y, x, w)
        plan = None if pol.last_fallback else pol.F_plan[:nd].copy()  # None: no QP answer
        self.steps.append((qp.vectors(theta, F_nom), plan, cmd.copy(), y.copy()))
        self.fallbacks = pol.fallbacks
        return cmd


class _Wrap:
    label = "recorded"

    def __init__(self, pol):
        self.pol = pol

    def bind(self, plant):
        return self.pol


def _closed_loop(car, road, cfg, seconds):
    pol = SemiActiveMPC(car, config=cfg).bind(Plant(car))
    rec = _Recorder(pol)
    evaluate(car, _Wrap(rec), road=road, speed_mps=20.0, duration_s=seconds)
    return pol, rec


CASES = {
    "quarter car": (QUARTER, lambda: iso8608("C", 40.0, 0.05, seed=3), {}),
    "quarter car, travel limit active": (
        QUARTER,
        lambda: iso8608("D", 40.0, 0.05, seed=3),
        {"travel_max": 0.004},
    ),
    "quarter car, affine band": (
        QUARTER,
        lambda: iso8608("C", 40.0, 0.05, seed=3),
        {"band": "affine"},
    ),
    "quarter car, measured curves": (CURVE_CAR, lambda: iso8608("C", 40.0, 0.05, seed=3), {}),
    "full car": (FULL, lambda: two_tracks("C", 40.0, 0.05, seed=3), {}),
}


def check_recorded_steps(car, pol, rec):
    """Every recorded first force is the reference optimum's, every command its projection."""
    plant = Plant(car)
    isoft = plant.index([c.soft for c in plant.channels])
    ihard = plant.index([c.hard for c in plant.channels])
    for (q, lo, up), F0, cmd, y in rec.steps:
        F_ref = pol.qp.forces(reference(pol.qp, q, lo, up))[: pol.qp.nd]
        scale = max(np.abs(F_ref).max(), 1.0)
        np.testing.assert_allclose(F0, F_ref, rtol=0, atol=REL * scale)
        band_lo = np.minimum(y[isoft], y[ihard])
        band_hi = np.maximum(y[isoft], y[ihard])
        np.testing.assert_allclose(cmd, np.clip(F_ref, band_lo, band_hi), rtol=0, atol=REL * scale)


@pytest.mark.parametrize("case", list(CASES))
def test_applied_first_force_is_the_exact_qp_optimum_in_closed_loop(case):
    car, road, kw = CASES[case]
    pol, rec = _closed_loop(car, road(), MPCConfig(horizon=20, **kw), 0.15)
    assert pol._fast is not None and pol.backend.compiled  # the compiled whole step ran
    assert rec.fallbacks == 0 and len(rec.steps) == 30
    check_recorded_steps(car, pol, rec)
    if "travel limit" in case:  # the whole QP (travel slacks) was needed on some steps
        assert pol.backend.full_solves > 0
    elif case == "quarter car":
        assert pol.backend.full_solves == 0


@settings(max_examples=20, deadline=None)
@given(
    x=st.tuples(
        st.floats(-0.03, 0.03), st.floats(-1.0, 1.0), st.floats(-0.01, 0.01), st.floats(-2, 2)
    ),
    bump=st.tuples(st.floats(-0.05, 0.05), st.integers(0, 20)),
    travel_max=st.sampled_from([0.003, 0.05]),
)
def test_plan_is_the_exact_qp_optimum_for_any_state_and_road(x, bump, travel_max):
    mpc = SemiActiveMPC(QUARTER, config=MPCConfig(horizon=20, travel_max=travel_max))
    height, start = bump
    k = np.arange(21)
    W = np.vstack([height * (k >= start), np.zeros(21)])
    plan = mpc.plan(x=np.array(x), w_ahead=W)
    pol = mpc.policy()
    qp = pol.qp
    theta = np.concatenate([np.array(x), W.T.ravel()])
    F_ref = qp.forces(reference(qp, *qp.vectors(theta, np.zeros(qp.N))))
    scale = max(np.abs(F_ref).max(), 1.0)
    # the applied first force, and the whole plan
    assert abs(plan.forces[0, 0] - F_ref[0]) <= REL * max(abs(F_ref[0]), 1.0)
    np.testing.assert_allclose(plan.forces[0], F_ref, rtol=0, atol=REL * scale)


@pytest.mark.parametrize(
    "car, band", [(QUARTER, "box"), (QUARTER, "affine"), (CURVE_CAR, "box"), (FULL, "box")]
)
@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_compiled_vectors_are_the_numpy_vectors(car, band, seed):
    qp = SemiActiveMPC(car, config=MPCConfig(horizon=12, band=band)).qp
    be = DaqpBackend(qp)
    rng = np.random.default_rng(seed)
    theta = rng.normal(size=qp.G.shape[1]) * rng.choice([1e-3, 0.05, 1.0])
    F_nom = rng.normal(size=qp.N * qp.nd) * 2000.0
    for got, want in zip(be.vectors(theta, F_nom), qp.vectors(theta, F_nom), strict=True):
        finite = np.abs(want) < 1e29
        np.testing.assert_array_equal(np.abs(got) < 1e29, finite)
        np.testing.assert_allclose(
            got[finite], want[finite], rtol=1e-12, atol=1e-12 * max(1.0, np.abs(want[finite]).max())
        )


def test_daqp_is_the_default_and_osqp_and_cvxpy_stay():
    assert QP_BACKENDS[0] == "daqp" and {"osqp", "cvxpy"} <= set(QP_BACKENDS)
    assert MPCConfig().backend == "daqp"
    assert SemiActiveMPC(QUARTER).label.startswith("MPC (daqp")


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(travel_weight=0.0), "travel_weight"),
        (dict(band="affine", band_weight=0.0), "band_weight"),
    ],
)
def test_daqp_needs_a_positive_definite_hessian(kwargs, name):
    with pytest.raises(ValueError, match=rf"backend='daqp' .* {name} must be > 0; got 0"):
        MPCConfig(**kwargs)
    MPCConfig(backend="osqp", **kwargs)  # OSQP takes a semidefinite Hessian


def test_solve_times_report_the_solver_time_per_step():
    pol, rec = _closed_loop(QUARTER, iso8608("C", 40.0, 0.05, seed=3), MPCConfig(horizon=10), 0.1)
    assert len(pol.solve_times) == len(rec.steps) == 20
    assert all(0.0 < t < 1.0 for t in pol.solve_times)


def test_without_the_compiled_step_the_daqp_package_gives_the_same_plan(monkeypatch):
    """No C compiler (or no daqp shipped with CasADi): each step calls the daqp package."""
    from suspopt.mpc import backends

    x = np.array([0.01, 0.25, -0.004, -0.3])
    W = np.vstack([0.02 * (np.arange(21) >= 6), np.zeros(21)])
    cfg = MPCConfig(horizon=20, travel_max=0.004)
    compiled = SemiActiveMPC(QUARTER, config=cfg).plan(x=x, w_ahead=W)
    monkeypatch.setattr(backends, "daqp_library", lambda: None)
    mpc = SemiActiveMPC(QUARTER, config=cfg)
    pol = mpc.policy()
    assert not pol.backend.compiled and pol._fast is None
    plain = mpc.plan(x=x, w_ahead=W)
    qp = pol.qp
    theta = np.concatenate([x, W.T.ravel()])
    F_ref = qp.forces(reference(qp, *qp.vectors(theta, np.zeros(qp.N))))
    scale = np.abs(F_ref).max()
    np.testing.assert_allclose(plain.forces[0], F_ref, rtol=0, atol=REL * scale)
    np.testing.assert_allclose(compiled.forces[0], F_ref, rtol=0, atol=REL * scale)


@pytest.mark.parametrize("formulation", ["auto", "condensed", "sparse"])
def test_formulation_names(formulation):
    assert MPCConfig(formulation=formulation).formulation == formulation
    with pytest.raises(
        ValueError, match="unknown formulation 'banded'; available: auto, condensed, sparse"
    ):
        MPCConfig(formulation="banded")

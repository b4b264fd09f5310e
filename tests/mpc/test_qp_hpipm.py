"""The HPIPM back end (``backend="hpipm"``, :mod:`suspopt.mpc.structured`) solves the QP exactly.

References from outside the code under test: the sparse QP's optimum by other solvers
(Clarabel, polished by OSQP on its active set: ``reference`` of the exactness tests),
the condensed QP's exact optimum by daqp (another formulation and another solver), and
the condensed QP's own size for the ``"auto"`` rule. The applied first force must equal
the reference's to 1e-6 relative at every step of a short closed loop on an ISO road and
for random states and roads.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspopt.control import Plant, evaluate
from suspopt.mpc import QP_BACKENDS, MPCConfig, SemiActiveMPC, structured
from suspopt.mpc.qp import CondensedQP
from suspopt.mpc.sparse import SparseQP
from suspopt.mpc.structured import HPIPM_ABOVE, HpipmBackend, hpipm_library
from suspopt.road import iso8608, two_tracks

from .test_qp_exact import (
    CASES,
    FULL,
    QUARTER,
    REL,
    _closed_loop,
    _Recorder,
    _Wrap,
    check_recorded_steps,
    reference,
)

pytestmark = pytest.mark.skipif(hpipm_library() is None, reason="CasADi ships no HPIPM here")


@pytest.mark.parametrize("case", list(CASES))
def test_applied_first_force_is_the_exact_qp_optimum_in_closed_loop(case):
    car, road, kw = CASES[case]
    pol, rec = _closed_loop(car, road(), MPCConfig(horizon=20, backend="hpipm", **kw), 0.15)
    assert isinstance(pol.backend, HpipmBackend) and isinstance(pol.qp, SparseQP)
    assert rec.fallbacks == 0 and len(rec.steps) == 30
    check_recorded_steps(car, pol, rec)


@settings(max_examples=20, deadline=None)
@given(
    x=st.tuples(
        st.floats(-0.03, 0.03), st.floats(-1.0, 1.0), st.floats(-0.01, 0.01), st.floats(-2, 2)
    ),
    bump=st.tuples(st.floats(-0.05, 0.05), st.integers(0, 20)),
    travel_max=st.sampled_from([0.003, 0.05]),
    band=st.sampled_from(["box", "affine"]),
)
def test_plan_is_the_exact_qp_optimum_for_any_state_and_road(x, bump, travel_max, band):
    cfg = MPCConfig(horizon=20, travel_max=travel_max, band=band, backend="hpipm")
    mpc = SemiActiveMPC(QUARTER, config=cfg)
    height, start = bump
    k = np.arange(21)
    W = np.vstack([height * (k >= start), np.zeros(21)])
    plan = mpc.plan(x=np.array(x), w_ahead=W)
    qp = mpc.policy().qp
    theta = np.concatenate([np.array(x), W.T.ravel()])
    F_ref = qp.forces(reference(qp, *qp.vectors(theta, np.zeros(qp.N))))
    scale = max(np.abs(F_ref).max(), 1.0)
    assert abs(plan.forces[0, 0] - F_ref[0]) <= REL * max(abs(F_ref[0]), 1.0)
    np.testing.assert_allclose(plan.forces[0], F_ref, rtol=0, atol=REL * scale)


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), travel_max=st.sampled_from([0.004, 0.05]))
def test_full_car_plan_is_the_condensed_qp_optimum(seed, travel_max):
    """Another formulation, another solver: the condensed QP solved by the reference."""
    kw = dict(horizon=16, travel_max=travel_max)
    cq = SemiActiveMPC(FULL, config=MPCConfig(formulation="condensed", **kw)).qp
    stage = SemiActiveMPC(FULL, config=MPCConfig(backend="hpipm", **kw))
    sq = stage.qp
    assert isinstance(cq, CondensedQP) and isinstance(sq, SparseQP)
    rng = np.random.default_rng(seed)
    theta = rng.normal(size=cq.G.shape[1]) * rng.choice([1e-3, 0.02])
    F_nom = rng.normal(size=cq.N * cq.nd) * 1000.0
    zc = reference(cq, *cq.vectors(theta, F_nom))
    zs, ok, status, _ = stage.policy().backend.step(theta, F_nom, None)
    assert ok, status
    Fc, Fs = cq.forces(zc), sq.forces(zs)
    np.testing.assert_allclose(
        Fs[: cq.nd], Fc[: cq.nd], rtol=0, atol=REL * max(np.abs(Fc).max(), 1)
    )
    # the states HPIPM returns are the prediction with its forces (the condensed map)
    X = zs[sq.n_c :]
    np.testing.assert_allclose(X, cq.Xn @ np.concatenate([theta, Fs]), atol=1e-7)


def test_auto_takes_hpipm_above_the_measured_crossover():
    nd, nt = 4, 4  # the full car: four dampers, four travel outputs
    n_above = HPIPM_ABOVE // (nd + nt) + 1  # the shortest horizon above the rule
    for N, expect in ((n_above - 1, "condensed"), (n_above, "sparse")):
        mpc = SemiActiveMPC(FULL, config=MPCConfig(horizon=N))
        assert mpc.formulation == expect, N
        assert (mpc.solver == "hpipm") == (expect == "sparse")
        assert mpc.label.startswith("MPC (sparse/hpipm" if expect == "sparse" else "MPC (daqp")
    # a quarter car (one damper, one travel row) stays condensed at N = 80
    assert SemiActiveMPC(QUARTER, config=MPCConfig(horizon=80)).formulation == "condensed"
    # the explicit forms are kept: sparse with daqp is still OSQP's polished solve
    assert SemiActiveMPC(FULL, config=MPCConfig(formulation="sparse")).solver == "osqp"
    assert SemiActiveMPC(FULL, config=MPCConfig(backend="osqp", horizon=n_above)).solver == "osqp"


def test_hpipm_is_a_back_end_of_the_sparse_form_only():
    assert "hpipm" in QP_BACKENDS and QP_BACKENDS[0] == "daqp"
    assert SemiActiveMPC(QUARTER, config=MPCConfig(backend="hpipm")).formulation == "sparse"
    with pytest.raises(ValueError, match="backend='hpipm' solves the sparse.*formulation='cond"):
        MPCConfig(backend="hpipm", formulation="condensed")


def test_a_failed_solve_falls_back_to_the_shifted_plan_within_the_band(monkeypatch):
    """HPIPM stopped after one iteration reports a failure; the policy's fallback acts."""
    cfg = MPCConfig(horizon=20, backend="hpipm")
    good = SemiActiveMPC(QUARTER, config=cfg).bind(Plant(QUARTER))
    monkeypatch.setattr(structured, "ITER_MAX", 1)
    pol = SemiActiveMPC(QUARTER, config=cfg).bind(Plant(QUARTER))
    rec = _Recorder(pol)
    evaluate(
        QUARTER, _Wrap(rec), road=iso8608("C", 40.0, 0.05, seed=3), speed_mps=20.0, duration_s=0.05
    )
    assert pol.fallbacks == len(rec.steps) == 10
    assert pol.last_status == "iteration limit"
    plant = Plant(QUARTER)
    isoft = plant.index([c.soft for c in plant.channels])
    ihard = plant.index([c.hard for c in plant.channels])
    for _, F0, cmd, y in rec.steps:
        assert F0 is None  # no plan from HPIPM: the passive fallback
        lo, hi = np.minimum(y[isoft], y[ihard]), np.maximum(y[isoft], y[ihard])
        assert np.all(cmd >= lo - 1e-9) and np.all(cmd <= hi + 1e-9)
    assert good.backend.lib is pol.backend.lib  # one library per process


def test_without_hpipm_auto_keeps_the_condensed_form(monkeypatch):
    monkeypatch.setattr(structured, "hpipm_library", lambda: None)
    N = HPIPM_ABOVE // 8 + 10
    mpc = SemiActiveMPC(FULL, config=MPCConfig(horizon=N))
    assert mpc.formulation == "condensed" and mpc.solver == "daqp"
    qp = SemiActiveMPC(QUARTER, config=MPCConfig(horizon=10, backend="hpipm")).qp
    with pytest.raises(ImportError, match="backend='hpipm' needs HPIPM's library"):
        HpipmBackend(qp)


def test_solve_times_and_iterations_are_reported():
    cfg = MPCConfig(horizon=10, backend="hpipm")
    pol, rec = _closed_loop(FULL, two_tracks("C", 40.0, 0.05, seed=3), cfg, 0.05)
    assert len(pol.solve_times) == len(rec.steps) == 10
    assert all(0.0 < t < 1.0 for t in pol.solve_times)
    assert 1 <= pol.backend.iterations <= structured.ITER_MAX

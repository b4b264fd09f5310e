"""The sparse, stage-wise QP (``MPCConfig(formulation="sparse")``) is the condensed QP.

References from outside the code under test: the condensed QP's exact optimum by another
solver (Clarabel, polished by OSQP on its active set: ``reference`` of the exactness
tests), the condensed QP's stacked prediction (``Xn``, built by a dense recursion), and
the condensed QP's own size for the ``"auto"`` rule.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspopt.control import Plant, evaluate
from suspopt.mpc import MPCConfig, SemiActiveMPC
from suspopt.mpc.controller import SPARSE_ABOVE, sparse_preferred
from suspopt.mpc.qp import CondensedQP, nominal_forces
from suspopt.mpc.sparse import SparseQP
from suspopt.mpc.structured import HPIPM_ABOVE, HpipmBackend, hpipm_library
from suspopt.road import iso8608, two_tracks

from .test_qp_exact import CURVE_CAR, FULL, QUARTER, REL, _Wrap, reference

#: Absolute floor of the polished comparison [N]: OSQP's polish regularises the KKT system
#: by delta = 1e-6 in the scaled units (forces in about 1 kN), so a force of zero at a
#: closed band (at rest) comes out within a few 1e-6 N.
FLOOR = 1e-5
#: OSQP tight enough that polishing finds the active set on many steps.
TIGHT = {"eps_abs": 1e-6, "eps_rel": 1e-6, "max_iter": 20000}


def _both(car, **kw):
    cfg = dict(horizon=12, **kw)
    dense = SemiActiveMPC(car, config=MPCConfig(formulation="condensed", **cfg))
    stage = SemiActiveMPC(car, config=MPCConfig(formulation="sparse", **cfg))
    return dense, stage


@pytest.mark.parametrize(
    "car, kw",
    [
        (QUARTER, {}),
        (QUARTER, {"band": "affine"}),
        (QUARTER, {"travel_max": 0.002}),
        (CURVE_CAR, {}),
        (FULL, {"travel_max": 0.004}),
    ],
)
@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_sparse_qp_has_the_condensed_qp_optimum(car, kw, seed):
    """Solved by the same reference solver, both forms give the same forces and states."""
    dense, stage = _both(car, **kw)
    cq, sq = dense.qp, stage.qp
    assert isinstance(cq, CondensedQP) and isinstance(sq, SparseQP)
    rng = np.random.default_rng(seed)
    theta = rng.normal(size=cq.G.shape[1]) * rng.choice([1e-3, 0.02])
    F_nom = rng.normal(size=cq.N * cq.nd) * 1000.0
    zc = reference(cq, *cq.vectors(theta, F_nom))
    zs = reference(sq, *sq.vectors(theta, F_nom))
    Fc, Fs = cq.forces(zc), sq.forces(zs)
    scale = max(np.abs(Fc).max(), 1.0)
    np.testing.assert_allclose(Fs, Fc, rtol=0, atol=1e-6 * scale)
    # the states of the sparse solution are the condensed prediction with its forces
    Xc, vc = cq.prediction(theta, zc)
    np.testing.assert_allclose(zs[sq.n_c :], cq.Xn @ np.concatenate([theta, Fs]), atol=1e-7)
    Xs, vs = sq.prediction(theta, zs)
    np.testing.assert_allclose(Xs, Xc, atol=1e-6 * max(1.0, np.abs(Xc).max()))
    np.testing.assert_allclose(vs, vc, atol=1e-6 * max(1.0, np.abs(vc).max()))


def test_plan_equals_the_condensed_daqp_plan():
    x = np.array([0.01, 0.25, -0.004, -0.3])
    W = np.vstack([0.02 * (np.arange(21) >= 6), np.zeros(21)])
    kw = dict(horizon=20, travel_max=0.004)
    exact = SemiActiveMPC(QUARTER, config=MPCConfig(formulation="condensed", **kw)).plan(x, W)
    mpc = SemiActiveMPC(QUARTER, config=MPCConfig(formulation="sparse", solver_options=TIGHT, **kw))
    pol = mpc.policy()
    plan = pol.solve(x, W)  # what plan() does, on a policy we keep
    be = pol.backend
    assert be.steps == 1 and be.polished == 1  # polished: the exact optimum
    scale = np.abs(exact.forces).max()
    np.testing.assert_allclose(plan.forces, exact.forces, rtol=0, atol=REL * scale)
    np.testing.assert_allclose(plan.states, exact.states, rtol=0, atol=1e-6)
    np.testing.assert_allclose(plan.velocity, exact.velocity, rtol=0, atol=1e-6)
    assert mpc.label == "MPC (sparse/osqp, N=20, preview)"


class _Recorder:
    """Wraps a policy: the condensed QP's vectors at each step and what the step did."""

    def __init__(self, pol, cq):
        self.pol, self.cq, self.steps = pol, cq, []
        self.kind, self.dt, self.preview_steps = pol.kind, pol.dt, pol.preview_steps
        self.fallbacks, self.last_fallback = 0, False

    def reset(self):
        self.pol.reset()

    def __call__(self, t, y, x, w):
        pol, nd = self.pol, self.cq.nd
        theta = pol._theta(pol._x_pred(x, w[:, 0]), w)
        F_nom = nominal_forces(pol.F_plan, self.cq.N, nd)
        before = pol.backend.polished
        cmd = pol(t, y, x, w)
        polished = pol.backend.polished > before
        self.steps.append((self.cq.vectors(theta, F_nom), pol.F_plan[:nd].copy(), polished))
        self.fallbacks = pol.fallbacks
        return cmd


CASES = {
    "quarter car": (QUARTER, lambda: iso8608("C", 40.0, 0.05, seed=3), {}),
    "quarter car, travel limit active": (
        QUARTER,
        lambda: iso8608("D", 40.0, 0.05, seed=3),
        {"travel_max": 0.004},
    ),
    "full car": (FULL, lambda: two_tracks("C", 40.0, 0.05, seed=3), {}),
    "full car, travel limit active": (
        FULL,
        lambda: two_tracks("D", 40.0, 0.05, seed=3),
        {"travel_max": 0.004},
    ),
}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("options", ["tight", "default"])
def test_closed_loop_first_force_is_the_exact_qp_optimum_when_polished(case, options):
    """Polished steps: the exact optimum to 1e-6; the others: ADMM's answer to its tolerance."""
    car, road, kw = CASES[case]
    opts = TIGHT if options == "tight" else {}
    cfg = dict(horizon=20, **kw)
    cq = SemiActiveMPC(car, config=MPCConfig(formulation="condensed", **cfg)).qp
    mpc = SemiActiveMPC(car, config=MPCConfig(formulation="sparse", solver_options=opts, **cfg))
    pol = mpc.bind(Plant(car))
    rec = _Recorder(pol, cq)
    evaluate(car, _Wrap(rec), road=road(), speed_mps=20.0, duration_s=0.1)
    assert rec.fallbacks == 0 and len(rec.steps) == 20
    n_polished = 0
    worst = slack = 0.0
    for (q, lo, up), F0, polished in rec.steps:
        z_ref = reference(cq, q, lo, up)
        slack = max(slack, z_ref[cq.N * cq.nd + cq.n_e :].max())
        F_ref = cq.forces(z_ref)[: cq.nd]
        scale = max(np.abs(F_ref).max(), 1.0)
        if polished:
            n_polished += 1
            np.testing.assert_allclose(F0, F_ref, rtol=0, atol=REL * scale + FLOOR)
        else:  # ADMM stopped at its tolerance (1e-3 in units of about 1 kN by default)
            worst = max(worst, np.abs(F0 - F_ref).max() / scale)
    assert worst < (0.05 if options == "default" else 1e-3)
    if options == "tight":
        assert n_polished >= 3
    if "travel limit" in case:  # the limit binds: a travel slack is positive at the optimum
        assert slack > 1e-3
    assert pol.backend.steps == 20 and pol.backend.polished == sum(s[2] for s in rec.steps)


@pytest.mark.parametrize(
    "car, N, band",
    [
        (QUARTER, 20, "box"),
        (QUARTER, 120, "affine"),
        (FULL, 20, "box"),
        (FULL, 60, "box"),
        (FULL, 61, "box"),
        (FULL, 80, "box"),
        (FULL, 40, "affine"),
    ],
)
def test_auto_takes_the_form_the_rule_says(car, N, band):
    """With OSQP, "auto" is sparse above SPARSE_ABOVE condensed variables; with the exact
    default back end (daqp) it stays condensed up to HPIPM_ABOVE, above it the sparse form
    solved by HPIPM (exact too)."""
    cfg = dict(horizon=N, band=band, travel_weight=1e4, band_weight=1.0)
    auto = SemiActiveMPC(car, config=MPCConfig(**cfg, backend="osqp"))
    n_c = SemiActiveMPC(car, config=MPCConfig(**cfg, formulation="condensed")).qp
    want = "sparse" if n_c.n_z > SPARSE_ABOVE else "condensed"
    assert sparse_preferred(n_c.n_z) == (want == "sparse")
    assert auto.formulation == want
    assert isinstance(auto.qp, SparseQP if want == "sparse" else CondensedQP)
    assert ("sparse/osqp" in auto.label) == (want == "sparse")
    exact = SemiActiveMPC(car, config=MPCConfig(**cfg))
    if n_c.n_z > HPIPM_ABOVE and hpipm_library() is not None:
        assert exact.formulation == "sparse" and "sparse/hpipm" in exact.label
        assert isinstance(exact.policy().backend, HpipmBackend)
    else:
        assert exact.formulation == "condensed" and "daqp" in exact.label


@pytest.mark.parametrize("bad", ["Sparse", "dense", "", None, 3])
def test_bad_formulation_is_a_value_error(bad):
    with pytest.raises(ValueError, match=r"formulation.*available: auto, condensed, sparse"):
        MPCConfig(formulation=bad)

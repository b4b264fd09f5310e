"""What the two MPC policies share (suspopt.mpc.predictive), through both front doors:
the plant checked against the prediction model, the road window, the fallback sequence
and the passive setting, reset."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspopt.control import Plant
from suspopt.models import half_car, quarter_car
from suspopt.models.dampers import Linear
from suspopt.models.semiactive import SemiActive, band
from suspopt.mpc import MPCConfig, NMPCConfig, NonlinearMPC, SemiActiveMPC

MS, MU, KS, KT = 250.0, 35.0, 16e3, 160e3
C_MIN, C_MAX = 300.0, 4000.0
N = 6
CAR = quarter_car(ms=MS, mu=MU, ks=KS, kt=KT, damper=SemiActive(c_min=C_MIN, c_max=C_MAX))
X_MOVING = np.array([0.01, 0.25, -0.004, -0.3])


def _controllers(**kw):
    return {
        "SemiActiveMPC": SemiActiveMPC(CAR, config=MPCConfig(horizon=N, **kw)),
        "NonlinearMPC": NonlinearMPC(CAR, config=NMPCConfig(horizon=N, **kw)),
    }


FRONT_DOORS = ["SemiActiveMPC", "NonlinearMPC"]


def _half(rear):
    return half_car(
        m=600.0,
        J=900.0,
        m1=40.0,
        m2=40.0,
        a=1.2,
        b=1.4,
        k1=20e3,
        k2=22e3,
        k01=180e3,
        k02=180e3,
        damper_front=SemiActive(c_min=C_MIN, c_max=C_MAX),
        damper_rear=rear,
    )


def _measure(plant, x, u):
    return np.asarray(plant.measure(x, u, np.zeros(plant.model.nw), plant.p), dtype=float).ravel()


@pytest.mark.parametrize("name", FRONT_DOORS)
def test_a_plant_without_the_predicted_states_is_refused_naming_the_front_door(name):
    mpc = _controllers()[name]
    with pytest.raises(ValueError, match=rf"^{name}: the plant must have the states .*zs_dot"):
        mpc.bind(Plant(_half(SemiActive(c_min=C_MIN, c_max=C_MAX))))


@pytest.mark.parametrize("mpc_class", [SemiActiveMPC, NonlinearMPC])
def test_a_plant_with_other_semi_active_dampers_is_refused(mpc_class):
    both = _half(SemiActive(c_min=C_MIN, c_max=C_MAX))
    cfg = (MPCConfig if mpc_class is SemiActiveMPC else NMPCConfig)(horizon=N)
    mpc = mpc_class(both, config=cfg)
    front_only = Plant(_half(Linear(c=1500.0)))
    with pytest.raises(ValueError, match=rf"^{mpc_class.__name__}: the plant's semi-active"):
        mpc.bind(front_only)


@pytest.mark.parametrize("name", FRONT_DOORS)
def test_without_preview_the_road_ahead_is_level_at_the_current_height(name):
    """A no-preview plan on a varying road equals a preview plan on the level road built
    here (the height now held, the rate zero)."""
    rng = np.random.default_rng(4)
    W = np.vstack([0.02 + 0.01 * rng.standard_normal(N + 1), 0.4 * rng.standard_normal(N + 1)])
    level = np.vstack([np.full(N + 1, W[0, 0]), np.zeros(N + 1)])
    blind = _controllers(preview=False)[name].plan(x=X_MOVING, w_ahead=W)
    seeing = _controllers(preview=True)[name].plan(x=X_MOVING, w_ahead=level)
    got = blind.forces if name == "SemiActiveMPC" else blind.commands
    want = seeing.forces if name == "SemiActiveMPC" else seeing.commands
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(
    columns=st.integers(1, N + 4),
    preview=st.booleans(),
    seed=st.integers(0, 2**32 - 1),
)
def test_the_road_window_holds_the_last_sample_or_levels_the_road(columns, preview, seed):
    """The window for any preview length, against an index-by-index construction."""
    W = np.random.default_rng(seed).standard_normal((2, columns))
    pol = SemiActiveMPC(CAR, config=MPCConfig(horizon=N, preview=preview)).policy()
    want = np.empty((2, N + 1))
    for j in range(N + 1):
        want[:, j] = W[:, min(j, columns - 1)] if preview else [W[0, 0], 0.0]
    np.testing.assert_array_equal(pol._road_window(W), want)


def _failing(pol, name):
    """Make every later solve of ``pol`` fail, as its solver would report it."""
    if name == "SemiActiveMPC":
        pol.backend.step = lambda theta, F_nom, z: (None, False, "forced failure", 0.0)
        pol._fast = None  # the compiled step (daqp) too: every step through backend.step
    else:
        pol.solver.solve = lambda z0, theta: (None, False, "forced failure", 0)


@pytest.mark.parametrize("name", FRONT_DOORS)
def test_failures_apply_the_previous_plan_while_it_lasts_then_the_passive_setting(name):
    mpc = _controllers(passive_c=1000.0)[name]
    pol = mpc.policy()
    plant = mpc.plant
    y = _measure(plant, X_MOVING, [C_MIN])
    v = y[plant.velocity_index[0]]
    W = np.zeros((2, N + 1))
    first = pol(0.0, y, X_MOVING, W)
    if name == "SemiActiveMPC":
        stages = pol.F_plan.reshape(N, 1).copy()
        lo, hi = band(v, C_MIN, C_MAX)
        expected = [np.clip(s, lo, hi) for s in stages] + [np.clip(-1000.0 * v, lo, hi)] * 2
    else:
        stages = pol.last_plan.commands.T.copy()
        expected = list(stages) + [np.array([1000.0])] * 2
    np.testing.assert_allclose(first, expected[0])
    assert pol.plan_age == 0 and pol.fallbacks == 0 and not pol.last_fallback
    _failing(pol, name)
    for k in range(1, N + 2):
        out = pol(k * 0.005, y, X_MOVING, W)
        np.testing.assert_allclose(out, expected[k], err_msg=f"step {k}")
        assert pol.plan_age == k and pol.fallbacks == k and pol.last_fallback
        assert pol.last_status == "forced failure"
    pol.reset()
    assert (pol.plan_age, pol.fallbacks, pol.last_fallback) == (0, 0, False)
    assert pol.solve_times == [] and pol.z_prev is None and pol.last_plan is None


@pytest.mark.parametrize("name", FRONT_DOORS)
def test_passive_c_outside_the_band_is_refused_naming_the_front_door(name):
    mpc = _controllers(passive_c=5000.0)[name]
    with pytest.raises(ValueError, match=rf"^{name}: passive_c = 5000 N s/m lies outside"):
        mpc.bind(Plant(CAR))


def test_derived_parts_are_built_once():
    qp_mpc, nl_mpc = _controllers().values()
    assert qp_mpc.plant is qp_mpc.plant and nl_mpc.plant is nl_mpc.plant
    assert qp_mpc.qp is qp_mpc.qp and qp_mpc.policy().qp is qp_mpc.qp
    assert nl_mpc.transcription is nl_mpc.policy().tr

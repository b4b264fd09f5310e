"""Semi-active damper between measured force-velocity characteristics (SemiActiveCurves).

Oracles: numpy's ``np.interp`` with the end segments extended by hand (the tables'
piecewise-linear interpolant, computed without the component's ramp sums), the closed
forms of the level law and of the first-order valve, and the coefficient damper
``SemiActive``, which a pair of straight characteristics must reproduce exactly.
"""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import suspopt as so
from suspopt.models import dampers, full_car, quarter_car
from suspopt.models.half_truck import half_truck
from suspopt.models.semiactive import SemiActive, SemiActiveCurves, semi_active_channels
from tests.models.test_half_truck import TRUCK
from tests.models.test_vehicles import CAR as FULL

QC = dict(ms=250.0, mu=35.0, ks=16e3, kt=160e3)
# Illustrative passenger-car damper: different rebound/compression slopes and a
# blow-off knee at ±0.1 m/s (soft 1500/700 then 600/300 N s/m; hard 5000/2500 then
# 1500/800 N s/m); the hard table has an extra breakpoint at 0.4 m/s (slope 1500 after).
V_S = [-1.0, -0.1, 0.0, 0.1, 1.0]
F_S = [-340.0, -70.0, 0.0, 150.0, 690.0]
V_H = [-0.6, -0.1, 0.0, 0.1, 0.4]
F_H = [-650.0, -250.0, 0.0, 500.0, 950.0]
SOFT, HARD = (V_S, F_S), (V_H, F_H)


def reference(v, vp, fp):
    """The table's interpolant with end-slope extrapolation, by np.interp."""
    v = np.asarray(v, dtype=float)
    vp, fp = np.asarray(vp), np.asarray(fp)
    s0 = (fp[1] - fp[0]) / (vp[1] - vp[0])
    s1 = (fp[-1] - fp[-2]) / (vp[-1] - vp[-2])
    out = np.interp(v, vp, fp)
    out = np.where(v < vp[0], fp[0] + s0 * (v - vp[0]), out)
    return np.where(v > vp[-1], fp[-1] + s1 * (v - vp[-1]), out)


def qc(**kw):
    return quarter_car(**QC, damper=SemiActive.from_curves(SOFT, HARD, **kw))


def outputs(model, x, u):
    y = np.array(model.out(x, u, np.zeros(model.nw), model.param_values())).ravel()
    return dict(zip(model.output_names, y, strict=True))


# ------------------------------------------------------------------- the tables
def test_from_curves_gives_a_frozen_component_with_tuples():
    d = SemiActive.from_curves(SOFT, HARD, tau=0.01, command="force", v_eps=2e-3)
    assert isinstance(d, SemiActiveCurves)
    assert d.soft == (tuple(V_S), tuple(F_S)) and d.hard == (tuple(V_H), tuple(F_H))
    assert (d.tau, d.command, d.v_eps) == (0.01, "force", 2e-3)
    assert d == SemiActiveCurves(
        soft=(np.array(V_S), F_S), hard=HARD, tau=0.01, command="force", v_eps=2e-3
    )
    with pytest.raises(AttributeError):
        d.tau = 0.0
    assert dampers.SemiActiveCurves is SemiActiveCurves


@given(v=st.floats(-3.0, 3.0))
def test_soft_and_hard_outputs_are_the_interpolated_tables(v):
    """Inside the table: linear interpolation; outside: the end slopes (np.interp oracle)."""
    y = outputs(qc(), [0.0, v, 0.0, 0.0], [0.3])
    fs, fh = reference(v, *SOFT), reference(v, *HARD)
    assert y["damper_force_soft"] == pytest.approx(-fs, abs=1e-9 * (1 + abs(fs)))
    assert y["damper_force_hard"] == pytest.approx(-fh, abs=1e-9 * (1 + abs(fh)))
    d = SemiActive.from_curves(SOFT, HARD)
    np.testing.assert_allclose(d.characteristic(v, "hard"), fh, rtol=1e-12, atol=1e-9)
    lo, hi = d.band(v)
    assert (lo, hi) == (pytest.approx(min(-fs, -fh)), pytest.approx(max(-fs, -fh)))


def test_breakpoint_values_exactly():
    m = qc()
    for v, fs in zip(V_S, F_S, strict=True):
        assert outputs(m, [0.0, v, 0.0, 0.0], [0.0])["damper_force_soft"] == pytest.approx(
            -fs, abs=1e-12
        )
    # 1.0 m/s lies beyond the hard table: 950 + 1500 (1.0 - 0.4)
    assert outputs(m, [0.0, 1.0, 0.0, 0.0], [0.0])["damper_force_hard"] == pytest.approx(-1850.0)
    assert isinstance(m.xdot, ca.SX)  # the law is SX: code-generation friendly


# ------------------------------------------------------------------ force laws
@pytest.mark.parametrize("lam", [-0.5, 0.0, 0.25, 1.0, 1.7])
@pytest.mark.parametrize("v", [-0.8, -0.05, 0.0, 0.3, 1.2])
def test_level_command(lam, v):
    """F = -(f_s + clip(λ, 0, 1)(f_h - f_s)); the request uses λ as given (unclipped)."""
    y = outputs(qc(), [0.0, v, 0.0, 0.0], [lam])
    fs, fh = reference(v, *SOFT), reference(v, *HARD)
    c = min(max(lam, 0.0), 1.0)
    assert y["damper_force"] == pytest.approx(-(fs + c * (fh - fs)), abs=1e-9)
    assert y["damper_force_req"] == pytest.approx(-(fs + lam * (fh - fs)), abs=1e-9)


@pytest.mark.parametrize(
    "F_req, v, expect",
    [
        (-300.0, 0.1, -300.0),  # band at 0.1 m/s: [-500, -150]
        (50.0, 0.1, -150.0),  # pushing: the soft end
        (-900.0, 0.1, -500.0),  # beyond the hard end
        (100.0, -0.1, 100.0),  # band at -0.1 m/s: [70, 250]
        (0.0, -0.1, 70.0),
        (400.0, 0.0, 0.0),  # no force without motion
    ],
)
def test_force_command_is_projected(F_req, v, expect):
    y = outputs(qc(command="force"), [0.0, v, 0.0, 0.0], [F_req])
    assert y["damper_force"] == pytest.approx(expect, abs=1e-9)
    assert y["damper_force_req"] == F_req


@given(
    v=st.floats(-3.0, 3.0),
    u=st.floats(-5e3, 5e3),
    s=st.floats(-3.0, 3.0),
    command=st.sampled_from(["level", "force"]),
    tau=st.sampled_from([0.0, 0.01]),
)
def test_every_realised_force_is_admissible(v, u, s, command, tau):
    """For any command and any valve state: between the soft and the hard output, and
    between -f_s(v) and -f_h(v) of the tables (np.interp)."""
    m = qc(command=command, tau=tau)
    x = [0.0, v, 0.0, 0.0] + ([s] if tau else [])
    y = outputs(m, x, [u])
    F = y["damper_force"]
    lo = min(y["damper_force_soft"], y["damper_force_hard"])
    hi = max(y["damper_force_soft"], y["damper_force_hard"])
    tol = 1e-9 * (1 + abs(lo) + abs(hi))
    assert lo - tol <= F <= hi + tol
    fs, fh = reference(v, *SOFT), reference(v, *HARD)
    assert min(-fs, -fh) - tol <= F <= max(-fs, -fh) + tol
    assert F * v <= 1e-9


def test_straight_characteristics_are_the_coefficient_damper():
    """Tables f = c_min v and c_max v reproduce SemiActive(c_min, c_max) in force mode."""
    c_min, c_max = 300.0, 4000.0
    v = [-2.0, 0.0, 2.0]
    curves = SemiActive.from_curves(
        (v, [c_min * x for x in v]), (v, [c_max * x for x in v]), command="force"
    )
    a = quarter_car(**QC, damper=curves)
    b = quarter_car(**QC, damper=SemiActive(c_min=c_min, c_max=c_max, command="force"))
    t = np.arange(0.0, 1.0, 1e-3)
    zr = 0.03 * np.sin(2 * np.pi * 1.3 * t)
    F_req = 800.0 * np.sin(2 * np.pi * 3.0 * t)
    ta = so.simulate(a, t, w={"zr": zr}, u={"u": F_req}, method="rk4")
    tb = so.simulate(b, t, w={"zr": zr}, u={"u": F_req}, method="rk4")
    for name in ("damper_force", "damper_force_soft", "damper_force_hard", "body_acc"):
        np.testing.assert_allclose(ta[name], tb[name], rtol=1e-10, atol=1e-9)


# ------------------------------------------------------------------------- lag
def test_level_lag_is_a_first_order_response():
    """Tau λ' = clip(λ_cmd) - λ: a step to 1 gives λ = 1 - exp(-t/tau) (closed form)."""
    tau = 0.015
    m = qc(tau=tau)
    assert m.state_names[-1] == "lam_sa" and m.params["tau"] == tau
    t = np.arange(0.0, 0.1, 1e-4)
    tr = so.simulate(m, t, u={"u": 3.0}, method="rk4")  # clipped to 1
    np.testing.assert_allclose(tr["lam_sa"], 1.0 - np.exp(-t / tau), rtol=1e-9)


def test_force_command_with_lag_tracks_the_level_of_the_request():
    m = qc(tau=0.01, command="force")
    p = m.param_values()
    # v = 0.1: f_s = 150, f_h = 500; F_req = -300 needs λ = (300 - 150) / 350
    f = m.ode([0.0, 0.1, 0.0, 0.0, 0.0], [-300.0], [0.0, 0.0], p)
    assert float(f[-1]) == pytest.approx((150.0 / 350.0) / 0.01)
    # the realised force uses the state, clipped: λ = 2 is the hard end
    y = outputs(m, [0.0, 0.1, 0.0, 0.0, 2.0], [-300.0])
    assert y["damper_force"] == pytest.approx(-500.0)
    # below v_eps the band is narrower than the guard d_eps = |d(±v_eps)| = 3.5 N (rebound)
    d = SemiActive.from_curves(SOFT, HARD, tau=0.01, command="force")
    assert d.d_eps == pytest.approx(max(5000 - 1500, 2500 - 700) * 1e-3)
    v = 1e-4
    width = (5000.0 - 1500.0) * v
    f = m.ode([0.0, v, 0.0, 0.0, 0.0], [-(1500.0 * v + 0.5 * width)], [0.0, 0.0], p)
    lam = 0.5 * width * width / d.d_eps**2
    assert float(f[-1]) == pytest.approx(lam / 0.01, rel=1e-9)


# ---------------------------------------------------------------- constraints
def _constraint_values(model, x, u):
    expr = ca.vertcat(*[c.expr for c in model.constraints])
    f = ca.Function("g", [model.x, model.u, model.w, model.p], [expr])
    return np.array(f(x, u, np.zeros(model.nw), model.param_values())).ravel()


def test_constraints_and_channels():
    m = qc()
    assert [c.name for c in m.constraints] == [
        "semi_active[u].level.lower",
        "semi_active[u].level.upper",
    ]
    np.testing.assert_allclose(_constraint_values(m, [0, 0.3, 0, 0], [0.25]), [0.25, 0.75])
    mf = qc(command="force", tau=0.02)
    # v = 0.1: band [-500, -150]; -200 is inside
    np.testing.assert_allclose(_constraint_values(mf, [0, 0.1, 0, 0, 0], [-200.0]), [300.0, 50.0])
    (ch,) = semi_active_channels(mf)
    assert (ch.coefficient_band, ch.command, ch.tau, ch.lag_state, ch.c_min) == (
        False,
        "force",
        "tau",
        "lam_sa",
        None,
    )
    (ch,) = semi_active_channels(m)
    assert (dict(ch.params), ch.command, ch.lag_state, ch.soft) == (
        {},
        "level",
        None,
        "damper_force_soft",
    )
    assert "tau" not in m.params  # the tables are data, not parameters


# ------------------------------------------------------------------- vehicles
def test_full_car_and_half_truck_at_every_corner():
    d = SemiActive.from_curves(SOFT, HARD, tau=0.01)
    car = full_car(**FULL, m2=80.0, J_beta2=60.0, E=1.5, dampers=d)
    assert car.input_names == ("u[FL]", "u[FR]", "u[RL]", "u[RR]")
    assert "lam_sa[RR]" in car.state_names and "tau[front]" in car.params
    t = np.arange(0.0, 0.5, 1e-3)
    bump = 0.02 * np.sin(np.pi * np.clip((t - 0.05) / 0.05, 0, 1)) ** 2
    tr = so.simulate(car, t, w={"zr[FL]": bump}, u={"u[FL]": 1.0}, method="rk4", substeps=2)
    for c in ("FL", "FR", "RL", "RR"):
        names = ("damper_force", "damper_force_soft", "damper_force_hard")
        F, s, h = (tr[f"{k}[{c}]"] for k in names)
        assert np.all(np.minimum(s, h) - 1e-9 <= F) and np.all(F <= np.maximum(s, h) + 1e-9)
    assert np.abs(tr["damper_force[FL]"]).max() > 50.0
    truck = half_truck(**TRUCK, dampers={"front": dampers.Linear(c=1e4), "rear": d, "trailer": d})
    assert truck.input_names == ("u[rear]", "u[trailer]")
    tr = so.simulate(truck, t, w={"zr[front]": bump}, u={"u[rear]": 0.5}, method="rk4")
    assert np.all(np.isfinite(tr["damper_force[rear]"]))
    assert [(c.command, c.coefficient_band) for c in semi_active_channels(truck)] == [
        ("level", False)
    ] * 2


# ------------------------------------------------------------------ bad input
GOOD = ([-1.0, 0.0, 1.0], [-100.0, 0.0, 100.0])
HARDER = ([-1.0, 0.0, 1.0], [-1000.0, 0.0, 1000.0])


@pytest.mark.parametrize(
    "soft, hard, match",
    [
        (([[-1.0, 0.0, 1.0]], [[-1, 0, 1]]), HARDER, "1-D"),
        (([-1.0, 0.0, 1.0], [-1.0, 0.0]), HARDER, "the same length >= 2"),
        (([0.0], [0.0]), HARDER, "the same length >= 2"),
        (([-1.0, 0.0, math.nan], [-1.0, 0.0, 1.0]), HARDER, "must be finite"),
        (([-1.0, 1.0, 0.5], [-1.0, 1.0, 0.5]), HARDER, "strictly increasing"),
        (([0.1, 1.0], [10.0, 100.0]), HARDER, "span v = 0"),
        (([-1.0, 1.0], [-100.0, 120.0]), HARDER, r"f\(0\) = 0"),
        (([-1.0, -0.5, 0.0, 1.0], [-100.0, 5.0, 0.0, 100.0]), HARDER, "dissipative"),
        (([-1.0, 0.0, 0.5, 1.0], [-100.0, 0.0, 100.0, 90.0]), HARDER, "slope >= 0"),
        (HARDER, GOOD, "outside the soft one"),
        (
            GOOD,
            ([-1.0, 0.0, 0.5, 1.0], [-1000.0, 0.0, 500.0, 520.0]),
            "end slope must be >= the soft",
        ),
        (GOOD, GOOD, "identical"),
    ],
)
def test_bad_tables(soft, hard, match):
    with pytest.raises(ValueError, match=match):
        SemiActive.from_curves(soft, hard)


def test_bad_settings_and_types():
    with pytest.raises(ValueError, match="unknown command"):
        SemiActive.from_curves(GOOD, HARDER, command="coefficient")
    with pytest.raises(ValueError, match="tau must be finite and >= 0"):
        SemiActive.from_curves(GOOD, HARDER, tau=-1.0)
    with pytest.raises(ValueError, match="v_eps must be finite and > 0"):
        SemiActive.from_curves(GOOD, HARDER, v_eps=0.0)
    with pytest.raises(TypeError, match="must be a pair"):
        SemiActive.from_curves([1.0, 2.0, 3.0], HARDER)
    with pytest.raises(TypeError, match="array of real numbers"):
        SemiActive.from_curves((["a", "b"], [0.0, 1.0]), HARDER)

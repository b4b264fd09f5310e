"""The MR damper (Spencer, Dyke, Sain & Carlson 1997) against an independent integration.

The oracle is Spencer et al.'s modified Bouc-Wen model written here again from the paper
(their eq. for F, y', z' and the coil filter u' = -eta (u - v), with their table of
identified parameters in cm units converted to SI in this file) and integrated with
scipy's LSODA under an imposed displacement x = X sin(2 pi f t), without calling the
component. The component is driven through the motion generator of
:mod:`suspopt.hysteresis` (the rig model behind ``hysteresis.loop``) and simulated by
suspopt's RK4.
"""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import suspopt as so
from suspopt.hysteresis import energy_per_cycle, loop
from suspopt.hysteresis.loops import imposed_motion_model
from suspopt.models import dampers, full_car, quarter_car
from suspopt.models.half_truck import half_truck
from suspopt.models.mr import MRDamper
from suspopt.models.semiactive import semi_active_channels
from tests.models.test_half_truck import TRUCK
from tests.models.test_vehicles import CAR as FULL

CM = 0.01  # m per cm
# Spencer et al. (1997), table of the identified parameters (cm units, as printed)
TABLE_CM = dict(
    c0a=21.0,  # N s/cm
    c0b=3.50,  # N s/(cm V)
    k0=46.9,  # N/cm
    c1a=283.0,  # N s/cm
    c1b=2.95,  # N s/(cm V)
    k1=5.00,  # N/cm
    x0=14.3,  # cm
    alpha_a=140.0,  # N/cm
    alpha_b=695.0,  # N/(cm V)
    gamma=363.0,  # cm^-2
    beta=363.0,  # cm^-2
    A=301.0,  # -
    n=2.0,  # -
    eta=190.0,  # 1/s
)
# ... in SI: N/cm -> N/m multiplies by 100, cm -> m by 0.01, cm^-2 -> m^-2 by 1e4
SI = {
    k: v / CM if k not in ("x0", "gamma", "beta", "A", "n", "eta") else v
    for k, v in TABLE_CM.items()
}
SI["x0"] = TABLE_CM["x0"] * CM
SI["gamma"] = TABLE_CM["gamma"] / CM**2
SI["beta"] = TABLE_CM["beta"] / CM**2
V_MAX = 2.25  # V, the largest voltage of Spencer et al.'s tests
X_AMP, F_HZ = 1.5 * CM, 2.5  # Spencer et al.'s validation test: 1.5 cm at 2.5 Hz
Z_BOUND = math.sqrt(SI["A"] / (SI["gamma"] + SI["beta"]))  # |z| on the yield plateau [m]


# ------------------------------------------------------------ the independent model
def spencer_coefficients(u):
    P = SI
    return (
        P["alpha_a"] + P["alpha_b"] * u,
        P["c0a"] + P["c0b"] * u,
        P["c1a"] + P["c1b"] * u,
    )


def spencer_force(z, y, u, x, xd, accumulator=False):
    """Spencer's F = c1 y' + k1 (x - x0), the rig force [N] (x0 term only with accumulator)."""
    alpha, c0, c1 = spencer_coefficients(u)
    yd = (alpha * z + c0 * xd + SI["k0"] * (x - y)) / (c0 + c1)
    return c1 * yd + SI["k1"] * (x - (SI["x0"] if accumulator else 0.0))


def spencer_rhs(t, s, V, X, f):
    z, y, u = s
    w = 2 * np.pi * f
    x, xd = X * np.sin(w * t), X * w * np.cos(w * t)
    alpha, c0, c1 = spencer_coefficients(u)
    yd = (alpha * z + c0 * xd + SI["k0"] * (x - y)) / (c0 + c1)
    r = xd - yd
    zd = -SI["gamma"] * abs(r) * z * abs(z) - SI["beta"] * r * z * z + SI["A"] * r
    return [zd, yd, -SI["eta"] * (u - V)]


def spencer_run(t, V, X=X_AMP, f=F_HZ, accumulator=False):
    """Rig force and displacement on the grid t, from rest (z = y = u = 0)."""
    sol = solve_ivp(
        spencer_rhs,
        (0.0, t[-1]),
        [0.0, 0.0, 0.0],
        args=(V, X, f),
        method="LSODA",
        rtol=1e-11,
        atol=1e-13,
        t_eval=t,
        max_step=2e-4,
    )
    assert sol.success
    w = 2 * np.pi * f
    x, xd = X * np.sin(w * t), X * w * np.cos(w * t)
    return spencer_force(*sol.y, x, xd, accumulator), x


def rig_run(damper, V, *, X=X_AMP, f=F_HZ, cycles=4, spc=1000, substeps=8):
    """The component under x = X sin(2 pi f t) from rest, by suspopt's RK4."""
    m = imposed_motion_model(damper)
    w = 2 * np.pi * f
    t = np.arange(cycles * spc + 1) / (spc * f)
    tr = so.simulate(
        m,
        t,
        u={"u": V},
        x0={"q_dot": X * w},
        params={"omega_motion": w},
        method="rk4",
        substeps=substeps,
    )
    return t, tr


def outputs(model, x, u):
    y = np.array(model.out(x, u, np.zeros(model.nw), model.param_values())).ravel()
    return dict(zip(model.output_names, y, strict=True))


RIG = imposed_motion_model(MRDamper())


def rig_outputs(z, y, uf, x, xd, V):
    """Outputs of the component at one state, through the rig model (x, x' imposed)."""
    return outputs(RIG, [x, xd, 0.0, z, y, uf], [V])


# ----------------------------------------------------------------------- defaults
def test_defaults_are_spencers_table_in_si():
    d = MRDamper()
    for k, v in SI.items():
        assert getattr(d, k) == pytest.approx(v, rel=1e-12), k
    assert d.v_max == V_MAX and d.accumulator is False
    car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=d)
    assert {k for k in SI if k not in ("n", "x0")} | {"v_max"} <= set(car.params)
    assert "x0" not in car.params and "n" not in car.params
    assert car.param_info["c1b"].unit == "N s/(m V)"
    assert car.state_names[-3:] == ("z_mr", "y_mr", "uf_mr")
    assert car.input_names == ("u",)


# ---------------------------------------------------------------- closed forms
@pytest.mark.parametrize("u", [0.0, 1.0, V_MAX])
def test_force_from_rest_state_is_the_series_dashpots(u):
    """With z = y = x = 0, y' = c0 x'/(c0 + c1), so F = c0 c1 x'/(c0 + c1) resists x'."""
    _, c0, c1 = spencer_coefficients(u)
    car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=MRDamper())
    y = outputs(car, [0.0, 0.3, 0.0, 0.0, 0.0, 0.0, u], [u])
    assert y["damper_force"] == pytest.approx(-c0 * c1 / (c0 + c1) * 0.3, rel=1e-12)
    assert y["damper_force"] * y["damper_vel"] < 0
    # a static deflection with y = x (k0 relaxed): only the accumulator stiffness k1 acts
    y = outputs(car, [0.01, 0.0, 0.0, 0.0, 0.0, 0.01, u], [u])
    assert y["damper_force"] == pytest.approx(-SI["k1"] * 0.01, rel=1e-12)


def test_static_equilibrium_unchanged_and_the_accumulator_option():
    car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=MRDamper())
    p = car.param_values()
    assert np.all(np.array(car.ode(np.zeros(car.nx), [0.0], [0.0, 0.0], p)) == 0.0)
    acc = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=MRDamper(accumulator=True))
    assert acc.params["x0"] == pytest.approx(SI["x0"], rel=1e-12)
    y = outputs(acc, np.zeros(acc.nx), [0.0])
    # the gas preload k1 x0 = 71.5 N pushes the body up (Spencer's -k1 x0 in the rig force)
    assert y["damper_force"] == pytest.approx(SI["k1"] * SI["x0"], rel=1e-12)
    xe = acc.equilibrium()  # the body rises by k1 x0 / (ks + k1)
    assert xe[0] - xe[2] == pytest.approx(SI["k1"] * SI["x0"] / (16e3 + SI["k1"]), rel=1e-9)


def test_coil_lag_is_first_order():
    """A voltage step: u_f = V (1 - exp(-eta t)) (closed form); at rest the coil is
    decoupled from the mechanics, so the whole quarter car shows it."""
    car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=MRDamper())
    t = np.arange(0.0, 0.03, 1e-4)
    tr = so.simulate(car, t, u={"u": 1.5}, method="rk4")
    np.testing.assert_allclose(tr["uf_mr"], 1.5 * (1 - np.exp(-SI["eta"] * t)), rtol=1e-8)
    # a command beyond v_max is clipped to it
    tr = so.simulate(car, t, u={"u": 9.0}, method="rk4")
    np.testing.assert_allclose(tr["uf_mr"], V_MAX * (1 - np.exp(-SI["eta"] * t)), rtol=1e-8)


# --------------------------------------------------- the independent integration
@pytest.mark.parametrize("V", [0.0, 0.75, 1.5, 2.25])
def test_loops_match_spencers_equations(V):
    """Spencer's test (1.5 cm, 2.5 Hz) from rest, coil lag included: the rig force of
    the component (RK4, h = 50 us) equals the LSODA integration of the paper's equations
    to 2e-5 of the peak (the RK4 error at this step, largest in the first steps from
    rest; at h = 100 us it is ~2e-3)."""
    t, tr = rig_run(MRDamper(), V)
    F_ref, x_ref = spencer_run(t, V)
    np.testing.assert_allclose(tr["q"], x_ref, atol=1e-12)
    peak = np.abs(F_ref).max()
    np.testing.assert_allclose(tr["force"], F_ref, atol=2e-5 * peak)


def test_energy_per_cycle_positive_and_increasing_with_voltage():
    """Steady cycle: E = ∮F dx > 0 and grows with the voltage; peak forces are
    approximately those of Spencer et al.'s Fig. (about ±1500 N at 2.25 V; a loose
    check, the independent integration above is the oracle)."""
    energies, peaks = [], []
    for V in (0.0, 0.75, 1.5, 2.25):
        t, tr = rig_run(MRDamper(), V)
        last = slice(3000, 4001)
        E = energy_per_cycle(tr["q"][last], tr["force"][last])
        F_ref, x_ref = spencer_run(t, V)
        assert E == pytest.approx(energy_per_cycle(x_ref[last], F_ref[last]), rel=1e-6)
        energies.append(E)
        peaks.append(np.abs(tr["force"][last]).max())
    assert energies[0] > 0 and np.all(np.diff(energies) > 0)
    assert np.all(np.diff(peaks) > 0)
    assert 1000.0 < peaks[-1] < 2200.0  # approximately 1500 N (Spencer et al., Fig.)


def test_loop_helper_takes_it_at_zero_volts():
    lp = loop(MRDamper(), q0=X_AMP, f_hz=F_HZ, cycles=4)
    t = np.arange(4001) / (1000 * F_HZ)
    F_ref, x_ref = spencer_run(t, 0.0)
    assert lp.energy == pytest.approx(energy_per_cycle(x_ref[3000:], F_ref[3000:]), rel=1e-6)
    assert set(lp.states) == {"z_mr", "y_mr", "uf_mr"}


def test_accumulator_offsets_the_rig_force_by_k1_x0():
    t, with_acc = rig_run(MRDamper(accumulator=True), 1.0, cycles=1)
    _, without = rig_run(MRDamper(), 1.0, cycles=1)
    np.testing.assert_allclose(
        with_acc["force"] - without["force"], -SI["k1"] * SI["x0"], atol=1e-9
    )
    F_ref, _ = spencer_run(t, 1.0, accumulator=True)
    np.testing.assert_allclose(with_acc["force"], F_ref, atol=1e-5 * np.abs(F_ref).max())


@settings(max_examples=8, deadline=None)
@given(
    q0=st.floats(0.002, 0.03),
    f_hz=st.floats(0.5, 5.0),
    V=st.floats(0.0, V_MAX),
)
def test_steady_cycles_dissipate(q0, f_hz, V):
    """∮F dx > 0 over a steady cycle for any amplitude, frequency and voltage (RK4 step
    below 2 / (9.3e4 |x'|max), the stiffness of the loading branch)."""
    v_peak = q0 * 2 * np.pi * f_hz
    spc = 400
    substeps = max(1, math.ceil((1.0 / (spc * f_hz)) / (2.0 / (9.3e4 * v_peak))))
    _, tr = rig_run(MRDamper(), V, X=q0, f=f_hz, cycles=3, spc=spc, substeps=substeps)
    last = slice(2 * spc, 3 * spc + 1)
    assert energy_per_cycle(tr["q"][last], tr["force"][last]) > 0.0


# ------------------------------------------------------------ soft and hard ends
def _range_over_voltage(z, y, x, xd, n=4001):
    """Min and max of Spencer's force on the body over a dense grid of u in [0, v_max]."""
    u = np.linspace(0.0, V_MAX, n)
    F = -spencer_force(z, y, u, x, xd)
    return F.min(), F.max(), F[0], F[-1]


states = dict(
    z=st.floats(-1.2 * Z_BOUND, 1.2 * Z_BOUND),
    y=st.floats(-0.05, 0.05),
    x=st.floats(-0.05, 0.05),
    xd=st.floats(-1.5, 1.5),
    uf=st.floats(-1.0, 3.5),
    V=st.floats(-1.0, 3.5),
)


@given(**states)
def test_realised_force_lies_between_soft_and_hard(z, y, x, xd, uf, V):
    """For any state (the filtered voltage even outside [0, v_max]) and any command."""
    o = rig_outputs(z, y, uf, x, xd, V)
    lo = min(o["damper_force_soft"], o["damper_force_hard"])
    hi = max(o["damper_force_soft"], o["damper_force_hard"])
    tol = 1e-9 * (1.0 + abs(hi) + abs(lo))
    assert lo - tol <= o["damper_force"] <= hi + tol
    assert lo - tol <= o["damper_force_req"] <= hi + tol


@given(**states)
def test_soft_and_hard_are_the_range_of_the_force_over_voltage(z, y, x, xd, uf, V):
    """Against a dense grid of Spencer's F(u), u in [0, v_max]: soft is the end of the
    range on the side of F(0), hard the end on the side of F(v_max); the request is
    F(clip(V)) (grid resolution error of an interior extremum < 1e-6 relative)."""
    o = rig_outputs(z, y, uf, x, xd, V)
    gmin, gmax, f0, fm = _range_over_voltage(z, y, x, xd)
    tol = 1e-6 * (1.0 + abs(gmin) + abs(gmax))
    soft, hard = (gmin, gmax) if f0 <= fm else (gmax, gmin)
    assert o["damper_force_soft"] == pytest.approx(soft, abs=tol)
    assert o["damper_force_hard"] == pytest.approx(hard, abs=tol)
    req = -spencer_force(z, y, np.clip(V, 0.0, V_MAX), x, xd)
    assert o["damper_force_req"] == pytest.approx(req, abs=1e-9 * (1 + abs(req)))
    real = -spencer_force(z, y, np.clip(uf, 0.0, V_MAX), x, xd)
    assert o["damper_force"] == pytest.approx(real, abs=1e-9 * (1 + abs(real)))


def test_force_is_not_monotone_in_voltage_everywhere():
    """A state (found by a random search) where F(u) peaks inside (0, v_max): the hard
    end is that interior maximum, 0.2 N above both end values."""
    z, y, x, xd = -0.004267586660788284, 0.004090707018411258, 0.0, 0.9020835885736311
    gmin, gmax, f0, fm = _range_over_voltage(z, y, x, xd, n=200001)
    assert gmax > max(f0, fm) + 0.2  # interior maximum (body-force sign)
    o = rig_outputs(z, y, 0.0, x, xd, 0.0)
    assert o["damper_force_soft"] == pytest.approx(f0, abs=1e-9)  # F(0) is the minimum
    assert o["damper_force_hard"] == pytest.approx(gmax, abs=1e-8)
    # ... and one where more voltage gives less force (z opposing the motion)
    gmin, gmax, f0, fm = _range_over_voltage(-Z_BOUND, 0.0, 0.0, 0.5)
    assert abs(fm) < 0.5 * abs(f0) and fm * f0 > 0
    o = rig_outputs(-Z_BOUND, 0.0, 0.0, 0.0, 0.5, 0.0)
    assert o["damper_force_hard"] == pytest.approx(fm, rel=1e-12)


def test_constraints():
    car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=MRDamper())
    assert [c.name for c in car.constraints] == [
        "semi_active[u].voltage.lower",
        "semi_active[u].voltage.upper",
    ]
    g = ca.Function("g", [car.u, car.p], [ca.vertcat(*[c.expr for c in car.constraints])])
    np.testing.assert_allclose(np.array(g([1.0], car.param_values())).ravel(), [1.0, 1.25])
    (ch,) = semi_active_channels(car)
    assert (dict(ch.params), ch.command, ch.lag_state, ch.c_min, ch.tau) == (
        {"v_max": "v_max", "eta": "eta"},
        "voltage",
        "uf_mr",
        None,
        None,
    )
    assert (ch.soft, ch.hard) == ("damper_force_soft", "damper_force_hard")
    with pytest.raises(ValueError, match="no coefficient band"):
        ch.bounds(car.params)


# --------------------------------------------------------------------- vehicles
def _bump(t, t0=0.05, width=0.05, h=0.02):
    s = np.clip((t - t0) / width, 0.0, 1.0)
    return h * np.sin(np.pi * s) ** 2


def _within_band(traj, corner):
    F = traj[f"damper_force[{corner}]"]
    s, h = traj[f"damper_force_soft[{corner}]"], traj[f"damper_force_hard[{corner}]"]
    return np.all(F >= np.minimum(s, h) - 1e-9) and np.all(F <= np.maximum(s, h) + 1e-9)


def test_every_corner_of_full_car_and_half_truck():
    """Built at every corner (states per corner, parameters shared per axle) and
    simulated over a bump with CVODES; forces stay in their band and dissipate."""
    t = np.arange(0.0, 0.4, 1e-3)
    car = full_car(**FULL, m2=80.0, J_beta2=60.0, E=1.5, dampers=MRDamper())
    assert car.input_names == ("u[FL]", "u[FR]", "u[RL]", "u[RR]")
    assert "z_mr[RR]" in car.state_names and "c1a[front]" in car.params
    tr = so.simulate(
        car,
        t,
        w={"zr[FL]": _bump(t), "zr[RR]": _bump(t, 0.1)},
        u={"u[FL]": 2.25, "u[RL]": 1.0},
        method="cvodes",
    )
    for c in ("FL", "FR", "RL", "RR"):
        assert np.all(np.isfinite(tr[f"damper_force[{c}]"])) and _within_band(tr, c)
    assert np.abs(tr["damper_force[FL]"]).max() > 100.0
    truck = half_truck(**TRUCK, dampers=MRDamper())
    assert truck.input_names == ("u[front]", "u[rear]", "u[trailer]")
    tr = so.simulate(truck, t, w={"zr[front]": _bump(t)}, u={"u[rear]": 2.25}, method="cvodes")
    for c in ("front", "rear", "trailer"):
        assert np.all(np.isfinite(tr[f"damper_force[{c}]"])) and _within_band(tr, c)
    assert [ch.command for ch in semi_active_channels(truck)] == ["voltage"] * 3


def test_rk4_and_cvodes_agree_in_a_quarter_car():
    """The two integrators on a quarter car over a bump (RK4 at h = 25 us)."""
    car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=MRDamper())
    t = np.arange(0.0, 0.4, 1e-3)
    kw = dict(w={"zr": _bump(t)}, u={"u": 1.0})
    a = so.simulate(car, t, method="rk4", substeps=40, **kw)
    b = so.simulate(car, t, method="cvodes", **kw)
    peak = np.abs(a["damper_force"]).max()
    np.testing.assert_allclose(a["damper_force"], b["damper_force"], atol=1e-4 * peak)


# ------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(c1a=0.0), "c1a must be finite and > 0"),
        (dict(c0a=-1.0), "c0a must be finite and >= 0"),
        (dict(eta=0.0), "eta must be finite and > 0"),
        (dict(v_max=-2.0), "v_max must be finite and > 0"),
        (dict(A=-301.0), "A must be finite and >= 0"),
        (dict(gamma=math.inf), "gamma must be finite"),
        (dict(x0=math.nan), "x0 must be finite"),
        (dict(n=0.5), "n must be finite and >= 1"),
    ],
)
def test_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MRDamper(**kwargs)


def test_bad_types_and_overrides():
    with pytest.raises(TypeError, match="accumulator must be True or False"):
        MRDamper(accumulator="yes")
    with pytest.raises(TypeError):
        MRDamper(c0=1.0)
    car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=MRDamper())
    with pytest.raises(ValueError, match="c1a must be finite and > 0"):
        car.with_params(c1a=0.0)
    assert dampers.MRDamper is MRDamper

"""Loops under imposed motion, energy per cycle (eq. 2.4) and the loss function (eq. 2.5).

Oracles: closed forms pi c omega X² (viscous), 4 F0 X (Coulomb), pi omega X² (c_b + c_r)/2
(bilinear), pi X² k² c omega / (k² + c² omega²) (Maxwell: the imaginary part of its
dynamic stiffness), zero for an inerter; the shoelace area of polygons; an independent
scipy solve_ivp integration of eq. 2.6b with the exact q' = q0 omega cos(omega t); the
analytical bound (A/(gamma + nu))^(1/n).
"""

import math

import casadi as ca
import numpy as np
import pytest
import scipy.integrate
from hypothesis import given, settings
from hypothesis import strategies as st

from suspopt.hysteresis import energy_per_cycle, loop, loss_function, nrmse
from suspopt.models import dampers

SEED_LOOPS = {  # Fig. 2.8-2.10 captions
    "linear": dict(gamma=0.9, nu=0.0, A=1.0, n=1.0),
    "softening": dict(gamma=0.75, nu=0.25, A=1.0, n=1.0),
    "hardening": dict(gamma=0.5, nu=-1.5, A=1.0, n=1.0),
}


@pytest.mark.parametrize("f_hz", [0.5, 1.5, 4.0])
def test_linear_viscous_energy_is_pi_c_omega_x2(f_hz):
    c, X = 1500.0, 0.03
    lp = loop(dampers.Linear(c=c), q0=X, f_hz=f_hz)
    exact = math.pi * c * 2 * math.pi * f_hz * X**2
    assert lp.energy == pytest.approx(exact, rel=5e-3)  # the 0.5 %
    assert lp.energy == pytest.approx(exact, rel=1e-4)  # what the quadrature gives
    assert lp.work == pytest.approx(exact, rel=1e-9)  # time integral of F q' (RK4)
    assert lp.loss == pytest.approx(exact * f_hz, rel=1e-4)  # eq. 2.5: E / T
    np.testing.assert_allclose(lp.F, c * lp.v, rtol=1e-12, atol=1e-9)  # F = c q'


def test_coulomb_energy_is_4_f0_x():
    """With a sharp smooth sign (v_eps = 1e-4 of the peak velocity)."""
    F0, X, f = 250.0, 0.02, 1.0
    v_peak = X * 2 * math.pi * f
    lp = loop(dampers.Coulomb(F0=F0, v_eps=1e-4 * v_peak), q0=X, f_hz=f)
    assert lp.energy == pytest.approx(4 * F0 * X, rel=5e-3)
    assert lp.energy == pytest.approx(4 * F0 * X, rel=1e-4)
    assert np.max(np.abs(lp.F)) == pytest.approx(F0, rel=1e-6)


def test_asymmetric_and_maxwell_energies():
    X, f = 0.025, 1.5
    w = 2 * math.pi * f
    lp = loop(dampers.Asymmetric(c_bump=1000.0, c_rebound=2500.0), q0=X, f_hz=f)
    assert lp.energy == pytest.approx(math.pi * w * X**2 * 1750.0, rel=1e-4)
    c, k = 1500.0, 2e4
    lp = loop(dampers.Maxwell(c=c, k=k), q0=X, f_hz=f, cycles=8)  # its state settles
    assert lp.energy == pytest.approx(
        math.pi * X**2 * k**2 * c * w / (k**2 + (c * w) ** 2), rel=1e-4
    )
    assert set(lp.states) == {"s_damper"}


def test_acceleration_dependent_law_under_imposed_motion():
    """An inerter F = b q'' stores and returns energy: zero per cycle; F = -b omega² q."""
    b, X, f = 15.0, 0.02, 2.0
    lp = loop(dampers.Custom(lambda x, v, a, b: -b * a, params={"b": b}), q0=X, f_hz=f)
    np.testing.assert_allclose(lp.F, -b * (2 * math.pi * f) ** 2 * lp.q, rtol=1e-9, atol=1e-9)
    assert abs(lp.energy) < 1e-9 * b * (2 * math.pi * f * X) ** 2
    np.testing.assert_allclose(lp.a, -((2 * math.pi * f) ** 2) * lp.q, rtol=1e-12)


def solve_ivp_bouc_wen(p, q0, f_hz, cycles, t_eval):
    """Eq. 2.6b with the exact imposed velocity, integrated by scipy (DOP853)."""
    w = 2 * math.pi * f_hz

    def rhs(t, z):
        v = q0 * w * math.cos(w * t)
        zz = z[0]
        return [
            -p["gamma"] * abs(v) * zz * abs(zz) ** (p["n"] - 1)
            - p["nu"] * v * abs(zz) ** p["n"]
            + p["A"] * v
        ]

    sol = scipy.integrate.solve_ivp(
        rhs,
        (0.0, cycles / f_hz),
        [0.0],
        t_eval=t_eval,
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
        max_step=1e-3,
    )
    return sol.y[0]


@pytest.mark.parametrize(
    "case", [*SEED_LOOPS.values(), dict(gamma=0.9, nu=0.1, A=1.0, n=2.0)], ids=[*SEED_LOOPS, "n=2"]
)
def test_bouc_wen_loop_matches_solve_ivp(case):
    lp = loop(dampers.BoucWen(**case), q0=1.0, f_hz=1.0, cycles=4)
    ref = solve_ivp_bouc_wen(case, 1.0, 1.0, 4, lp.t)
    np.testing.assert_allclose(lp.states["z_bw"], ref, atol=1e-6 * np.max(np.abs(ref)))
    np.testing.assert_allclose(lp.F, ref, atol=1e-6 * np.max(np.abs(ref)))  # alpha = 1
    np.testing.assert_allclose(lp.q, np.sin(2 * np.pi * lp.t), atol=1e-9)


@settings(max_examples=25)
@given(
    gamma=st.floats(0.05, 5.0),
    nu=st.floats(-0.9, 5.0),
    A=st.floats(0.1, 5.0),
    n=st.floats(1.0, 3.0),
    q0=st.floats(0.1, 3.0),
)
def test_z_stays_within_its_bound(gamma, nu, A, n, q0):
    """|z| <= (A/(gamma + nu))^(1/n) whenever gamma + nu > 0 (z starts at 0, inside)."""
    if gamma + nu <= 0.01:
        return
    d = dampers.BoucWen(gamma=gamma, nu=nu, A=A, n=n)
    lp = loop(d, q0=q0, f_hz=1.0, cycles=3, samples_per_cycle=200)
    bound = (A / (gamma + nu)) ** (1 / n)
    assert d.z_bound == pytest.approx(bound, rel=1e-12)
    assert np.max(np.abs(lp.states["z_bw"])) <= bound * (1 + 1e-9)


@settings(max_examples=25)
@given(
    gamma=st.floats(0.0, 5.0),
    ratio=st.floats(-1.0, 1.0),
    A=st.floats(0.1, 10.0),
    n=st.floats(1.0, 3.0),
    q0=st.floats(0.05, 3.0),
    c0=st.floats(0.0, 2.0),
)
def test_bouc_wen_dissipates_per_cycle(gamma, ratio, A, n, q0, c0):
    """E = ∮F dq >= 0 for A, alpha >= 0 and gamma >= |nu| (a passive Bouc-Wen element)."""
    d = dampers.BoucWen(gamma=gamma, nu=ratio * gamma, A=A, n=n, c0=c0)
    lp = loop(d, q0=q0, f_hz=1.0, cycles=3, samples_per_cycle=200)
    assert lp.energy >= -1e-9 * np.max(np.abs(lp.F)) * q0
    assert lp.work >= -1e-9 * np.max(np.abs(lp.F)) * q0


@pytest.mark.parametrize("name", list(SEED_LOOPS))
def test_seed_loops_dissipate(name):
    assert loop(dampers.BoucWen(**SEED_LOOPS[name]), q0=1.0, f_hz=1.0).energy > 0.5


def test_energy_per_cycle_is_the_enclosed_area():
    """Shoelace areas: a clockwise rectangle and ellipse (dissipative orientation)."""
    X, F0 = 0.02, 100.0
    q = np.array([-X, X, X, -X])
    F = np.array([F0, F0, -F0, -F0])
    assert energy_per_cycle(q, F) == pytest.approx(4 * F0 * X, rel=1e-14)
    th = np.linspace(0.0, 2 * np.pi, 5001)
    e = energy_per_cycle(X * np.sin(th), F0 * np.cos(th))
    assert e == pytest.approx(math.pi * X * F0, rel=1e-6)
    assert energy_per_cycle(X * np.sin(th), -F0 * np.cos(th)) == pytest.approx(-e)  # reversed


def test_loss_function_closed_form():
    t = np.linspace(0.0, 2.0, 4001)
    v = 0.2 * np.cos(2 * np.pi * t)
    assert loss_function(t, 800.0 * v, v) == pytest.approx(800.0 * 0.2**2 / 2, rel=1e-9)


def test_loop_record_is_immutable_and_complete():
    lp = loop(dampers.BoucWen(**SEED_LOOPS["softening"]), q0=1.0, f_hz=1.0, samples_per_cycle=100)
    assert lp.t.shape == lp.q.shape == lp.v.shape == lp.a.shape == lp.F.shape == (101,)
    assert lp.t[-1] - lp.t[0] == pytest.approx(1.0)
    with pytest.raises(ValueError):
        lp.F[0] = 1.0
    with pytest.raises(AttributeError):
        lp.q0 = 2.0
    with pytest.raises(TypeError):
        lp.states["z_bw"] = lp.q


def test_loop_params_override():
    base = loop(dampers.BoucWen(**SEED_LOOPS["linear"]), q0=1.0, f_hz=1.0)
    other = loop(dampers.BoucWen(**SEED_LOOPS["softening"]), q0=1.0, f_hz=1.0)
    over = loop(
        dampers.BoucWen(**SEED_LOOPS["linear"]),
        q0=1.0,
        f_hz=1.0,
        params={"gamma": 0.75, "nu": 0.25},
    )
    np.testing.assert_allclose(over.F, other.F, rtol=1e-12)
    assert nrmse(base.F, other.F) > 0.01


def test_bad_input():
    d = dampers.Linear(c=1.0)
    with pytest.raises(ValueError, match=r"loop: q0 must be finite and > 0 \[m\]; got -0.01"):
        loop(d, q0=-0.01, f_hz=1.0)
    with pytest.raises(ValueError, match=r"f_hz must be finite and > 0 \[Hz\]; got 0.0"):
        loop(d, q0=0.01, f_hz=0.0)
    with pytest.raises(ValueError, match="cycles must be an integer >= 1; got 0"):
        loop(d, q0=0.01, f_hz=1.0, cycles=0)
    with pytest.raises(ValueError, match="unknown parameter 'cs'; available: c"):
        loop(d, q0=0.01, f_hz=1.0, params={"cs": 2.0})
    with pytest.raises(TypeError, match="damper must be a damper component"):
        loop(ca.SX.sym("c"), q0=0.01, f_hz=1.0)
    with pytest.raises(ValueError, match="equal lengths; got q 3, F 4"):
        energy_per_cycle([0.0, 1.0, 0.0], [1.0, 2.0, 3.0, 4.0])
    with pytest.raises(ValueError, match="F must be finite; got nan at index 1"):
        energy_per_cycle([0.0, 1.0, 0.0], [1.0, np.nan, 3.0])
    with pytest.raises(ValueError, match="at least 3 samples"):
        energy_per_cycle([0.0, 1.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="t must be strictly increasing"):
        loss_function([0.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="reference must not be constant"):
        nrmse([1.0, 2.0, 3.0], [1.0, 1.0, 1.0])


def test_plot_loop_labels_axes():
    from suspopt.plotting import plot_loop, subplots

    lp = loop(dampers.BoucWen(**SEED_LOOPS["softening"]), q0=1.0, f_hz=1.0, samples_per_cycle=100)
    fig, (a, b) = subplots(1, 2)
    assert plot_loop(lp, ax=a).get_xlabel() == "displacement q [m]"
    assert plot_loop(lp, kind="damping", ax=b).get_ylabel() == "force F [N]"
    np.testing.assert_allclose(a.lines[0].get_xydata()[:, 1], lp.F)
    with pytest.raises(ValueError, match="unknown kind 'stiffness'"):
        plot_loop(lp, kind="stiffness", ax=a)

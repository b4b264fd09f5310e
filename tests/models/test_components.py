"""Damper component laws and exact Jacobians of nonlinear models."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from suspopt.linear import invariant_points
from suspopt.models import dampers, quarter_car
from tests.oracles import quarter_car_tf

CAR = dict(ms=250.0, mu=35.0, ks=16e3, kt=160e3)


def force_at(damper, v, defl=0.0):
    """The damper force on the body at relative velocity v (through the model's output)."""
    m = quarter_car(**CAR, damper=damper)
    x = np.array([defl, v, 0.0, 0.0])
    y = np.array(m.out(x, [], [0.0, 0.0], m.param_values())).ravel()
    return y[m.output_names.index("damper_force")]


@given(v=st.floats(-3.0, 3.0))
def test_asymmetric_is_bilinear(v):
    d = dampers.Asymmetric(c_bump=1000.0, c_rebound=2500.0)
    expect = -2500.0 * v if v > 0 else -1000.0 * v
    assert force_at(d, v) == pytest.approx(expect, rel=1e-12, abs=1e-12)


@given(v=st.floats(-3.0, 3.0))
def test_coulomb_smooth_sign(v):
    assert force_at(dampers.Coulomb(F0=120.0, v_eps=0.02), v) == pytest.approx(
        -120.0 * np.tanh(v / 0.02), rel=1e-12, abs=1e-12
    )
    assert force_at(dampers.Coulomb(F0=120.0, v_eps=0.0), v) == pytest.approx(
        -120.0 * np.sign(v), abs=0.0
    )


@given(v=st.floats(-3.0, 3.0), c=st.floats(0.0, 1e4))
def test_passive_dampers_dissipate(v, c):
    """F v <= 0: a passive damper never pushes the body along its relative velocity."""
    for d in (
        dampers.Linear(c=c),
        dampers.Asymmetric(c_bump=c, c_rebound=2 * c),
        dampers.Coulomb(F0=c / 10.0),
    ):
        assert force_at(d, v) * v <= 0.0


def test_regularised_laws_for_variable_step_integrators():
    m = quarter_car(
        **CAR, damper=dampers.Asymmetric(c_bump=1000.0, c_rebound=2500.0, v_smooth=1e-3)
    )
    assert not m.is_smooth and "tanh blend over 0.001 m/s" in m.smoothing
    import casadi as ca

    smooth = ca.Function("s", [m.x, m.u, m.w, m.p], [m.y_smooth])
    i = m.output_names.index("damper_force")
    for v in (-0.5, -0.01, 0.01, 0.5):  # |v| >> v_smooth: the blend equals the bilinear law
        y = np.array(smooth([0.0, v, 0.0, 0.0], [], [0.0, 0.0], m.param_values())).ravel()
        assert y[i] == pytest.approx(-(2500.0 if v > 0 else 1000.0) * v, rel=1e-8)
    assert quarter_car(**CAR, damper=dampers.Coulomb(F0=100.0, v_eps=0.01)).is_smooth


def central_difference_jacobian(fun, z, h=1e-6):
    cols = []
    for i in range(z.size):
        dz = np.zeros_like(z)
        dz[i] = h * max(1.0, abs(z[i]))
        cols.append((fun(z + dz) - fun(z - dz)) / (2 * dz[i]))
    return np.stack(cols, axis=1)


@pytest.mark.parametrize(
    "damper",
    [dampers.Coulomb(F0=150.0, v_eps=0.05), dampers.Asymmetric(c_bump=900.0, c_rebound=2700.0)],
    ids=["coulomb", "asymmetric"],
)
@pytest.mark.parametrize("v", [-0.3, 0.02, 0.4])
def test_linearize_jacobians_match_finite_differences(damper, v):
    m = quarter_car(**CAR, ct=200.0, damper=damper)
    p = m.param_values()
    x = np.array([0.01, v, -0.004, 0.05])
    w = np.array([0.002, 0.1])
    ss = m.linearize(x=x, w=w)

    def f_x(z):
        return np.array(m.ode(z, [], w, p)).ravel()

    def f_w(z):
        return np.array(m.ode(x, [], z, p)).ravel()

    def g_x(z):
        return np.array(m.out(z, [], w, p)).ravel()

    np.testing.assert_allclose(ss.A, central_difference_jacobian(f_x, x), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(ss.B, central_difference_jacobian(f_w, w), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(ss.C, central_difference_jacobian(g_x, x), rtol=1e-6, atol=1e-6)


def test_linearize_bad_operating_point():
    m = quarter_car(**CAR, damper=dampers.Linear(c=1500.0))
    with pytest.raises(
        ValueError, match=r"x must have 4 entries \(zs, zs_dot, zu, zu_dot\); got 3"
    ):
        m.linearize(x=[0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="unknown state 'z_b'; available: zs, zs_dot"):
        m.linearize(x={"z_b": 0.1})
    with pytest.raises(ValueError, match="unknown parameter 'kz'"):
        m.linearize(params={"kz": 1.0})
    with pytest.raises(ValueError, match=r"ms must be finite and > 0 \[kg\]; got nan"):
        m.linearize(params={"ms": float("nan")})


def test_maxwell_damper_owns_a_state_and_matches_its_impedance():
    """Series spring-dashpot: the closed form with cs s replaced by k c s / (c s + k)."""
    c, k = 1500.0, 2e5
    m = quarter_car(**CAR, damper=dampers.Maxwell(c=c, k=k))
    assert m.state_names[-1] == "s_damper" and m.params["k_series"] == k
    f = np.logspace(-1, 2, 300)
    ref = quarter_car_tf(
        f, 250.0, 35.0, 16e3, 0.0, 160e3, damper_impedance=lambda s: k * c * s / (c * s + k)
    )
    ss = m.linearize()
    for out in ("body_acc", "susp_defl", "tyre_force", "damper_force"):
        np.testing.assert_allclose(ss.freqresp(f, "zr", out), ref[out], rtol=1e-9)
    assert max(pt.max_deviation for pt in invariant_points(m, n=3)) < 1e-9
    with pytest.raises(ValueError, match=r"dampers.Maxwell: c must be finite and > 0 \[N s/m\]"):
        dampers.Maxwell(c=0.0, k=1e5)

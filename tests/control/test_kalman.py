"""The Kalman algebra's exact discretisation against closed forms and quadrature."""

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from hypothesis import given
from hypothesis import strategies as st

from suspopt.control.kalman import discrete_model


@given(
    a=st.floats(-50.0, 50.0),
    c=st.floats(0.0, 200.0),
    b=st.floats(1e-3, 1.0),
    q=st.floats(1e-6, 10.0),
    dt=st.floats(1e-4, 0.1),
)
def test_scalar_model_is_the_closed_form(a, c, b, q, dt):
    """s' = a s + b (f - c s) + ξ: Phi = e^{λ dt}, Gamma = b (e^{λ dt} - 1) / λ and
    Q = q (e^{2 λ dt} - 1) / (2 λ) with λ = a - b c (the limits dt, b dt, q dt at λ = 0)."""
    lam = a - b * c
    Phi, Gamma, Q = discrete_model(
        np.array([[a]]), np.array([[b]]), np.array([[q]]), np.array([[1.0]]), np.array([c]), dt
    )
    x = lam * dt
    phi1 = math.expm1(x) / x if abs(x) > 1e-12 else 1.0
    phi2 = math.expm1(2 * x) / (2 * x) if abs(x) > 1e-12 else 1.0
    assert Phi[0, 0] == pytest.approx(math.exp(x), rel=1e-10)
    assert Gamma[0, 0] == pytest.approx(b * dt * phi1, rel=1e-8)
    assert Q[0, 0] == pytest.approx(q * dt * phi2, rel=1e-8)


def test_matrix_model_matches_quadrature_of_the_matrix_exponential():
    """A quarter car with a damper coefficient in the loop, noise on the road input:
    Gamma = ∫ e^{Ac τ} dτ B and Q = ∫ e^{Ac τ} W e^{Acᵀ τ} dτ by adaptive quadrature."""
    ms, mu, ks, kt = 250.0, 35.0, 16e3, 160e3
    A = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-ks / ms, 0.0, ks / ms, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [ks / mu, 0.0, -(ks + kt) / mu, 0.0],
        ]
    )
    B = np.array([[0.0], [1.0 / ms], [0.0], [-1.0 / mu]])
    Cv = np.array([[0.0, 1.0, 0.0, -1.0]])
    G = np.array([[-1.0], [0.0], [-1.0], [0.0]])
    W = 1e-3 * G @ G.T
    c = np.array([1500.0])
    dt = 5e-3
    Phi, Gamma, Q = discrete_model(A, B, W, Cv, c, dt)
    Ac = A - B @ (c[:, None] * Cv)

    def gamma(t):
        return scipy.linalg.expm(Ac * t) @ B

    def noise(t):
        E = scipy.linalg.expm(Ac * t)
        return E @ W @ E.T

    Gq, _ = scipy.integrate.quad_vec(gamma, 0.0, dt, epsabs=0.0, epsrel=1e-12)
    Qq, _ = scipy.integrate.quad_vec(noise, 0.0, dt, epsabs=0.0, epsrel=1e-12)
    np.testing.assert_allclose(Phi, scipy.linalg.expm(Ac * dt), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(Gamma, Gq, rtol=1e-8, atol=1e-14)
    np.testing.assert_allclose(Q, Qq, rtol=1e-8, atol=1e-14 * np.max(np.abs(Qq)))
    np.testing.assert_array_equal(Q, Q.T)
    assert np.all(np.linalg.eigvalsh(Q) > -1e-12 * np.max(np.abs(Q)))

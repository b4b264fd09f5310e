"""StateSpace: frequency response against scipy, poles, naming errors, discretisation."""

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.signal

from suspopt.linear import StateSpace, discretize
from suspopt.models import dampers, quarter_car

F = np.logspace(-1, 2, 200)


@pytest.fixture(scope="module")
def ss():
    car = quarter_car(
        ms=250.0, mu=35.0, ks=16e3, kt=160e3, ct=100.0, damper=dampers.Linear(c=1500.0)
    )
    return car.linearize()


def test_freqresp_matches_scipy_signal_per_channel(ss):
    G = ss.freqresp(F)
    assert G.shape == (len(ss.output_names), 2, F.size)
    for j, name in enumerate(ss.input_names):
        sys = scipy.signal.StateSpace(ss.A, ss.B[:, [j]], ss.C, ss.D[:, [j]])
        for i in range(len(ss.output_names)):
            num, den = scipy.signal.ss2tf(sys.A, sys.B, sys.C[[i]], sys.D[[i]])
            _, H = scipy.signal.freqs(num[0], den, worN=2 * np.pi * F)
            np.testing.assert_allclose(
                G[i, j],
                H,
                rtol=1e-7,
                atol=1e-9 * np.abs(H).max(),
                err_msg=f"{ss.output_names[i]}/{name}",
            )


def test_freqresp_selection_shapes(ss):
    assert ss.freqresp(F, input="zr", output="body_acc").shape == (F.size,)
    assert ss.freqresp(F, input="zr", output=["body_acc", "susp_defl"]).shape == (2, 1, F.size)
    sub = ss.subsystem(inputs=["zr"], outputs=["body_acc"])
    np.testing.assert_allclose(sub.freqresp(F)[0, 0], ss.freqresp(F, "zr", "body_acc"))


def test_freqresp_bad_names_and_frequencies(ss):
    with pytest.raises(
        ValueError, match="freqresp: unknown output 'z_b'; available: body_acc, susp_defl"
    ):
        ss.freqresp(F, input="zr", output="z_b")
    with pytest.raises(ValueError, match="freqresp: unknown input 'z0'; available: zr, zr_dot"):
        ss.freqresp(F, input="z0", output="body_acc")
    with pytest.raises(
        ValueError, match=r"f_hz must be a non-empty array of finite values >= 0 \[Hz\]"
    ):
        ss.freqresp([-1.0, 2.0])


def test_poles_and_scipy_export(ss):
    np.testing.assert_allclose(
        np.sort_complex(ss.poles()), np.sort_complex(np.linalg.eigvals(ss.A)), rtol=1e-12
    )
    sys = ss.to_scipy()
    np.testing.assert_array_equal(sys.A, ss.A)
    lam = ss.poles()
    pair = lam[lam.imag > 0]
    np.testing.assert_allclose(ss.natural_frequencies(), np.sort(np.abs(pair)) / (2 * np.pi))


def test_statespace_validates_shapes():
    with pytest.raises(ValueError, match=r"StateSpace: B must have shape \(2, 1\); got \(2, 2\)"):
        StateSpace(
            np.eye(2),
            np.ones((2, 2)),
            np.ones((1, 2)),
            np.zeros((1, 1)),
            ("a", "b"),
            ("u",),
            ("y",),
        )


def test_discretize_matches_quadrature_of_the_convolution():
    """Φ = e^{Ah}; Γ0, Γ1 from the convolution integral with a linear input (trapezoid, fine)."""
    rng = np.random.default_rng(3)
    A = rng.standard_normal((3, 3)) - 2 * np.eye(3)
    Bz, Bf = rng.standard_normal((3, 1)), rng.standard_normal((3, 2))
    h = 0.05
    Phi, Gz, G0, G1 = discretize(A, Bz, Bf, h)
    s = np.linspace(0.0, h, 4001)
    E = np.stack([scipy.linalg.expm(A * (h - si)) for si in s])  # e^{A(h-s)}
    np.testing.assert_allclose(Phi, scipy.linalg.expm(A * h), rtol=1e-12)
    np.testing.assert_allclose(Gz, scipy.integrate.trapezoid(E @ Bz, s, axis=0), rtol=1e-6)
    np.testing.assert_allclose(G0, scipy.integrate.trapezoid(E @ Bf, s, axis=0), rtol=1e-6)
    np.testing.assert_allclose(
        G1, scipy.integrate.trapezoid((E @ Bf) * (s / h)[:, None, None], s, axis=0), rtol=1e-6
    )

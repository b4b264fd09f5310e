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


def test_modes_of_a_half_car_are_labelled_by_their_coordinate():
    """Undamped half car: bounce, pitch and two wheel hops at the eigenfrequencies of
    M^-1 K (eq. 2.9); each wheel-hop mode is dominated by its own wheel."""
    from suspopt.models import half_car

    p = dict(
        m=1100.0, J=1800.0, m1=45.0, m2=50.0, a=1.1, b=1.4, k1=28e3, k2=24e3, k01=190e3, k02=200e3
    )
    car = half_car(**p, damper_front=dampers.Linear(c=0.0), damper_rear=dampers.Linear(c=0.0))
    modes = car.linearize().modes()
    k1, k2, a, b = p["k1"], p["k2"], p["a"], p["b"]
    K = np.array(
        [
            [k1 + k2, a * k1 - b * k2, -k1, -k2],
            [a * k1 - b * k2, a * a * k1 + b * b * k2, -a * k1, b * k2],
            [-k1, -a * k1, k1 + p["k01"], 0],
            [-k2, b * k2, 0, k2 + p["k02"]],
        ]
    )
    M = np.diag([p["m"], p["J"], p["m1"], p["m2"]])
    f_ref = np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(M, K)).real)) / (2 * np.pi)
    np.testing.assert_allclose([m.f_hz for m in modes], f_ref, rtol=1e-9)
    # rear wheel alone: sqrt((k2 + k02) / m2) / 2π = 10.65 Hz < front 11.08 Hz
    assert [m.dominant for m in modes][2:] == ["zu[rear]", "zu[front]"]
    assert all(abs(m.damping_ratio) < 1e-9 for m in modes)
    assert max(abs(v) for v in modes[0].shape.values()) == pytest.approx(1.0)


def test_zeros_and_bode_of_the_quarter_car_closed_form():
    """Zs/Zr = (cs s + ks)(ct s + kt) / Δ: zeros -ks/cs and -kt/ct."""
    car = quarter_car(
        ms=250.0, mu=35.0, ks=16e3, kt=160e3, ct=200.0, damper=dampers.Linear(c=1500.0)
    )
    full = car.linearize()
    # the channel zr -> body_pos alone has numerator (cs s + ks) kt: one zero at -ks/cs
    z = full.zeros("zr", "body_pos")
    np.testing.assert_allclose(z, [-16e3 / 1500.0], rtol=1e-9)
    # zr_dot -> body_pos: (cs s + ks) ct: the same zero
    np.testing.assert_allclose(full.zeros("zr_dot", "body_pos"), [-16e3 / 1500.0], rtol=1e-9)
    mag, ph = full.bode(np.array([0.0, 1.0]), "zr", "body_pos")
    assert mag[0] == pytest.approx(0.0, abs=1e-9) and ph[0] == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ValueError, match="zeros: unknown input 'z0'"):
        full.zeros("z0", "body_pos")


def test_to_control_where_python_control_is_installed():
    control = pytest.importorskip("control", reason="python-control is an optional extra")
    car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    ss = car.linearize()
    sys = ss.to_control()
    resp = control.frequency_response(sys, 2 * np.pi * F)
    np.testing.assert_allclose(
        np.asarray(resp.magnitude)[0, 0], np.abs(ss.freqresp(F)[0, 0]), rtol=1e-9
    )


def test_subsystem_keeps_control_inputs_first():
    # a semi-active quarter car: one control input (the damper's), then the road
    from suspopt.models import semiactive

    car = quarter_car(
        ms=250.0,
        mu=35.0,
        ks=16e3,
        kt=160e3,
        damper=semiactive.SemiActive(c_min=300.0, c_max=4000.0),
    )
    full = car.linearize()
    u = full.input_names[0]
    sub = full.subsystem(inputs=["zr", u], outputs=["body_acc"])
    assert sub.input_names == (u, "zr") and sub.n_control == 1
    # the same columns of B and D as the full system, by name
    np.testing.assert_array_equal(sub.B, full.B[:, [0, full.input_names.index("zr")]])

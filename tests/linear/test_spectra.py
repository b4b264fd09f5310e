"""Road-PSD response: closed forms, independent numpy constructions, a long simulation."""

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st

import suspopt as so
from suspopt.linear import WheelLayout, output_psd, rms, road_damage, wheel_layout
from suspopt.models import dampers, full_car, half_car, quarter_car
from suspopt.road import RoadProfile, iso8608_psd, isotropic_coherence
from tests.oracles import quarter_car_tf

QC = dict(ms=250.0, mu=35.0, ks=16e3, kt=160e3)
F = np.geomspace(0.2, 200.0, 500)


def qcar(c=1500.0, **kw):
    return quarter_car(**{**QC, **kw}, damper=dampers.Linear(c=c))


def test_quarter_car_output_psd_is_closed_form_times_road_psd():
    """S_y = |H|² G with G(f) = Gd(f/V)/V (eq. 2.36 with the correct eq. 2.35)."""
    V = 25.0
    S = output_psd(qcar(ct=100.0), F, "D", V)
    H = quarter_car_tf(F, 250.0, 35.0, 16e3, 1500.0, 160e3, 100.0)
    G = iso8608_psd(F / V, "D") / V
    for out in ("body_acc", "susp_defl", "tyre_force"):
        np.testing.assert_allclose(S[out], np.abs(H[out]) ** 2 * G, rtol=1e-9)


@pytest.mark.parametrize(
    "c, w", [(500.0, 2.0), (1500.0, 2.0), (4000.0, 2.0), (1500.0, 2.5), (1500.0, 3.0)]
)
def test_covariance_rms_equals_psd_integral(c, w):
    """One Lyapunov equation against the integral of the PSD of the same road spectrum
    (low cut at 0.001 cycle/m, integral to 1000 cycle/m): 1 %."""
    car = qcar(c)
    cov = rms(
        car, "C", 20.0, w=w, method="covariance", band=(0.001, 10.0), weighting={"body_acc": "Wk"}
    )
    f = np.geomspace(0.02, 20000.0, 30000)
    S = output_psd(car, f, "C", 20.0, w=w, weighting={"body_acc": "Wk"})
    for out in ("body_acc", "body_acc_w", "susp_defl", "tyre_force", "wheel_acc"):
        assert cov[out] == pytest.approx(np.sqrt(scipy.integrate.trapezoid(S[out], f)), rel=0.01)


def test_white_road_velocity_closed_form_for_a_1dof_body():
    """1DOF on a w = 2 road: x = z - zr obeys x'' + (c/m) x' + (k/m) x = -zr'' with white
    zr' (one-sided PSD Φ = (2π n0)² Gd(n0) V, intensity Φ/2). For X/Ξ = -s/(s² + a s + b),
    ∫|H|² dω/2π = 1/(2a): σ²_x = Φ m / (4 c). Body acceleration and relative velocity
    have a direct white term (c/m): their variance is infinite."""
    m, k, c = 300.0, 2e4, 1500.0
    model = so.single_dof(m=m, k=k, damper=dampers.Linear(c=c))
    V, g0 = 20.0, 256e-6
    phi = (2 * np.pi * 0.1) ** 2 * g0 * V
    r = rms(model, "C", V, method="covariance", band=(1e-7, 10.0))
    assert r["susp_defl"] == pytest.approx(np.sqrt(phi * m / (4 * c)), rel=1e-5)
    assert r["body_acc"] == np.inf and r["damper_vel"] == np.inf


def test_half_car_wheelbase_delay_and_full_car_tracks():
    """Independent numpy: h from C (sI-A)^-1 B of the linearised model is not independent, so
    compare structure: on identical-track roads the full car's heave PSD equals the half
    car's (lumped axles) including the wheelbase delay; the full car rolls only through the
    left/right incoherence, and not at all with a fully coherent pair of tracks."""
    L = 2.7
    full = full_car(
        m=1200.0,
        m1=40.0,
        m2=40.0,
        J_alpha=2000.0,
        J_beta=500.0,
        a=1.2,
        b=1.5,
        d1=0.75,
        d2=0.75,
        k1=30e3,
        k2=25e3,
        k01=200e3,
        k02=200e3,
        dampers=dampers.Linear(c=2500.0),
        rear="independent",
    )
    half = half_car(
        m=1200.0,
        J=2000.0,
        m1=80.0,
        m2=80.0,
        a=1.2,
        b=1.5,
        k1=60e3,
        k2=50e3,
        k01=400e3,
        k02=400e3,
        damper_front=dampers.Linear(c=5000.0),
        damper_rear=dampers.Linear(c=5000.0),
    )
    V = 20.0
    coherent = WheelLayout(("FL", "FR", "RL", "RR"), (0, 0, L, L), (0, 0, 0, 0))
    Sf = output_psd(full, F, "C", V, layout=coherent)
    Sh = output_psd(half, F, "C", V)
    np.testing.assert_allclose(Sf["body_acc"], Sh["body_acc"], rtol=1e-8)
    np.testing.assert_allclose(Sf["pitch_acc"], Sh["pitch_acc"], rtol=1e-8)
    assert np.max(Sf["roll_acc"]) < 1e-12 * np.max(Sh["body_acc"])  # rounding only
    # the delay: the half car's body PSD from the closed-form sum of front and rear paths
    ss = half.linearize()
    G = ss.freqresp(
        F, input=["zr[front]", "zr_dot[front]", "zr[rear]", "zr_dot[rear]"], output="body_acc"
    )[0]
    jw = 2j * np.pi * F
    hf, hr = G[0] + jw * G[1], G[2] + jw * G[3]
    expect = np.abs(hf + hr * np.exp(-jw * L / V)) ** 2 * iso8608_psd(F / V, "C") / V
    np.testing.assert_allclose(Sh["body_acc"], expect, rtol=1e-9)
    # two tracks with the isotropic coherence: roll appears, heave drops at short waves
    S2 = output_psd(full, F, "C", V)
    assert wheel_layout(full).track_m == pytest.approx(1.5)
    assert np.max(S2["roll_acc"]) > 0
    rho = np.sqrt(isotropic_coherence(F / V, 1.5))
    assert np.all(S2["body_acc"] <= Sf["body_acc"] * (1 + 1e-9))
    assert rho[-1] < 0.1


def test_rms_agrees_with_a_long_simulation():
    """Quarter car at 20 m/s for 600 s on a road built here as rms() describes it.

    The low-cut spectrum Gd(n0) n0² / (n² + n_lo²) is that of an Ornstein-Uhlenbeck process
    in x, z' = -a z + ξ with a = 2π n_lo and white ξ of two-sided intensity q = 2π² Gd(n0)
    n0² (one-sided PSD 2q / (a² + (2πn)²)), sampled exactly: z[k+1] = e^{-a dx} z[k] +
    sqrt(q (1 - e^{-2a dx}) / (2a)) ε. Both methods equal the integral of the closed-form
    transfer functions times that PSD, and the simulated RMS within four standard errors
    of a T-second estimate, sd(σ̂²) = sqrt(∫ S(f)² df / T) for a Gaussian process of
    one-sided PSD S.
    """
    V, dx, g0, n_lo, T = 20.0, 0.01, 256e-6, 0.01, 600.0
    a, q = 2 * np.pi * n_lo, 2 * np.pi**2 * g0 * 0.1**2
    rng = np.random.default_rng(5)
    n = int((T + 20.0) * V / dx)
    e = rng.standard_normal(n) * np.sqrt(q * (1 - np.exp(-2 * a * dx)) / (2 * a))
    e[0] = rng.standard_normal() * np.sqrt(q / (2 * a))  # start in the stationary state
    z = scipy.signal.lfilter([1.0], [1.0, -np.exp(-a * dx)], e)
    road = RoadProfile(np.arange(n) * dx, z)
    t = np.arange(0.0, T + 10.0, dx / V)
    car = qcar(ct=0.0)
    traj = so.simulate(car, t, w=road.at_speed(V, t))
    steady = t >= 10.0
    f = np.geomspace(1e-4, 1e5, 100001)
    H = quarter_car_tf(f, 250.0, 35.0, 16e3, 1500.0, 160e3)
    G = 2 * q / (a**2 + (2 * np.pi * f / V) ** 2) / V  # temporal PSD of the road
    for method in ("covariance", "psd"):
        r = rms(car, "C", V, method=method)
        for out in ("body_acc", "susp_defl", "tyre_force"):
            S = np.abs(H[out]) ** 2 * G
            var = scipy.integrate.trapezoid(S, f)
            assert r[out] == pytest.approx(np.sqrt(var), rel=1e-4), (method, out)
            sd_rms = np.sqrt(scipy.integrate.trapezoid(S**2, f) / T) / (2 * var) * np.sqrt(var)
            sim = np.sqrt(np.mean(traj[out][steady] ** 2))
            assert abs(sim - r[out]) < 4 * sd_rms, (method, out, sim, r[out], sd_rms)


def test_road_damage_factor_is_the_gaussian_fourth_moment():
    car = qcar()
    dmg = road_damage(car, "D", 25.0)["tyre_force"]
    static = (250.0 + 35.0) * 9.80665
    assert dmg["static_load_N"] == pytest.approx(static)
    dlc = rms(car, "D", 25.0)["tyre_force"] / static
    assert dmg["dlc"] == pytest.approx(dlc)
    x = np.linspace(-10, 10, 20001)
    pdf = np.exp(-(x**2) / 2) / np.sqrt(2 * np.pi)
    moment = scipy.integrate.trapezoid((1 + dlc * x) ** 4 * pdf, x)
    assert dmg["damage_factor"] == pytest.approx(moment, rel=1e-9)


def test_bad_input():
    car = qcar()
    with pytest.raises(ValueError, match="unknown method 'lyap'"):
        rms(car, method="lyap")
    with pytest.raises(ValueError, match=r"speed_mps must be finite and > 0 \[m/s\]; got -1"):
        rms(car, "C", -1.0)
    with pytest.raises(ValueError, match="unknown output 'z' to weight"):
        rms(car, weighting={"z": "Wk"})
    with pytest.raises(ValueError, match="unknown road_class 'K'"):
        rms(car, "K")
    half = half_car(
        m=1200.0,
        J=2000.0,
        m1=80.0,
        m2=80.0,
        a=1.2,
        b=1.5,
        k1=60e3,
        k2=50e3,
        k01=400e3,
        k02=400e3,
        damper_front=dampers.Linear(c=5000.0),
        damper_rear=dampers.Linear(c=5000.0),
    )
    with pytest.raises(ValueError, match="method='covariance' needs one road input"):
        rms(half, method="covariance")
    with pytest.raises(ValueError, match=r"f_hz must be finite and > 0 \[Hz\]"):
        output_psd(car, [0.0, 1.0])


SINGLE = {  # one wheel excited: the case both methods cover
    "quarter": None,
    "half": WheelLayout(("front",), (0.0,), (0,)),
    "full": WheelLayout(("FL",), (0.0,), (0,)),
}


def _vehicle(kind, k, c, kt):
    if kind == "quarter":
        return quarter_car(ms=250.0, mu=35.0, ks=k, kt=kt, damper=dampers.Linear(c=c))
    if kind == "half":
        return half_car(
            m=1200.0, J=2000.0, m1=40.0, m2=45.0, a=1.2, b=1.5, k1=2 * k, k2=1.6 * k,
            k01=kt, k02=kt, damper_front=dampers.Linear(c=2 * c),
            damper_rear=dampers.Linear(c=1.6 * c),
        )  # fmt: skip
    return full_car(
        m=1200.0, m1=40.0, m2=45.0, J_alpha=2000.0, J_beta=500.0, a=1.2, b=1.5, d1=0.75,
        d2=0.7, k1=k, k2=0.8 * k, k01=kt, k02=1.1 * kt, dampers=dampers.Linear(c=c),
        rear="independent",
    )  # fmt: skip


@settings(max_examples=12)
@given(
    kind=st.sampled_from(sorted(SINGLE)),
    k=st.floats(1e4, 6e4),
    c=st.floats(500.0, 6000.0),
    kt=st.floats(1e5, 4e5),
    speed=st.floats(2.0, 45.0),
    road_class=st.sampled_from("ABCDEFGH"),
    n_lo=st.sampled_from([0.005, 0.01, 0.02]),
)
def test_covariance_and_psd_integrate_the_same_road(kind, k, c, kt, speed, road_class, n_lo):
    """One road, one answer: the two methods agree to 1e-3 on every output.

    The Lyapunov covariance and the PSD integral of the same low-cut spectrum, on a
    quarter, half and full car excited at one wheel (where both methods apply), weighted
    outputs included; the outputs with a direct road-velocity term are infinite in both.
    """
    car = _vehicle(kind, k, c, kt)
    kw = dict(
        band=(n_lo, 10.0),
        weighting={"body_acc": "Wk", **({} if kind == "quarter" else {"pitch_acc": "We"})},
        layout=SINGLE[kind],
    )
    cov = rms(car, road_class, speed, method="covariance", **kw)
    psd = rms(car, road_class, speed, method="psd", **kw)
    assert cov.keys() == psd.keys()
    for out, value in cov.items():
        if math.isinf(value):
            assert math.isinf(psd[out]), out
        else:
            assert psd[out] == pytest.approx(value, rel=1e-3), out


@pytest.mark.parametrize("method", ["covariance", "psd"])
def test_1dof_on_the_low_cut_road_closed_forms(method):
    """1DOF base-excited body on the default road: closed-form variances.

    m zs'' = -k (zs - zr) - c (zs' - zr'), w = 2: the road velocity v is white (one-sided
    PSD Φ = (2π n0)² Gd(n0) V) and zr = v / (s + ωc), ωc = 2π n_lo V. Hence, from v,
    zs = (cs + k) / ((ms² + cs + k)(s + ωc)), zs' = s times that and zs - zr =
    -m s² / ((ms² + cs + k)(s + ωc)): third-order H = (b2 s² + b1 s + b0) /
    (a3 s³ + a2 s² + a1 s + a0) with a3 = m, a2 = c + m ωc, a1 = k + c ωc, a0 = k ωc. A
    white input of one-sided PSD Φ gives σ² = (Φ/2) I3 with I3 = (1/2π) ∫|H(jω)|² dω =
    (b2² a0 a1 + (b1² - 2 b0 b2) a0 a3 + b0² a2 a3) / (2 a0 a3 (a1 a2 - a0 a3)) (the
    integral table of James, Nichols and Phillips, Theory of Servomechanisms, 1947;
    Åström, Introduction to Stochastic Control Theory,
    1970, ch. 5). As ωc -> 0, σ²(zs') -> (Φ/4)(k/c + c/m): the classic white-velocity
    result. The body acceleration has the direct term (c/m) v: infinite.
    """
    m, k, c, V, g0, n_lo = 300.0, 2e4, 1500.0, 20.0, 256e-6, 0.01
    phi = (2 * np.pi * 0.1) ** 2 * g0 * V
    wc = 2 * np.pi * n_lo * V
    a3, a2, a1, a0 = m, c + m * wc, k + c * wc, k * wc

    def var(b2, b1, b0):
        i3 = (b2**2 * a0 * a1 + (b1**2 - 2 * b0 * b2) * a0 * a3 + b0**2 * a2 * a3) / (
            2 * a0 * a3 * (a1 * a2 - a0 * a3)
        )
        return phi / 2 * i3

    r = rms(so.single_dof(m=m, k=k, damper=dampers.Linear(c=c)), "C", V, method=method)
    assert r["body_vel"] == pytest.approx(np.sqrt(var(c, k, 0.0)), rel=1e-5)
    assert r["body_pos"] == pytest.approx(np.sqrt(var(0.0, c, k)), rel=1e-5)
    assert r["susp_defl"] == pytest.approx(np.sqrt(var(-m, 0.0, 0.0)), rel=1e-5)
    assert math.isinf(r["body_acc"]) and math.isinf(r["damper_vel"])
    # the white-velocity limit, far below the body mode
    r0 = rms(so.single_dof(m=m, k=k, damper=dampers.Linear(c=c)), "C", V, band=(1e-6, 10.0),
             method=method)  # fmt: skip
    assert r0["body_vel"] == pytest.approx(np.sqrt(phi / 4 * (k / c + c / m)), rel=1e-4)


@settings(max_examples=25, deadline=None)
@given(
    l1=st.floats(0.5, 2.0),
    l2=st.floats(2.0, 4.0),
    frac=st.floats(0.0, 1.0),
    l5=st.floats(3.0, 8.0),
    l6=st.floats(2.0, 6.0),
)
def test_half_truck_layout_follows_its_geometry(l1, l2, frac, l5, l6):
    """The declared layout is evaluated at the overrides: axles at 0, l1 + l2 and
    l1 + l4 + l5 + l6 behind the front one (the fifth wheel at l4 between the axles)."""
    from suspopt.linear import layout_parameters
    from suspopt.models import presets

    truck = so.half_truck(**presets.TRACTOR_SEMITRAILER, dampers=dampers.Linear(c=1e4))
    l4 = -l1 + 1e-3 + frac * (l2 + l1 - 1e-3)
    over = dict(l1=l1, l2=l2, l4=l4, l5=l5, l6=l6)
    lay = wheel_layout(truck, over)
    assert lay.labels == ("front", "rear", "trailer") and lay.tracks == (0, 0, 0)
    expected = (0.0, l1 + l2, l1 + l4 + l5 + l6)
    assert lay.offsets_m == pytest.approx(expected, rel=1e-12, abs=1e-12)
    assert layout_parameters(truck) == ("l1", "l2", "l4", "l5", "l6")

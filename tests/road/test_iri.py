"""IRI against the standard's published coefficients, closed-form sinusoid responses built
here with numpy, a literal per-sample transcription of Sayers' loop, and invariants."""

import numpy as np
import pytest
from scipy.linalg import expm

from suspopt.road import RoadProfile, flat, multi_harmonic, sine
from suspopt.road.iri import GOLDEN_CAR, IRI_SPEED_MPS, _st_pr, iri, iri_response
from tests.oracles import quarter_car_matrices

V80 = 80.0 / 3.6  # the standard's speed [m/s]
BASE = 0.25  # tyre-patch moving average [m]


def golden_car():
    """The golden car (WB TP 46: k1 = 653, k2 = 63.3 s^-2, mu = 0.15, c = 6 s^-1) as a
    quarter car of unit sprung mass; slope input, output z1 - z3."""
    A, B = quarter_car_matrices(ms=1.0, mu=0.15, ks=63.3, cs=6.0, kt=653.0)
    return A, B[:, 0], np.array([1.0, 0.0, -1.0, 0.0])


def slope_gain(wavelength_m, speed_mps=V80):
    """Steady-state complex response of z1 - z3 to a unit profile slope, at the temporal
    frequency the wavelength makes at the speed."""
    A, B, C = golden_car()
    w = 2 * np.pi * speed_mps / wavelength_m
    return C @ np.linalg.solve(1j * w * np.eye(4) - A, B)


def nint(r):
    """Fortran NINT for r > 0 (halves away from zero)."""
    return int(np.floor(r + 0.5 + 1e-9))


def sayers_loop(y, dx, speed_mps=V80):
    """Sayers (1995) / ASTM E1926 transcribed literally: per-sample loop, ST = expm(A dt),
    PR = A^-1 (ST - I) B, 250 mm moving average as the slope over K samples."""
    A, B, C = golden_car()
    ST = expm(A * dx / speed_mps)
    PR = np.linalg.solve(A, (ST - np.eye(4)) @ B)
    K = max(1, nint(BASE / dx))
    i11 = nint(11.0 / dx)
    s0 = (y[i11] - y[0]) / (i11 * dx)
    Z = np.array([s0, 0.0, s0, 0.0])
    total, n = 0.0, 0
    for j in range(len(y) - K):
        Z = ST @ Z + PR * (y[j + K] - y[j]) / (K * dx)
        total += abs(Z[0] - Z[2])
        n += 1
    return 1000.0 * total / n


def test_golden_car_parameters():
    assert dict(GOLDEN_CAR) == {"k1": 653.0, "k2": 63.3, "mu": 0.15, "c": 6.0}
    assert IRI_SPEED_MPS == pytest.approx(22.2222222, rel=1e-8)


def test_st_pr_match_published_coefficients_for_quarter_metre():
    """The ST and PR coefficients printed for dx = 0.25 m with Sayers' reference program
    (WB Technical Paper 46, 1986; Sayers 1995). They are given to 7 digits; PR[0], a small
    difference of near-equal numbers, was evidently computed in single precision
    (0.005476107 printed, 0.0054762056 exactly), hence the looser PR tolerance."""
    st_pub = np.array(
        [
            [0.9966071, 0.01091514, -0.002083274, 0.0003190145],
            [-0.5563044, 0.9438768, -0.8324718, 0.05064701],
            [0.02153176, 0.002126763, 0.7508714, 0.008221888],
            [3.335013, 0.3376467, -39.12762, 0.4347564],
        ]
    )
    pr_pub = np.array([0.005476107, 1.388776, 0.2275968, 35.79262])
    st, pr = _st_pr(0.25, V80)
    np.testing.assert_allclose(st, st_pub, rtol=1e-6)
    np.testing.assert_allclose(pr, pr_pub, rtol=5e-5)


@pytest.mark.parametrize("dx", [0.01, 0.25])
def test_flat_road_is_zero(dx):
    assert iri(flat(100.0, dx_m=dx)) == 0.0
    two = RoadProfile(np.arange(0, 50.0, dx), np.zeros((2, np.arange(0, 50.0, dx).size)))
    assert np.array_equal(iri(two), np.zeros(2))


@pytest.mark.parametrize(
    "wavelength, speed",
    [(2.3, V80), (5.0, V80), (10.0, V80), (20.0, V80), (10.0, 50.0 / 3.6)],
)
def test_sinusoid_matches_steady_state_response(wavelength, speed):
    """IRI of y = A sin(2π x/λ) = (2/π) |H| (2π A/λ) x 1000, H the test's own steady-state
    slope response; times the 0.25 m average's gain sinc(L/λ) and the slope hold's
    sinc(dx/λ). 2 km long: the start-up transient (decay length ~9 m) costs < 0.5 %."""
    amp, dx = 0.005, 0.05
    p = sine(wavelength_m=wavelength, amplitude_m=amp, length_m=2000.0, dx_m=dx)
    slope_amp = 2 * np.pi * amp / wavelength * np.sinc(BASE / wavelength) * np.sinc(dx / wavelength)
    expected = 2 / np.pi * abs(slope_gain(wavelength, speed)) * slope_amp * 1000.0
    assert iri(p, speed_mps=speed) == pytest.approx(expected, rel=1e-2)


def test_sum_of_sines_matches_synthesised_steady_state():
    """Several incommensurate sines: the steady-state slope signal is synthesised here from
    each sine's complex response and rectified-averaged on the same grid. The moving
    average's and the hold's delays shift every component alike, so only their gains
    enter."""
    dx = 0.05
    x = np.arange(0.0, 2000.0 + dx / 2, dx)
    waves = [(1.9, 0.001, 0.3), (4.3, 0.002, 1.7), (9.7, 0.003, 4.0), (17.1, 0.006, 2.2)]
    y = sum(a * np.sin(2 * np.pi * x / lam + ph) for lam, a, ph in waves)
    out = np.zeros_like(x)
    for lam, a, ph in waves:
        H = slope_gain(lam)
        u = 2 * np.pi * a / lam * np.sinc(BASE / lam) * np.sinc(dx / lam)
        out += u * abs(H) * np.cos(2 * np.pi * x / lam + ph + np.angle(H))
    expected = 1000.0 * np.abs(out).mean()
    assert iri(RoadProfile(x, y)) == pytest.approx(expected, rel=1e-2)


@pytest.mark.parametrize("dx, length", [(0.05, 150.0), (0.03, 60.0), (0.25, 300.0)])
def test_vectorised_recursion_matches_literal_loop(dx, length):
    p = multi_harmonic(length, dx_m=dx, seed=7)
    assert iri(p) == pytest.approx(sayers_loop(p.z, dx), rel=1e-10)


def test_linear_in_amplitude_and_blind_to_offset_and_grade():
    p = multi_harmonic(500.0, dx_m=0.05, seed=2)
    x, z = p.x, p.z
    r = iri(p)
    assert r > 0
    assert iri(RoadProfile(x, 2 * z)) == pytest.approx(2 * r, rel=1e-12)
    assert iri(RoadProfile(x, z + 3.0)) == pytest.approx(r, rel=1e-9)
    # the 11 m initial slope puts the car in steady state on the added grade
    assert iri(RoadProfile(x, z + 0.01 * x)) == pytest.approx(r, rel=1e-9)


def test_tracks():
    p = multi_harmonic(300.0, dx_m=0.1, seed=4)
    two = RoadProfile(p.x, np.vstack([p.z, -0.5 * p.z]))
    both = iri(two)
    assert isinstance(both, np.ndarray) and both.shape == (2,)
    assert isinstance(iri(two, track=1), float)
    assert both[0] == pytest.approx(iri(p), rel=1e-12)
    assert both[1] == pytest.approx(0.5 * iri(p), rel=1e-12)
    assert iri(two, track=1) == pytest.approx(both[1], rel=1e-12)
    assert isinstance(iri(p), float)


def test_response_matches_independent_construction():
    lam = np.array([1.0, 2.3, 7.0, 15.4, 40.0])
    H = iri_response(1 / lam, tyre_patch=True)
    expected = [2j * np.pi / w * slope_gain(w) * np.sinc(BASE / w) for w in lam]
    np.testing.assert_allclose(H, expected, rtol=1e-10)
    assert iri_response(0.0) == 0.0
    assert iri_response(np.ones((2, 3))).shape == (2, 3)


def test_slope_gain_peaks_at_published_wavelengths():
    """Sayers & Karamihas (1998), The Little Book of Profiling, the IRI filter's response
    to profile slope: most sensitive near 2.4 m (wheel hop) and 15.4 m (body bounce) at
    80 km/h. Local maxima within ±15 %."""
    lam = np.geomspace(0.5, 100.0, 4000)
    f = 1 / lam
    gain = np.abs(iri_response(f)) / (2 * np.pi * f)
    peaks = lam[1:-1][(gain[1:-1] > gain[:-2]) & (gain[1:-1] > gain[2:])]
    assert len(peaks) == 2
    assert sorted(peaks)[0] == pytest.approx(2.4, rel=0.15)
    assert sorted(peaks)[1] == pytest.approx(15.4, rel=0.15)


def test_bad_input():
    ok = flat(100.0, dx_m=0.05)
    short = r"iri: the profile must be at least 11 m .*got length_m=10"
    with pytest.raises(ValueError, match=short):
        iri(flat(10.0, dx_m=0.05))
    coarse = r"iri: the profile spacing dx_m must be <= 0.25 m .*got 0.3"
    with pytest.raises(ValueError, match=coarse):
        iri(flat(100.0, dx_m=0.3))
    for bad in (0.0, -5.0):
        with pytest.raises(ValueError, match=r"iri: speed_mps must be finite and > 0 \[m/s\]; got"):
            iri(ok, speed_mps=bad)
    with pytest.raises(ValueError, match=r"iri: speed_mps must be finite and > 0 \[m/s\]; got inf"):
        iri(ok, speed_mps=float("inf"))
    with pytest.raises(ValueError, match=r"track must be an integer in \[0, 0\]"):
        iri(ok, track=1)
    with pytest.raises(TypeError, match="RoadProfile"):
        iri(np.zeros(100))
    with pytest.raises(ValueError, match=r"iri_response: f_cycle_per_m must be finite and >= 0"):
        iri_response([0.1, -0.2])
    with pytest.raises(ValueError, match=r"iri_response: speed_mps must be finite and > 0"):
        iri_response(0.1, speed_mps=0.0)


@pytest.mark.parametrize("fn", [iri, iri_response])
def test_unknown_keywords_raise_type_error(fn):
    # documented parameters and examples: tests/test_docstrings.py
    with pytest.raises(TypeError):
        fn(flat(20.0) if fn is iri else 0.1, speed_kmh=80.0)

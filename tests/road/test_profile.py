"""RoadProfile, road inputs at speed, events and deterministic profiles."""

import math

import numpy as np
import pytest
import scipy.signal

import suspopt as so
from suspopt.models import dampers, full_car, quarter_car
from suspopt.road import (
    RoadProfile,
    bump,
    flat,
    iso8608,
    multi_harmonic,
    pothole,
    psd,
    ramp,
    sine,
    square,
    step,
    swept_sine,
    triangle,
    two_tracks,
)


def test_sine_at_speed_is_a_time_sine_with_the_wheelbase_delay():
    """Wavelength 5 m at 20 m/s is 4 Hz; the rear wheel 2.5 m behind lags by 0.125 s."""
    p = sine(wavelength_m=5.0, amplitude_m=0.01, length_m=200.0, dx_m=0.01)
    t = np.arange(0.0, 5.0, 1e-3)
    r = p.at_speed(20.0, t, offsets_m=(0.0, 2.5), names=("front", "rear"), start_m=10.0)
    np.testing.assert_allclose(
        r["zr[front]"], 0.01 * np.sin(2 * np.pi * 4.0 * t + 2 * np.pi * 2.0), atol=3e-7
    )  # linear interpolation of a 1 cm-sampled sine
    np.testing.assert_allclose(
        r["zr[rear]"], 0.01 * np.sin(2 * np.pi * 4.0 * (t - 0.125) + 2 * np.pi * 2.0), atol=3e-7
    )
    np.testing.assert_allclose(
        r["zr_dot[front]"],
        0.01 * 2 * np.pi * 4.0 * np.cos(2 * np.pi * 4.0 * t + 2 * np.pi * 2.0),
        atol=2e-4,
    )
    assert r.speed_mps == 20.0 and len(r) == 4


def test_single_wheel_signals_drive_a_quarter_car_and_four_wheels_a_full_car():
    road = two_tracks("C", 400.0, 0.05, seed=1)
    t = np.arange(0.0, 5.0, 1e-3)
    car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    w = road.at_speed(20.0, t)
    assert list(w) == ["zr", "zr_dot"]
    traj = so.simulate(car, t, w=w)
    assert np.all(np.isfinite(traj["body_acc"]))
    L = 2.7
    fc = full_car(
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
    w4 = road.at_speed(
        20.0, t, offsets_m=(0, 0, L, L), tracks=(0, 1, 0, 1), names=("FL", "FR", "RL", "RR")
    )
    np.testing.assert_allclose(w4["zr[RL]"][135:], w4["zr[FL]"][:-135], atol=1e-12)  # L/V
    traj4 = so.simulate(fc, t, w=w4)
    assert np.std(traj4["roll"]) > 0  # two different tracks roll the body


def test_at_speed_bad_input():
    p = flat(50.0)
    t = np.arange(0.0, 1.0, 1e-3)
    with pytest.raises(ValueError, match=r"speed_mps must be finite and > 0 \[m/s\]; got -5"):
        p.at_speed(-5.0, t)
    with pytest.raises(ValueError, match=r"runs over \[.*\] m, outside the profile \[0, 50\] m"):
        p.at_speed(60.0, t)
    with pytest.raises(ValueError, match="offsets_m must be finite and >= 0"):
        p.at_speed(10.0, t, offsets_m=(0.0, -1.0))
    with pytest.raises(ValueError, match=r"track must be an integer in \[0, 0\]; got 1"):
        p.at_speed(10.0, t, offsets_m=(0.0, 0.0), tracks=(0, 1))
    with pytest.raises(ValueError, match="names needs one entry per offset"):
        p.at_speed(10.0, t, offsets_m=(0.0, 1.0), names=("a",))
    with pytest.raises(ValueError, match="z contains NaN"):
        RoadProfile(np.arange(3.0), np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="x must be uniformly spaced"):
        RoadProfile(np.array([0.0, 1.0, 3.0]), np.zeros(3))


@pytest.mark.parametrize("speed", [10.0, 20.0])
def test_events_at_speed_have_the_right_duration_and_peak(speed):
    p = flat(60.0, 0.005).with_event(20.0, bump(0.5, 0.05)).with_event(40.0, pothole(0.4, 0.03))
    t = np.arange(0.0, 50.0 / speed, 1e-4)
    zr = p.at_speed(speed, t, start_m=0.0)["zr"]
    dt = t[1] - t[0]
    on_bump = zr > 1e-9
    assert on_bump.sum() * dt == pytest.approx(0.5 / speed, abs=3 * dt)
    assert zr.max() == pytest.approx(0.05, rel=1e-3)
    in_hole = zr < -0.015  # half depth: the walls are one sample wide on the grid
    assert in_hole.sum() * dt == pytest.approx(0.4 / speed, abs=0.005 / speed + 3 * dt)  # dx
    assert zr.min() == pytest.approx(-0.03, rel=1e-12)
    t_peak = t[np.argmax(zr)]
    assert t_peak == pytest.approx((20.0 + 0.25) / speed, abs=2 * dt)


def test_step_ramp_and_event_placement():
    p = flat(10.0).with_event(2.0, step(0.02))
    assert p.z[p.x < 2.0 - 1e-9].max() == 0.0 and p.z[p.x >= 2.0].min() == 0.02
    r = flat(10.0).with_event(4.0, ramp(2.0, 0.1))
    assert float(np.interp(5.0, r.x, r.z)) == pytest.approx(0.05)
    assert r.z[-1] == pytest.approx(0.1)
    with pytest.raises(ValueError, match=r"from at_m=9.8 m to 10.3 m lies outside the profile"):
        flat(10.0).with_event(9.8, bump(0.5, 0.05))
    with pytest.raises(ValueError, match=r"bump: height_m must be finite and > 0 \[m\]; got -0.1"):
        bump(0.5, -0.1)
    with pytest.raises(ValueError, match="unknown shape 'round'"):
        pothole(0.5, 0.1, shape="round")
    two = flat(10.0)
    two = RoadProfile(two.x, np.vstack([two.z, two.z])).with_event(3.0, bump(1.0, 0.05), track=1)
    assert two.track(0).max() == 0.0 and two.track(1).max() == pytest.approx(0.05, rel=1e-3)


def test_periodic_profiles_closed_forms():
    lam, A = 4.0, 0.01
    x = np.arange(0, 401) * 0.01
    np.testing.assert_allclose(sine(lam, A, 4.0).z, A * np.sin(2 * np.pi * x / lam), atol=1e-15)
    sq = square(lam, A, 4.0).z
    assert np.mean(sq) == pytest.approx(0.0, abs=A / 100)
    np.testing.assert_allclose(np.abs(sq), A)
    tri = triangle(lam, A, 4.0).z
    assert tri.max() == pytest.approx(A) and tri.min() == pytest.approx(-A)
    assert tri[50] == pytest.approx(A / 2, rel=1e-9)  # linear rise to A over λ/4
    sw = swept_sine(10.0, 1.0, A, 100.0)
    # the instantaneous wavelength at the end: zero crossings ~0.5 m apart
    zc = np.flatnonzero(np.diff(np.sign(sw.z[-300:])) != 0)  # last 3 m: n = 0.97-1 cycle/m
    assert np.median(np.diff(zc)) * 0.01 == pytest.approx(0.5, rel=0.05)


def test_multi_harmonic_equal_spacing_follows_eq_2_33():
    """Frequencies j ΔΩ + e/1000, amplitude sqrt(2 S ΔΩ): each line of a long profile's
    periodogram carries S(Ω_j) ΔΩ of power, and the profile never repeats."""
    C, w = 4.8e-7, 2.1
    p = multi_harmonic(4000.0, 0.05, form="equal", psd=(C, w), n_waves=10, band=(0.05, 0.5), seed=3)
    var_expected = sum(C * (0.05 + 0.05 * j + math.e / 1000) ** (-w) * 0.05 for j in range(10))
    assert p.z.var() == pytest.approx(var_expected, rel=0.02)
    f, P = scipy.signal.periodogram(p.z, fs=20.0, window="boxcar")
    peaks = f[scipy.signal.find_peaks(P, height=P.max() * 1e-3)[0]]
    expected = 0.05 + 0.05 * np.arange(10) + math.e / 1000
    assert len(peaks) == 10
    np.testing.assert_allclose(peaks, expected, atol=1.0 / 4000.0)
    ratio = multi_harmonic(1000.0, form="ratio", n_waves=20, seed=1)
    n, G = psd(ratio, nperseg=4096)
    assert ratio.label == "pseudo-random, 20 sines (ratio)"
    assert np.all(np.isfinite(G))


def test_multi_harmonic_bad_input():
    with pytest.raises(ValueError, match=r"dx_m=0.5 m is too coarse for band\[1\]=2.0"):
        multi_harmonic(100.0, 0.5)
    with pytest.raises(ValueError, match="unknown form 'log'"):
        multi_harmonic(100.0, form="log")
    with pytest.raises(ValueError, match="n_waves must be an integer >= 2"):
        multi_harmonic(100.0, n_waves=1)


def test_generated_profiles_are_immutable():
    p = iso8608("B", 100.0, 0.05, seed=0)
    with pytest.raises(ValueError):
        p.z[0] = 1.0
    with pytest.raises(AttributeError):
        p.label = "x"

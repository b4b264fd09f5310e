"""Tyre envelopment (seed §2.6): radial-spring tyre and moving-average filter.

Oracles: closed forms (contact chord, box-filter gain sin(πL/λ)/(πL/λ), box average of a
step and of a pit, the flat-road spring count), geometric invariants (vertical shift,
mirror symmetry, order preservation, bounds) and an independent brute-force radial-spring
tyre written here with dense ray sampling and scipy's brentq.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from suspopt.road import RoadProfile, bump, flat, pothole, sine, step
from suspopt.road.envelopment import (
    contact_length,
    moving_average,
    radial_spring,
    spring_deflections,
)

R, D0 = 0.3, 0.015  # tyre radius [m], static deflection [m] (the defaults)
LC = 2.0 * math.sqrt(R**2 - (R - D0) ** 2)  # chord of the circle R - d0 below its centre
A_HALF = 0.5 * LC


def at(p: RoadProfile, x: float, z=None) -> float:
    """The (effective) road interpolated at x [m]."""
    return float(np.interp(x, p.x, p.z if z is None else z))


# --------------------------------------------------------------------------------------------
# contact length


def test_contact_length_is_the_chord():
    assert contact_length(R, D0) == pytest.approx(LC, rel=1e-14)
    assert contact_length(0.5, 0.1) == pytest.approx(0.6, rel=1e-14)  # 3-4-5 triangle


# --------------------------------------------------------------------------------------------
# flat roads come back unchanged


@pytest.mark.parametrize("level", [0.0, 0.123, -0.05])
def test_flat_road_is_unchanged(level):
    x = np.arange(0.0, 5.0, 0.01)
    p = RoadProfile(x, np.full_like(x, level), "level")
    for out in (radial_spring(p), moving_average(p, LC)):
        assert np.max(np.abs(out.z - level)) <= 1e-12
        assert out.z.shape == p.z.shape and np.array_equal(out.x, p.x)


def test_flat_two_tracks_at_different_levels():
    x = np.arange(0.0, 3.0, 0.01)
    z = np.vstack([np.zeros_like(x), np.full_like(x, 0.07)])
    p = RoadProfile(x, z, "two levels")
    for out in (radial_spring(p), moving_average(p, 0.2)):
        assert out.z.shape == (2, x.size)
        assert np.max(np.abs(out.z - z)) <= 1e-12


# --------------------------------------------------------------------------------------------
# long waves pass, short waves are filtered with the box gain


def test_long_wave_passes_both_filters():
    A = 0.02
    p = sine(wavelength_m=20.0, amplitude_m=A, length_m=60.0, dx_m=0.02)
    inner = (p.x > 1.0) & (p.x < 59.0)
    for out in (radial_spring(p, radius_m=R), moving_average(p, LC)):
        assert np.max(np.abs(out.z - p.z)[inner]) <= 0.01 * A


def test_moving_average_gain_on_a_sine():
    lam, L, A = 2.0, 0.3, 0.01
    p = sine(wavelength_m=lam, amplitude_m=A, length_m=20.0, dx_m=0.01)
    out = moving_average(p, L)
    gain = math.sin(math.pi * L / lam) / (math.pi * L / lam)
    inner = (p.x >= 2.0) & (p.x <= 18.0)  # whole periods, away from the padded ends
    fitted = np.dot(out.z[inner], p.z[inner]) / np.dot(p.z[inner], p.z[inner])
    assert abs(fitted - gain) <= 1e-3
    assert np.max(np.abs(out.z - gain * p.z)[inner]) <= 1e-3 * A  # and no phase shift


def test_moving_average_of_a_step_is_a_ramp():
    # The sampled step rises over the one sample before x = 1 m, so the piecewise-linear road
    # is centred on 1 - dx/2; its box average is a ramp of length L about that point.
    h, L, dx = 0.02, 0.2, 0.01
    p = flat(2.0, dx_m=dx).with_event(1.0, step(h))
    out = moving_average(p, L)
    ramp = h * np.clip((p.x - (1.0 - dx / 2)) / L + 0.5, 0.0, 1.0)
    assert np.max(np.abs(out.z - ramp)) <= h * dx / L


# --------------------------------------------------------------------------------------------
# a step


@pytest.fixture(scope="module")
def step_case():
    h, x_s = 0.02, 1.5
    p = flat(3.0, dx_m=0.005).with_event(x_s, step(h))
    return p, radial_spring(p, radius_m=R, static_deflection_m=D0), h, x_s


def test_step_is_monotone_and_reaches_its_height(step_case):
    p, out, h, x_s = step_case
    assert np.all(np.diff(out.z) >= -1e-12)
    assert np.max(np.abs(out.z[p.x < x_s - 0.2])) <= 1e-9  # well before: flat road
    after = p.x >= x_s + LC
    assert np.max(np.abs(out.z[after] - h)) <= 0.01 * h


def test_step_is_spread_over_about_the_contact_length(step_case):
    p, out, h, _ = step_case
    x10 = p.x[np.argmax(out.z >= 0.1 * h)]
    x90 = p.x[np.argmax(out.z >= 0.9 * h)]
    assert 0.3 * LC <= x90 - x10 <= 3.0 * LC
    assert np.max(np.diff(out.z)) < 0.2 * h  # a point contact would jump h in one sample


def test_step_rises_before_the_step(step_case):
    p, out, h, x_s = step_case
    assert at(out, x_s - 0.5 * A_HALF) > 0.0
    # Onset: the unloaded circle around a centre at R - d0 first reaches the step corner
    # (x_s, h) when the centre is sqrt(R² - (R - d0 - h)²) ahead; before that nothing moves.
    reach = math.sqrt(R**2 - (R - D0 - h) ** 2)
    dx = p.dx_m
    assert np.max(np.abs(out.z[p.x < x_s - reach - dx])) <= 1e-12
    assert at(out, x_s - reach + 0.01) > 0.0


# --------------------------------------------------------------------------------------------
# a narrow pothole is bridged


def test_narrow_pothole_is_bridged():
    depth, width = 0.03, 0.05
    assert width < LC
    p = flat(1.5, dx_m=0.005).with_event(0.7, pothole(width, depth))
    rs = radial_spring(p)
    dip = -rs.z.min()
    assert 0.0 < dip < 0.5 * depth
    # the box average of a pit narrower than the window dips by depth * width / L
    ma = moving_average(p, LC)
    assert -ma.z.min() == pytest.approx(depth * width / LC, rel=1e-9)


# --------------------------------------------------------------------------------------------
# static geometry


@pytest.mark.parametrize(
    ("radius", "d0", "n"),
    [(0.3, 0.015, 360), (0.35, 0.02, 360), (0.5, 0.01, 360), (0.3, 0.015, 100)],
)
def test_flat_road_static_contact(radius, d0, n):
    theta, d = spring_deflections(flat(2.0), 1.0, radius - d0, radius_m=radius, n_springs=n)
    alpha = math.acos((radius - d0) / radius)
    step_angle = 2.0 * math.pi / n
    assert (alpha / step_angle) % 1.0 > 1e-6  # no spring exactly at the patch edge
    assert int((d > 0).sum()) == 2 * math.floor(alpha / step_angle) + 1
    touching = np.abs(theta) < alpha
    expected = radius - (radius - d0) / np.cos(theta[touching])
    np.testing.assert_allclose(d[touching], expected, rtol=0, atol=1e-14)
    assert np.all(d[~touching] == 0.0)


# --------------------------------------------------------------------------------------------
# an independent brute-force radial-spring tyre


def _brute_force(x, z, xc, radius, d0, n_springs, n_r=4001):
    """Dense sampling of every ray, first crossing refined linearly, brentq on the height."""
    ang = 2.0 * np.pi * np.arange(n_springs) / n_springs
    ang = ang[np.cos(ang) > 1e-9]
    s, c = np.sin(ang)[:, None], np.cos(ang)[:, None]
    r = np.linspace(0.0, radius, n_r)[None, :]

    def force(zc):
        g = np.interp(xc + r * s, x, z) - (zc - r * c)
        hit = g >= 0
        k = np.argmax(hit, axis=1)
        rows = np.arange(len(ang))
        k1 = np.maximum(k - 1, 0)
        g0, g1 = g[rows, k1], g[rows, k]
        r0, r1 = r[0, k1], r[0, k]
        with np.errstate(divide="ignore", invalid="ignore"):
            rc = np.where(k == 0, r0, r0 - g0 * (r1 - r0) / (g1 - g0))
        delta = np.where(hit.any(axis=1), radius - rc, 0.0)
        return float(np.sum(delta * c[:, 0]))

    F0 = float(np.sum(np.maximum(radius - (radius - d0) / np.cos(ang), 0.0) * np.cos(ang)))
    lo, hi = z.min() + radius - d0 - 1e-3, z.max() + radius - d0 + 1e-3
    return brentq(lambda zc: force(zc) - F0, lo, hi, xtol=1e-13) - (radius - d0)


def test_against_brute_force():
    rng = np.random.default_rng(7)
    p = (
        flat(2.0, dx_m=0.01)
        .with_event(0.6, step(0.015))
        .with_event(1.1, bump(0.2, 0.03))
        .with_event(1.6, pothole(0.06, 0.02))
    )
    z = p.z + 0.002 * rng.standard_normal(p.z.size)
    p = RoadProfile(p.x, z, "rough events")
    out = radial_spring(p, n_springs=120)
    for xc in (0.3, 0.52, 0.58, 0.6, 0.66, 1.05, 1.2, 1.6, 1.63):
        i = int(round(xc / p.dx_m))
        ref = _brute_force(p.x, z, p.x[i], R, D0, 120)
        assert out.z[i] == pytest.approx(ref, abs=1e-6), xc


# --------------------------------------------------------------------------------------------
# invariants on rough roads


def _rough(seed: int) -> RoadProfile:
    rng = np.random.default_rng(seed)
    x = np.arange(0.0, 2.0, 0.01)
    z = np.cumsum(rng.normal(0.0, 0.002, x.size))  # random walk: steep, irregular
    return RoadProfile(x, z - z.mean(), f"random walk {seed}")


@settings(max_examples=8)
@given(seed=st.integers(0, 2**31), shift=st.floats(-0.5, 0.5), extra=st.floats(0.0, 0.03))
def test_radial_spring_invariants(seed, shift, extra):
    p = _rough(seed)
    out = radial_spring(p)
    # vertical shift
    shifted = radial_spring(RoadProfile(p.x, p.z + shift))
    assert np.max(np.abs(shifted.z - (out.z + shift))) <= 1e-11
    # mirror symmetry (the spring set is symmetric about straight down)
    mirrored = radial_spring(RoadProfile(p.x, p.z[::-1]))
    assert np.max(np.abs(mirrored.z[::-1] - out.z)) <= 1e-11
    # a higher road never gives a lower effective road
    higher = radial_spring(RoadProfile(p.x, p.z + extra * np.exp(-(((p.x - 1.0) / 0.05) ** 2))))
    assert np.all(higher.z >= out.z - 1e-12)
    # the effective road lies within the road's range under the tyre
    w = int(math.ceil(R / p.dx_m))
    pad = np.pad(p.z, w, mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(pad, 2 * w + 1)
    assert np.all(out.z <= windows.max(axis=1) + 1e-12)
    assert np.all(out.z >= windows.min(axis=1) - 1e-12)


# --------------------------------------------------------------------------------------------
# tracks, labels, immutability


def test_tracks_and_labels():
    x = np.arange(0.0, 2.0, 0.01)
    z = np.vstack([np.zeros_like(x), np.where(x >= 1.0, 0.02, 0.0)])
    p = RoadProfile(x, z, "two tracks")
    both = radial_spring(p)
    right = radial_spring(p, track=1)
    assert right.z.shape == (x.size,)
    np.testing.assert_allclose(right.z, both.z[1], rtol=0, atol=1e-15)
    assert both.label == "two tracks, radial-spring tyre R=0.3 m"
    assert right.label == "two tracks, radial-spring tyre R=0.3 m (track 1)"
    assert moving_average(p, 0.2, track=0).label == "two tracks, moving average 0.2 m (track 0)"
    assert not both.z.flags.writeable


# --------------------------------------------------------------------------------------------
# bad input


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"radius_m": 0.0}, r"radial_spring: radius_m must be finite and > 0 \[m\]; got 0\.0"),
        ({"radius_m": -0.3}, r"radius_m must be finite and > 0 \[m\]; got -0\.3"),
        (
            {"static_deflection_m": 0.0},
            r"0 < static_deflection_m < radius_m/2 = 0\.15 \[m\]; got 0\.0",
        ),
        (
            {"static_deflection_m": 0.16},
            r"static_deflection_m < radius_m/2 = 0\.15 \[m\]; got 0\.16",
        ),
        ({"n_springs": 7}, r"n_springs must be an integer >= 8; got 7"),
        ({"n_springs": 360.0}, r"n_springs must be an integer >= 8; got 360\.0"),
        ({"n_springs": True}, r"n_springs must be an integer >= 8; got True"),
        ({"track": 1}, r"track must be an integer in \[0, 0\]; got 1"),
    ],
)
def test_radial_spring_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        radial_spring(flat(2.0, dx_m=0.01), **kwargs)


def test_radial_spring_rejects_a_coarse_grid():
    limit = LC / 3  # 0.06245 m for the default tyre
    with pytest.raises(
        ValueError,
        match=r"dx_m must be <= contact_length/3 = 0\.06245 m.*"
        r"got dx_m=0\.07 m",
    ):
        radial_spring(flat(10.0, dx_m=0.07))
    assert radial_spring(flat(10.0, dx_m=0.05)).z.max() == 0.0  # below the limit: fine
    assert limit > 0.05


@pytest.mark.parametrize(
    ("length", "match"),
    [
        (0.0, r"moving_average: length_m must be finite and > 0 \[m\]; got 0\.0"),
        (-0.2, r"length_m must be finite and > 0 \[m\]; got -0\.2"),
        (0.015, r"length_m must span at least 2 samples \(2 dx_m = 0\.02 m\) \[m\]; got 0\.015"),
    ],
)
def test_moving_average_bad_input(length, match):
    with pytest.raises(ValueError, match=match):
        moving_average(flat(2.0, dx_m=0.01), length)


def test_other_bad_input():
    with pytest.raises(ValueError, match=r"contact_length: static_deflection_m must satisfy"):
        contact_length(0.3, 0.2)
    with pytest.raises(ValueError, match=r"contact_length: radius_m must be finite and > 0"):
        contact_length(-1.0, 0.01)
    with pytest.raises(TypeError, match=r"profile must be a suspopt.road.RoadProfile"):
        radial_spring(np.zeros(100))
    with pytest.raises(TypeError, match=r"profile must be a suspopt.road.RoadProfile"):
        moving_average([0.0, 0.0], 0.2)
    with pytest.raises(TypeError):
        radial_spring(flat(2.0), radius=0.3)  # unknown keyword
    with pytest.raises(ValueError, match=r"spring_deflections: x_m and centre_z_m must be finite"):
        spring_deflections(flat(2.0), np.nan, 0.3)

"""Measured profiles from CSV: closed-form profiles written to a file, read back.

Every expectation is a closed form of the profile written (a line, a sine, a sine's cell
mean), numpy's own least-squares line, or the same analysis of the generated profile the
file was written from.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspopt.road import classify_iso8608, iri, iso8608, read_profile_csv


def _write(path, header, columns, fmt="%.12e", delimiter=",", preamble=""):
    rows = np.column_stack(columns)
    body = "\n".join(delimiter.join(fmt % v for v in row) for row in rows)
    path.write_text(preamble + delimiter.join(header) + "\n" + body + "\n")
    return path


def _jittered(n, dx, rng):
    """Increasing distances about ``dx`` apart, each spacing within ±30 %."""
    return np.concatenate([[0.0], np.cumsum(dx * rng.uniform(0.7, 1.3, n - 1))])


def test_a_sine_on_an_irregular_grid_comes_back_on_a_uniform_one(tmp_path):
    rng = np.random.default_rng(3)
    x = _jittered(4001, 0.05, rng)
    A, lam = 0.01, 5.0
    z = A * np.sin(2 * np.pi * x / lam)
    f = _write(tmp_path / "sine.csv", ["x_m", "z_mm"], [x, 1e3 * z])
    p = read_profile_csv(f, x="x_m", z="z_mm", z_unit="mm", dx_m=0.05)
    assert p.dx_m == pytest.approx(0.05) and p.x[0] == 0.0 and p.x[-1] <= x[-1]
    # linear interpolation of a sine: error <= A (2π/λ)² h² / 8 with h <= 1.3 dx
    bound = A * (2 * np.pi / lam) ** 2 * (1.3 * 0.05) ** 2 / 8
    np.testing.assert_allclose(p.z, A * np.sin(2 * np.pi * p.x / lam), atol=bound)
    assert p.label == "measured: sine.csv"


def test_two_tracks_with_comments_and_semicolons(tmp_path):
    x = np.arange(0.0, 20.0, 0.1)
    left, right = 0.002 * np.cos(x), -0.001 * x / 20
    f = _write(
        tmp_path / "two.csv",
        ["x", "right", "left"],
        [x, right, left],
        delimiter=";",
        preamble="# profilometer run 7\n# units: m\n\n",
    )
    p = read_profile_csv(f, z=("left", "right"))
    assert p.n_tracks == 2
    np.testing.assert_allclose(p.track(0), left, atol=1e-15)
    np.testing.assert_allclose(p.track(1), right, atol=1e-15)


def test_a_coarser_grid_averages_short_waves_out_instead_of_aliasing_them(tmp_path):
    # a 1 m wave sampled every 1 cm, resampled every 1 m: sampling would read one phase of
    # it everywhere (a constant offset of 0.005 sin(2π 0.25) = 5 mm: aliasing onto
    # wavelength infinity); the cell mean over one whole period is 0
    x = np.arange(0.0, 100.0 + 1e-9, 0.01)
    z = 0.005 * np.sin(2 * np.pi * (x + 0.25)) + 0.001 * x
    f = _write(tmp_path / "short.csv", ["x", "z"], [x, z])
    p = read_profile_csv(f, dx_m=1.0)
    inner = slice(1, -1)  # the end cells are half cells
    np.testing.assert_allclose(p.z[inner], 0.001 * p.x[inner], atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(
    st.integers(min_value=0, max_value=10_000),
    st.floats(min_value=0.02, max_value=0.5),
    st.floats(min_value=0.5, max_value=4.0),
    st.floats(min_value=-0.05, max_value=0.05),
)
def test_a_straight_road_stays_straight_at_any_spacing(tmp_path_factory, seed, dx, ratio, slope):
    """Interpolation and cell means both return a line exactly at the grid points."""
    rng = np.random.default_rng(seed)
    x = 3.0 + _jittered(200, dx, rng)
    z = 0.1 + slope * x
    f = _write(tmp_path_factory.mktemp("line") / "line.csv", ["x", "z"], [x, z])
    new = ratio * dx
    if (x[-1] - x[0]) / new < 2:
        return
    p = read_profile_csv(f, dx_m=new)
    inner = slice(1, -1)
    np.testing.assert_allclose(p.z[inner], 0.1 + slope * p.x[inner], atol=1e-12)


def test_detrending_removes_the_mean_or_the_least_squares_line(tmp_path):
    x = np.arange(0.0, 50.0, 0.05)
    z = 0.3 + 0.02 * x + 0.004 * np.sin(2 * np.pi * x / 7.0)
    f = _write(tmp_path / "ramp.csv", ["x", "z"], [x, z])
    mean = read_profile_csv(f, detrend="mean")
    np.testing.assert_allclose(mean.z, z - z.mean(), atol=1e-12)
    line = read_profile_csv(f, detrend="linear")
    b, a = np.polyfit(x, z, 1)
    np.testing.assert_allclose(line.z, z - (a + b * x), atol=1e-12)


def test_a_read_profile_analyses_as_the_generated_one(tmp_path):
    gen = iso8608("C", 400.0, 0.05, seed=11)
    f = _write(tmp_path / "c.csv", ["x", "z"], [gen.x, gen.z], fmt="%.15e")
    p = read_profile_csv(f)
    assert p.x.size == gen.x.size
    # the file's 16 digits and the grid rebuilt from its median spacing: equal to 1e-9 m
    np.testing.assert_allclose(p.z, gen.z, rtol=0, atol=1e-9)
    c_gen, c_read = classify_iso8608(gen), classify_iso8608(p)
    assert c_read.road_class == c_gen.road_class
    assert c_read.Gd0 == pytest.approx(c_gen.Gd0, rel=1e-6)
    assert iri(p) == pytest.approx(iri(gen), rel=1e-6)
    w = p.at_speed(20.0, np.arange(0.0, 10.0, 1e-3))
    assert set(w) == {"zr", "zr_dot"} and np.all(np.isfinite(w["zr"]))


def test_bad_files_and_options_get_one_clear_line(tmp_path):
    good = _write(tmp_path / "g.csv", ["x", "z"], [np.arange(0.0, 1.0, 0.1), np.zeros(10)])
    cases = [
        ({"path": tmp_path / "none.csv"}, "no such file"),
        ({"path": good, "z": "elev"}, r"no column 'elev' \(z\); its columns: 'x', 'z'"),
        ({"path": good, "x_unit": "ft"}, "x_unit must be one of 'm', 'mm'; got 'ft'"),
        ({"path": good, "detrend": "quadratic"}, "detrend must be one of"),
        ({"path": good, "dx_m": -0.1}, r"dx_m must be finite and > 0 \[m\]; got -0.1"),
        ({"path": good, "max_gap_m": 0.0}, r"max_gap_m must be finite and > 0 \[m\]"),
        ({"path": good, "z": ("z", "z", "z")}, "one or two columns"),
        ({"path": good, "dx_m": 5.0}, "fewer than 2 samples"),
    ]
    for kw, msg in cases:
        with pytest.raises(ValueError, match=msg):
            read_profile_csv(**kw)
    text = tmp_path / "t.csv"
    text.write_text("x,z\n0,0\n0.1,0.0\n0.2,abc\n")
    with pytest.raises(ValueError, match=r"line 4, column 'z': 'abc' is not a number"):
        read_profile_csv(text)
    nan = tmp_path / "nan.csv"
    nan.write_text("x,z\n0,0\n0.1,nan\n0.2,0\n")
    with pytest.raises(ValueError, match=r"line 3, column 'z': 'nan' is not finite"):
        read_profile_csv(nan)
    back = tmp_path / "back.csv"
    back.write_text("x,z\n0,0\n0.2,0\n0.1,0\n")
    with pytest.raises(ValueError, match=r"reading 3 is at 0.1 after 0.2 \[m\]"):
        read_profile_csv(back)
    x = np.concatenate([np.arange(0.0, 10.0, 0.1), np.arange(12.0, 20.0, 0.1)])
    gap = _write(tmp_path / "gap.csv", ["x", "z"], [x, np.zeros(x.size)])
    with pytest.raises(ValueError, match=r"a gap of 2.1 m between x = 9.9 m and 12 m"):
        read_profile_csv(gap)
    assert read_profile_csv(gap, max_gap_m=3.0).length_m == pytest.approx(19.9, abs=0.1)
    one = tmp_path / "one.csv"
    one.write_text("x,z\n0,0\n")
    with pytest.raises(ValueError, match="has 1 readings; need >= 2"):
        read_profile_csv(one)
    assert math.isclose(read_profile_csv(good).dx_m, 0.1)

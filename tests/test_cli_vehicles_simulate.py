"""``suspopt simulate`` on vehicles other than the quarter car.

The vehicles are built in Python and handed to the sub-command in place of the vehicle
file (``use_vehicle``). Oracles: ``suspopt.simulate`` of the same model on the road a
user builds with ``RoadProfile.at_speed`` from the same profile; the road under each
wheel by ``numpy.interp`` of the profile at ``start + v t - offset`` with the offsets of
the builders' closed forms (a + b; l1 + l2 and l1 + l4 + l5 + l6 for the truck); the
step under each wheel at ``at + offset / v``. ``suspopt demo`` runs on every example
vehicle file in ``tests/test_cli_examples.py``, with the same oracles.
"""

from __future__ import annotations

import csv
import types
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from suspopt import simulate
from suspopt.cli import main
from suspopt.cli import simulate as cli_simulate
from suspopt.cli.config.vehicle import VehicleSpec
from suspopt.models import dampers, full_car, half_car, half_truck, presets, single_dof
from suspopt.road import two_tracks

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "quarter_car.toml"
LIN = dampers.Linear(c=2500.0)


def spec_of(model, source="python"):
    """The VehicleSpec of a model built in Python."""
    return VehicleSpec(model, source)


@pytest.fixture
def use_vehicle(monkeypatch):
    """Make simulate drive ``model`` whatever --vehicle names."""

    def use(model):
        spec = spec_of(model)
        checked = types.SimpleNamespace(build=lambda source=None: spec)
        monkeypatch.setattr(cli_simulate, "read_vehicle_file", lambda path: checked)
        return spec

    return use


def half_car_pitch():
    """A half car in pitch, front and rear a + b = 2.7 m apart."""
    return half_car(
        m=1200.0, J=2000.0, m1=40.0, m2=40.0, a=1.2, b=1.5, k1=30e3, k2=25e3,
        k01=200e3, k02=200e3, damper_front=LIN, damper_rear=dampers.Linear(c=2200.0),
    )  # fmt: skip


VEHICLES = {
    "half_car": (half_car_pitch, {"zr[front]": 0.0, "zr[rear]": 2.7}),
    "full_car": (
        lambda: full_car(**presets.MIDSIZE_CAR, dampers=LIN),
        {"zr[FL]": 0.0, "zr[FR]": 0.0, "zr[RL]": 2.7, "zr[RR]": 2.7},
    ),
    "half_truck": (
        lambda: half_truck(**presets.TRACTOR_SEMITRAILER, dampers=dampers.Linear(c=2e4)),
        {"zr[front]": 0.0, "zr[rear]": 1.2 + 2.6, "zr[trailer]": 1.2 + 2.4 + 5.5 + 4.5},
    ),
}
RIGHT = {"zr[FR]", "zr[RR]"}  # the full car's wheels on the right track


def read_csv(path):
    """Header and data of a CSV written by the CLI."""
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


@pytest.fixture(scope="module")
def road_file(tmp_path_factory):
    """A measured two-track road (class C, 400 m at 5 cm) as a CSV, and its profile."""
    prof = two_tracks("C", 400.0, 0.05, seed=7)
    path = tmp_path_factory.mktemp("road") / "road.csv"
    with path.open("w") as fh:
        fh.write("x,z_left,z_right\n")
        for x, zl, zr in zip(prof.x, prof.z[0], prof.z[1], strict=True):
            fh.write(f"{float(x)!r},{float(zl)!r},{float(zr)!r}\n")
    return path, prof


# ---------------------------------------------------------------- simulate = the API
@pytest.mark.parametrize("name", list(VEHICLES))
def test_simulate_a_road_file_is_the_python_api(tmp_path, use_vehicle, road_file, name):
    """The CSV on a measured road equals suspopt.simulate on the road at_speed gives."""
    build, offsets = VEHICLES[name]
    model = build()
    use_vehicle(model)
    path, prof = road_file
    v, T, dt = 15.0, 3.0, 2e-3
    out = tmp_path / "s.csv"
    argv = ["simulate", "--vehicle", str(EXAMPLE), "--road", str(path), "--speed-mps", str(v)]
    assert main([*argv, "--duration-s", str(T), "--dt-s", str(dt), "--out", str(out)]) == 0
    header, data = read_csv(out)
    t = data[:, 0]
    np.testing.assert_allclose(t, np.arange(t.size) * dt, rtol=0, atol=1e-12)
    assert t.size == round(T / dt) + 1
    # the road under each wheel: the profile at start + v t - offset (closed-form offsets)
    start = prof.x[0] + max(offsets.values())
    for wheel, off in offsets.items():
        track = 1 if wheel in RIGHT else 0
        expect = np.interp(start + v * t - off, prof.x, prof.z[track])
        # to 0.1 nm: the positions are rounded differently (v t in pieces of the grid)
        np.testing.assert_allclose(data[:, header.index(wheel)], expect, rtol=0, atol=1e-10)
    # the response: the Python API on the same road, from rest on its first level
    lay_off = [offsets[f"zr[{lab}]"] for lab in model.layout.labels]
    tracks = [1 if f"zr[{lab}]" in RIGHT else 0 for lab in model.layout.labels]
    w = prof.at_speed(v, t, lay_off, tracks=tracks, names=list(model.layout.labels))
    x0 = model.equilibrium(w={k: float(a[0]) for k, a in w.items() if not k.startswith("zr_dot")})
    traj = simulate(model, t, w=w, x0=x0)
    assert set(traj.names) | {"t"} == set(header)
    for n in traj.names:
        # same model, road and integrator: rounding only (positions v t per piece)
        scale = np.max(np.abs(traj[n])) + 1e-300
        np.testing.assert_allclose(data[:, header.index(n)], traj[n], rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize("name", list(VEHICLES))
def test_step_reaches_each_wheel_offset_over_speed_later(tmp_path, use_vehicle, name):
    """Each wheel's step rises at the first sample after at + offset / v."""
    build, offsets = VEHICLES[name]
    use_vehicle(build())
    v, at, dt, h = 12.5, 0.5, 1e-3, 0.02
    out = tmp_path / "s.csv"
    argv = ["simulate", "--vehicle", str(EXAMPLE), "--speed-mps", str(v), "--step-mm", "20"]
    argv += ["--step-at-s", str(at), "--duration-s", "2", "--dt-s", str(dt), "--out", str(out)]
    assert main(argv) == 0
    header, data = read_csv(out)
    t = data[:, 0]
    for wheel, off in offsets.items():
        zr = data[:, header.index(wheel)]
        rise = at + off / v
        np.testing.assert_array_equal(zr, np.where(t > rise, h, 0.0))
        first = int(np.argmax(zr > 0))
        assert t[first - 1] <= rise + 1e-12 < t[first]


def test_iso_road_two_tracks_and_delays(tmp_path, use_vehicle):
    """An ISO road on a full car: two different tracks; the rear sees the front L / v later."""
    model = full_car(**presets.MIDSIZE_CAR, dampers=LIN)
    use_vehicle(model)
    v, dt = 20.0, 1e-3
    out = tmp_path / "s.csv"
    argv = ["simulate", "--vehicle", str(EXAMPLE), "--road", "iso", "--seed", "3"]
    assert main([*argv, "--duration-s", "2", "--dt-s", str(dt), "--out", str(out)]) == 0
    header, data = read_csv(out)
    fl, fr = data[:, header.index("zr[FL]")], data[:, header.index("zr[FR]")]
    rl, rr = data[:, header.index("zr[RL]")], data[:, header.index("zr[RR]")]
    k = round(2.7 / v / dt)  # 135 samples: the delay is a whole number of them here
    np.testing.assert_allclose(rl[k:], fl[:-k], rtol=0, atol=1e-12)
    np.testing.assert_allclose(rr[k:], fr[:-k], rtol=0, atol=1e-12)
    assert np.std(fl - fr) > 0.1 * np.std(fl)  # two tracks, not one
    # the run starts at rest on the road: no jolt at t = 0
    assert abs(data[0, header.index("body_acc")]) < 1e-9


def test_iso_in_pieces_is_the_one_piece_result(tmp_path, use_vehicle, monkeypatch):
    """An ISO run on a half truck written in pieces equals the one-piece run."""
    use_vehicle(VEHICLES["half_truck"][0]())
    argv = ["simulate", "--vehicle", str(EXAMPLE), "--road", "iso", "--seed", "5"]
    argv += ["--duration-s", "1.5"]
    assert main([*argv, "--out", str(tmp_path / "one.csv")]) == 0
    monkeypatch.setattr(cli_simulate, "SIM_CHUNK", 333)
    assert main([*argv, "--out", str(tmp_path / "pieces.csv")]) == 0
    ha, a = read_csv(tmp_path / "one.csv")
    hb, b = read_csv(tmp_path / "pieces.csv")
    assert ha == hb
    # same grid, road and one-step integrator: equal to rounding, relative to each signal
    scale = np.max(np.abs(a), axis=0) + 1e-300
    np.testing.assert_allclose(b / scale, a / scale, rtol=0, atol=1e-9)


def test_bump_under_the_front_wheel_is_the_half_sine(tmp_path, use_vehicle):
    """--road bump: z = h sin(pi (v (t - at)) / L) under the first wheel, 0 elsewhere."""
    use_vehicle(half_car_pitch())
    v, at, L, h = 10.0, 0.4, 0.5, 0.04
    out, png = tmp_path / "b.csv", tmp_path / "b.png"
    argv = ["simulate", "--vehicle", str(EXAMPLE), "--road", "bump", "--bump-mm", "40"]
    argv += ["--bump-at-s", str(at), "--bump-length-m", str(L), "--speed-mps", str(v)]
    assert main([*argv, "--duration-s", "1", "--out", str(out), "--plot", str(png)]) == 0
    header, data = read_csv(out)
    t = data[:, 0]
    s = v * (t - at)
    expect = np.where((s >= 0) & (s <= L), h * np.sin(np.pi * np.clip(s, 0, L) / L), 0.0)
    # linear interpolation of the profile at spacing L / 20: error <= h (pi / 20)^2 / 8
    np.testing.assert_allclose(data[:, header.index("zr[front]")], expect, atol=h * 0.0031)
    s_rear = s - 2.7
    assert np.all(data[s_rear < -0.05, header.index("zr[rear]")] == 0.0)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_single_dof_base_and_force_excited(tmp_path, use_vehicle, capsys):
    """A base-excited 1DOF takes a pothole; a force-excited one has no road: exit 2."""
    use_vehicle(single_dof(m=250.0, k=16e3, damper=dampers.Linear(c=1500.0)))
    out = tmp_path / "s.csv"
    argv = ["simulate", "--vehicle", str(EXAMPLE), "--road", "pothole", "--out", str(out)]
    assert main([*argv, "--plot", str(tmp_path / "p.png")]) == 0
    header, data = read_csv(out)
    assert data[:, header.index("zr")].min() == pytest.approx(-0.03)
    use_vehicle(single_dof(m=250.0, k=16e3, damper=dampers.Linear(c=1500.0), excitation="force"))
    capsys.readouterr()
    assert main([*argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "declares no wheel layout" in err and "--road pothole" in err


# ------------------------------------------------------------------ flag errors
@pytest.mark.parametrize(
    ("extra", "needles"),
    [
        (["--bump-mm", "20"], ["--bump-mm = 20", "is a flag of --road bump", "--road step"]),
        (["--road", "iso", "--step-mm", "5"], ["--step-mm = 5", "--road step"]),
        (["--road", "nope.csv"], ["--road = nope.csv", "existing road file"]),
        (["--road", "bump", "--bump-at-s", "6"], ["--bump-at-s = 6", "[0, 5)", "[s]"]),
        (
            ["--road", "bump", "--bump-length-m", "0.01", "--dt-s", "0.01"],
            ["--bump-length-m = 0.01 m", "two samples", "--dt-s"],
        ),
        (["--speed-mps", "0"], ["--speed-mps = 0", "(0, 200]", "[m/s]"]),
        (["--road", "pothole", "--pothole-shape", "square"], ["--pothole-shape = square"]),
    ],
)
def test_bad_road_flags_are_one_line(tmp_path, capsys, extra, needles):
    """A bad road flag: one line naming the flag, the rule and the unit; nothing written."""
    out = tmp_path / "never" / "s.csv"
    code = main(["simulate", "--vehicle", str(EXAMPLE), *extra, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    for n in needles:
        assert n in err, (n, err)
    assert not out.parent.exists()


def test_a_road_file_in_mm_is_the_same_road(tmp_path, road_file):
    """--units mm: the same profile written in millimetres gives the CSV of the one in m."""
    path, prof = road_file
    mm = tmp_path / "road_mm.csv"
    with mm.open("w") as fh:
        fh.write("x,z_left,z_right\n")
        for x, zl, zr in zip(prof.x, prof.z[0], prof.z[1], strict=True):
            fh.write(f"{1e3 * float(x)!r},{1e3 * float(zl)!r},{1e3 * float(zr)!r}\n")
    base = ["simulate", "--vehicle", str(EXAMPLE), "--duration-s", "1", "--dt-s", "2e-3"]
    out_m, out_mm = tmp_path / "m.csv", tmp_path / "mm.csv"
    assert main([*base, "--road", str(path), "--out", str(out_m)]) == 0
    assert main([*base, "--road", str(mm), "--units", "mm", "--out", str(out_mm)]) == 0
    (h_m, d_m), (h_mm, d_mm) = read_csv(out_m), read_csv(out_mm)
    assert h_m == h_mm
    scale = np.max(np.abs(d_m), axis=0) + 1e-300
    np.testing.assert_allclose(d_mm / scale, d_m / scale, rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    ("extra", "needles"),
    [
        (["--units", "mm"], ["--units = mm", "is a flag of --road a road file", "--road step"]),
        (["--units", "km"], ["--units = km", "m", "mm"]),
    ],
)
def test_units_belong_to_a_csv_road_file(tmp_path, capsys, extra, needles):
    """--units without a road file, or with a bad value: one line naming the flag."""
    code = main(["simulate", "--vehicle", str(EXAMPLE), *extra, "--out", str(tmp_path / "s.csv")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    for n in needles:
        assert n in err, (n, err)


def test_units_of_a_crg_road_file_are_refused(tmp_path, capsys):
    """--units with an OpenCRG file: refused (the file states its units)."""
    crg = Path(__file__).parent.parent / "examples" / "road_profile.crg"
    argv = ["simulate", "--vehicle", str(EXAMPLE), "--road", str(crg), "--units", "mm"]
    assert main([*argv, "--out", str(tmp_path / "s.csv")]) == 2
    err = capsys.readouterr().err
    assert "--units = mm" in err and "OpenCRG" in err and err.count("\n") == 1


def test_a_road_file_shorter_than_the_run(tmp_path, capsys, use_vehicle, road_file):
    """A road shorter than speed x duration plus the wheelbase: exit 2 naming the flags."""
    use_vehicle(half_car_pitch())
    path, _ = road_file
    argv = ["simulate", "--vehicle", str(EXAMPLE), "--road", str(path), "--duration-s", "30"]
    assert main([*argv, "--out", str(tmp_path / "s.csv")]) == 2
    err = capsys.readouterr().err
    assert "399.95 m long" in err and "602.7 m" in err and "--duration-s" in err


def test_plot_cannot_be_the_csv(tmp_path, capsys):
    """--plot naming the --out file is refused before the run."""
    out = tmp_path / "s.csv"
    assert main(["simulate", "--vehicle", str(EXAMPLE), "--out", str(out), "--plot", str(out)]) == 2
    assert "--plot" in capsys.readouterr().err and not out.exists()

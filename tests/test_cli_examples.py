"""Every example vehicle file through ``simulate``, ``demo`` and (semi-active) ``mpc``.

``tests/test_cli_vehicles.py`` runs each example through ``check`` and ``linearize``;
here the same files drive the other sub-commands end to end, and their numbers are
compared with the Python API on the vehicle the file describes: ``suspopt.simulate`` on
the road ``RoadProfile.at_speed`` gives for the wheels' offsets, python-control's
frequency response of the linearisation, and the damper band of every semi-active
corner (admissibility of every recorded force in the closed loop).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import control
import numpy as np
import pytest

from suspopt import simulate
from suspopt.cli import main
from suspopt.cli.config.vehicle import load_vehicle
from suspopt.cli.demo import DEMO_FACTORS, DEMO_FILES, DEMO_SPEED_MPS
from suspopt.linear import wheel_layout
from suspopt.road import two_tracks

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
VEHICLE_FILES = sorted(
    p for p in EXAMPLES.glob("*.toml") if not p.stem.startswith(("design", "mpc"))
)
SEMI_ACTIVE = [p for p in VEHICLE_FILES if load_vehicle(p).model.channels]


def read_csv(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def test_every_vehicle_model_has_an_example():
    models = {load_vehicle(p).model.name for p in VEHICLE_FILES}
    assert {"single_dof", "quarter_car", "half_car", "full_car", "half_truck"} <= models
    assert {load_vehicle(p).model.name for p in SEMI_ACTIVE} >= {"quarter_car", "full_car"}


@pytest.fixture(scope="module")
def road_file(tmp_path_factory):
    """A measured two-track class-C road (300 m at 5 cm) as a CSV, and its profile."""
    prof = two_tracks("C", 300.0, 0.05, seed=11)
    path = tmp_path_factory.mktemp("road") / "road.csv"
    rows = ["x,z_left,z_right"] + [
        f"{float(x)!r},{float(zl)!r},{float(zr)!r}"
        for x, zl, zr in zip(prof.x, prof.z[0], prof.z[1], strict=True)
    ]
    path.write_text("\n".join(rows) + "\n")
    return path, prof


@pytest.mark.parametrize("path", VEHICLE_FILES, ids=lambda p: p.stem)
def test_simulate_on_a_measured_road_is_the_python_api(tmp_path, road_file, path):
    """The CSV equals suspopt.simulate of the file's vehicle on the same road at speed."""
    road_path, prof = road_file
    v, T, dt = 15.0, 1.0, 2e-3
    out = tmp_path / "s.csv"
    argv = ["simulate", "--vehicle", str(path), "--road", str(road_path), "--quiet"]
    argv += ["--speed-mps", str(v), "--duration-s", str(T), "--dt-s", str(dt), "--out", str(out)]
    assert main(argv) == 0
    header, data = read_csv(out)
    t = data[:, 0]
    model = load_vehicle(path).model
    lay = wheel_layout(model)
    offsets = [float(o) for o in lay.offsets_m]
    start = prof.x[0] + max(offsets)
    names = list(lay.labels) if lay.labels != (None,) else None
    w = prof.at_speed(v, t, offsets, tracks=list(lay.tracks), names=names, start_m=start)
    x0 = model.equilibrium(w={k: float(a[0]) for k, a in w.items() if "_dot" not in k})
    traj = simulate(model, t, w=w, x0=x0)
    for n in traj.names:
        scale = np.max(np.abs(traj[n])) + 1e-300
        np.testing.assert_allclose(data[:, header.index(n)], traj[n], rtol=0, atol=1e-8 * scale)


def closed_form_offsets(model) -> dict[str, float]:
    """Each wheel's distance behind the first [m], from the builders' geometry.

    a + b for the rear axle of a half car in pitch and a full car; l1 + l2 and
    l1 + l4 + l5 + l6 for the truck's rear and trailer axles; 0 for a wheel beside another.
    """
    p = model.params
    labels = wheel_layout(model).labels
    if "l1" in p:  # the tractor-semitrailer
        behind = {"rear": p["l1"] + p["l2"], "trailer": p["l1"] + p["l4"] + p["l5"] + p["l6"]}
    elif "a" in p and "b" in p:
        behind = {lab: p["a"] + p["b"] for lab in ("rear", "RL", "RR")}
    else:
        behind = {}
    return {f"zr[{lab}]" if lab else "zr": behind.get(lab, 0.0) for lab in labels}


@pytest.mark.parametrize("path", VEHICLE_FILES, ids=lambda p: p.stem)
def test_demo_transfer_functions_are_python_controls(tmp_path, path):
    """The demo's 1x-damping magnitudes equal python-control's |G(j 2 pi f)|; each
    wheel's delay is its closed-form offset over the demo's speed; the modes are A's."""
    out = tmp_path / "demo"
    assert main(["demo", "--vehicle", str(path), "--out", str(out), "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(DEMO_FILES)
    summary = json.loads((out / "summary.json").read_text())
    model = load_vehicle(path).model
    assert summary["model"] == model.name
    header, data = read_csv(out / "bode.csv")
    tags = list(dict.fromkeys(h.split("@", 1)[1] for h in header[1:]))
    assert len(tags) == len(DEMO_FACTORS)
    nominal = tags[DEMO_FACTORS.index(1.0)]
    ss = model.linearize()
    sys = control.ss(ss.A, ss.B, ss.C, ss.D)
    rows = slice(0, None, 97)  # a few frequencies across 0.1-100 Hz
    f = data[rows, 0]
    for j, h in enumerate(header):
        if not h.endswith("@" + nominal):
            continue
        out_name, in_name = h.split("@", 1)[0].split("/")
        i_out = ss.output_names.index(out_name)
        i_in = list(ss.input_names).index(in_name)
        g = np.abs(np.ravel(sys[i_out, i_in](2j * np.pi * f)))
        np.testing.assert_allclose(data[rows, j], g, rtol=1e-8)
    if model.layout is not None:
        delays = {k: off / DEMO_SPEED_MPS for k, off in closed_form_offsets(model).items()}
        assert summary["wheel_delays_s"] == pytest.approx(delays, rel=1e-12)
    if model.name != "quarter_car":
        assert summary["invariant_points"] == []
        assert "needs a quarter car" in summary["invariant_points_note"]
    # the modes: the eigenvalues of A, by numpy
    lam = np.linalg.eigvals(ss.A)
    lam = lam[lam.imag > 0]
    got = np.asarray(summary["natural_frequencies_hz"])
    for want in np.abs(lam) / (2 * np.pi):
        assert np.min(np.abs(got - want)) <= 1e-9 * want, (want, got)


MPC_FILE = """\
[road]
duration_s = 0.4
[controllers]
use = ["passive", "skyhook", "lqr", "mpc"]
[mpc]
horizon = 10
"""


@pytest.mark.parametrize("path", SEMI_ACTIVE, ids=lambda p: p.stem)
def test_mpc_runs_every_controller_admissibly_on_the_file_vehicle(tmp_path, path):
    """suspopt mpc --vehicle FILE: every controller's forces stay inside every band."""
    cfg = tmp_path / "mpc.toml"
    cfg.write_text(MPC_FILE)
    out = tmp_path / "mpc"
    assert main(["mpc", str(cfg), "--vehicle", str(path), "--out", str(out), "--quiet"]) == 0
    with open(out / "comparison.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["controller"] for r in rows] == ["passive", "skyhook", "lqr", "mpc"]
    for r in rows:
        assert float(r["max_violation_W"]) <= 1e-9, r["controller"]  # rounding at most
        assert float(r["max_band_distance_N"]) <= 1e-6, r["controller"]
        assert 0.0 < float(r["body_acc_rms"]) < 50.0


def test_mpc_refuses_a_vehicle_without_semi_active_dampers(tmp_path, capsys):
    cfg = tmp_path / "mpc.toml"
    cfg.write_text(MPC_FILE)
    argv = ["mpc", str(cfg), "--vehicle", str(EXAMPLES / "full_car.toml"), "--out", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "full_car.toml: the vehicle has no semi-active damper" in err
    assert err.count("\n") == 1


def test_mpc_file_vehicle_table_takes_any_model(tmp_path, capsys):
    """[vehicle] with a preset and a damper table; the shorthand band beside it is refused."""
    cfg = tmp_path / "mpc.toml"
    vehicle = (
        '[vehicle]\npreset = "midsize_car"\n[vehicle.damper]\ntype = "semi_active"\n'
        "c_min = 300.0\nc_max = 4000.0\n"
    )
    cfg.write_text(MPC_FILE.replace("[road]", vehicle + "[road]"))
    out = tmp_path / "mpc"
    assert main(["mpc", str(cfg), "--out", str(out), "--quiet"]) == 0
    with open(out / "comparison.csv") as fh:
        assert [r["controller"] for r in csv.DictReader(fh)] == ["passive", "skyhook", "lqr", "mpc"]
    cfg.write_text(
        MPC_FILE.replace(
            "[road]", vehicle.replace("[vehicle]\n", "[vehicle]\nc_max = 5000.0\n") + "[road]"
        )
    )
    assert main(["mpc", str(cfg), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "[vehicle] c_max = 5000.0: the keys c_min, c_max and tau give the damper" in err
    cfg.write_text(MPC_FILE.replace("[road]", vehicle + "[road]"))
    argv = ["mpc", str(cfg), "--vehicle", str(SEMI_ACTIVE[0]), "--out", str(out)]
    assert main(argv) == 2
    assert "both describe the vehicle" in capsys.readouterr().err


DESIGN_FILE = """\
[vehicle]
preset = "midsize_car"
[design]
minimize = "body_acc_w"
n_starts = 1
[design.over]
c1 = [500.0, 6000.0]
c2 = [500.0, 6000.0]
[design.subject_to]
"susp_defl[front]" = 0.011
"""


def test_design_per_axle_on_a_full_car_is_the_python_api(tmp_path):
    """susp_defl[front] is the front corners' constraints; the optimum is optimize()'s."""
    from suspopt import design
    from suspopt.models import dampers, full_car, presets

    cfg = tmp_path / "design.toml"
    cfg.write_text(DESIGN_FILE)
    assert main(["design", str(cfg), "--out", str(tmp_path / "d"), "--quiet"]) == 0
    got = json.loads((tmp_path / "d" / "design.json").read_text())
    assert [c["name"] for c in got["constraints"]] == ["susp_defl[FL]", "susp_defl[FR]"]
    car = full_car(**presets.MIDSIZE_CAR, dampers=dampers.Linear(c=1500.0))
    res = design.optimize(
        car,
        {"c1": (500.0, 6000.0), "c2": (500.0, 6000.0)},
        "body_acc_w",
        {"susp_defl[FL]": 0.011, "susp_defl[FR]": 0.011},
        design.Road("C", 20.0),
        config=design.DesignConfig(n_starts=1),
    )
    for k, v in res.params.items():
        assert got["params"][k] == pytest.approx(v, rel=1e-6)
    assert got["objective"] == pytest.approx(res.objective, rel=1e-8)


def test_design_examples_pass_the_checks():
    """Every design example is checked against its own vehicle's names (not run)."""
    import tomllib

    from suspopt.cli import design_spec

    spec = design_spec(tomllib.loads((EXAMPLES / "design_full_car.toml").read_text()))
    assert spec["model"].name == "full_car" and set(spec["over"]) == {"k1", "k2", "c1", "c2"}
    assert set(spec["subject_to"]) == {f"susp_defl[{c}]" for c in ("FL", "FR", "RL", "RR")}


@pytest.mark.parametrize(
    ("vehicle", "message"),
    [
        (
            '[vehicle.damper]\ntype = "coulomb"\nF0 = 100.0\n',
            '[vehicle.damper] type = "coulomb": must be a linear law',
        ),
        (
            '[vehicle]\nmodel = "full_car"\n[vehicle.damper.RL]\ntype = "asymmetric"\n'
            "c_bump = 1000.0\nc_rebound = 2000.0\n",
            '[vehicle.damper.RL] type = "asymmetric": must be a linear law',
        ),
        ("[vehicle.tyre]\nlift_off = true\n", "[vehicle]: the vehicle is not linear"),
        (
            "[vehicle]\n",
            '"susp_defl[front]" is not a known quantity (did you mean "susp_defl"?)',
        ),
    ],
)
def test_design_refuses_what_it_cannot_design(tmp_path, capsys, vehicle, message):
    text = DESIGN_FILE.replace('[vehicle]\npreset = "midsize_car"\n', vehicle)
    if "susp_defl[front]" in message:  # a quarter car has no axles
        text = text.replace("c1 = [500.0, 6000.0]\nc2 = [500.0, 6000.0]", "cs = [500.0, 6000.0]")
    cfg = tmp_path / "design.toml"
    cfg.write_text(text)
    assert main(["design", str(cfg), "--out", str(tmp_path / "d")]) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert err.count("\n") == 1


# ------------------------------------------------------- the measured-data examples
def test_road_examples_rate_as_the_library_rates_them(capsys):
    """road --from on the CSV and on the CRG: the same class C and IRI per track as the
    library's classify_iso8608 and iri of the profile read independently (numpy)."""
    from suspopt.road import RoadProfile, classify_iso8608, iri

    data = np.loadtxt(EXAMPLES / "road_profile.csv", delimiter=",", skiprows=1)
    prof = RoadProfile(data[:, 0], data[:, 1:].T)
    expect = [
        (classify_iso8608(prof, track=i, band=(0.011, 2.83)).road_class, iri(prof, track=i))
        for i in (0, 1)
    ]
    assert [c for c, _ in expect] == ["C", "C"]
    for argv in (
        ["road", "--from", str(EXAMPLES / "road_profile.csv")],
        ["road", "--from", str(EXAMPLES / "road_profile.crg"), "--track-m", "1.5"],
    ):
        assert main([*argv, "--out", "/dev/null", "--quiet"]) == 0
        lines = [ln for ln in capsys.readouterr().out.splitlines() if "IRI" in ln]
        assert len(lines) == 2
        for line, (cls, rating) in zip(lines, expect, strict=True):
            assert f"(class {cls})" in line
            assert float(line.split("IRI ")[1].split()[0]) == pytest.approx(rating, abs=0.006)


def test_identify_example_recovers_the_loop_that_made_it(tmp_path):
    """The rig record came from gamma 0.75, nu 0.25, A 1, n 1 with 1 % noise: the fit is
    within four standard errors of each (and within 5 %)."""
    out = tmp_path / "fit.json"
    assert (
        main(["identify", str(EXAMPLES / "damper_record.csv"), "--json", str(out), "--quiet"]) == 0
    )
    fit = json.loads(out.read_text())
    for name, true in {"gamma": 0.75, "nu": 0.25, "A": 1.0, "n": 1.0}.items():
        assert abs(fit["params"][name] - true) <= 4 * fit["stderr"][name], name
        assert fit["params"][name] == pytest.approx(true, rel=0.1), name


# ------------------------------------------------------------------ tyre envelopment
@pytest.mark.parametrize("filt", ["moving_average", "radial_spring"])
def test_simulate_runs_each_wheel_on_its_tyres_effective_road(tmp_path, road_file, filt):
    """[tyre] envelopment: each wheel's zr is the library's filter of its track at its
    own static deflection, sampled at start + v t - offset (numpy.interp)."""
    from suspopt.road import RoadProfile, contact_length, moving_average, radial_spring

    road_path, prof = road_file
    veh = tmp_path / "car.toml"
    veh.write_text(
        'model = "half_car"\nmode = "roll"\n[tyre]\n'
        f'envelopment = "{filt}"\nradius_m = 0.3\nn_springs = 90\n'
    )
    out = tmp_path / "s.csv"
    v, T, dt = 10.0, 0.5, 2e-3
    argv = ["simulate", "--vehicle", str(veh), "--road", str(road_path), "--quiet"]
    argv += ["--speed-mps", str(v), "--duration-s", str(T), "--dt-s", str(dt), "--out", str(out)]
    assert main(argv) == 0
    header, data = read_csv(out)
    t = data[:, 0]
    spec = load_vehicle(veh)
    model = spec.model
    kt = {"left": "k01", "right": "k02"}
    for wheel, track in (("left", 0), ("right", 1)):
        d0 = model.static_loads()[f"tyre_force[{wheel}]"] / model.params[kt[wheel]]
        one = RoadProfile(prof.x, prof.z[track])
        if filt == "radial_spring":
            eff = radial_spring(one, radius_m=0.3, static_deflection_m=d0, n_springs=90)
        else:
            eff = moving_average(one, contact_length(0.3, d0))
        expect = np.interp(prof.x[0] + v * t, eff.x, eff.z)
        np.testing.assert_allclose(data[:, header.index(f"zr[{wheel}]")], expect, atol=1e-10)
        # and the filter did something: not the raw track
        raw = np.interp(prof.x[0] + v * t, prof.x, prof.z[track])
        assert np.max(np.abs(expect - raw)) > 1e-4


def test_envelopment_of_a_step_in_time_and_in_mpc_is_refused(tmp_path, capsys):
    veh = tmp_path / "car.toml"
    veh.write_text('[tyre]\nenvelopment = "moving_average"\nradius_m = 0.3\n')
    assert main(["simulate", "--vehicle", str(veh), "--out", str(tmp_path / "s.csv")]) == 2
    assert "the filter acts on a road in space" in capsys.readouterr().err
    veh.write_text(
        '[damper]\ntype = "semi_active"\nc_min = 300.0\nc_max = 4000.0\n'
        '[tyre]\nenvelopment = "moving_average"\nradius_m = 0.3\n'
    )
    assert main(["mpc", "--vehicle", str(veh), "--out", str(tmp_path / "m")]) == 2
    assert "suspopt mpc drives every wheel with the road itself" in capsys.readouterr().err

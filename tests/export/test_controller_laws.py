"""Classic laws exported as C: the package drives suspopt's plant in closed loop and gives
the Python controller's commands (its law, the command map, and an independent numpy
projection onto each damper's range or band) at every sample."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from suspopt.control import (
    ADD,
    ClippedLQR,
    Controller,
    Groundhook,
    Hybrid,
    Passive,
    Plant,
    Policy,
    PowerDriven,
    Skyhook,
    evaluate,
)
from suspopt.errors import SuspoptError
from suspopt.export import controller
from suspopt.export.package import MANIFEST, build
from suspopt.models import full_car, presets, quarter_car
from suspopt.models.mr import MRDamper
from suspopt.models.semiactive import SemiActive, SemiActiveCurves
from suspopt.road import iso8608, two_tracks

from .native import Package, sanitizers_work

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler")

QC = dict(ms=250.0, mu=35.0, ks=16e3, kt=160e3)
SA = SemiActive(c_min=300.0, c_max=4000.0)
_V = np.array([-2.0, -0.5, -0.1, 0.0, 0.1, 0.5, 2.0])
CURVES = SemiActiveCurves(
    soft=(_V, np.array([-500.0, -180.0, -50.0, 0.0, 60.0, 220.0, 600.0])),
    hard=(_V, np.array([-3000.0, -1500.0, -400.0, 0.0, 500.0, 2000.0, 4200.0])),
    command="level",
)
CARS = {
    "quarter": quarter_car(**QC, damper=SA),
    "quarter_force": quarter_car(**QC, damper=SemiActive(300.0, 4000.0, command="force")),
    "quarter_lag": quarter_car(**QC, damper=SemiActive(300.0, 4000.0, tau=0.01)),
    "curves": quarter_car(**QC, damper=CURVES),
    "full": full_car(**presets.MIDSIZE_CAR, dampers=SA),
    "mr": quarter_car(**QC, damper=MRDamper()),
}
ROAD = iso8608("C", 150.0, 0.05, seed=11)
ROADS = {"full": two_tracks("C", 150.0, 0.05, seed=11)}
SUBSTEPS = {"mr": 50}  # the MR damper's hysteresis is stiff: 50 RK4 steps a millisecond
STEPS = 2000
DT = 1e-3


def exported(ctrl, car, tmp_path: Path, name="pkg") -> Package:
    folder = controller(ctrl, car, tmp_path / name)
    return Package(folder, build(folder, tmp_path / f"{name}.so"))


def projected(plant: Plant, u, y):
    """Each input onto its admissible set, by numpy: the range from the model's
    constraints (plant.command_min/max), or the band between the measured soft and hard
    forces for a force request."""
    soft = y[plant.index([c.soft for c in plant.channels])]
    hard = y[plant.index([c.hard for c in plant.channels])]
    ranged = np.isfinite(plant.command_min)
    lo = np.where(ranged, plant.command_min, np.minimum(soft, hard))
    hi = np.where(ranged, plant.command_max, np.maximum(soft, hard))
    return np.clip(u, lo, hi), lo, hi


@dataclass(frozen=True, kw_only=True, eq=False)
class Compared(Controller):
    """The C package in the loop; at each sample the Python controller's inputs beside it."""

    inner: Controller
    package: Package
    log: list
    dt: float = DT
    _KIND = "input"

    def bind(self, plant: Plant) -> Policy:
        pol = self.inner.bind(plant)
        pick = self.package.sources
        iv = plant.velocity_index
        isoft = plant.index([c.soft for c in plant.channels])
        ihard = plant.index([c.hard for c in plant.channels])

        def law(t, y, x, w):
            cmd = np.asarray(pol(t, y, x, w), dtype=float)
            u = plant.commands(pol.kind, cmd, y[iv], y[isoft], y[ihard])
            ref, lo, hi = projected(plant, u, y)
            src = {"y": y, "x": x, "w": w[:, 0]}
            meas = np.array([src[k][i] for k, i in pick])
            status, u_c = self.package.step(meas)
            self.log.append((status, u_c, ref, lo, hi, meas))
            return u_c

        return Policy("input", self.dt, law)


def closed_loop(ctrl, which, tmp_path):
    car = CARS[which]
    pkg = exported(ctrl, car, tmp_path)
    log: list = []
    duration = STEPS * DT
    evaluate(
        car,
        Compared(inner=ctrl, package=pkg, log=log),
        road=ROADS.get(which, ROAD),
        speed_mps=20.0,
        duration_s=duration,
        record_dt=DT,
        substeps=SUBSTEPS.get(which),
    )
    assert len(log) == STEPS
    status = np.array([e[0] for e in log])
    u_c, ref, lo, hi = (np.array([e[i] for e in log]) for i in (1, 2, 3, 4))
    return pkg, status, u_c, ref, lo, hi, log


CASES = [
    ("quarter", Passive(c=1500.0)),
    ("quarter", Skyhook(mode="on_off")),
    ("quarter", Skyhook(c_sky=2500.0)),
    ("quarter", Groundhook(mode="on_off")),
    ("quarter", Groundhook(c_ground=1500.0)),
    ("quarter", Hybrid(alpha=0.6)),
    ("quarter", ADD()),
    ("quarter", PowerDriven()),
    ("quarter", ClippedLQR()),
    ("quarter_force", Skyhook(c_sky=2500.0)),
    ("quarter_force", ClippedLQR()),
    ("quarter_lag", Hybrid()),
    ("curves", Skyhook(mode="on_off")),
    ("curves", Hybrid(alpha=0.5)),
    ("curves", PowerDriven()),
    ("mr", Skyhook()),
    ("mr", ClippedLQR()),
    ("full", Hybrid()),
    ("full", ADD()),
    ("full", ClippedLQR()),
]


@pytest.mark.parametrize(("car", "ctrl"), CASES, ids=[f"{c}-{k.label}" for c, k in CASES])
def test_the_package_gives_the_python_controllers_commands_in_closed_loop(car, ctrl, tmp_path):
    """2000 samples at 1 kHz on an ISO 8608 class C road at 20 m/s, the C in the loop:
    the same inputs as the Python law, map and projection to 1e-9 relative, each inside
    its damper's range or band, status 0."""
    _, status, u_c, ref, lo, hi, _ = closed_loop(ctrl, car, tmp_path)
    assert np.all(status == 0)
    err = np.abs(u_c - ref) / np.maximum(np.abs(ref), 1.0)
    assert err.max() <= 1e-9, err.max()
    assert np.all(u_c >= lo) and np.all(u_c <= hi)
    if isinstance(ctrl, Passive):
        assert np.all(u_c == 1500.0)
        return
    # the run is not trivial: the commands move across the range
    spread = (u_c.max(axis=0) - u_c.min(axis=0)) / np.maximum(hi - lo, 1e-12).max(axis=0)
    assert np.all(spread > 0.05), spread


def test_an_on_off_law_switches_between_the_two_ends_exactly(tmp_path):
    """Skyhook on-off on the coefficient damper: every command is c_min or c_max."""
    _, _, u_c, *_ = closed_loop(Skyhook(mode="on_off"), "quarter", tmp_path)
    assert set(np.unique(u_c)) == {300.0, 4000.0}


def test_a_non_finite_input_gives_the_soft_commands_and_status_minus_one(tmp_path):
    pkg = exported(Hybrid(), CARS["full"], tmp_path)
    n = len(pkg.names)
    for bad in (np.nan, np.inf, -np.inf):
        meas = np.full(n, 0.1)
        meas[n // 2] = bad
        status, u = pkg.step(meas)
        assert status == -1 and np.all(u == 300.0)
    status, u = pkg.step(np.full(n, 0.1))
    assert status == 0


def test_a_force_request_damper_falls_back_to_its_measured_soft_force(tmp_path):
    pkg = exported(Skyhook(), CARS["quarter_force"], tmp_path)
    meas = {"damper_vel": 0.2, "sprung_vel": np.nan, "damper_force_soft": -60.0}
    row = np.array([meas.get(n, -800.0) for n in pkg.names])
    status, u = pkg.step(row)
    assert status == -1 and u.tolist() == [-60.0]


def test_the_makefile_builds_the_library_with_every_warning_an_error(tmp_path):
    folder = controller(ClippedLQR(), CARS["full"], tmp_path / "lqr", prefix="lqr_fc")
    done = subprocess.run(["make", "-C", str(folder)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "-Werror" in done.stdout and (folder / "liblqr_fc.a").is_file()
    header = (folder / "lqr_fc.h").read_text()
    assert "#define LQR_FC_N_COMMANDS 4" in header and "#define LQR_FC_DT 0.001" in header
    meta = json.loads((folder / MANIFEST).read_text())
    # full information: the mechanical states and the road level under each wheel
    assert [s["name"] for s in meta["inputs"] if s["name"].startswith("road:")] == [
        f"road:zr[{c}]" for c in ("FL", "FR", "RL", "RR")
    ]
    readme = (folder / "README.md").read_text()
    assert "every **0.001 s**" in readme and "bytes on" in readme


HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include "san.h"
int main(int argc, char **argv) {
  FILE *f;
  int n, i, j, bad = 0;
  static san_t c;
  double meas[SAN_N_INPUTS], u[SAN_N_COMMANDS];
  if (argc != 3) return 1;
  f = fopen(argv[1], "rb");
  n = atoi(argv[2]);
  if (!f || san_init(&c) != 0) return 2;
  for (i = 0; i < n; ++i) {
    if (fread(meas, sizeof(double), SAN_N_INPUTS, f) != SAN_N_INPUTS) return 3;
    if (san_step(&c, meas, NULL, u) != 0) ++bad;
    for (j = 0; j < SAN_N_COMMANDS; ++j) printf("%.17g\n", u[j]);
  }
  san_reset(&c);
  fclose(f);
  return bad ? 4 : 0;
}
"""


def test_a_sanitizer_build_runs_the_recorded_loop_clean_and_agrees(tmp_path):
    if not sanitizers_work(tmp_path):
        pytest.skip("the C compiler has no address/undefined sanitizer runtime")
    _, _, _, ref, _, _, log = closed_loop(ClippedLQR(), "full", tmp_path)
    folder = controller(ClippedLQR(), CARS["full"], tmp_path / "san", prefix="san")
    data = tmp_path / "meas.bin"
    np.array([e[5] for e in log]).tofile(data)
    (folder / "harness.c").write_text(HARNESS)
    exe = tmp_path / "harness"
    flags = ["-std=c99", "-g", "-O1", "-fno-omit-frame-pointer", "-Wall", "-Wextra", "-Werror"]
    flags += ["-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
    sources = [str(p) for p in sorted(folder.glob("*.c"))]
    subprocess.run(
        ["gcc", *flags, "-I", str(folder), *sources, "-lm", "-o", str(exe)],
        check=True,
        capture_output=True,
    )
    env = {**os.environ, "ASAN_OPTIONS": "detect_leaks=1", "UBSAN_OPTIONS": "halt_on_error=1"}
    done = subprocess.run(
        [str(exe), str(data), str(STEPS)], capture_output=True, text=True, env=env, timeout=120
    )
    report = [ln for ln in done.stderr.splitlines() if "Sanitizer" in ln or "runtime error" in ln]
    assert done.returncode == 0 and report == [], done.stderr[-3000:]
    u = np.array([float(v) for v in done.stdout.split()]).reshape(STEPS, -1)
    assert np.max(np.abs(u - ref) / np.maximum(np.abs(ref), 1.0)) <= 1e-9


# ------------------------------------------------------------------ the arguments
def test_bad_arguments_are_clear_errors(tmp_path):
    car = CARS["quarter"]
    with pytest.raises(ValueError, match=r"prefix must be a C identifier .*got '9x'"):
        controller(Skyhook(), car, tmp_path / "a", prefix="9x")
    with pytest.raises(ValueError, match="ctrl must be a suspopt controller"):
        controller("skyhook", car, tmp_path / "a")
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="is a file; give a folder"):
        controller(Skyhook(), car, tmp_path / "file")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="holds files of something else"):
        controller(Skyhook(), car, tmp_path / "other")
    with pytest.raises(ValueError, match="does not exist"):
        controller(Skyhook(), car, tmp_path / "missing" / "pkg")
    with pytest.raises(ValueError, match=r"Skyhook: dt must be .*> 0"):
        controller(Skyhook(), car, tmp_path / "a", dt=-1.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "other"]


def test_dt_redesigns_the_law_and_a_new_export_replaces_the_old_folder(tmp_path):
    car = CARS["quarter"]
    folder = controller(ClippedLQR(), car, tmp_path / "pkg", dt=0.005)
    assert json.loads((folder / MANIFEST).read_text())["dt_s"] == 0.005
    (folder / "stale.o").write_text("")
    controller(Skyhook(), car, folder, prefix="sky")
    names = sorted(p.name for p in folder.iterdir())
    assert "stale.o" not in names and "sky.h" in names and "suspopt_ctrl.h" not in names
    assert [p.name for p in tmp_path.iterdir()] == ["pkg"]  # no staging folder left


def test_a_failing_compiler_leaves_no_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "false")
    with pytest.raises(SuspoptError, match=r"compiling .* failed"):
        controller(Skyhook(), CARS["quarter"], tmp_path / "pkg")
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ the command line
def _cli(*argv):
    from suspopt.cli import main

    return main(list(argv))


def test_the_command_line_exports_a_controller_of_a_comparison_file(tmp_path, capsys):
    cfg = tmp_path / "mpc.toml"
    cfg.write_text('[controllers]\nuse = ["skyhook", "hybrid"]\nalpha = 0.4\n')
    assert (
        _cli(
            "export", "controller", str(cfg), "--out", str(tmp_path / "h"), "--controller", "hybrid"
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "Hybrid(alpha=0.4) for quarter_car" in out and "1 command" in out
    meta = json.loads((tmp_path / "h" / MANIFEST).read_text())
    assert meta["controller"] == "Hybrid(alpha=0.4)" and meta["prefix"] == "suspopt_ctrl"
    # the file's only controller needs no --controller; a law it does not use is built too
    one = tmp_path / "one.toml"
    one.write_text('[controllers]\nuse = ["lqr"]\n')
    assert (
        _cli("export", "controller", str(one), "--out", str(tmp_path / "l"), "--prefix", "lqr") == 0
    )
    assert (tmp_path / "l" / "lqr.h").is_file()
    assert (
        _cli("export", "controller", str(one), "--out", str(tmp_path / "a"), "--controller", "add")
        == 0
    )


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--controller", "nmpc"], "--controller = nmpc: NonlinearMPC has no memoryless law"),
        (["--prefix", "a-b", "--controller", "skyhook"], "--prefix = a-b: must be a C identifier"),
        (["--dt-s", "0.01", "--controller", "skyhook"], "--dt-s is a flag of export fmu"),
        ([], "use names 2 controllers (skyhook, nmpc); choose one with --controller"),
    ],
)
def test_command_line_mistakes_are_one_line(tmp_path, capsys, argv, message):
    cfg = tmp_path / "mpc.toml"
    cfg.write_text('[controllers]\nuse = ["skyhook", "nmpc"]\n')
    code = _cli("export", "controller", str(cfg), "--out", str(tmp_path / "p"), *argv)
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "p").exists()

"""The exported QP MPC (suspopt.export.mpc) commands what SemiActiveMPC commands.

The package is compiled with the system C compiler (every warning an error) and run
through ctypes in closed loop with suspopt's plant (``control.evaluate``) on ISO 8608
roads; at every step the Python policy (``backend="daqp"``, the condensed QP) is called
on the same measurements, state and preview, and its force is turned into each damper's
input by the plant's own command map (``Plant.commands``), projected onto the input's
range as the damper does. The reference is therefore the Python controller, computed
with CasADi's bundled daqp (another daqp version than the vendored sources), numpy and
CasADi's virtual machine, not the exported code.
"""

from __future__ import annotations

import json
import os
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from suspopt import export
from suspopt.control import Plant, evaluate
from suspopt.control.laws import Policy
from suspopt.export import controller
from suspopt.export.package import MANIFEST, build
from suspopt.models import full_car, quarter_car
from suspopt.models.presets import MIDSIZE_CAR
from suspopt.models.semiactive import SemiActive, SemiActiveCurves
from suspopt.mpc import MPCConfig, SemiActiveMPC
from suspopt.road import iso8608, two_tracks

from .native import Package, cc, sanitizers_work

SA = SemiActive(c_min=300.0, c_max=4000.0)
QUARTER = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=SA)
FULL = full_car(**MIDSIZE_CAR, dampers=SA)
_V = np.array([-2.0, -0.5, -0.1, 0.0, 0.1, 0.5, 2.0])
CURVES = SemiActiveCurves(
    soft=(_V, np.array([-500.0, -180.0, -50.0, 0.0, 60.0, 220.0, 600.0])),
    hard=(_V, np.array([-3000.0, -1500.0, -400.0, 0.0, 500.0, 2000.0, 4200.0])),
    command="level",
)
CURVE_CAR = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=CURVES)
LAGGED = quarter_car(
    ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=SemiActive(c_min=300.0, c_max=4000.0, tau=0.01)
)
PREFIX = "sq"
STEPS = 2000  # closed-loop steps of each equivalence run (10 s at 5 ms)
#: The commands agree to this, relative to the input's range (issue 16's bound). Measured
#: (largest over each run): 6e-14 quarter car, 6e-9 full car, 3e-7 with the travel limit
#: binding, 2e-14 to 5e-9 on the other cases. Each exported solve is exact for its own
#: data; the differences come from the plan's later stages, which the next step's band
#: linearisation reads (the nominal forces): where the travel limit binds they are
#: sensitive to rounding (4e-4 N apart after 1600 steps, the first force 4e-4 N apart).
REL = 1e-6


pytestmark = pytest.mark.skipif(cc() is None, reason="no C compiler")


def package(ctrl, car, folder: Path, *flags: str) -> tuple[Path, Path]:
    """The package written by export.controller, and a shared library of it (more flags)."""
    out = controller(ctrl, car, folder, prefix=PREFIX)
    return out, build(out, folder.parent / f"{folder.name}.so", flags=flags)


class Lockstep(Policy):
    """The exported step in the loop, the Python policy beside it on the same signals.

    Returns the exported commands (the damper inputs, ``kind="input"``) and records, per
    step, the exported and the Python inputs, the exported status, the Python policy's
    fallback flag and plan age, the measurements and the exported step's inputs. With
    ``follow_failures`` the Python policy's compiled step reports a failure (daqp's
    iteration limit) wherever the exported one did, so both take their fallback on the
    same steps.
    """

    def __init__(self, exported: Package, pol, plant: Plant, *, follow_failures=False):
        super().__init__("input", pol.dt)
        self.c, self.pol, self.plant = exported, pol, plant
        self.preview_steps = pol.preview_steps
        m, names = plant.model, list(plant.measurement_names)
        self.pick = []  # (source, index) of each input: state, road now, measurement
        for n in exported.names:
            if n.startswith("state:"):
                self.pick.append(("x", m.state_names.index(n[6:])))
            elif n.startswith("road:"):
                self.pick.append(("w", m.disturbance_names.index(n[5:])))
            else:
                self.pick.append(("y", names.index(n)))
        self.iw = [m.disturbance_names.index(n[5:]) for n in exported.preview_rows]
        self.n_cols = exported.preview_samples
        self.to_input = plant.commands
        self.iv = plant.velocity_index
        self.isoft = plant.index([c.soft for c in plant.channels])
        self.ihard = plant.index([c.hard for c in plant.channels])
        self.rows = []
        self._c_failed = False
        if follow_failures:
            assert pol._fast is not None
            run, set_plan = pol._fast

            def failing_run(x, w, y, have_plan):
                return -4 if self._c_failed else run(x, w, y, have_plan)

            pol._fast = (failing_run, set_plan)

    def reset(self) -> None:
        super().reset()
        self.pol.reset()
        self.c.reset()
        self.rows = []

    def __call__(self, t, y, x, w):
        src = {"x": x, "y": y, "w": w[:, 0]}
        meas = np.array([src[k][i] for k, i in self.pick])
        preview = w[self.iw, : self.n_cols].T.ravel()
        status, u_c = self.c.step(meas, preview)
        self._c_failed = status == 1
        F = self.pol(t, y, x, w)
        p = self.plant
        u_py = self.to_input("force", F, y[self.iv], y[self.isoft], y[self.ihard])
        u_py = np.clip(u_py, p.command_min, p.command_max)  # as the damper projects it
        self.last_fallback = status != 0
        pol = self.pol
        self.rows.append(
            (u_c, u_py, status, pol.last_fallback, pol.plan_age, y.copy(), meas, preview)
        )
        return u_c


class _Run:
    label = "exported MPC"

    def __init__(self, pol):
        self.pol = pol

    def bind(self, plant):
        return self.pol


def closed_loop(car, road, cfg, folder, *, steps=STEPS, extra=(), follow_failures=False):
    """The exported step in closed loop on ``road`` at 20 m/s for ``steps`` samples."""
    plant = Plant(car)
    ctrl = SemiActiveMPC(car, config=cfg)
    exported = Package(*package(ctrl, car, folder / "pkg", *extra))
    lock = Lockstep(exported, ctrl.bind(plant), plant, follow_failures=follow_failures)
    evaluate(car, _Run(lock), road=road, speed_mps=20.0, duration_s=steps * cfg.dt)
    return lock, plant


def check_rows(lock, plant, rel=REL):
    """Every exported command the Python one, admissible; the largest relative difference."""
    span = plant.command_max - plant.command_min
    scale = np.where(np.isfinite(span), span, 1.0)
    worst = 0.0
    for u_c, u_py, status, py_fallback, _, y, *_ in lock.rows:
        assert bool(status) == bool(py_fallback)
        assert np.all(u_c >= plant.command_min) and np.all(u_c <= plant.command_max)
        for k, ch in enumerate(plant.channels):
            if ch.lower is None:  # a force request: inside the measured band
                lo, hi = sorted((y[lock.isoft[k]], y[lock.ihard[k]]))
                assert lo <= u_c[k] <= hi
        d = np.abs(u_c - u_py) / np.maximum(scale, np.abs(u_py))
        worst = max(worst, float(d.max()))
    print(f"worst relative difference {worst:.3g}")
    assert worst <= rel, worst
    return worst


CASES = {
    "quarter car": (QUARTER, lambda: iso8608("C", 260.0, 0.05, seed=3), {}),
    "full car": (FULL, lambda: two_tracks("C", 260.0, 0.05, seed=3), {}),
    "quarter car, travel limit active": (
        QUARTER,
        lambda: iso8608("D", 260.0, 0.05, seed=5),
        {"travel_max": 0.004},
    ),
    # the other paths of the step: measured curves (their bands tabulated, a level
    # command), the valve lag predicted (the realised force read), no preview (a level
    # road ahead), the affine band (four rows per force, band slacks)
    "quarter car, measured curves": (CURVE_CAR, lambda: iso8608("C", 260.0, 0.05, seed=3), {}),
    "quarter car, valve lag predicted": (
        LAGGED,
        lambda: iso8608("C", 260.0, 0.05, seed=3),
        {},
    ),
    "quarter car, no preview": (
        QUARTER,
        lambda: iso8608("C", 260.0, 0.05, seed=3),
        {"preview": False},
    ),
    "quarter car, affine band": (
        QUARTER,
        lambda: iso8608("C", 260.0, 0.05, seed=3),
        {"band": "affine"},
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_exported_commands_are_the_python_controllers_in_closed_loop(case, tmp_path):
    car, road, kw = CASES[case]
    lock, plant = closed_loop(car, road(), MPCConfig(horizon=20, **kw), tmp_path)
    assert len(lock.rows) == STEPS
    assert not any(r[2] for r in lock.rows)  # no fallback: every step solved
    check_rows(lock, plant)


def test_the_fallback_is_the_python_controllers(tmp_path):
    """daqp held to 20 iterations per solve (where the travel limit binds, a solve needs
    more on most steps): the exported step fails on those; the Python policy is told it
    failed there too (its compiled step's flag), and both apply the previous plan's
    stages, then the passive force."""
    lock, plant = closed_loop(
        QUARTER,
        iso8608("D", 260.0, 0.05, seed=5),
        MPCConfig(horizon=20, travel_max=0.004),
        tmp_path,
        extra=(f"-D{PREFIX.upper()}_MPC_ITER_LIMIT=20",),
        follow_failures=True,
    )
    status = np.array([r[2] for r in lock.rows])
    age = np.array([r[4] for r in lock.rows])
    assert 0 < status.sum() < len(status)  # solved on some steps, failed on others
    assert np.any((status == 1) & (age < 20)) and np.any((status == 1) & (age >= 20))
    check_rows(lock, plant)


def test_bad_configurations_are_refused(tmp_path):
    for cfg, what in (
        (MPCConfig(horizon=10, backend="osqp"), "backend='osqp'"),
        (MPCConfig(horizon=10, formulation="sparse"), "formulation='sparse'"),
        (MPCConfig(horizon=10, backend="hpipm"), "backend='hpipm'"),
    ):
        with pytest.raises(ValueError, match="the export takes the condensed daqp QP") as e:
            controller(SemiActiveMPC(QUARTER, config=cfg), QUARTER, tmp_path / "x")
        assert what in str(e.value)
        assert not (tmp_path / "x").exists()
    with pytest.raises(ValueError, match="dt"):
        controller(SemiActiveMPC(QUARTER), QUARTER, tmp_path / "x", dt=0.01)


def test_the_makefile_and_pedantic_builds_have_no_warning(tmp_path):
    folder = controller(
        SemiActiveMPC(FULL, config=MPCConfig(horizon=20)), FULL, tmp_path / "pkg", prefix="fmpc"
    )
    jobs = f"-j{os.cpu_count() or 1}"
    done = subprocess.run(["make", jobs, "-C", str(folder)], capture_output=True, text=True)
    assert done.returncode == 0 and "warning" not in done.stderr, done.stderr
    assert "-Werror" in done.stdout and (folder / "libfmpc.a").is_file()

    def pedantic(src: Path):
        return subprocess.run(
            [cc(), "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I", str(folder)]
            + ["-c", str(src), "-o", str(tmp_path / (src.stem + ".o"))],
            capture_output=True,
            text=True,
        )

    sources = sorted(folder.glob("*.c"))  # every file, the vendored daqp too
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        for src, done in zip(sources, pool.map(pedantic, sources), strict=True):
            assert done.returncode == 0 and done.stderr == "", (src.name, done.stderr)
    meta = json.loads((folder / MANIFEST).read_text())
    assert meta["relaxed"] == [] and meta["preview_samples"] == 21
    assert [s["name"] for s in meta["preview"]] == [f"road:{n}" for n in FULL.disturbance_names]
    assert (folder / "LICENSE").read_text().startswith("MIT License")


HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include "san.h"
long allocations = 0;
#ifdef COUNT_ALLOCATIONS /* every allocation of the package's objects (--wrap) is counted */
void *__real_malloc(size_t n);
void *__real_calloc(size_t k, size_t n);
void *__real_realloc(void *p, size_t n);
void __real_free(void *p);
void *__wrap_malloc(size_t n) { ++allocations; return __real_malloc(n); }
void *__wrap_calloc(size_t k, size_t n) { ++allocations; return __real_calloc(k, n); }
void *__wrap_realloc(void *p, size_t n) { ++allocations; return __real_realloc(p, n); }
void __wrap_free(void *p) { ++allocations; __real_free(p); }
#endif
static san_t c;
int main(int argc, char **argv) {
  FILE *f;
  int n, i, j, status;
  double meas[SAN_N_INPUTS], pv[SAN_N_PREVIEW_ROWS * SAN_N_PREVIEW_SAMPLES], u[SAN_N_COMMANDS];
  if (argc != 3) return 1;
  f = fopen(argv[1], "rb");
  n = atoi(argv[2]);
  if (!f || san_init(&c) != 0) return 2;
  for (i = 0; i < n; ++i) {
    if (fread(meas, sizeof(double), SAN_N_INPUTS, f) != SAN_N_INPUTS) return 3;
    if (fread(pv, sizeof(double), sizeof pv / sizeof pv[0], f) != sizeof pv / sizeof pv[0])
      return 3;
    status = san_step(&c, meas, pv, u);
    printf("%d", status);
    for (j = 0; j < SAN_N_COMMANDS; ++j) printf(" %.17g", u[j]);
    printf("\n");
  }
  san_reset(&c);
  fclose(f);
  fprintf(stderr, "allocations %ld\n", allocations);
  return 0;
}
"""


@pytest.mark.parametrize("sanitize", [True, False], ids=["sanitizers", "plain"])
def test_a_c_harness_runs_the_recorded_loop_clean_without_allocating(sanitize, tmp_path):
    """The recorded inputs of the fallback run (solves, plan stages and passive forces),
    through a C program: under address and undefined-behaviour sanitizers with no report,
    or plain with every malloc/calloc/realloc/free of the package counted (none, init
    included); its commands are the Python controller's."""
    if sanitize and not sanitizers_work(tmp_path):
        pytest.skip("the C compiler has no address/undefined sanitizer runtime")
    cfg = MPCConfig(horizon=20, travel_max=0.004)
    road = iso8608("D", 260.0, 0.05, seed=5)
    limit = f"-D{PREFIX.upper()}_MPC_ITER_LIMIT=20"
    lock, _ = closed_loop(
        QUARTER, road, cfg, tmp_path, steps=600, extra=(limit,), follow_failures=True
    )
    folder = controller(SemiActiveMPC(QUARTER, config=cfg), QUARTER, tmp_path / "san", prefix="san")
    data = tmp_path / "inputs.bin"
    with data.open("wb") as fh:
        for row in lock.rows:
            np.concatenate([row[6], row[7]]).tofile(fh)
    (folder / "harness.c").write_text(HARNESS)
    exe = tmp_path / "harness"
    flags = ["-std=c99", "-g", "-Wall", "-Wextra", "-Werror", "-DSAN_MPC_ITER_LIMIT=20"]
    if sanitize:
        flags += ["-O1", "-fno-omit-frame-pointer", "-fsanitize=address,undefined"]
        flags += ["-fno-sanitize-recover=all"]
    else:
        flags += ["-O2", "-DCOUNT_ALLOCATIONS"]
        flags += ["-Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free"]

    def unit(src: Path):  # each file on its own, one compiler per core
        obj = tmp_path / (src.stem + ".o")
        cmd = [cc(), *flags, "-I", str(folder), "-c", str(src), "-o", str(obj)]
        return obj, subprocess.run(cmd, capture_output=True, text=True)

    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        built = list(pool.map(unit, sorted(folder.glob("*.c"))))
    for _, done in built:
        assert done.returncode == 0, done.stderr
    objs = [str(obj) for obj, _ in built]
    done = subprocess.run(
        [cc(), *flags, *objs, "-lm", "-o", str(exe)], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    env = {**os.environ, "ASAN_OPTIONS": "detect_leaks=1", "UBSAN_OPTIONS": "halt_on_error=1"}
    done = subprocess.run(
        [str(exe), str(data), str(len(lock.rows))],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    report = [ln for ln in done.stderr.splitlines() if "Sanitizer" in ln or "runtime error" in ln]
    assert done.returncode == 0 and report == [], done.stderr[-3000:]
    if not sanitize:
        assert "allocations 0" in done.stderr.splitlines()
    out = np.array([[float(v) for v in ln.split()] for ln in done.stdout.splitlines()])
    status, u = out[:, 0], out[:, 1:]
    assert np.array_equal(status, [r[2] for r in lock.rows])
    assert 0 < status.sum() < status.size  # the fallback ran, and the solves
    u_py = np.array([r[1] for r in lock.rows])
    assert np.max(np.abs(u - u_py)) <= REL * (4000.0 - 300.0)


def test_without_preview_it_runs_in_a_closed_loop_fmu_as_in_suspopts_loop(tmp_path):
    """The MPC without preview (the road now among its inputs) inside a closed-loop FMU
    (export.ClosedLoop), driven by hand with the road: 1000 samples, every state to 1e-8
    of its peak and every command to 1e-8 of the range, against ``evaluate`` with the
    Python controller (recording step = the sample time, the same RK4 substeps)."""
    pytest.importorskip("fmpy")
    from .fmi import Slave

    steps, substeps = 1000, 5
    ctrl = SemiActiveMPC(QUARTER, config=MPCConfig(horizon=20, preview=False))
    dt = ctrl.dt
    path = export.fmu(
        export.ClosedLoop(QUARTER, ctrl), tmp_path / "loop.fmu", dt=dt, substeps=substeps
    )
    ref = evaluate(
        QUARTER,
        ctrl,
        road=iso8608("C", 120.0, 0.05, seed=21),
        speed_mps=20.0,
        duration_s=steps * dt,
        record_dt=dt,
        substeps=substeps,
    ).runs[0]
    traj, m = ref.trajectory, QUARTER
    s = Slave(path)
    try:
        s.start(x0=dict(zip(m.state_names, traj.x[:, 0], strict=True)))
        w_vr = [s.vr[n] for n in m.disturbance_names]
        X, U = np.empty((m.nx, steps)), np.empty(steps)
        for k in range(steps):
            s.set(dict(zip(m.disturbance_names, traj.w[:, k], strict=True)))
            slope = (traj.w[:, k + 1] - traj.w[:, k]) / dt
            s.slave.setRealInputDerivatives(w_vr, [1] * len(w_vr), list(slope))
            s.slave.doStep(k * dt, dt)
            X[:, k] = s.get(m.state_names)
            U[k] = s.get(["u"])[0]
        log = s.log
    finally:
        s.close()
    peak = np.max(np.abs(traj.x), axis=1)
    assert np.max(np.abs(X - traj.x[:, 1 : steps + 1]).max(axis=1) / peak) < 1e-8
    ref_u = np.clip(traj.u[0, :steps], 300.0, 4000.0)  # the damper projects what arrives
    assert np.max(np.abs(U - ref_u)) < 1e-8 * 3700.0
    assert np.ptp(U) > 1000.0 and not [msg for st, msg in log if st > 1]

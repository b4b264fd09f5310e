"""Exported controllers' C step against the Python controller's step, on recorded inputs.

For each controller a closed-loop run (ISO 8608 class C at 20 m/s, 10 s) records the
inputs the exported package reads at every sample; a C harness compiled with the package's
own flags (``-O2``) steps the package through them cyclically, timing every call with
``clock_gettime`` (the timer's own cost, measured in the same harness, is printed beside);
the Python controller steps through the same samples in this process (the law or MPC, the
command map and, for the laws, the projection: what the closed loop calls). The two are
interleaved in rounds; the table gives the median, p99 and max over all rounds, the
``size`` of the package's objects (text, and data + bss) and its static memory
(``sizeof`` the controller's struct plus the objects' data and bss).

Run from the repository root::

    .venv/bin/python benchmarks/export_step.py            # 1e5 C steps per round, 3 rounds
    .venv/bin/python benchmarks/export_step.py --quick    # 1e4, 1 round

Targets (issue 16): a classic law <= 1 us per step; the QP MPC (:func:`mpc_rows`:
``SemiActiveMPC``, daqp, horizon 20 at 5 ms, with road preview) <= 20 us on the quarter
car and <= 200 us on the full car.

Measured (3 rounds of 1e5 C steps and 1e4 Python steps, near idle; the README's
performance section has the whole table)::

    controller           car      C med us  C p99 us  Py med us  text B   static B
    Clipped LQR          quarter     0.049     0.051      7.34     1712       200
    Hybrid(alpha=0.7)    full        0.110     0.160     14.69     2953       464
    MPC (daqp, N=20)     quarter     5.66     10.99      30.72   176776     64208
    MPC (daqp, N=20)     full      155.2     302.9      208.8    969855    708968

Every law is within 1 us (median and p99). The QP MPC's medians are within the targets;
the full car's p99 is not (about 300 us). The Python MPC step takes 5x the C step's time
on the quarter car and 1.3x on the full car (the Python step is itself one compiled call
of CasADi's bundled daqp; what it spends in Python is about 15 us). The static memory is
``sizeof`` the controller's struct (daqp's workspace for the whole QP, N (nd + nt)
variables, about 0.7 MB on the full car) plus the objects' data and bss (none); the text
is mostly the QP's constant tables. The C max is the machine's (a preempted step), not the
controller's.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from suspopt.control import (
    ADD,
    ClippedLQR,
    Groundhook,
    Hybrid,
    Passive,
    Plant,
    PowerDriven,
    Skyhook,
    evaluate,
)
from suspopt.export import controller
from suspopt.models import full_car, presets, quarter_car
from suspopt.models.semiactive import SemiActive
from suspopt.road import iso8608, two_tracks

SA = SemiActive(c_min=300.0, c_max=4000.0)
CARS = {
    "quarter": quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=SA),
    "full": full_car(**presets.MIDSIZE_CAR, dampers=SA),
}
DURATION_S = 10.0
SPEED_MPS = 20.0

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "PREFIX.h"
static long long now_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (long long) t.tv_sec * 1000000000LL + t.tv_nsec;
}
static int cmp(const void *a, const void *b) {
  long long x = *(const long long *) a, y = *(const long long *) b;
  return (x > y) - (x < y);
}
int main(int argc, char **argv) {
  static PREFIX_t c;
  FILE *f;
  long n_rec, steps, k, i, np, bad = 0;
  double *meas, *prev, u[PREFIXU_N_COMMANDS];
  long long *dt, t0, t1, timer = 0;
  double sink = 0.0;
  if (argc != 4) return 1;
  n_rec = atol(argv[2]);
  steps = atol(argv[3]);
  np = PREFIXU_N_PREVIEW_ROWS * PREFIXU_N_PREVIEW_SAMPLES;
  meas = malloc(sizeof(double) * (n_rec * PREFIXU_N_INPUTS + 1));
  prev = malloc(sizeof(double) * (n_rec * np + 1));
  dt = malloc(sizeof(long long) * steps);
  f = fopen(argv[1], "rb");
  if (!f || !meas || !prev || !dt) return 2;
  k = n_rec * PREFIXU_N_INPUTS;
  if (k && fread(meas, sizeof(double), k, f) != (size_t) k) return 3;
  if (np && fread(prev, sizeof(double), n_rec * np, f) != (size_t) (n_rec * np)) return 3;
  fclose(f);
  if (PREFIX_init(&c) != 0) return 4;
  for (k = 0; k < 1000; ++k) { t0 = now_ns(); t1 = now_ns(); timer += t1 - t0; }
  for (k = 0; k < steps; ++k) {
    i = k % n_rec;
    if (i == 0) PREFIX_reset(&c);
    t0 = now_ns();
    if (PREFIX_step(&c, meas + i * PREFIXU_N_INPUTS, np ? prev + i * np : NULL, u) < 0) ++bad;
    t1 = now_ns();
    dt[k] = t1 - t0;
    sink += u[0];
  }
  qsort(dt, steps, sizeof(long long), cmp);
  printf("%lld %lld %lld %lld %ld %g\n", dt[steps / 2], dt[(long) (0.99 * (steps - 1))],
         dt[steps - 1], timer / 1000, bad, sink);
  return 0;
}
"""


def recorded_inputs(ctrl, car: str, names: list[tuple[str, int]]):
    """A Python closed-loop run's package inputs at every sample, its samples, its road.

    ``names`` are the inputs' (source, index) from the manifest; the samples are the
    ``(t, y, x, w)`` the Python controller sees at each sample; the road is the run's
    road inputs at every record (n_dist, n + 1).
    """
    model = CARS[car]
    plant = Plant(model)
    road = (two_tracks if car == "full" else iso8608)("C", 260.0, 0.05, seed=5)
    run = evaluate(
        model, ctrl, road=road, speed_mps=SPEED_MPS, duration_s=DURATION_S, record_dt=ctrl.dt
    ).runs[0]
    tr = run.trajectory
    n = tr.t.size - 1
    u_prev = np.hstack([np.zeros((model.nu, 1)), tr.u[:, : n - 1]])  # in force at the sample
    meas = plant.measure.map(n)(tr.x[:, :n], u_prev, tr.w[:, :n], plant.p)
    Y = np.array(meas, dtype=float)
    source = {"y": Y, "x": tr.x[:, :n], "w": tr.w[:, :n]}
    rows = [source[where][i] for where, i in names]
    samples = [(tr.t[k], Y[:, k], tr.x[:, k], tr.w[:, k : k + 1]) for k in range(n)]
    inputs = np.ascontiguousarray(np.array(rows).reshape(len(names), n).T)
    return inputs, samples, tr.w


def build_harness(folder: Path, prefix: str, exe: Path, extra=()) -> None:
    text = HARNESS.replace("PREFIXU", prefix.upper()).replace("PREFIX", prefix)
    (folder / "bench_harness.c").write_text(text)
    sources = [str(p) for p in sorted(folder.glob("*.c"))]
    flags = ["-std=c99", "-O2", "-fno-math-errno", *extra]
    subprocess.run(
        ["gcc", *flags, "-I", str(folder), *sources, "-lm", "-o", str(exe)],
        check=True,
        capture_output=True,
    )
    (folder / "bench_harness.c").unlink()


def sizes(folder: Path, prefix: str) -> tuple[int, int]:
    """(text, data + bss) bytes of the package's objects (``size``), static memory included."""
    with tempfile.TemporaryDirectory() as tmp:
        objs = []
        for src in sorted(folder.glob("*.c")):
            obj = Path(tmp, src.stem + ".o")
            subprocess.run(
                ["gcc", "-std=c99", "-O2", "-I", str(folder), "-c", str(src), "-o", str(obj)],
                check=True,
                capture_output=True,
            )
            objs.append(str(obj))
        out = subprocess.run(["size", *objs], check=True, capture_output=True, text=True)
    text = data = 0
    for line in out.stdout.splitlines()[1:]:
        t, d, b = (int(v) for v in line.split()[:3])
        text, data = text + t, data + d + b
    return text, data


def python_step_times(policy_step, samples, n: int) -> np.ndarray:
    times = np.empty(n)
    for k in range(n):
        s = samples[k % len(samples)]
        t0 = time.perf_counter()
        policy_step(*s)
        times[k] = time.perf_counter() - t0
    return times


def bench(
    label: str,
    car: str,
    ctrl,
    folder: Path,
    inputs,
    preview,
    python_step,
    samples,
    args,
    extra=(),
):
    """Time one exported package against its Python step; print and return the row.

    ``extra``: more flags of the C harness's build (the package's own macros).
    """
    meta = json.loads((folder / "controller.json").read_text())
    prefix = meta["prefix"]
    exe = folder.parent / f"{prefix}_bench{len(extra)}"
    build_harness(folder, prefix, exe, extra)
    data = folder.parent / f"{prefix}_inputs.bin"
    with data.open("wb") as fh:
        np.ascontiguousarray(inputs, dtype=float).tofile(fh)
        if preview is not None:
            np.ascontiguousarray(preview, dtype=float).tofile(fh)
    n_rec = inputs.shape[0]
    c_med, c_p99, c_max, py = [], [], [], []
    timer = 0
    for _ in range(args.rounds):
        done = subprocess.run(
            [str(exe), str(data), str(n_rec), str(args.steps)],
            check=True,
            capture_output=True,
            text=True,
        )
        med, p99, mx, timer, bad, _ = done.stdout.split()
        assert int(bad) == 0, f"{label}: {bad} steps failed"
        c_med.append(int(med))
        c_p99.append(int(p99))
        c_max.append(int(mx))
        py.append(python_step_times(python_step, samples, args.python_steps))
    text, static = sizes(folder, prefix)
    lib_mem = int(meta.get("memory_bytes", 0))
    py_all = np.concatenate(py)
    row = {
        "controller": label,
        "car": car,
        "c_median_us": float(np.median(c_med)) / 1e3,
        "c_p99_us": float(np.median(c_p99)) / 1e3,
        "c_max_us": max(c_max) / 1e3,
        "timer_ns": int(timer),
        "py_median_us": float(np.median(py_all)) * 1e6,
        "py_p99_us": float(np.percentile(py_all, 99)) * 1e6,
        "text_bytes": text,
        "static_bytes": static + lib_mem,  # the objects' data and bss, and PREFIX_t
    }
    row["ratio"] = row["py_median_us"] / row["c_median_us"]
    print(
        f"| {label:<26} | {car:<7} | {row['c_median_us']:7.3f} | {row['c_p99_us']:7.3f} | "
        f"{row['c_max_us']:8.2f} | {row['py_median_us']:8.2f} | {row['py_p99_us']:8.2f} | "
        f"{row['ratio']:7.0f}x | {text:7d} | {row['static_bytes']:7d} |",
        flush=True,
    )
    return row


def header() -> None:
    print(
        "| controller                 | car     | C med us | C p99 us | C max us | Py med us "
        "| Py p99 us |   ratio | text B  | static B |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")


def python_controller(pol, plant: Plant):
    """The Python controller's step as the closed loop calls it.

    The policy, each damper's command map and the projection onto its input's range.
    """
    convert = plant.commands
    iv = plant.velocity_index
    isoft = plant.index([c.soft for c in plant.channels])
    ihard = plant.index([c.hard for c in plant.channels])
    lo, hi = plant.command_min, plant.command_max

    def step(t, y, x, w):
        cmd = pol(t, y, x, w)
        return np.clip(convert(pol.kind, cmd, y[iv], y[isoft], y[ihard]), lo, hi)

    return step


def law_rows(args, tmp: Path) -> list[dict]:
    """The classic laws on the quarter car and the full car."""
    laws = [
        Passive(c=1500.0),
        Skyhook(mode="on_off"),
        Skyhook(),
        Groundhook(),
        Hybrid(),
        ADD(),
        PowerDriven(),
        ClippedLQR(),
    ]
    rows = []
    for car in ("quarter", "full"):
        for i, ctrl in enumerate(laws):
            if car == "full" and isinstance(ctrl, (Passive, Groundhook, PowerDriven)):
                continue
            prefix = f"law{i}_{car}"
            folder = controller(ctrl, CARS[car], tmp / prefix, prefix=prefix)
            meta = json.loads((folder / "controller.json").read_text())
            names = [(s["source"], s["index"]) for s in meta["inputs"]]
            inputs, samples, _ = recorded_inputs(ctrl, car, names)
            plant = Plant(CARS[car])
            python_step = python_controller(ctrl.bind(plant), plant)
            rows.append(
                bench(ctrl.label, car, ctrl, folder, inputs, None, python_step, samples, args)
            )
    return rows


def mpc_rows(args, tmp: Path) -> list[dict]:
    """The QP MPC (SemiActiveMPC, daqp, N = 20) on the quarter car and the full car.

    The Python closed loop (the MPC itself) is recorded on the 5 ms grid; at each sample
    the package reads the plant states and the measurements its manifest names, and the
    road under each wheel at the N + 1 samples of the horizon (held past the record's
    end, as the Python policy holds a short preview). The Python step is the policy, the
    command map and the projection onto the input's range.
    """
    from suspopt.mpc import MPCConfig, SemiActiveMPC

    rows = []
    for car in ("quarter", "full"):
        model = CARS[car]
        ctrl = SemiActiveMPC(model, config=MPCConfig(horizon=20))
        prefix = f"mpc_{car}"
        folder = controller(ctrl, model, tmp / prefix, prefix=prefix)
        meta = json.loads((folder / "controller.json").read_text())
        names = [(s["source"], s["index"]) for s in meta["inputs"]]
        inputs, samples, W = recorded_inputs(ctrl, car, names)
        plant = Plant(model)
        n_rec, N = inputs.shape[0], ctrl.config.horizon
        cols = np.minimum(np.arange(n_rec)[:, None] + np.arange(N + 1)[None, :], W.shape[1] - 1)
        iw = [s["index"] for s in meta["preview"]]
        windows = W[:, cols]  # (n_dist, n_rec, N + 1)
        preview = np.ascontiguousarray(windows[iw].transpose(1, 2, 0).reshape(n_rec, -1))
        samples = [(t, y, x, windows[:, k]) for k, (t, y, x, _) in enumerate(samples)]
        pol = ctrl.bind(plant)
        python_step = python_controller(pol, plant)

        pol.reset()
        rows.append(
            bench(ctrl.label, car, ctrl, folder, inputs, preview, python_step, samples, args)
        )
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="1e4 C steps, one round")
    p.add_argument("--steps", type=int, default=100_000, help="C steps per round")
    p.add_argument("--rounds", type=int, default=3, help="interleaved rounds")
    p.add_argument("--python-steps", type=int, default=10_000, help="Python steps per round")
    p.add_argument("--only", choices=("laws", "mpc"), help="one table only")
    args = p.parse_args(argv)
    if args.quick:
        args.steps, args.rounds, args.python_steps = 10_000, 1, 2_000
    print(f"# {args.rounds} rounds of {args.steps} C steps and {args.python_steps} Python steps")
    header()
    with tempfile.TemporaryDirectory() as tmp:
        rows = [] if args.only == "mpc" else law_rows(args, Path(tmp))
        if args.only != "laws":
            rows += mpc_rows(args, Path(tmp))
    timer = max(r["timer_ns"] for r in rows)
    print(f"# C columns include one clock_gettime pair (about {timer} ns here)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The exported controllers' C step against the Python controllers' step.

QP MPC rows (:func:`mpc_rows`): :class:`suspopt.mpc.SemiActiveMPC` (daqp, condensed,
horizon 20 at 5 ms) exported as C (:mod:`suspopt.export.mpc`) and compiled with
``-O2``, on the quarter car and the full car (c in [300, 4000] N s/m). A closed loop on
ISO 8608 class C at 20 m/s runs the exported step (through ctypes) with the Python
policy beside it on the same signals, both timed per step, interleaved; its inputs are
recorded, and a C program replays them for 1e5 steps (the recorded loop repeated),
timing every step with ``clock_gettime`` (no Python in the way): median, p99 and max
(the median of three runs of a third each, alternated with the same package built with
``-DPREFIX_MPC_REFACTOR=0``: daqp's factors of the whole QP's working set kept from step
to step instead of formed afresh at each of its solves, the row "factors kept").
``size`` gives the compiled package's text, data and bss; the state (``PREFIX_t``,
daqp's workspace included) is ``sizeof``; nothing is allocated on the heap.

Run: ``python benchmarks/export_step.py`` (``--quick``: 1e4 replayed steps, a shorter
loop). Timing on a shared machine: compare the rows of one run.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from suspopt.control import Plant, evaluate  # noqa: E402
from suspopt.control.laws import Policy  # noqa: E402
from suspopt.export.mpc import mpc_code  # noqa: E402
from suspopt.models import full_car, quarter_car  # noqa: E402
from suspopt.models.presets import MIDSIZE_CAR  # noqa: E402
from suspopt.models.semiactive import SemiActive  # noqa: E402
from suspopt.mpc import MPCConfig, SemiActiveMPC  # noqa: E402
from suspopt.road import iso8608, two_tracks  # noqa: E402

PREFIX = "sq"
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror")

WRAPPER = r"""
#include "mpc.h"
typedef struct { STATE } PREFIX_t;
int PREFIX_size(void) { return (int) sizeof(PREFIX_t); }
int PREFIX_init(PREFIX_t *c) { INIT return 0; }
void PREFIX_reset(PREFIX_t *c) { RESET }
int PREFIX_step(PREFIX_t *c, const double *meas, const double *preview, double *commands) {
  int status = 0;
  STEP
  return status;
}
"""

REPLAY = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
int PREFIX_size(void);
int PREFIX_init(void *c);
int PREFIX_step(void *c, const double *meas, const double *preview, double *commands);
static int cmp(const void *a, const void *b) {
  double x = *(const double *) a, y = *(const double *) b;
  return (x > y) - (x < y);
}
int main(int argc, char **argv) {
  long nrec, steps, nin, npv, nout, k;
  double *meas, *pv, *cmd, *t, sum = 0.0;
  void *c;
  FILE *f;
  if (argc != 8) return 1;
  nrec = atol(argv[3]); steps = atol(argv[4]); nin = atol(argv[5]); npv = atol(argv[6]);
  nout = atol(argv[7]);
  meas = malloc(sizeof(double) * nrec * nin); pv = malloc(sizeof(double) * (nrec * npv + 1));
  cmd = malloc(sizeof(double) * (nout + 1)); t = malloc(sizeof(double) * steps);
  c = malloc((size_t) PREFIX_size());
  f = fopen(argv[1], "rb");
  if (!f || fread(meas, sizeof(double), nrec * nin, f) != (size_t) (nrec * nin)) return 2;
  fclose(f);
  f = fopen(argv[2], "rb");
  if (!f || (npv && fread(pv, sizeof(double), nrec * npv, f) != (size_t) (nrec * npv))) return 3;
  fclose(f);
  if (PREFIX_init(c) != 0) return 4;
  for (k = 0; k < steps; ++k) {
    struct timespec a, b;
    long r = k % nrec;
    clock_gettime(CLOCK_MONOTONIC, &a);
    PREFIX_step(c, meas + r * nin, pv + r * npv, cmd);
    clock_gettime(CLOCK_MONOTONIC, &b);
    t[k] = (double) (b.tv_sec - a.tv_sec) + 1e-9 * (double) (b.tv_nsec - a.tv_nsec);
    sum += cmd[0];
  }
  qsort(t, (size_t) steps, sizeof(double), cmp);
  printf("%.9g %.9g %.9g %.17g\n", t[steps / 2], t[(long) (0.99 * (double) (steps - 1))],
         t[steps - 1], sum);
  return 0;
}
"""


def _write(code, folder: Path) -> list[Path]:
    """The controller's files and the wrapper in ``folder``; the C sources."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in code.files.items():
        (folder / name).write_text(text.replace("PREFIX", PREFIX))
    text = WRAPPER
    for key in ("STATE", "INIT", "RESET", "STEP"):
        text = text.replace(key, getattr(code, key.lower()))
    (folder / "wrapper.c").write_text(text.replace("PREFIX", PREFIX))
    return sorted(folder.glob("*.c"))


def _compile(cc: str, sources, folder: Path, *, shared: bool, extra=()) -> tuple[Path, dict]:
    """The objects (and ``size`` of them), then a shared library or the replay program."""
    objs = []
    for s in sources:
        o = folder / (s.stem + ".o")
        flags = ["-fPIC"] if shared else []
        subprocess.run(
            [cc, *CFLAGS, *flags, *extra, "-I", str(folder), "-c", str(s), "-o", str(o)],
            check=True,
        )
        objs.append(o)
    sizes = {"text": 0, "data": 0, "bss": 0}
    size = shutil.which("size")
    if size:
        out = subprocess.run([size, *map(str, objs)], capture_output=True, text=True).stdout
        for line in out.splitlines()[1:]:
            text, data, bss = (int(v) for v in line.split()[:3])
            sizes["text"] += text
            sizes["data"] += data
            sizes["bss"] += bss
    if shared:
        target = folder / "libmpc.so"
        subprocess.run([cc, "-shared", *map(str, objs), "-lm", "-o", str(target)], check=True)
    else:
        (folder / "replay.c").write_text(REPLAY.replace("PREFIX", PREFIX))
        target = folder / "replay"
        subprocess.run(
            [cc, *CFLAGS, "-I", str(folder), str(folder / "replay.c"), *map(str, objs), "-lm"]
            + ["-o", str(target)],
            check=True,
        )
    return target, sizes


class _Timed(Policy):
    """The exported step drives the loop; the Python policy beside it; both timed."""

    def __init__(self, lib, code, pol, plant: Plant) -> None:
        import ctypes

        super().__init__("input", pol.dt)
        self.preview_steps = pol.preview_steps
        self.pol, self.code = pol, code
        vp = ctypes.c_void_p
        lib.sq_size.restype = ctypes.c_int
        lib.sq_init.argtypes = [vp]
        lib.sq_reset.argtypes = [vp]
        lib.sq_step.argtypes = [vp, vp, vp, vp]
        self.lib = lib
        self.mem = ctypes.create_string_buffer(lib.sq_size() + 64)
        self.h = ctypes.addressof(self.mem) + (-ctypes.addressof(self.mem)) % 64
        assert lib.sq_init(self.h) == 0
        m, names = plant.model, list(plant.measurement_names)
        self.from_x = [m.state_names.index(s.name[2:]) for s in code.inputs if s.name[:2] == "x:"]
        self.from_y = [names.index(s.name) for s in code.inputs if s.name[:2] != "x:"]
        self.iw = [m.disturbance_names.index(s.name) for s in code.preview]
        self.cols = code.preview_samples
        self.out = np.zeros(len(code.commands))
        self.t_c, self.t_py, self.meas, self.pv = [], [], [], []

    def reset(self) -> None:
        super().reset()
        self.pol.reset()
        self.lib.sq_reset(self.h)

    def __call__(self, t, y, x, w):
        meas = np.ascontiguousarray(np.concatenate([x[self.from_x], y[self.from_y]]))
        pv = np.ascontiguousarray(w[self.iw, : self.cols].T.ravel())
        t0 = time.perf_counter()
        self.lib.sq_step(self.h, meas.ctypes.data, pv.ctypes.data, self.out.ctypes.data)
        t1 = time.perf_counter()
        self.pol(t, y, x, w)
        t2 = time.perf_counter()
        self.t_c.append(t1 - t0)
        self.t_py.append(t2 - t1)
        self.meas.append(meas)
        self.pv.append(pv)
        return self.out.copy()


class _Bound:
    label = "exported MPC"

    def __init__(self, pol) -> None:
        self.pol = pol

    def bind(self, plant):
        return self.pol


def _stats(t) -> str:
    t = np.asarray(t[1:]) * 1e6  # the first call excluded
    return f"{np.median(t):9.1f} {np.percentile(t, 99):9.1f} {t.max():9.1f}"


def mpc_rows(quick: bool = False) -> list[str]:
    """The QP MPC rows: the exported C step (replayed, ctypes) and the Python step.

    Parameters
    ----------
    quick : bool
        1e4 replayed steps and a 4 s loop instead of 1e5 and 20 s.

    Returns
    -------
    list of str
        The table's lines.
    """
    import ctypes

    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        return ["QP MPC export: no C compiler, not available"]
    sa = SemiActive(c_min=300.0, c_max=4000.0)
    cars = {
        "quarter car": (
            quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=sa),
            lambda n: iso8608("C", n, 0.05, seed=1),
        ),
        "full car": (
            full_car(**MIDSIZE_CAR, dampers=sa),
            lambda n: two_tracks("C", n, 0.05, seed=1),
        ),
    }
    replay_steps = 10_000 if quick else 100_000
    seconds = 4.0 if quick else 20.0
    lines = [
        "QP MPC (SemiActiveMPC, daqp, N = 20, dt = 5 ms) exported as C, ISO C at 20 m/s",
        f"  step [us]: the C replayed {replay_steps} steps (clock_gettime); through ctypes and "
        "the Python policy interleaved in the closed loop",
        "  vehicle      what                       median       p99       max",
    ]
    sizes_lines = []
    for name, (car, road) in cars.items():
        plant = Plant(car)
        ctrl = SemiActiveMPC(car, config=MPCConfig(horizon=20))
        code = mpc_code(ctrl, plant)
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            lib_path, sizes = _compile(cc, _write(code, folder / "so"), folder / "so", shared=True)
            timed = _Timed(ctypes.CDLL(str(lib_path)), code, ctrl.bind(plant), plant)
            evaluate(
                car,
                _Bound(timed),
                road=road(20.0 * seconds + 60.0),
                speed_mps=20.0,
                duration_s=seconds,
            )
            meas, pv = np.array(timed.meas), np.array(timed.pv)
            exe, _ = _compile(cc, _write(code, folder / "exe"), folder / "exe", shared=False)
            # the same without refactorising the hot-started working set every solve
            hot, _ = _compile(
                cc,
                _write(code, folder / "hot"),
                folder / "hot",
                shared=False,
                extra=(f"-D{PREFIX}_MPC_REFACTOR=0",),
            )
            (folder / "meas.bin").write_bytes(meas.tobytes())
            (folder / "pv.bin").write_bytes(pv.tobytes())
            runs = {exe: [], hot: []}
            for _ in range(3):  # alternated, so that the machine's load hits both alike
                for prog in (exe, hot):
                    out = subprocess.run(
                        [str(prog), str(folder / "meas.bin"), str(folder / "pv.bin")]
                        + [str(v) for v in (len(meas), replay_steps // 3, meas.shape[1])]
                        + [str(pv.shape[1]), str(len(code.commands))],
                        capture_output=True,
                        text=True,
                        check=True,
                    ).stdout.split()
                    runs[prog].append([float(v) * 1e6 for v in out[:3]])
            med, p99, mx = np.median(runs[exe], axis=0)
            med_h, p99_h, mx_h = np.median(runs[hot], axis=0)
            size = lib_path.stat().st_size
            state = timed.lib.sq_size()
        lines.append(f"  {name:<12} {'C step (replayed)':<24} {med:9.1f} {p99:9.1f} {mx:9.1f}")
        lines.append(
            f"  {'':<12} {'C, factors kept (hot)':<24} {med_h:9.1f} {p99_h:9.1f} {mx_h:9.1f}"
        )
        lines.append(f"  {'':<12} {'C step through ctypes':<24} {_stats(timed.t_c)}")
        lines.append(f"  {'':<12} {'Python SemiActiveMPC':<24} {_stats(timed.t_py)}")
        ratio = np.median(timed.t_py[1:]) / med * 1e6
        lines.append(f"  {'':<12} Python / C replayed median: {ratio:.1f}x")
        sizes_lines.append(
            f"  {name:<12} text {sizes['text']:>9} B  data {sizes['data']:>7} B  "
            f"bss {sizes['bss']:>5} B  state sizeof(PREFIX_t) {state:>8} B  heap 0  "
            f"(.so {size} B)"
        )
    return [*lines, "  memory (size of the package's objects, -O2):", *sizes_lines]


def main(argv=None) -> None:
    """Print the rows."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    for line in mpc_rows(args.quick):
        print(line)


if __name__ == "__main__":
    main()

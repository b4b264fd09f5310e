"""Design optimisation: suspopt.design.optimize against scipy SLSQP with finite differences.

Two problems, class C at 20 m/s, default settings of suspopt (four starts, stopped once
two have converged to the same optimum; the modal evaluator with exact gradients, SLSQP,
the independent check of the optimum):

- quarter car (ms 250 kg, mu 35 kg, kt 160 kN/m): minimise the Wk-weighted RMS body
  acceleration over (ks, cs) subject to RMS susp_defl <= 12 mm (covariance objective);
- full car per axle: k1, k2, c1, c2 with travel (12 mm) and DLC (0.3) limits at the front
  and rear corners (4 variables, 4 constraints) on the PSD objective with wheelbase delay
  and two-track coherence (400 frequencies across the band, 934 in all).

The alternative is what a user would write otherwise: SLSQP (one start) with
finite-difference gradients on ``suspopt.linear.rms`` (``method="covariance"``, or
``"psd"`` on the same grid), variables scaled to [0, 1].

Rows: *warm* is ``DesignProblem.optimize()`` on a problem built before (median over the
repeats, interleaved with the SLSQP-FD runs in one process, and the worst); *cold* is a
fresh Python process that imports suspopt, builds a new ``DesignProblem`` and optimises
(median over fresh processes; the import, about 0.2 s, is reported apart and not
included). The ratio is SLSQP-FD's median over suspopt's warm median, in the same run.
``--symbolic`` adds the symbolic transcription (CasADi graph, IPOPT with the exact
Hessian; ``DesignConfig(derivatives="symbolic")``, one start) for comparison.

Measured on a loaded 2-core machine (load average 2.5-3: other engineers' processes at
once; ``import suspopt`` took 1.3 s there against about 0.2 s quiet, so absolute times
run well above an idle one; the ratios, interleaved in one process, are the stable
figures), ``--repeats 9 --cold 5 --symbolic``:

| problem | warm, default starts | worst | cold | SLSQP-FD, 1 start | ratio | optimum vs SLSQP-FD |
|---|---|---|---|---|---|---|
| quarter car | 22.6 ms | 36 ms | 0.06 s | 68 ms | 3.0 | -5.4e-10 |
| quarter car, symbolic IPOPT, 1 start | 94.5 ms | | 0.38 s | | 0.7 | -8.8e-09 |
| full car per axle | 122.6 ms | 171 ms | 0.21 s | 1389 ms | 11.3 | -5.6e-16 |
| full car per axle, symbolic IPOPT, 1 start | 16.3 s | | 31.9 s | | 0.1 | -1.8e-08 |

A second run (load average 1.5-2.1, ``--repeats 9 --cold 5``): quarter car 20.2 ms warm
(worst 26 ms), 0.04 s cold, SLSQP-FD 69 ms, ratio 3.4; full car 99.2 ms warm (worst
139 ms), 0.15 s cold, SLSQP-FD 1230 ms, ratio 12.4; the same optima.

The same run before this round of work (same machine, load 4.5-5.3): quarter car 60.5 ms
warm (ratio 1.3), full car 370 ms (ratio 6.8). What changed, measured on the warm full-car
solve: the PSD sums over all 934 frequencies in one pass with the weighted coherence
products formed once, and the gradient's double sums Σ_f r_k r_l (...) by partial
fractions over the modes (two sums against g instead of a product with n² nch columns):
an evaluation with its gradient about 1.4 ms, the value alone 0.9 ms (was 2.2 and 1.2 ms
at best); the CasADi functions called through preallocated buffers (0.06-0.1 ms a call to
microseconds); the BLAS thread limit set once per start instead of per evaluation (tens
of microseconds to half a millisecond each on a busy machine); the multi-start stopped
once two starts reach the same optimum (``DesignConfig.stop_after_same``; both problems
solve two starts of four: 19 SLSQP iterations instead of 35 (full car) or 32 (quarter
car)); a cache of the last evaluations by point, so the checks after a solve
(violation, KKT fit, the early-stop test) evaluate nothing again. Full car now: about 25
evaluations in all; the independent check of the optimum (one ``rms`` on the outputs
needed, once per optimize) is about 8 ms of it. The quarter car: 19 evaluations of about
0.27 ms (a 13-state Lyapunov in the modal basis; half of it the eigendecomposition),
2.2 ms of independent check, the rest scipy's SLSQP wrapper and Python.

Run: ``.venv/bin/python benchmarks/design_quarter_car.py [--repeats N] [--symbolic]``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import scipy.optimize

from suspopt import design
from suspopt.linear import rms
from suspopt.models import dampers, full_car, presets, quarter_car

FCAR = dict(presets.MIDSIZE_CAR)
W = {"body_acc": "Wk"}
QBOX = {"ks": (10e3, 40e3), "cs": (300.0, 6000.0)}
QLIMITS = {"susp_defl": 0.012}
FBOX = {"k1": (15e3, 60e3), "k2": (15e3, 60e3), "c1": (500.0, 8000.0), "c2": (500.0, 8000.0)}
FLIMITS = {
    "susp_defl[FL]": 0.012,
    "susp_defl[RL]": 0.012,
    "tyre_force[FL]/static": 0.3,
    "tyre_force[RL]/static": 0.3,
}


def quarter():
    return quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))


def full():
    corner = {"FL": 2500.0, "FR": 2500.0, "RL": 2200.0, "RR": 2200.0}
    return full_car(**FCAR, dampers={k: dampers.Linear(c=c) for k, c in corner.items()})


PROBLEMS = {
    "quarter car (ks, cs; covariance)": (quarter, QBOX, QLIMITS, "covariance"),
    "full car per axle (k1, k2, c1, c2; PSD)": (full, FBOX, FLIMITS, "psd"),
}


def slsqp(model, box, limits, method, n_freq=400):
    """SLSQP with finite differences on the numeric rms; variables scaled to [0, 1]."""
    names = list(box)
    lo = np.array([box[k][0] for k in names])
    hi = np.array([box[k][1] for k in names])
    cache = {}

    def ev(z):
        key = tuple(z)
        if key not in cache:
            p = dict(zip(names, lo + (hi - lo) * z, strict=True))
            kw = (
                {"method": method}
                if method == "covariance"
                else {"method": "psd", "n_freq": n_freq}
            )
            cache[key] = (rms(model, "C", 20.0, weighting=W, params=p, **kw), model.static_loads(p))
        return cache[key]

    f0 = ev(np.full(len(names), 0.5))[0]["body_acc_w"]

    def f(z):
        return ev(z)[0]["body_acc_w"] / f0

    def g(z):
        r, loads = ev(z)
        out = []
        for name, lim in limits.items():
            key = name.removesuffix("/static")
            v = r[key] / loads[key] if name.endswith("/static") else r[key]
            out.append(1.0 - v / lim)
        return np.array(out)

    z0 = (np.array([model.params[k] for k in names]) - lo) / (hi - lo)
    res = scipy.optimize.minimize(
        f,
        np.clip(z0, 0, 1),
        method="SLSQP",
        bounds=[(0, 1)] * len(names),
        constraints=[{"type": "ineq", "fun": g}],
        options={"ftol": 1e-10, "maxiter": 200},
    )
    return f(res.x) * f0, res.nfev


COLD = """
import sys, time
t0 = time.perf_counter()
sys.path.insert(0, {bench!r})
import suspopt
from suspopt import design
import design_quarter_car as b
t1 = time.perf_counter()
make, box, limits, _ = b.PROBLEMS[{name!r}]
model = make()
t2 = time.perf_counter()
res = design.DesignProblem(model, box, "body_acc_w", limits).optimize()
t3 = time.perf_counter()
print(t1 - t0, t3 - t2, res.objective)
"""


def cold(name: str, repeats: int):
    """(import s, build + optimise s, objective) in fresh processes: medians."""
    rows = []
    for _ in range(repeats):
        code = COLD.format(bench=str(Path(__file__).parent), name=name)
        out = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        ).stdout.split()
        rows.append([float(v) for v in out[-3:]])
    a = np.array(rows)
    return float(np.median(a[:, 0])), float(np.median(a[:, 1])), float(a[0, 2])


def main() -> int:
    """Run both problems and print times, ratios and the optimum agreement."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="warm repeats (default 5)")
    ap.add_argument("--cold", type=int, default=3, help="fresh processes (default 3)")
    ap.add_argument("--symbolic", action="store_true", help="add the symbolic IPOPT row")
    args = ap.parse_args()
    print(
        f"{'problem':42s} {'suspopt warm':>13s} {'worst':>8s} {'cold':>8s} {'SLSQP-FD':>9s} "
        f"{'ratio':>6s}  optimum (suspopt / SLSQP-FD - 1)"
    )
    for name, (make, box, limits, method) in PROBLEMS.items():
        model = make()
        prob = design.DesignProblem(model, box, "body_acc_w", limits)
        res = prob.optimize()  # first call: nothing left to build
        t_so, t_sp = [], []
        for _ in range(args.repeats):  # interleaved
            t = time.perf_counter()
            res = prob.optimize()
            t_so.append(time.perf_counter() - t)
            t = time.perf_counter()
            f_sp, nfev = slsqp(model, box, limits, method)
            t_sp.append(time.perf_counter() - t)
        imp, t_cold, f_cold = cold(name, args.cold)
        warm, sp = statistics.median(t_so), statistics.median(t_sp)
        print(
            f"{name:42s} {warm * 1e3:10.1f} ms {max(t_so) * 1e3:5.0f} ms {t_cold:6.2f} s "
            f"{sp * 1e3:6.0f} ms {sp / warm:6.1f}  {res.objective / f_sp - 1:+.1e} "
            f"({res.objective:.8f}; cold {f_cold / f_sp - 1:+.1e})"
        )
        solved = [s for s in res.starts if not s.status.startswith("Skipped")]
        its = [s.iterations for s in solved]
        print(
            f"{'':42s} {len(res.starts)} starts, {len(solved)} solved (the rest skipped: the "
            f"same optimum), SLSQP iterations {its}; SLSQP-FD one start, {nfev} rms "
            f"evaluations; imports (suspopt, its design layer, scipy) {imp:.2f} s (not in cold)"
        )
        if args.symbolic:
            cfg = design.DesignConfig(n_starts=1, derivatives="symbolic")
            t = time.perf_counter()
            sprob = design.DesignProblem(model, box, "body_acc_w", limits, config=cfg)
            sres = sprob.optimize()
            first = time.perf_counter() - t
            t = time.perf_counter()
            sres = sprob.optimize()
            again = time.perf_counter() - t
            print(
                f"{'  symbolic, IPOPT exact Hessian, 1 start':42s} {again * 1e3:10.1f} ms "
                f"{'':8s} {first:6.2f} s {'':9s} {sp / again:6.1f}  "
                f"{sres.objective / f_sp - 1:+.1e}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

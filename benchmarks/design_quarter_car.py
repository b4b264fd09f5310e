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

Measured on a loaded 2-core machine (load average 2.2-2.8 during the run, printed at its
start and end: other engineers' processes at once; ``import suspopt`` took 0.8-0.9 s
there, so absolute times run above an idle one; the ratios, interleaved in one process,
are the stable figures), ``--repeats 9 --cold 5 --symbolic``:

| problem | warm, default starts | worst | cold | SLSQP-FD, 1 start | ratio | optimum vs SLSQP-FD |
|---|---|---|---|---|---|---|
| quarter car | 7.5 ms | 10 ms | 0.03 s | 36 ms | 4.8 | +1.1e-12 |
| quarter car, symbolic IPOPT, 1 start | 23.0 ms | | 0.11 s | | 1.6 | -8.8e-09 |
| full car per axle | 83.2 ms | 122 ms | 0.15 s | 993 ms | 11.9 | -5.6e-16 |
| full car per axle, symbolic IPOPT, 1 start | 11.8 s | | 9.6 s | | 0.1 | -1.8e-08 |

On the idle machine (load 0.3-0.7, ``--repeats 9 --cold 3``): quarter car 7.3 ms warm
(worst 8 ms), 0.03 s cold, SLSQP-FD 34 ms, ratio 4.6; full car 37.4 ms warm (worst
54 ms), 0.07 s cold, SLSQP-FD 395 ms, ratio 10.6; the same optima. (A run just before,
right after other benchmarks, load 1.0: 12.3 ms and 32.3 ms warm against SLSQP-FD's 56
and 330 ms, ratios 4.6 and 10.2: every method slower alike.)

Two more runs without ``--symbolic`` (load 2.6-3.1): quarter car 8.3 and 9.1 ms warm
(worst 9 and 11 ms), 0.04 s cold, ratio 4.7 both; full car 87.2 and 95.0 ms warm,
0.15 s cold, ratio 11.7 and 11.5. The code before this round, run alternately with them
on the same machine: quarter car 21.5 and 14.3 ms warm (ratio 3.4 and 3.2), full car 98.9
and 61.4 ms (ratio 10.4 and 20.6: the full car's warm time swings with the load by more
than the change). Both versions in one process, interleaved (30 repeats, load 2.4): quarter
car 14.1 ms before, 8.6 ms now (1.64x); full car 92.2 and 88.2 ms (1.04x, within noise).

What changed for the quarter car (13 states with the road's low cut and the Wk filter):
the Lyapunov equation is one linear system in the 91 entries of the symmetric P instead
of an eigendecomposition; the Wk filter's block of the operator is constant, so its 36
unknowns are eliminated by an inverse formed once and the other 55 are factorised per
evaluation; the operator, its right-hand side and the exact partial derivatives of the
residual and of the variances come from two CasADi functions through their buffers, the
stability test is the Cholesky factor of the solution of A X + X Aᵀ = -I, and the gradient
takes the forward sensitivities with the same factors: an evaluation with its gradient
0.10-0.14 ms against 0.25-0.33 ms in the modal basis, measured side by side (the modal
path stays for more than ``modal.KRONECKER_MAX_STATES`` = 20 states; crossover about 21).
SLSQP's four callbacks share one evaluation per point; the independent check (linearise,
``linear.rms``) builds no ISO filter, layout or static-load function it does not need and
skips the kink search of a model already known to be linear: about 1.0-1.3 ms instead of
2.0. Each ``optimize`` now evaluates afresh (it used to find every point of an earlier
identical solve in its cache once a solve needed at most 16 points: a warm time of cache
hits). The number of evaluations depends on the last bits of rounding in SLSQP's end game:
this run 6 + 10 iterations, 16-24 evaluations across versions and paths, the optimum the
same to 1e-11. Now about 19 evaluations x 0.14 ms, 1.2-1.5 ms of independent check, 0.3
ms of KKT fits, the rest scipy's SLSQP wrapper (about 0.6 ms a start) and Python.

Before that round (same machine, load 4.5-5.3): quarter car 60.5 ms warm (ratio 1.3), full
car 370 ms (ratio 6.8); then 22.6 ms and 122.6 ms (load 2.5-3). What changed then,
measured on the warm full-car solve: the PSD sums over all 934 frequencies in one pass
with the weighted coherence products formed once, and the gradient's double sums
Σ_f r_k r_l (...) by partial fractions over the modes (two sums against g instead of a
product with n² nch columns): an evaluation with its gradient about 1.4 ms, the value
alone 0.9 ms (was 2.2 and 1.2 ms at best); the CasADi functions called through
preallocated buffers (0.06-0.1 ms a call to microseconds); the BLAS thread limit set once
per start instead of per evaluation; the multi-start stopped once two starts reach the
same optimum (``DesignConfig.stop_after_same``; both problems solve two starts of four);
a cache of the last evaluations by point, so the checks after a solve (violation, KKT fit,
the early-stop test) evaluate nothing again. Full car: about 25 evaluations in all; the
independent check of the optimum (one ``rms`` on the outputs needed, once per optimize)
is about 8 ms of it.

Run: ``.venv/bin/python benchmarks/design_quarter_car.py [--repeats N] [--symbolic]``.
"""

from __future__ import annotations

import argparse
import os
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
    print("load average (1, 5, 15 min) at the start: {:.1f} {:.1f} {:.1f}".format(*os.getloadavg()))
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
    print("load average (1, 5, 15 min) at the end: {:.1f} {:.1f} {:.1f}".format(*os.getloadavg()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Design optimisation: suspopt.design.optimize against scipy SLSQP with finite differences.

Quarter car (ms 250 kg, mu 35 kg, kt 160 kN/m), class C at 20 m/s: minimise the
Wk-weighted RMS body acceleration over (ks, cs) subject to RMS susp_defl <= 12 mm.
suspopt: one IPOPT solve with exact first and second derivatives of the Lyapunov
covariance (NLP built once, then timed) — the build is reported apart. scipy: SLSQP with
finite-difference gradients on ``suspopt.linear.rms(method="covariance")`` (what a user
would write otherwise). Full car: per-axle k1, k2, c1, c2 with travel and DLC limits (4
variables, 2 groups of constraints) on the PSD objective with wheelbase delay and
two-track coherence, against SLSQP on ``rms(method="psd")`` with the same grid.

Run: ``.venv/bin/python benchmarks/design_quarter_car.py``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import scipy.optimize

from suspopt import design
from suspopt.linear import rms
from suspopt.models import dampers, full_car, presets, quarter_car

sys.path.insert(0, str(Path(__file__).parent))
from _common import timed  # noqa: E402

FCAR = dict(presets.MIDSIZE_CAR)


def slsqp(model, names, box, objective, limits, method, n_freq=400):
    """SLSQP with finite differences on the numeric rms; variables scaled to [0, 1]."""
    lo = np.array([box[k][0] for k in names])
    hi = np.array([box[k][1] for k in names])
    W = {"body_acc": "Wk"}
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
            r = rms(model, "C", 20.0, weighting=W, params=p, **kw)
            loads = model.static_loads(p)
            cache[key] = (r, loads)
        return cache[key]

    f0 = ev(np.full(len(names), 0.5))[0][objective]

    def f(z):
        return ev(z)[0][objective] / f0

    def g(z):
        r, loads = ev(z)
        out = []
        for name, lim in limits.items():
            v = r[name[:-7]] / loads[name[:-7]] if name.endswith("/static") else r[name]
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
    return res, f(res.x) * f0, res.nfev


def main() -> int:
    """Run both problems and print times and ratios."""
    qc = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    box = {"ks": (10e3, 40e3), "cs": (300.0, 6000.0)}
    cfg = design.DesignConfig(n_starts=1)
    t0 = time.perf_counter()
    prob = design.DesignProblem(qc, box, "body_acc_w", {"susp_defl": 0.012}, config=cfg)
    prob.optimize()  # builds the solver and its derivative functions
    build = time.perf_counter() - t0
    t_so, res = timed(prob.optimize, 5)
    t_sp, (sp, f_sp, nfev) = timed(
        lambda: slsqp(qc, ["ks", "cs"], box, "body_acc_w", {"susp_defl": 0.012}, "covariance"), 3
    )
    print("quarter car, class C at 20 m/s, min body_acc_w s.t. RMS susp_defl <= 12 mm")
    print(
        f"  suspopt  {t_so * 1e3:8.1f} ms  ({res.iterations} IPOPT iterations, "
        f"first call with build {build * 1e3:.0f} ms)  body_acc_w = {res.objective:.8f}"
    )
    print(f"  SLSQP-FD {t_sp * 1e3:8.1f} ms  ({nfev} evaluations)  body_acc_w = {f_sp:.8f}")
    print(f"  ratio SLSQP / suspopt: {t_sp / t_so:.1f}")

    fc = full_car(
        **FCAR,
        dampers={
            "FL": dampers.Linear(c=2500.0),
            "FR": dampers.Linear(c=2500.0),
            "RL": dampers.Linear(c=2200.0),
            "RR": dampers.Linear(c=2200.0),
        },
    )
    fbox = {"k1": (15e3, 60e3), "k2": (15e3, 60e3), "c1": (500.0, 8000.0), "c2": (500.0, 8000.0)}
    limits = {
        "susp_defl[FL]": 0.012,
        "susp_defl[RL]": 0.012,
        "tyre_force[FL]/static": 0.3,
        "tyre_force[RL]/static": 0.3,
    }
    t0 = time.perf_counter()
    fprob = design.DesignProblem(fc, fbox, "body_acc_w", limits, config=cfg)
    fres = fprob.optimize()
    t_first = time.perf_counter() - t0
    t_fso, fres = timed(fprob.optimize, 2)
    t_fsp, (fsp, ff_sp, fnfev) = timed(
        lambda: slsqp(fc, list(fbox), fbox, "body_acc_w", limits, "psd"), 1
    )
    print("full car per axle (k1, k2, c1, c2), travel and DLC limits, PSD objective (400 f)")
    print(
        f"  suspopt  {t_fso:8.2f} s   ({fres.iterations} IPOPT iterations, first call with "
        f"build {t_first:.2f} s)  body_acc_w = {fres.objective:.8f}"
    )
    print(f"  SLSQP-FD {t_fsp:8.2f} s   ({fnfev} evaluations)  body_acc_w = {ff_sp:.8f}")
    print(f"  ratio SLSQP / suspopt: {t_fsp / t_fso:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

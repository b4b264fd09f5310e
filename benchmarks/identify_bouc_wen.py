"""Bouc-Wen identification from one noisy 1 Hz cycle: suspopt against the plain scipy approach.

The data: one steady-state cycle of the seed's softening loop (Fig. 2.9: gamma = 0.75,
nu = 0.25, A = 1, n = 1) under q = sin(2π t) m, 500 samples, with Gaussian force noise of
2 % of the force's standard deviation (seed 0).

* suspopt: ``identify_bouc_wen(q, F, t)`` from the default bounds alone (differential
  evolution over a compiled RK4 simulation of the component, then trust-region least
  squares with the exact Jacobian).
* plain DE: what a user would otherwise write, ``scipy.optimize.differential_evolution``
  (its defaults: popsize 15, tol 0.01, L-BFGS-B polish) over the same bounds, on the
  mean squared force error of ``solve_ivp`` (RK45, rtol 1e-6) of eq. 2.6b with q' the
  numerical derivative of the measured q.
* plain LS: ``scipy.optimize.least_squares`` with finite differences (its default step,
  and a step of 1e-4 suited to solve_ivp's tolerance) on the same solve_ivp residual,
  from a rough start (every parameter 50 % off the truth) and from a close one (10 %).

Accuracy is the NRMSE of the fitted force against the noise-free force (the noise
level is 2 % in the same measure) and the largest relative parameter error. Times are
wall-clock in this process; suspopt's first call (code generation and compilation,
unless the on-disk cache has it) is shown apart from the median of repeated calls.

Run: ``.venv/bin/python benchmarks/identify_bouc_wen.py`` (``--quick``: the plain DE
limited to 3 generations, its time per generation shown).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import scipy.integrate
import scipy.optimize

from suspopt.hysteresis import DEFAULT_BOUNDS, identify_bouc_wen, loop, nrmse
from suspopt.models import dampers

sys.path.insert(0, str(Path(__file__).parent))
from _common import timed  # noqa: E402

TRUE = {"gamma": 0.75, "nu": 0.25, "A": 1.0, "n": 1.0}
NAMES = tuple(TRUE)


def data(seed: int = 0):
    """One clean and one noisy cycle (t [s], q [m], F_clean [N], F_noisy [N])."""
    lp = loop(dampers.BoucWen(**TRUE), q0=1.0, f_hz=1.0, cycles=6, samples_per_cycle=500)
    rng = np.random.default_rng(seed)
    noisy = lp.F + 0.02 * np.std(lp.F) * rng.standard_normal(lp.F.size)
    return lp.t - lp.t[0], lp.q, lp.F, noisy


def plain_simulate(theta, t, v, z0):
    """solve_ivp of eq. 2.6b, q' interpolated linearly between its samples."""
    g, nu, A, n = theta

    def rhs(tt, z):
        vv = np.interp(tt, t, v)
        zz = z[0]
        return [-g * abs(vv) * zz * abs(zz) ** (n - 1) - nu * vv * abs(zz) ** n + A * vv]

    sol = scipy.integrate.solve_ivp(rhs, (t[0], t[-1]), [z0], t_eval=t, rtol=1e-6, atol=1e-9)
    if not sol.success or sol.y.shape[1] != t.size:
        return np.full(t.size, np.nan)
    return sol.y[0]


def physical_bounds(q, F):
    """The default bounds of suspopt in physical units for n = 1 (the plain search's box)."""
    q_s, F_s = 0.5 * np.ptp(q), 0.5 * np.ptp(F)
    factor = {"gamma": 1 / q_s, "nu": 1 / q_s, "A": F_s / q_s, "n": 1.0}
    return [tuple(v * factor[k] for v in DEFAULT_BOUNDS[k]) for k in NAMES]


def main(argv=None) -> int:
    """Run the fits and print times, accuracy and ratios."""
    np.seterr(all="ignore")  # the plain searches try parameter sets that overflow
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="limit the plain DE to 3 generations")
    args = ap.parse_args(argv)
    t, q, F_clean, F = data()
    v = np.gradient(q, t)
    truth = np.array([TRUE[k] for k in NAMES])
    print(f"one noisy 1 Hz cycle, {t.size} samples, 2 % force noise; truth {TRUE}")
    rows = []

    def accuracy(theta, F_fit):
        err = float(np.max(np.abs(np.asarray(theta) - truth) / np.abs(truth)))
        return nrmse(F_fit, F_clean), err

    # --- suspopt
    t0 = time.perf_counter()
    identify_bouc_wen(q, F, t)
    first = time.perf_counter() - t0
    t_so, fit = timed(lambda: identify_bouc_wen(q, F, t), 5)
    theta_so = [fit.params[k] for k in NAMES]
    acc_so = accuracy(theta_so, fit.loop.F)
    rows.append(
        (
            "suspopt identify_bouc_wen",
            t_so,
            acc_so,
            f"first call {first:.2f} s, {fit.n_simulations} simulations",
        )
    )

    # --- plain least squares with finite differences from a rough start
    def residual(theta):
        r = plain_simulate(theta, t, v, F[0]) - F
        return np.where(np.isfinite(r), r, 1e3)

    t_ls = math.inf
    for factor, diff_step, label in (
        (1.5, None, "default step, start 1.5 x truth"),
        (1.5, 1e-4, "diff_step 1e-4, start 1.5 x truth"),
        (1.1, 1e-4, "diff_step 1e-4, start 1.1 x truth"),
    ):
        t0 = time.perf_counter()
        ls = scipy.optimize.least_squares(
            residual,
            factor * truth,
            bounds=([-np.inf, -np.inf, 0.0, 1.0], np.inf),
            diff_step=diff_step,
        )
        sec = time.perf_counter() - t0
        acc_ls = accuracy(ls.x, plain_simulate(ls.x, t, v, F[0]))
        if acc_ls[0] < 0.01:  # converged (NRMSE against the clean force below 1 %)
            t_ls = min(t_ls, sec)
        rows.append(
            (f"plain LS, {label}", sec, acc_ls, f"{ls.nfev} residuals, {ls.njev} FD Jacobians")
        )

    # --- plain differential evolution over solve_ivp
    def cost(theta):
        y = plain_simulate(theta, t, v, F[0])
        val = float(np.mean((y - F) ** 2))
        return val if math.isfinite(val) else 1e6

    bounds = physical_bounds(q, F)
    maxiter = 3 if args.quick else 1000
    t0 = time.perf_counter()
    de = scipy.optimize.differential_evolution(cost, bounds, seed=0, maxiter=maxiter)
    t_de = time.perf_counter() - t0
    acc_de = accuracy(de.x, plain_simulate(de.x, t, v, F[0]))
    note = f"{de.nfev} objective calls, {de.nit} generations"
    if args.quick:
        note += f" (quick: {t_de / max(de.nit, 1):.1f} s per generation)"
    rows.append(("plain differential_evolution", t_de, acc_de, note))

    print(f"{'method':<44} {'time':>9} {'NRMSE vs clean':>15} {'max param err':>14}")
    for label, sec, (e_f, e_p), note in rows:
        print(f"{label:<44} {sec:8.2f}s {e_f:15.4f} {e_p:14.4f}   {note}")
    print(f"suspopt: {t_de / t_so:.0f}x faster than the plain DE", end="")
    if math.isfinite(t_ls):
        print(f", {t_ls / t_so:.1f}x faster than the plain least squares that converged")
    else:
        print("; no plain least-squares run converged")
    print("(noise level: NRMSE 0.02 against the noisy data)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

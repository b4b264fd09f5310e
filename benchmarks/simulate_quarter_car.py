"""Quarter car, 60 s of sampled road at 1 kHz: suspopt.simulate against scipy solve_ivp.

The plain alternative is what a user would otherwise write: ``solve_ivp`` (RK45) with a
numpy right-hand side of eq. 2.7 and the road linearly interpolated between its samples
(``numpy.interp``, the same input convention as suspopt). Accuracy is measured against
an independent reference (``scipy.signal.lsim``, exact for such inputs, for the linear
damper; DOP853 at rtol 1e-12 for the asymmetric damper), and solve_ivp is timed at the
loosest tolerance of ``RTOLS`` that is at least as accurate as suspopt (or the tightest
one, if none is). Times are medians of repeated runs in this process; suspopt's first
call, which generates and compiles its C loop unless the cache already has it, is shown
apart.

Run: ``.venv/bin/python benchmarks/simulate_quarter_car.py`` (``--quick`` for 10 s).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import scipy.integrate
import scipy.signal

import suspopt as so
from suspopt.models import dampers, quarter_car

sys.path.insert(0, str(Path(__file__).parent))
from _common import matched, rel_error, report, timed  # noqa: E402

MS, MU, KS, KT, CS = 250.0, 35.0, 16e3, 160e3, 1500.0
CB, CR = 1000.0, 2500.0


def road(t: np.ndarray, seed: int = 0) -> np.ndarray:
    """Band-limited random road, 0.5-25 Hz at 20 m/s (a few mm RMS)."""
    rng = np.random.default_rng(seed)
    f = np.geomspace(0.5, 25.0, 80)
    amp = 0.004 / f * np.sqrt(np.gradient(f))
    ph = rng.uniform(0, 2 * np.pi, f.size)
    return np.sin(2 * np.pi * f[:, None] * t + ph[:, None]).T @ amp


def numpy_rhs(tg: np.ndarray, zr_s: np.ndarray, asymmetric: bool):
    """Eq. 2.7 written the obvious way, road by numpy.interp of its samples."""

    def rhs(t, x):
        zs, vs, zu, vu = x
        zr = np.interp(t, tg, zr_s)
        v = vs - vu
        c = (CR if v > 0 else CB) if asymmetric else CS
        fd = -c * v
        fs = -KS * (zs - zu)
        return np.array([vs, (fs + fd) / MS, vu, (KT * (zr - zu) - fs - fd) / MU])

    return rhs


def case(label: str, model, method: str, t, zr, ref, asymmetric: bool, repeats: int):
    """Time one suspopt method and solve_ivp at matched accuracy; print one row."""
    t0 = time.perf_counter()
    so.simulate(model, t, w={"zr": zr}, method=method)
    first = time.perf_counter() - t0
    t_so, traj = timed(lambda: so.simulate(model, t, w={"zr": zr}, method=method), repeats)
    err_so = rel_error(traj.x, ref)
    rhs = numpy_rhs(t, zr, asymmetric)

    def solve(rtol):
        return scipy.integrate.solve_ivp(
            rhs, (t[0], t[-1]), np.zeros(4), method="RK45", t_eval=t, rtol=rtol, atol=rtol * 1e-3
        ).y

    ivp = matched(solve, ref, err_so)
    report(label, method, t_so, first, err_so, ivp, t[-1] - t[0], "solve_ivp RK45")


def main(argv=None) -> int:
    """Run the three cases."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10 s of road instead of 60 s")
    args = ap.parse_args(argv)
    duration = 10.0 if args.quick else 60.0
    t = np.arange(0.0, duration + 5e-4, 1e-3)
    zr = road(t)
    print(f"quarter car, {duration:g} s of road sampled at 1 kHz ({t.size} samples)")
    lin = quarter_car(ms=MS, mu=MU, ks=KS, kt=KT, damper=dampers.Linear(c=CS))
    A = np.array(
        [
            [0, 1, 0, 0],
            [-KS / MS, -CS / MS, KS / MS, CS / MS],
            [0, 0, 0, 1],
            [KS / MU, CS / MU, -(KS + KT) / MU, -CS / MU],
        ]
    )
    B = np.array([[0.0], [0.0], [0.0], [KT / MU]])
    _, _, ref_lin = scipy.signal.lsim((A, B, np.eye(4), np.zeros((4, 1))), zr, t)
    case("linear damper (exact FOH)", lin, "exact", t, zr, ref_lin.T, False, 20)
    case("linear damper (RK4)", lin, "rk4", t, zr, ref_lin.T, False, 20)
    asym = quarter_car(ms=MS, mu=MU, ks=KS, kt=KT, damper=dampers.Asymmetric(CB, CR))
    ref = scipy.integrate.solve_ivp(
        numpy_rhs(t, zr, True),
        (t[0], t[-1]),
        np.zeros(4),
        method="DOP853",
        t_eval=t,
        rtol=1e-12,
        atol=1e-15,
        max_step=1e-3,
    )
    case("asymmetric damper (RK4)", asym, "rk4", t, zr, ref.y, True, 20)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

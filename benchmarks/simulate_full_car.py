"""Full car with asymmetric dampers, 60 s of road at 1 kHz: suspopt against solve_ivp.

The model: 7DOF, rigid rear axle, 14 states, an asymmetric damper at each corner, a
sampled road under each wheel.

The plain alternative is scipy ``solve_ivp`` (LSODA) with a numpy right-hand side written
the obvious way from eq. 2.10-2.30 (z = P q, forces on the eight points, M q'' = Pᵀ f),
the four road signals linearly interpolated between their samples (``numpy.interp``, the
same input convention as suspopt). Two random tracks (left and right), the rear wheels
on the front wheels' track delayed by wheelbase / speed at 20 m/s. Accuracy is measured
against DOP853 at rtol 1e-12, and LSODA is timed at the loosest tolerance at least as
accurate as suspopt (or its tightest). suspopt's first call, which compiles its C loop
unless the cache has it, is shown apart.

Run: ``.venv/bin/python benchmarks/simulate_full_car.py`` (``--quick`` for 10 s).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import scipy.integrate

import suspopt as so
from suspopt.models import dampers, full_car, presets

sys.path.insert(0, str(Path(__file__).parent))
from _common import matched, rel_error, report, timed  # noqa: E402

CAR = dict(presets.MIDSIZE_CAR)
CB, CR = 1200.0, 3000.0  # bump and rebound damping [N s/m]
SPEED = 20.0  # m/s


def track(t: np.ndarray, seed: int) -> np.ndarray:
    """Band-limited random road under one wheel, 0.5-25 Hz at 20 m/s (a few mm RMS)."""
    rng = np.random.default_rng(seed)
    f = np.geomspace(0.5, 25.0, 80)
    amp = 0.004 / f * np.sqrt(np.gradient(f))
    ph = rng.uniform(0, 2 * np.pi, f.size)
    return np.sin(2 * np.pi * f[:, None] * t + ph[:, None]).T @ amp


def seed_matrices():
    """P (eq. 2.15) and the diagonal of M (eq. 2.19), q = [z, z5, z6, z'', α, β, β']."""
    a, b, d1, d2, E = (CAR[k] for k in ("a", "b", "d1", "d2", "E"))
    P = np.array(
        [
            [1, 0, 0, 0, -a, d1, 0],
            [1, 0, 0, 0, -a, -d1, 0],
            [1, 0, 0, 0, b, d2, 0],
            [1, 0, 0, 0, b, -d2, 0],
            [0, 1, 0, 0, 0, 0, 0],
            [0, 0, 1, 0, 0, 0, 0],
            [0, 0, 0, 1, 0, 0, E / 2],
            [0, 0, 0, 1, 0, 0, -E / 2],
        ],
        dtype=float,
    )
    M = np.array([CAR[k] for k in ("m", "m1", "m1", "m2", "J_alpha", "J_beta", "J_beta2")])
    return P, M


def numpy_rhs(tg: np.ndarray, roads: np.ndarray):
    """Eq. 2.10-2.30 written the obvious way, with bilinear dampers."""
    P, M = seed_matrices()
    ks = np.array([CAR["k1"], CAR["k1"], CAR["k2"], CAR["k2"]])
    kt = np.array([CAR["k01"], CAR["k01"], CAR["k02"], CAR["k02"]])

    def rhs(t, y):
        q, qd = y[:7], y[7:]
        z, zd = P @ q, P @ qd
        zr = np.array([np.interp(t, tg, r) for r in roads])
        defl, vel = z[:4] - z[4:], zd[:4] - zd[4:]
        fd = -np.where(vel > 0, CR, CB) * vel
        f_body = -ks * defl + fd
        f_wheel = -f_body + kt * (zr - z[4:])
        qdd = (P.T @ np.concatenate([f_body, f_wheel])) / M
        return np.concatenate([qd, qdd])

    return rhs


# suspopt's states are (position, velocity) pairs in the order z, α, β, z5, z6, z'', β';
# the seed's q is [z, z5, z6, z'', α, β, β']
_POS = [0, 6, 8, 10, 2, 4, 12]
TO_SEED = _POS + [i + 1 for i in _POS]


def main(argv=None) -> int:
    """Run the benchmark."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10 s of road instead of 60 s")
    args = ap.parse_args(argv)
    duration = 10.0 if args.quick else 60.0
    t = np.arange(0.0, duration + 5e-4, 1e-3)
    delay = (CAR["a"] + CAR["b"]) / SPEED
    left, right = track(t, 1), track(t, 2)
    roads = np.vstack([left, right, track(t - delay, 1), track(t - delay, 2)])
    w = {f"zr[{c}]": r for c, r in zip(("FL", "FR", "RL", "RR"), roads, strict=True)}
    car = full_car(**CAR, dampers=dampers.Asymmetric(c_bump=CB, c_rebound=CR))
    print(
        f"full car, {car.nx} states, asymmetric dampers, {duration:g} s of road at 1 kHz "
        f"per wheel ({t.size} samples)"
    )
    rhs = numpy_rhs(t, roads)
    ref = scipy.integrate.solve_ivp(
        rhs,
        (t[0], t[-1]),
        np.zeros(14),
        method="DOP853",
        t_eval=t,
        rtol=1e-12,
        atol=1e-15,
        max_step=1e-3,
    ).y
    for substeps in (1, 2):
        t0 = time.perf_counter()
        so.simulate(car, t, w=w, substeps=substeps)
        first = time.perf_counter() - t0
        t_so, traj = timed(lambda s=substeps: so.simulate(car, t, w=w, substeps=s), 20)
        err_so = rel_error(traj.x[TO_SEED], ref)

        def solve(rtol):
            return scipy.integrate.solve_ivp(
                rhs,
                (t[0], t[-1]),
                np.zeros(14),
                method="LSODA",
                t_eval=t,
                rtol=rtol,
                atol=rtol * 1e-3,
            ).y

        ivp = matched(solve, ref, err_so)
        report(
            f"asymmetric (RK4 x{substeps})",
            "rk4",
            t_so,
            first,
            err_so,
            ivp,
            duration,
            "solve_ivp LSODA",
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

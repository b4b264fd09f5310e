"""Shared pieces of the benchmark scripts: timing, accuracy, matched-tolerance search."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np

RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)


def timed(fn: Callable, repeats: int):
    """Median wall time of ``repeats`` calls, and the last result."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def rel_error(x: np.ndarray, ref: np.ndarray) -> float:
    """Worst state error over the run, relative to each state's peak (rows: states)."""
    peak = np.max(np.abs(ref), axis=1)
    return float(np.max(np.max(np.abs(x - ref), axis=1) / np.where(peak > 0, peak, 1.0)))


def matched(solve: Callable[[float], np.ndarray], ref: np.ndarray, target: float):
    """Time ``solve(rtol)`` from loose to tight until its error is at most ``target``.

    Returns (rtol, seconds, error) of the first tolerance that is at least as accurate,
    or of the tightest one tried if none is.
    """
    chosen = None
    for rtol in RTOLS:
        seconds, x = timed(lambda rtol=rtol: solve(rtol), 1)
        chosen = (rtol, seconds, rel_error(x, ref))
        if chosen[2] <= target:
            break
    return chosen


def report(
    label: str,
    method: str,
    t_so: float,
    first: float,
    err_so: float,
    ivp: tuple[float, float, float],
    duration_s: float,
    ivp_name: str,
) -> None:
    """Print one row: suspopt's time and error, the alternative's, their ratio."""
    rtol, t_ivp, err_ivp = ivp
    print(
        f"{label:<28} {method:<6} {t_so * 1e3:9.2f} ms (first {first * 1e3:7.1f} ms) "
        f"err {err_so:8.1e} | {ivp_name} rtol {rtol:6.0e} {t_ivp:8.3f} s err {err_ivp:8.1e} | "
        f"{t_ivp / t_so:8.0f}x faster, {duration_s / t_so:8.0f}x real time"
    )

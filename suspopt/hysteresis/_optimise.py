"""The two stages every identification here runs: differential evolution, then Gauss-Newton.

``global_search`` is scipy's differential evolution (the seed's genetic-algorithm stage,
a well-kept implementation) evaluated a population at a time; ``refine`` is scipy's
bounded trust-region least squares with an exact Jacobian supplied by the caller.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np
import scipy.optimize

#: Cost of a candidate whose simulation did not stay finite.
BAD_COST = 1e6


def global_search(
    cost: Callable[[np.ndarray], np.ndarray],
    lo: np.ndarray,
    hi: np.ndarray,
    *,
    seed: int | None,
    popsize: int,
    maxiter: int,
) -> scipy.optimize.OptimizeResult:
    """Minimise ``cost(population)`` (rows: candidates) over the box [lo, hi]."""

    def vectorised(x: np.ndarray) -> np.ndarray:
        pop = np.atleast_2d(np.asarray(x, dtype=float).T)
        out = np.asarray(cost(pop), dtype=float)
        return np.where(np.isfinite(out), out, BAD_COST)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return scipy.optimize.differential_evolution(
            vectorised,
            list(zip(lo, hi, strict=True)),
            popsize=int(popsize),
            maxiter=int(maxiter),
            tol=1e-8,
            atol=1e-12,
            mutation=(0.5, 1.0),
            recombination=0.9,
            seed=seed,
            polish=False,
            vectorized=True,
            updating="deferred",
            init="sobol",
        )


def refine(
    residual_jacobian: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    x0: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    *,
    max_nfev: int = 200,
) -> tuple[scipy.optimize.OptimizeResult, np.ndarray, np.ndarray]:
    """Bounded least squares on ``residual_jacobian(x) -> (r, J)``; returns (res, r, J).

    Residuals and Jacobians come from one simulation, cached for the pair of calls
    scipy makes at each point; non-finite or absurd entries (a diverging trial step,
    |r| > 1e6 for residuals normalised to O(1)) become a large residual with a zero
    Jacobian row, so the trust region shrinks instead of failing.
    """
    cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def evaluate(x: np.ndarray):
        key = np.asarray(x, dtype=float).tobytes()
        if key not in cache:
            cache.clear()
            r, J = residual_jacobian(np.asarray(x, dtype=float))
            with np.errstate(invalid="ignore"):
                bad = ~np.isfinite(r) | (np.abs(r) > 1e6)  # residuals are normalised: O(1)
            if bad.any() or not np.all(np.isfinite(J)):
                r = np.where(bad, 1e3, r)
                J = np.where(bad[:, None] | ~np.isfinite(J), 0.0, J)
            cache[key] = (r, J)
        return cache[key]

    x0 = np.clip(np.asarray(x0, dtype=float), lb, ub)
    res = scipy.optimize.least_squares(
        lambda x: evaluate(x)[0],
        x0,
        jac=lambda x: evaluate(x)[1],
        bounds=(lb, ub),
        method="trf",
        x_scale="jac",
        ftol=1e-12,
        xtol=1e-12,
        gtol=1e-12,
        max_nfev=max_nfev,
    )
    r, J = evaluate(res.x)
    return res, r, J

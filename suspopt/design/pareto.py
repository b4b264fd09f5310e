"""Pareto fronts of two design quantities by the ε-constraint method, warm-started.

The front between, say, ride comfort f1 (``body_acc_w``) and road holding f2
(``tyre_force/static``) is traced by minimising f1 subject to f2 <= ε for ε stepping from
f2 at the f1-optimal design (one end of the front) down to the least achievable f2 (the
other end), each solve starting from the previous optimum (under IPOPT with its
multipliers too: a warm start). The multiplier λ of the ε constraint is the local trade-off:
d f1 / d f2 = -λ along the front (Miettinen, Nonlinear Multiobjective Optimization, 1999,
§3.2).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .._validation import real_scalar
from ..errors import SolverError
from ..models.core import Model
from ._analysis import Road
from .config import DesignConfig
from .problem import DesignProblem
from .results import DesignResult, frozen_map

__all__ = ["ParetoFront", "pareto"]


@dataclass(frozen=True)
class ParetoFront:
    """A two-objective Pareto front.

    Attributes
    ----------
    objectives : (str, str)
        The two quantities (f1 minimised, f2 bounded by ε).
    units : (str, str)
        Their SI units.
    values : ndarray
        Shape (n_points, 2): f1 and f2 at each front point, f2 decreasing.
    params : dict
        Decision parameter name -> ndarray (n_points,) [SI units].
    slope : ndarray
        d f1 / d f2 along the front at each point (= -λ of the ε constraint; 0 at the
        f1-optimal end, NaN at the f2-optimal end where it tends to -inf), shape
        (n_points,) [unit of f1 per unit of f2].
    iterations : ndarray of int
        Solver iterations of each point (the two ends: of their best start).
    warm : ndarray of bool
        Whether each point was solved warm-started from its neighbour.
    points : tuple of DesignResult
        The full result of each point.
    solve_time_s : float
        Wall time of all solves [s].
    """

    objectives: tuple[str, str]
    units: tuple[str, str]
    values: np.ndarray
    params: Mapping[str, np.ndarray]
    slope: np.ndarray
    iterations: np.ndarray
    warm: np.ndarray
    points: tuple[DesignResult, ...]
    solve_time_s: float

    def __len__(self) -> int:
        return self.values.shape[0]

    def __repr__(self) -> str:
        (n1, n2), (u1, u2) = self.objectives, self.units
        return (
            f"ParetoFront({n1} [{u1}] vs {n2} [{u2}], {len(self)} points, "
            f"over {list(self.params)!r})"
        )

    def _repr_html_(self) -> str:
        """The notebook view: every point's objectives, slope, parameters with units."""
        from .. import _html as h

        (n1, n2), (u1, u2) = self.objectives, self.units
        punit = self.points[0].units if self.points else {}
        pnames = list(self.params)
        head = [
            "point",
            f"{n1} [{u1}]",
            f"{n2} [{u2}]",
            f"slope d{n1}/d{n2} [{u1}/{u2}]" if u1 != u2 else f"slope d{n1}/d{n2} [-]",
            *(n + (f" [{punit[n]}]" if punit.get(n) else "") for n in pnames),
            "iterations",
            "warm start",
        ]
        rows = [
            [
                i + 1,
                float(self.values[i, 0]),
                float(self.values[i, 1]),
                float(self.slope[i]),
                *(float(self.params[n][i]) for n in pnames),
                int(self.iterations[i]),
                bool(self.warm[i]),
            ]
            for i in range(len(self))
        ]
        return h.document(
            f"ParetoFront: {n1} vs {n2}",
            h.line(
                f"{len(self)} points, {n1} minimised subject to {n2} <= ε; solved in "
                f"{h.cell(self.solve_time_s, 3)} s"
            ),
            h.table(head, rows),
        )

    def plot(self, ax=None, *, annotate: str | None = None, **line_kwargs):
        """The front, f1 against f2 (:func:`~suspopt.plotting.plot_pareto`).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw; a new figure is made when None.
        annotate : str, optional
            A decision parameter whose value is written beside each point.
        **line_kwargs
            Passed to :func:`suspopt.plotting.plot_pareto` (``label``, ``color``...).

        Returns
        -------
        matplotlib.axes.Axes
            The line's data are ``values[:, 0]`` and ``values[:, 1]``.
        """
        from ..plotting import plot_pareto

        return plot_pareto(self, ax=ax, annotate=annotate, **line_kwargs)

    def rows(self) -> list[dict]:
        """One dict per point: objectives, slope, parameters, every quantity, iterations."""
        out = []
        for i, pt in enumerate(self.points):
            row = {
                self.objectives[0]: float(self.values[i, 0]),
                self.objectives[1]: float(self.values[i, 1]),
                "slope": float(self.slope[i]),
            }
            row.update({k: float(v[i]) for k, v in self.params.items()})
            row.update({k: v for k, v in pt.quantities.items() if k not in row})
            row["iterations"] = int(self.iterations[i])
            row["warm"] = bool(self.warm[i])
            out.append(row)
        return out


def pareto(
    model: Model,
    over: Mapping[str, tuple[float, float]],
    objectives: tuple[str, str] = ("body_acc_w", "tyre_force/static"),
    subject_to: Mapping[str, object] | None = None,
    road: Road | tuple | None = None,
    *,
    n_points: int = 11,
    weighting: Mapping[str, str] | None = None,
    config: DesignConfig | None = None,
    report: Sequence[str] = (),
    progress=None,
) -> ParetoFront:
    """The Pareto front of two quantities by ε-constraint sweeps, warm-started.

    Parameters
    ----------
    model : Model
        A linear vehicle (see :func:`suspopt.design.optimize`).
    over : dict
        Decision parameters: name -> (lower, upper) [SI units].
    objectives : (str, str)
        Quantities f1 (minimised) and f2 (bounded): e.g. ``("body_acc_w",
        "tyre_force/static")`` (comfort vs road holding) or ``("body_acc_w",
        "susp_defl")`` (comfort vs working space).
    subject_to : dict, optional
        Constraints that hold on the whole front (as in ``optimize``).
    road : Road or (str, float), optional
        Road class and speed [m/s] (default class C at 20 m/s).
    n_points : int
        Points on the front, >= 2, both ends included (default 11), at equal steps of f2.
    weighting : dict, optional
        ISO 2631-1 weightings for ``<output>_w``.
    config : DesignConfig, optional
        Starts (used for the two ends), transcription, derivatives, solver options.
    report : sequence of str
        More quantities to evaluate at every point.
    progress : callable or tqdm-like, optional
        Called as ``progress(1)`` (or ``progress.update(1)``, e.g. a ``tqdm`` bar) as
        each point of the front is solved (``n_points`` in all). Default: none.

    Returns
    -------
    ParetoFront

    Raises
    ------
    SolverError
        An end of the front or a front point could not be solved (the message gives ε).

    Examples
    --------
    >>> from suspopt.models import quarter_car, dampers
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    >>> front = pareto(car, {"cs": (100.0, 1e4)}, n_points=5,
    ...                config=DesignConfig(n_starts=1))
    >>> bool(front.params["cs"][0] < front.params["cs"][-1])
    True
    """
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) or n_points < 2:
        raise ValueError(f"pareto: n_points must be an integer >= 2; got {n_points!r}.")
    if not (isinstance(objectives, (tuple, list)) and len(objectives) == 2):
        raise ValueError(f"pareto: objectives must be two quantity names; got {objectives!r}.")
    f1, f2 = objectives
    if f1 == f2:
        raise ValueError(f"pareto: the two objectives must differ; got {f1!r} twice.")
    prob = DesignProblem(
        model,
        over,
        f1,
        subject_to,
        road,
        weighting=weighting,
        config=config,
        report=(f2, *report),
    )
    if f2 not in prob.quantities:
        raise ValueError(
            f"pareto: objective {f2!r} names several quantities in this model (one per "
            "corner); name one, e.g. with its corner in brackets."
        )
    t0 = time.perf_counter()
    i2 = prob.quantities.index(f2)
    w1 = prob._w_obj
    w2 = np.zeros_like(w1)
    w2[i2] = 1.0
    base = list(prob.constraints)

    def best_of_starts(w):
        runs = [prob._solve_once(s, w, base) for s in prob.starts()]
        good = [r for r in runs if r["success"] and prob._violation(r["x"], base) <= 1e-6]
        if not good:
            prob._raise_failure(runs)
        return min(good, key=lambda r: r["f"]), runs

    tick = getattr(progress, "update", progress) or (lambda n: None)
    end_a, runs_a = best_of_starts(w1)  # f1-optimal end
    tick(1)
    end_b, runs_b = best_of_starts(w2)  # f2-optimal end
    q2_a = float(np.asarray(prob._q(end_a["x"])).ravel()[i2])
    q2_b = float(np.asarray(prob._q(end_b["x"])).ravel()[i2])
    real_scalar("pareto", f2, q2_a)
    fref = end_a["fref"]
    eps = np.linspace(q2_a, q2_b, n_points)
    results = [prob._result(end_a, runs_a, 0.0)]
    iters, warm_flags = [end_a["iterations"]], [False]
    prev = end_a
    for e in eps[1:-1]:
        cons = [*base, (f2, "<=", float(e))]
        r = prob._solve_once(
            prev["x"], w1, cons, warm=(prev["lam_x_raw"], prev["lam_g_raw"]), fref=fref
        )
        warm = True
        if not (r["success"] and prob._violation(r["x"], cons) <= 1e-6):
            warm = False
            tries = [prob._solve_once(s, w1, cons, fref=fref) for s in prob.starts()]
            ok = [t for t in tries if t["success"] and prob._violation(t["x"], cons) <= 1e-6]
            if not ok:
                raise SolverError(
                    f"pareto: the front point {f2} <= {e:g} [{prob.units[f2]}] failed from "
                    "its neighbour and from every start.",
                    status=", ".join(sorted({t["status"] for t in tries})),
                )
            r = min(ok, key=lambda t: t["f"])
        results.append(prob._result(r, [r], 0.0, cons))
        iters.append(r["iterations"])
        warm_flags.append(warm)
        prev = r
        tick(1)
    # the f2-optimal end, reported with f1 minimised at that f2 (it may be weakly dominated)
    cons = [*base, (f2, "<=", float(q2_b) * (1 + 1e-9) if q2_b > 0 else float(q2_b))]
    r = prob._solve_once(end_b["x"], w1, cons, fref=fref)
    if not (r["success"] and prob._violation(r["x"], cons) <= 1e-6):
        r = end_b
    results.append(prob._result(r, runs_b, 0.0, cons))
    iters.append(r["iterations"])
    warm_flags.append(False)
    tick(1)
    values = np.array([[pt.quantities[f1], pt.quantities[f2]] for pt in results])
    slope = np.zeros(len(results))
    slope[-1] = np.nan  # the f2-optimal end: f2 cannot decrease further (slope -> -inf)
    for i, pt in enumerate(results[1:-1], start=1):
        lam = [c.multiplier for c in pt.constraints if c.name == f2 and c.op == "<="]
        slope[i] = -lam[-1] if lam else 0.0
    params = {k: np.array([pt.params[k] for pt in results]) for k in prob.names}
    return ParetoFront(
        objectives=(f1, f2),
        units=(prob.units[f1], prob.units[f2]),
        values=values,
        params=frozen_map(params),
        slope=slope,
        iterations=np.array(iters),
        warm=np.array(warm_flags),
        points=tuple(results),
        solve_time_s=time.perf_counter() - t0,
    )

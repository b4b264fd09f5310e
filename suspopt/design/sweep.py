"""Many designs at once: grids and scatter through any concurrent.futures Executor.

:func:`sweep` evaluates a function of a parameter set, or an :class:`Evaluation` (the
random-road quantities of a model, compiled once), over a grid or a list of designs. The
designs go to the executor in chunks: a local process pool by default, any
``concurrent.futures.Executor`` otherwise — a Dask cluster's
``distributed.Client(...).get_executor()`` takes the same call to many machines
(``pip install suspopt[dask]``). Inside one worker an Evaluation runs its chunk as one
CasADi ``map`` call. Results come back in the order of the designs, as a
:class:`SweepResult` table.
"""

from __future__ import annotations

import csv
import itertools
import math
import os
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._validation import real_scalar
from ..errors import SolverError
from ..models.core import Model
from ._analysis import Road, linear_matrices
from .config import DesignConfig
from .problem import DesignProblem
from .results import frozen_map

__all__ = ["Evaluation", "SweepResult", "grid_designs", "scatter", "sweep"]


class Evaluation:
    """The random-road quantities of a model as one compiled, picklable function.

    Parameters
    ----------
    model : Model
        A linear vehicle; parameters a design does not set keep the model's values.
    quantities : sequence of str
        Quantities as in :func:`suspopt.design.optimize` (``"body_acc_w"``,
        ``"susp_defl"`` for every corner, ``"tyre_force/static"``, ``"road_damage"``...).
    road : Road or (str, float), optional
        Road class and speed [m/s] (default class C at 20 m/s).
    weighting : dict, optional
        ISO 2631-1 weightings for ``<output>_w``.
    config : DesignConfig, optional
        Transcription (``method``, ``n_freq``).

    Examples
    --------
    >>> from suspopt.models import quarter_car, dampers
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    >>> ev = Evaluation(car, ["body_acc_w", "susp_defl"])
    >>> table = ev.batch([{"cs": 1000.0}, {"cs": 2000.0}])
    >>> table["body_acc_w"].round(3).tolist()
    [1.138, 1.507]
    """

    def __init__(
        self,
        model: Model,
        quantities: Sequence[str],
        road: Road | tuple | None = None,
        *,
        weighting: Mapping[str, str] | None = None,
        config: DesignConfig | None = None,
    ) -> None:
        if isinstance(quantities, str) or not quantities:
            raise ValueError(
                "Evaluation: quantities must be a non-empty list of quantity names; got "
                f"{quantities!r}."
            )
        prob = DesignProblem(
            model,
            {},
            quantities[0],
            None,
            road,
            weighting=weighting,
            config=config,
            report=tuple(quantities[1:]),
            _evaluation_only=True,
        )
        self.quantities = prob.quantities
        self.param_names = model.param_names
        self._info = {k: (v.unit, v.rule(), v.lower, v.strict) for k, v in model.param_info.items()}
        self._defaults = model.param_values()
        self._fn = prob._q_of_p
        self._A = linear_matrices(model)
        self._nx = model.nx
        self.road = prob.road
        self.method = prob.method

    def _column(self, design: Mapping[str, float]) -> np.ndarray:
        p = self._defaults.copy()
        for k, v in design.items():
            if k not in self._info:
                raise ValueError(
                    f"Evaluation: unknown parameter {k!r}; available: "
                    f"{', '.join(self.param_names)}."
                )
            unit, rule, lower, strict = self._info[k]
            x = real_scalar("Evaluation", k, v, unit=unit, rule=rule)
            if not (x > lower if strict else x >= lower):
                raise ValueError(f"Evaluation: {k} must be {rule}; got {x!r}.")
            p[self.param_names.index(k)] = x
        return p

    def batch(self, designs: Sequence[Mapping[str, float]]) -> dict[str, np.ndarray]:
        """Evaluate many designs in one CasADi ``map`` call.

        Parameters
        ----------
        designs : sequence of dict
            Parameter values by name [SI units], one dict per design.

        Returns
        -------
        dict
            Quantity name -> ndarray (n_designs,) [SI units]; NaN where the vehicle is not
            stable (no stationary RMS).
        """
        if not designs:
            return {q: np.zeros(0) for q in self.quantities}
        P = np.column_stack([self._column(d) for d in designs])
        n = P.shape[1]
        out = np.asarray(self._fn.map(n)(P), dtype=float).reshape(len(self.quantities), -1)
        A = np.asarray(self._A.map(n)(P)[0], dtype=float).reshape(self._nx, n, self._nx)
        unstable = np.linalg.eigvals(A.transpose(1, 0, 2)).real.max(axis=1) >= 0
        out[:, unstable] = np.nan  # no stationary RMS: never a finite wrong number
        return {q: out[i] for i, q in enumerate(self.quantities)}

    def __call__(self, design: Mapping[str, float]) -> dict[str, float]:
        """Evaluate one design (a dict of parameter values [SI units])."""
        return {k: float(v[0]) for k, v in self.batch([design]).items()}


@dataclass(frozen=True)
class SweepResult:
    """A table of designs and their results, one row per design.

    Attributes
    ----------
    columns : tuple of str
        Column names: the design parameters, then the results, then ``error``.
    data : dict
        Column name -> ndarray (n_rows,) (float; ``error`` is an object array of str, empty
        where the design succeeded).
    """

    columns: tuple[str, ...]
    data: Mapping[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.data[self.columns[0]]) if self.columns else 0

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.data:
            raise KeyError(f"SweepResult: no column {name!r}; columns: {', '.join(self.columns)}.")
        return self.data[name]

    def rows(self) -> list[dict]:
        """One dict per row."""
        return [{c: self.data[c][i] for c in self.columns} for i in range(len(self))]

    def to_csv(self, path: str | Path) -> Path:
        """Write the table as CSV (header = column names, SI units).

        Parameters
        ----------
        path : str or Path
            The file to write (overwritten if it exists).

        Returns
        -------
        Path
            ``path``.
        """
        path = Path(path)
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(self.columns)
            for i in range(len(self)):
                w.writerow([_cell(self.data[c][i]) for c in self.columns])
        return path


def _cell(v):
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return v


def grid_designs(axes: Mapping[str, Sequence[float]]) -> list[dict[str, float]]:
    """The full-factorial designs of a grid, the last parameter varying fastest.

    Parameters
    ----------
    axes : dict
        Parameter name -> values [SI units].

    Returns
    -------
    list of dict

    Examples
    --------
    >>> grid_designs({"ks": [1e4, 2e4], "cs": [1e3, 2e3]})[1]
    {'ks': 10000.0, 'cs': 2000.0}
    """
    names = list(axes)
    values = [[float(v) for v in np.atleast_1d(axes[n])] for n in names]
    if any(len(v) == 0 for v in values):
        raise ValueError("grid_designs: every axis needs at least one value.")
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*values)]


def scatter(
    nominal: Mapping[str, float], rel_sd: Mapping[str, float], n: int, *, seed: int = 0
) -> list[dict[str, float]]:
    """Monte-Carlo designs: Gaussian scatter of parameters about their nominal values.

    Parameters
    ----------
    nominal : dict
        Nominal values by name [SI units].
    rel_sd : dict
        Relative standard deviation of each scattered parameter (0.05 = 5 %), >= 0.
    n : int
        Number of designs, >= 1.
    seed : int
        Random seed (reproducible).

    Returns
    -------
    list of dict
        ``n`` designs; parameters without ``rel_sd`` stay nominal.

    Examples
    --------
    >>> d = scatter({"ks": 16e3, "cs": 1500.0}, {"cs": 0.1}, 3, seed=1)
    >>> len(d), d[0]["ks"]
    (3, 16000.0)
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"scatter: n must be an integer >= 1; got {n!r}.")
    unknown = [k for k in rel_sd if k not in nominal]
    if unknown:
        raise ValueError(f"scatter: rel_sd names parameters not in nominal: {unknown}.")
    rng = np.random.default_rng(seed)
    out = []
    z = {k: rng.standard_normal(n) for k in rel_sd}
    for i in range(n):
        d = {k: float(v) for k, v in nominal.items()}
        for k, s in rel_sd.items():
            if not (math.isfinite(s) and s >= 0):
                raise ValueError(f"scatter: rel_sd[{k!r}] must be finite and >= 0; got {s!r}.")
            d[k] = d[k] * (1.0 + s * z[k][i])
        out.append(d)
    return out


def _run_chunk(fn, designs):
    """Worker: evaluate a chunk; a design that raises ValueError/SolverError gets its message."""
    if isinstance(fn, Evaluation):
        try:
            table = fn.batch(designs)
            return [({k: float(v[i]) for k, v in table.items()}, "") for i in range(len(designs))]
        except ValueError:
            pass  # fall back to one by one, so only the bad designs carry the error
    out = []
    for d in designs:
        try:
            r = fn(d)
            if not isinstance(r, Mapping):
                raise TypeError(
                    f"sweep: the function must return a dict of numbers; got {type(r).__name__}."
                )
            out.append(({k: float(v) for k, v in r.items()}, ""))
        except (ValueError, SolverError) as exc:
            out.append(({}, f"{type(exc).__name__}: {exc}"))
    return out


def sweep(
    fn_or_spec: Callable[[Mapping[str, float]], Mapping[str, float]] | Evaluation,
    grid: Mapping[str, Sequence[float]] | Sequence[Mapping[str, float]],
    executor: Executor | None = None,
    *,
    chunksize: int | None = None,
    progress: bool = True,
) -> SweepResult:
    """Evaluate many designs through a concurrent.futures Executor, with a progress bar.

    Parameters
    ----------
    fn_or_spec : callable or Evaluation
        ``fn(design: dict) -> dict`` of numbers (picklable for a process pool: a
        module-level function), or an :class:`Evaluation` (run per chunk by CasADi map).
        A design for which it raises ``ValueError`` or ``SolverError`` gets NaN results
        and the message in the ``error`` column; other exceptions propagate.
    grid : dict or sequence of dict
        A full-factorial grid (parameter -> values) or a list of designs (e.g.
        :func:`scatter`).
    executor : concurrent.futures.Executor, optional
        Where to run (default: a local ``ProcessPoolExecutor`` with one worker per core,
        shut down afterwards); e.g. ``distributed.Client(cluster).get_executor()``.
    chunksize : int, optional
        Designs per task, >= 1 (default: about four tasks per worker).
    progress : bool
        Show a tqdm progress bar on stderr (default True).

    Returns
    -------
    SweepResult
        One row per design, in order: its parameters, its results, ``error``.

    Examples
    --------
    >>> from concurrent.futures import ThreadPoolExecutor
    >>> from suspopt.models import quarter_car, dampers
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    >>> with ThreadPoolExecutor(2) as ex:
    ...     res = sweep(Evaluation(car, ["body_acc_w"]), {"cs": [1000.0, 2000.0]}, ex,
    ...                 progress=False)
    >>> res["body_acc_w"].round(3).tolist()
    [1.138, 1.507]
    """
    if isinstance(grid, Mapping):
        designs = grid_designs(grid)
    else:
        designs = [dict(d) for d in grid]
    if not designs:
        raise ValueError("sweep: the grid has no designs.")
    if not (callable(fn_or_spec) or isinstance(fn_or_spec, Evaluation)):
        raise TypeError(f"sweep: fn_or_spec must be callable or an Evaluation; got {fn_or_spec!r}.")
    own = executor is None
    if own:
        executor = ProcessPoolExecutor(max_workers=os.cpu_count() or 1)
    elif not isinstance(executor, Executor):
        raise TypeError(
            f"sweep: executor must be a concurrent.futures.Executor; got {type(executor).__name__}."
        )
    workers = getattr(executor, "_max_workers", None) or os.cpu_count() or 1
    if chunksize is None:
        chunksize = max(1, math.ceil(len(designs) / (4 * workers)))
    elif isinstance(chunksize, bool) or not isinstance(chunksize, int) or chunksize < 1:
        raise ValueError(f"sweep: chunksize must be an integer >= 1; got {chunksize!r}.")
    chunks = [designs[i : i + chunksize] for i in range(0, len(designs), chunksize)]
    results: list = [None] * len(chunks)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(designs), desc="sweep", unit="design")
    try:
        futures = {executor.submit(_run_chunk, fn_or_spec, c): i for i, c in enumerate(chunks)}
        for fut in as_completed(futures):
            i = futures[fut]
            results[i] = fut.result()
            if bar is not None:
                bar.update(len(chunks[i]))
    finally:
        if bar is not None:
            bar.close()
        if own:
            executor.shutdown()
    flat = [r for chunk in results for r in chunk]
    pnames = list(dict.fromkeys(k for d in designs for k in d))
    rnames = list(dict.fromkeys(k for r, _ in flat for k in r if k not in pnames))
    data = {k: np.array([d.get(k, np.nan) for d in designs], dtype=float) for k in pnames}
    for k in rnames:
        data[k] = np.array([r.get(k, np.nan) for r, _ in flat], dtype=float)
    data["error"] = np.array([e for _, e in flat], dtype=object)
    return SweepResult(tuple(data), frozen_map(data))

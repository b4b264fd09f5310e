"""Grey-box identification of any model's parameters from input-output records.

:func:`identify_model` is the machinery of :func:`identify_bouc_wen` applied to a whole
model: the physical parameters of, say, a mass on a spring with a Bouc-Wen element (the
Bouc-Wen benchmark system) or a quarter car on a rig, fitted to measured responses by
output error. The model's own equations are simulated over each record by a compiled
RK4 loop with the parameters as inputs; a differential-evolution stage over the bounds
finds the basin, and bounded Gauss-Newton (trust-region least squares) with the exact
Jacobian of the simulated output (discrete forward sensitivities) refines it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from .._validation import one_of
from ..errors import SolverError
from ..models.core import Model
from ._optimise import BAD_COST, global_search, refine
from ._record import RecordSimulator

__all__ = ["ModelFit", "identify_model"]

METHODS = ("ga+refine", "ga", "refine")


@dataclass(frozen=True, eq=False)
class ModelFit:
    """Result of :func:`identify_model`.

    Attributes
    ----------
    model : Model
        The model with the fitted parameters as its defaults.
    params : Mapping[str, float]
        Every parameter of the model, the fitted ones updated (SI units).
    fitted : tuple of str
        The fitted parameters.
    stderr : Mapping[str, float]
        Approximate standard errors of the fitted parameters (Gauss-Newton information,
        sigma² (JᵀJ)⁻¹ with sigma² the residual variance), same units.
    covariance : ndarray
        Their covariance, shape (n_fitted, n_fitted).
    nrmse : float
        RMS(y_fit - y) / std(y) over all records [-].
    y_fit : tuple of ndarray
        The fitted output at the measured samples of each record.
    n_simulations : int
        Record simulations of both stages together.
    message : str
        Termination message of the last stage.
    """

    model: Model
    params: Mapping[str, float]
    fitted: tuple[str, ...]
    stderr: Mapping[str, float]
    covariance: np.ndarray
    nrmse: float
    y_fit: tuple[np.ndarray, ...]
    n_simulations: int
    message: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", MappingProxyType(dict(self.params)))
        object.__setattr__(self, "stderr", MappingProxyType(dict(self.stderr)))
        self.covariance.setflags(write=False)


class _Prepared:
    """One record as the simulators need it."""

    def __init__(self, where: str, model: Model, rec: Mapping, i: int) -> None:
        if not isinstance(rec, Mapping) or "t" not in rec or "y" not in rec:
            raise ValueError(
                f"{where}: records[{i}] must be a dict with 't', 'y' and optionally 'w', "
                "'y_index', 'x0'."
            )
        unknown = [k for k in rec if k not in ("t", "w", "y", "y_index", "x0")]
        if unknown:
            raise ValueError(
                f"{where}: records[{i}] has unknown key {', '.join(map(repr, unknown))}; "
                "allowed: t, w, y, y_index, x0."
            )
        t = np.asarray(rec["t"], dtype=float)
        if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise ValueError(
                f"{where}: records[{i}]['t'] must be a finite, strictly increasing 1-D "
                "array of at least 2 times [s]."
            )
        self.H = np.diff(t)
        self.W = np.zeros((t.size, model.nw))
        w = rec.get("w") or {}
        if not isinstance(w, Mapping):
            raise TypeError(f"{where}: records[{i}]['w'] must be a dict by disturbance name.")
        for k, v in w.items():
            if k not in model.disturbance_names:
                raise ValueError(
                    f"{where}: records[{i}]['w'] has unknown disturbance {k!r}; available: "
                    f"{', '.join(model.disturbance_names) or '(none)'}."
                )
            arr = np.asarray(v, dtype=float)
            if arr.shape != t.shape or not np.all(np.isfinite(arr)):
                raise ValueError(
                    f"{where}: records[{i}]['w'][{k!r}] must be finite with one value per "
                    f"time sample ({t.size}); got shape {arr.shape}."
                )
            self.W[:, model.disturbance_names.index(k)] = arr
        idx = rec.get("y_index")
        self.idx = np.arange(t.size) if idx is None else np.asarray(idx, dtype=int)
        if (
            self.idx.ndim != 1
            or self.idx.size == 0
            or self.idx.min() < 0
            or (self.idx.max() >= t.size)
        ):
            raise ValueError(
                f"{where}: records[{i}]['y_index'] must index the samples of t (0..{t.size - 1})."
            )
        self.y = np.asarray(rec["y"], dtype=float)
        if self.y.shape != self.idx.shape or not np.all(np.isfinite(self.y)):
            raise ValueError(
                f"{where}: records[{i}]['y'] must be finite with one value per measured "
                f"sample ({self.idx.size}); got shape {self.y.shape}."
            )
        self.x0 = model.vector("x", rec.get("x0"), where=where)


def identify_model(
    model: Model,
    records: Sequence[Mapping],
    *,
    output: str,
    free: Sequence[str],
    bounds: Mapping[str, tuple[float, float]],
    method: str = "ga+refine",
    global_records: Sequence[Mapping] | None = None,
    guess: Mapping[str, float] | None = None,
    seed: int | None = 0,
    substeps: int = 1,
    global_substeps: int | None = None,
    popsize: int = 10,
    maxiter: int = 60,
) -> ModelFit:
    """Fit parameters of a model to measured outputs by output error (DE + Gauss-Newton).

    Each record is simulated from its initial state with the model's own equations
    (fixed-step RK4, ``substeps`` per sample interval, disturbances linear between
    samples); the residual is the simulated ``output`` minus the measured one at the
    measured samples, scaled by the standard deviation of all measurements.

    Parameters
    ----------
    model : Model
        Any suspopt model (e.g. ``single_dof(..., excitation="force")``).
    records : sequence of dict
        Each ``{"t": t, "w": {name: array}, "y": y, "y_index": idx, "x0": x0}``:
        simulation grid [s] shape (n,), disturbances on it (missing ones zero), the
        measured output [its unit] at the samples ``t[idx]`` (default: every sample;
        leave out a transient or measure at a lower rate), and the initial state
        (default: rest).
    output : str
        The measured output's name (e.g. ``"body_pos"``).
    free : sequence of str
        Parameters to fit.
    bounds : dict of str to (float, float)
        Search box of every free parameter [its unit]; it must respect the parameter's
        admissible range (e.g. n >= 1).
    method : {"ga+refine", "ga", "refine"}
        Stages to run; ``"refine"`` starts from ``guess``.
    global_records : sequence of dict, optional
        Records for the global stage only (e.g. fewer, or on a coarser grid); default
        ``records``.
    guess : dict of str to float, optional
        Starting point of ``"refine"`` (default: the model's current values, clipped).
    seed : int or None
        Seed of the global stage (default 0).
    substeps, global_substeps : int
        RK4 steps per sample interval in the refinement and in the global stage
        (default: ``substeps``), >= 1.
    popsize, maxiter : int
        Differential evolution's population per free parameter and its generations.

    Returns
    -------
    ModelFit
        The fitted model, parameters, standard errors, NRMSE and fitted outputs.

    Raises
    ------
    ValueError
        Unknown names, bounds missing or outside a parameter's admissible range,
        malformed records.
    SolverError
        No candidate within the bounds simulates a finite output.

    Examples
    --------
    >>> import numpy as np
    >>> from suspopt.models import single_dof, dampers
    >>> true = single_dof(m=2.0, k=5e4, damper=dampers.Linear(c=10.0), excitation="force")
    >>> t = np.arange(0.0, 0.5, 1e-3)
    >>> u = 50.0 * np.sin(2 * np.pi * 30.0 * t)
    >>> import suspopt as so
    >>> y = so.simulate(true, t, w={"force": u})["body_pos"]
    >>> fit = identify_model(true, [{"t": t, "w": {"force": u}, "y": y}], output="body_pos",
    ...                      free=["k", "c"], bounds={"k": (1e4, 1e5), "c": (0.0, 50.0)},
    ...                      method="refine", guess={"k": 4e4, "c": 20.0}, substeps=4)
    >>> round(fit.params["k"]), round(fit.params["c"], 3)
    (50000, 10.0)
    """
    where = "identify_model"
    if not isinstance(model, Model):
        raise TypeError(f"{where}: model must be a suspopt Model; got {type(model).__name__}.")
    one_of(where, "method", method, METHODS)
    if output not in model.output_names:
        raise ValueError(
            f"{where}: unknown output {output!r}; available: {', '.join(model.output_names)}."
        )
    free = tuple(free)
    unknown = [k for k in free if k not in model.param_names]
    if not free or unknown:
        raise ValueError(
            f"{where}: free must list parameters of the model; unknown "
            f"{', '.join(map(repr, unknown)) or '(none given)'}; available: "
            f"{', '.join(model.param_names)}."
        )
    if not isinstance(bounds, Mapping):
        raise TypeError(f"{where}: bounds must be a dict name -> (lower, upper).")
    lo, hi = np.empty(len(free)), np.empty(len(free))
    for i, k in enumerate(free):
        if k not in bounds:
            raise ValueError(f"{where}: bounds must give (lower, upper) for {k!r}.")
        a, b = (float(v) for v in bounds[k])
        info = model.param_info[k]
        if not (math.isfinite(a) and math.isfinite(b) and a < b):
            raise ValueError(
                f"{where}: bounds[{k!r}] must be finite with lower < upper [{info.unit}]; "
                f"got ({a!r}, {b!r})."
            )
        if not (info.admits(a) or (not info.strict and a == info.lower)):
            raise ValueError(
                f"{where}: bounds[{k!r}] must lie within the admissible range of {k}, "
                f"{info.rule()}; got ({a!r}, {b!r})."
            )
        lo[i], hi[i] = a, b
    for name, v in (("substeps", substeps), ("popsize", popsize), ("maxiter", maxiter)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{where}: {name} must be an integer >= 1; got {v!r}.")
    g_steps = substeps if global_substeps is None else global_substeps
    if isinstance(g_steps, bool) or not isinstance(g_steps, (int, np.integer)) or g_steps < 1:
        raise ValueError(f"{where}: global_substeps must be an integer >= 1; got {g_steps!r}.")
    recs = [_Prepared(where, model, r, i) for i, r in enumerate(records)]
    if not recs:
        raise ValueError(f"{where}: records must hold at least one record.")
    g_recs = (
        recs
        if global_records is None
        else [_Prepared(where, model, r, i) for i, r in enumerate(global_records)]
    )
    y_all = np.concatenate([r.y for r in recs])
    scale = float(np.std(y_all)) or 1.0
    p_base = model.param_values()
    ifree = [model.param_names.index(k) for k in free]

    def p_of(theta: np.ndarray) -> np.ndarray:
        p = p_base.copy()
        p[ifree] = theta
        return p

    n_sim = 0
    message = ""
    if method in ("ga+refine", "ga"):
        sim_g = RecordSimulator(model, output, (), substeps=int(g_steps))
        g_scale = float(np.std(np.concatenate([r.y for r in g_recs]))) or 1.0

        def cost(pop: np.ndarray) -> np.ndarray:
            nonlocal n_sim
            P = np.stack([p_of(th) for th in pop])
            total = np.zeros(P.shape[0])
            count = 0
            for r in g_recs:
                Y = sim_g.outputs(P, np.tile(r.x0, (P.shape[0], 1)), r.W, r.H)[:, r.idx]
                total += np.sum(((Y - r.y) / g_scale) ** 2, axis=1)
                count += r.idx.size
            n_sim += P.shape[0] * len(g_recs)
            return total / count

        de = global_search(cost, lo, hi, seed=seed, popsize=popsize, maxiter=maxiter)
        if not np.isfinite(de.fun) or de.fun >= BAD_COST:
            raise SolverError(
                f"{where}: no parameter set within the bounds simulates a finite output; "
                "widen or correct the bounds.",
                status=str(de.message),
            )
        theta = np.asarray(de.x, dtype=float)
        message = f"global stage: {de.message}"
    else:
        start = {k: float(p_base[i]) for k, i in zip(free, ifree, strict=True)}
        if guess:
            bad = [k for k in guess if k not in free]
            if bad:
                raise ValueError(
                    f"{where}: guess for unknown or unfitted parameter "
                    f"{', '.join(map(repr, bad))}; fitted here: {', '.join(free)}."
                )
            start.update({k: float(v) for k, v in guess.items()})
        theta = np.clip(np.array([start[k] for k in free]), lo, hi)

    sim = RecordSimulator(model, output, free, substeps=int(substeps))

    def residual_jacobian(th: np.ndarray):
        nonlocal n_sim
        rs, Js = [], []
        for r in recs:
            y, J = sim.sensitivities(p_of(th), r.x0, r.W, r.H)
            rs.append((y[r.idx] - r.y) / scale)
            Js.append(J[r.idx] / scale)
        n_sim += len(recs)
        return np.concatenate(rs), np.vstack(Js)

    if method in ("ga+refine", "refine"):
        res, r, J = refine(residual_jacobian, theta, lo, hi)
        theta = res.x
        message = f"refinement: {res.message}"
    else:
        r, J = residual_jacobian(theta)
    dof = max(1, r.size - len(free))
    # r and J are both divided by scale, which leaves sigma² (JᵀJ)⁻¹ unchanged
    cov = (float(r @ r) / dof) * np.linalg.pinv(J.T @ J)
    stderr = {k: float(math.sqrt(max(cov[i, i], 0.0))) for i, k in enumerate(free)}
    fitted_params = {k: float(v) for k, v in zip(free, theta, strict=True)}
    y_fit, offset = [], 0
    for rec in recs:
        n = rec.idx.size
        y_fit.append(r[offset : offset + n] * scale + rec.y)
        offset += n
    err = r * scale
    return ModelFit(
        model=model.with_params(**fitted_params),
        params={**dict(model.params), **fitted_params},
        fitted=free,
        stderr=stderr,
        covariance=cov,
        nrmse=float(np.sqrt(np.mean(err**2)) / (float(np.std(y_all)) or 1.0)),
        y_fit=tuple(y_fit),
        n_simulations=n_sim,
        message=message,
    )

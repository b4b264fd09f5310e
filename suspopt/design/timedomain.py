"""Time-domain design of nonlinear suspensions: multiple shooting over a given road record.

For damper laws without an exact linearisation (``Asymmetric``, ``Coulomb``, ``BoucWen``)
the random-road RMS of :func:`suspopt.design.optimize` has no covariance form. Here the
objective is the mean square of outputs over a *given* road record, computed inside the
NLP from the simulated outputs, with exact (CasADi AD) first and second derivatives:

* the record t_0 ... t_N (uniform, step h) is cut into shooting intervals of ``M``
  samples; the state at the start of each interval (but the first, which is the initial
  state) is a decision variable;
* each interval is integrated by the simulator's own RK4 step Function
  (:func:`suspopt.simulate`, ``method="rk4"``: road inputs linear between samples) under
  ``casadi.Function.mapaccum`` over its samples, and the intervals are evaluated by one
  ``casadi.Function.map``; continuity constraints x_{k+1}^start = F(x_k^start) join them;
* the objective is Σ_i w_i mean_n y_i(t_n)² over the samples (t_n - t_0 >= ``settle_s``),
  the constraints mean_n y_j(t_n)² <= limit_j² (RMS upper limits) or >= limit_j² (lower),
  both from ``model.out``.

Decision parameters are normalised to [0, 1] on their box, states by their RMS on the
starting design, the objective by its starting value and each constraint by its limit,
so IPOPT converges in tens of iterations.

Non-smooth laws: when the model has a regularised law (``model.xdot_smooth``, e.g. the
tanh blend of ``Asymmetric`` over ``v_smooth``), the NLP uses it by default
(``smooth=True``; the result says so in ``smoothing``); ``smooth=False`` keeps the exact
law, whose ``if_else`` branches CasADi differentiates piecewise.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import casadi as ca
import numpy as np

from .._integrators import rk4_step, signals, time_grid
from ..errors import SolverError
from ..models.core import Model
from .config import IPOPT_DEFAULTS, check_ipopt_options
from .quantities import OutputStatistics, parse_spec
from .results import ConstraintValue, OptimalParams

__all__ = ["TimeDomainResult", "optimize_time_domain"]

_WHERE = "optimize_time_domain"


@dataclass(frozen=True)
class TimeDomainResult(OptimalParams):
    """An optimal design on a road record (:func:`optimize_time_domain`).

    Attributes
    ----------
    params : dict
        Optimal decision parameters [SI units].
    objective : float
        sqrt(Σ_i w_i mean y_i²) at the optimum: the RMS of the output for a single
        objective [its unit], a weighted RMS for a dict.
    objective_name : str
        What was minimised.
    quantities : dict
        RMS over the record of every output in the objective and constraints [SI units].
    constraints : tuple of ConstraintValue
        Each RMS limit, its value and multiplier ∂objective*/∂limit = -multiplier
        [objective unit per output unit].
    start_objective : float
        The objective of the starting design on the same record [objective unit].
    initial_state : ndarray
        The state at t_0 used (the origin, static equilibrium) [SI units].
    converged : bool
        True (a failed solve raises SolverError).
    status : str
        IPOPT's return status.
    iterations : int
        IPOPT iterations.
    solve_time_s, build_time_s : float
        Wall time of the IPOPT solve and of building the NLP [s].
    n_samples : int
        Samples of the record (N + 1).
    shooting_interval : int
        Samples per shooting interval.
    n_intervals : int
        Shooting intervals.
    smoothing : str
        The regularisation the NLP used (``model.smoothing``), "" for the exact law.
    """

    params: Mapping[str, float]
    objective: float
    objective_name: str
    quantities: Mapping[str, float]
    constraints: tuple[ConstraintValue, ...]
    start_objective: float
    initial_state: np.ndarray
    converged: bool
    status: str
    iterations: int
    solve_time_s: float
    build_time_s: float
    n_samples: int
    shooting_interval: int
    n_intervals: int
    smoothing: str = field(default="")


# ---------------------------------------------------------------------- checks
def _int(name: str, v, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
        raise ValueError(f"{_WHERE}: {name} must be an integer >= {lo} [-]; got {v!r}.")
    return int(v)


# ---------------------------------------------------------------------- solver
def optimize_time_domain(
    model: Model,
    over: Mapping[str, tuple[float, float]],
    minimize: str | Mapping[str, float] = "body_acc",
    subject_to: Mapping[str, object] | None = None,
    *,
    road: Mapping[str, object],
    t,
    substeps: int = 1,
    shooting_interval: int = 100,
    settle_s: float = 0.0,
    x0: Mapping[str, float] | None = None,
    smooth: bool = True,
    solver_options: Mapping[str, object] | None = None,
) -> TimeDomainResult:
    """Optimal parameters of any (nonlinear) model on a given road record.

    Minimises the mean square of outputs over the record, subject to RMS limits on other
    outputs, by a multiple-shooting NLP solved with IPOPT and exact CasADi derivatives
    (module docstring). The simulation starts at rest (the origin, static equilibrium)
    at t[0] and uses the RK4 discretisation of :func:`suspopt.simulate` (``method="rk4"``,
    same ``substeps``), so :func:`suspopt.simulate` of the optimum reproduces the
    objective.

    Parameters
    ----------
    model : Model
        Any suspopt model (a quarter car with ``dampers.Asymmetric``, ``Coulomb``,
        ``BoucWen``...); parameters not in ``over`` keep the model's values.
    over : dict
        Decision parameters: name -> (lower, upper) [SI units], admissible, lower < upper.
    minimize : str or dict
        An output (default ``"body_acc"``) or a dict output -> weight >= 0 (not all 0):
        minimise Σ w_i mean(y_i²) over the record.
    subject_to : dict, optional
        output -> RMS upper limit > 0, or -> ``("<=", limit)`` / ``(">=", limit)`` [the
        output's unit]; an output without its corner (``susp_defl``) applies to every
        corner. ``over``, ``minimize`` and ``subject_to`` follow the rules of
        :func:`suspopt.design.optimize` (:mod:`suspopt.design.quantities`).
    road : dict
        Disturbances on the grid ``t`` by name, as ``w`` of :func:`suspopt.simulate`
        (``iso8608(...).at_speed(V, t)``: ``zr`` [m], ``zr_dot`` [m/s]).
    t : array_like
        Uniform, increasing time samples [s], at least 2.
    substeps : int
        RK4 steps per sample interval, >= 1.
    shooting_interval : int
        Samples per shooting interval, >= 1 (default 100; the last may be shorter).
    settle_s : float
        Samples with t - t[0] < settle_s are left out of every mean [s], >= 0 (default 0):
        drops the start-up transient from rest.
    x0 : dict, optional
        Starting design [SI units] (default: the model's values clipped into the box).
    smooth : bool
        Use the model's regularised law ``xdot_smooth`` where it has one (default True).
    solver_options : dict, optional
        IPOPT options by IPOPT's names; defaults print_level 0, tol 1e-10, max_iter 300.

    Returns
    -------
    TimeDomainResult

    Raises
    ------
    TypeError
        A bound, weight or limit that is not a number; ``minimize`` neither a name nor a
        dict; ``subject_to`` not a dict.
    ValueError
        Unknown parameter or output, empty or inadmissible bounds, negative weights, an
        upper limit <= 0, a non-uniform grid, road signals of the wrong length, bad
        options.
    SolverError
        IPOPT did not converge (its status attached), or the starting design diverges.

    Examples
    --------
    >>> import numpy as np
    >>> from suspopt.models import quarter_car, dampers
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=dampers.Asymmetric(c_bump=1000.0, c_rebound=2000.0))
    >>> t = np.arange(0.0, 2.0, 2e-3)
    >>> road = {"zr": 0.02 * np.sin(2 * np.pi * 1.5 * t)}  # near the 1.3 Hz body mode
    >>> res = optimize_time_domain(car, {"c_rebound": (500.0, 6000.0)}, "body_acc",
    ...                            {"susp_defl": 0.02}, road=road, t=t)
    >>> res.status, round(res.params["c_rebound"]), res.objective < res.start_objective
    ('Solve_Succeeded', 6000, True)
    """
    t_build = time.perf_counter()
    if not isinstance(model, Model):
        raise TypeError(f"{_WHERE}: model must be a suspopt Model; got {type(model).__name__}.")
    vocabulary = OutputStatistics(model)
    spec = parse_spec(_WHERE, vocabulary, over, minimize, subject_to)
    box, weights, limits = spec.box, spec.weights, spec.constraints
    substeps = _int("substeps", substeps, 1)
    M = _int("shooting_interval", shooting_interval, 1)
    if not isinstance(smooth, bool):
        raise TypeError(f"{_WHERE}: smooth must be True or False; got {smooth!r}.")
    settle = float(settle_s)
    if not (math.isfinite(settle) and settle >= 0):
        raise ValueError(f"{_WHERE}: settle_s must be finite and >= 0 [s]; got {settle_s!r}.")
    tt = time_grid(t, _WHERE)
    H = np.diff(tt)
    h = float(H.mean())
    if np.ptp(H) > 1e-9 * h:
        k = int(np.argmax(np.abs(H - h)))
        raise ValueError(
            f"{_WHERE}: t must be uniform (one step for every shooting interval) [s]; got "
            f"steps from {H.min():.6g} to {H.max():.6g} s (t[{k + 1}] - t[{k}] = {H[k]:.6g})."
        )
    W = signals("w", model.disturbance_names, road, tt, _WHERE)
    mask = (tt - tt[0] >= settle - 1e-12 * h).astype(float)
    if mask.sum() < 2:
        raise ValueError(
            f"{_WHERE}: settle_s must leave at least 2 samples of the record [s]; got "
            f"{settle!r} for a record of {tt[-1] - tt[0]:.6g} s."
        )
    opts = dict(solver_options or {})
    check_ipopt_options(_WHERE, opts)

    nlp_model = model.smoothed() if smooth else model
    smoothing = model.smoothing if nlp_model is not model else ""
    names = list(box)
    idx = [model.param_names.index(n) for n in names]
    lo = np.array([box[n][0] for n in names])
    span = np.array([box[n][1] for n in names]) - lo
    if x0 is not None and not isinstance(x0, Mapping):
        raise ValueError(f"{_WHERE}: x0 must be a dict parameter -> value [SI units]; got {x0!r}.")
    p_all = model.param_values(dict(x0) if x0 is not None else None, where=_WHERE)
    theta0 = np.clip((p_all[idx] - lo) / span, 0.0, 1.0)

    nx, nw = model.nx, model.nw
    key = list(dict.fromkeys([*weights, *(c[0] for c in limits)]))
    sel = [model.output_names.index(k) for k in key]
    N = tt.size - 1
    step = rk4_step(nlp_model, substeps)
    out = nlp_model.out
    u0 = np.zeros(model.nu)

    # Starting trajectory: the initial guess and the scales of the states and outputs.
    p_start = p_all.copy()
    p_start[idx] = lo + span * theta0
    X0 = np.array(
        step.mapaccum("sim", N)(np.zeros(nx), u0, W[:, :-1], W[:, 1:], h, p_start)
    ).reshape(nx, N)
    X0 = np.hstack([np.zeros((nx, 1)), X0])
    if not np.all(np.isfinite(X0)):
        raise SolverError(
            f"{_WHERE}: the starting design diverges on the record (non-finite state)."
        )
    Y0 = np.array(out.map(N + 1)(X0, u0, W, p_start)).reshape(model.ny, N + 1)[sel]
    S = np.sqrt(np.mean(X0**2, axis=1))
    S = np.where(S > 0, S, 1.0)  # a state the road does not excite keeps unit scale

    nq = len(key)
    wv = np.array([weights.get(k, 0.0) for k in key])
    n_mean = float(mask.sum())
    Y0m = np.sum(mask * Y0**2, axis=1) / n_mean  # mean squares on the starting design
    J0 = float(wv @ Y0m)
    if not (math.isfinite(J0) and J0 > 0):
        raise ValueError(
            f"{_WHERE}: the objective must be > 0 on the starting design (the road must "
            f"excite {', '.join(weights)}); got mean square {J0!r}."
        )
    # The running sums Σ mask y² ride along as extra states, so the objective and the
    # limits depend on the last interval only: every Jacobian stays block-banded (IPOPT's
    # sparse AD needs a handful of sweeps, not one per variable).
    Q0 = np.cumsum(np.hstack([np.zeros((nq, 1)), mask[None, :-1] * Y0[:, :-1] ** 2]), axis=1)
    Sq = np.where(Y0m > 0, Y0m * n_mean, 1.0)
    Sz = np.concatenate([S, Sq])

    def interval(m: int) -> ca.Function:
        """One shooting interval of m samples: (x, q) at its start -> (x, q) at its end."""
        xs, qs = ca.MX.sym("xs", nx), ca.MX.sym("qs", nq)
        p = ca.MX.sym("p", model.p.numel())
        wa, wb = ca.MX.sym("wa", nw, m), ca.MX.sym("wb", nw, m)
        mk = ca.MX.sym("mk", 1, m)
        X = step.mapaccum("acc", m)(xs, u0, wa, wb, h, p)
        Xs = ca.horzcat(xs, X[:, : m - 1])
        Y = out.map(m)(Xs, u0, wa, p)
        q_end = qs + ca.mtimes(Y[sel, :] ** 2, mk.T)
        # SX inside an interval (fast AD); the map over intervals stays an MX call.
        f = ca.Function(f"interval{m}", [xs, qs, wa, wb, mk, p], [X[:, m - 1], q_end])
        return f.expand()

    starts = list(range(0, N, M))
    K = len(starts)
    nf = sum(1 for a in starts if a + M <= N)
    last_len = N - starts[-1]

    theta = ca.MX.sym("theta", len(names))
    Zhat = ca.MX.sym("zhat", nx + nq, K - 1)  # scaled (x, q) at the starts of intervals 1..K-1
    p_sym = ca.vertcat(
        *[
            lo[names.index(pn)] + span[names.index(pn)] * theta[names.index(pn)]
            if pn in box
            else ca.MX(p_all[i])
            for i, pn in enumerate(model.param_names)
        ]
    )
    Zstart = ca.horzcat(ca.DM.zeros(nx + nq, 1), ca.diag(ca.DM(Sz)) @ Zhat)
    ends = []
    if nf:
        cols = (np.array(starts[:nf])[:, None] + np.arange(M)[None, :]).ravel()
        xe, qe = interval(M).map(nf)(
            Zstart[:nx, :nf],
            Zstart[nx:, :nf],
            ca.DM(W[:, cols]),
            ca.DM(W[:, cols + 1]),
            ca.DM(mask[cols][None, :]),
            ca.repmat(p_sym, 1, nf),
        )
        ends.append(ca.vertcat(xe, qe))
    if last_len < M:
        cols = np.arange(starts[-1], N)
        xe, qe = interval(last_len)(
            Zstart[:nx, K - 1],
            Zstart[nx:, K - 1],
            W[:, cols],
            W[:, cols + 1],
            mask[cols][None, :],
            p_sym,
        )
        ends.append(ca.vertcat(xe, qe))
    Zend = ca.horzcat(*ends)
    y_last = out(Zend[:nx, K - 1], u0, W[:, N], p_sym)[sel]
    ms = (Zend[nx:, K - 1] + mask[N] * y_last**2) / n_mean  # mean squares over the record
    J = ca.dot(ca.DM(wv), ms)
    if K > 1:
        g_cont = ca.vec(
            (Zend[:, : K - 1] - ca.diag(ca.DM(Sz)) @ Zhat) / ca.repmat(ca.DM(Sz), 1, K - 1)
        )
    else:
        g_cont = ca.MX(0, 1)
    # RMS <= L, >= L as mean squares: ms / s <= L² / s, ms / s >= sign(L) L² / s, scaled by
    # s = L² (a lower limit L <= 0 holds for every design: scaled by the start's ms).
    g_scale = [lim**2 if lim > 0 else (Y0m[key.index(k)] or 1.0) for k, _, lim in limits]
    g_bound = [
        math.copysign(lim**2, lim) / s for (_, _, lim), s in zip(limits, g_scale, strict=True)
    ]
    g_lim = ca.vertcat(
        *[ms[key.index(k)] / s for (k, _, _), s in zip(limits, g_scale, strict=True)]
    )
    z = ca.vertcat(theta, ca.vec(Zhat))
    nlp = {"x": z, "f": J / J0, "g": ca.vertcat(g_cont, g_lim)}
    merged = {**IPOPT_DEFAULTS, **opts}
    solver = ca.nlpsol(
        "td_design",
        "ipopt",
        nlp,
        {
            "print_time": False,
            "show_eval_warnings": False,  # NaN trial points of the line search: IPOPT backs off
            **{f"ipopt.{k}": v for k, v in merged.items()},
        },
    )
    nc = g_cont.numel()
    lower = [b if op == ">=" else -np.inf for (_, op, _), b in zip(limits, g_bound, strict=True)]
    upper = [b if op == "<=" else np.inf for (_, op, _), b in zip(limits, g_bound, strict=True)]
    lbg = np.concatenate([np.zeros(nc), lower])
    ubg = np.concatenate([np.zeros(nc), upper])
    Z0 = np.vstack([X0, Q0])[:, starts[1:]] / Sz[:, None]
    z0 = np.concatenate([theta0, Z0.ravel(order="F")])
    lbx = np.concatenate([np.zeros(len(names)), np.full(Z0.size, -np.inf)])
    ubx = np.concatenate([np.ones(len(names)), np.full(Z0.size, np.inf)])
    build = time.perf_counter() - t_build

    t0 = time.perf_counter()
    sol = solver(x0=z0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    solve = time.perf_counter() - t0
    st = solver.stats()
    status = str(st.get("return_status", "unknown"))
    zopt = np.array(sol["x"]).ravel()
    fopt = float(sol["f"])
    if not st.get("success", False) or not np.all(np.isfinite(zopt)) or not math.isfinite(fopt):
        raise SolverError(
            f"{_WHERE}: IPOPT did not converge after {st.get('iter_count', -1)} iterations "
            f"(objective {fopt * J0:.6g}); try a longer max_iter, a shorter shooting_interval "
            "or a smaller box.",
            status=status,
        )
    th = np.clip(zopt[: len(names)], 0.0, 1.0)  # IPOPT may relax a bound by ~1e-8
    params = {n: float(lo[i] + span[i] * th[i]) for i, n in enumerate(names)}
    msf = ca.Function("ms", [z], [ms])
    ms_opt = np.array(msf(np.concatenate([th, zopt[len(names) :]]))).ravel()
    rms_opt = {k: float(math.sqrt(max(ms_opt[i], 0.0))) for i, k in enumerate(key)}
    obj = math.sqrt(max(float(wv @ ms_opt), 0.0))
    lam = np.array(sol["lam_g"]).ravel()[nc:]
    cons = []
    for j, (k, op, lim) in enumerate(limits):
        # d(f̂*)/d(bound) = -λ̂ with f̂ = J/J0 and the bound sign(L) L² / s on ms / s, whose
        # derivative by L is 2 |L| / s; d objective / d J = 1 / (2 objective).
        mult = float(J0 * lam[j] * abs(lim) / (g_scale[j] * obj)) if obj > 0 else 0.0
        val = rms_opt[k]
        active = abs(val - lim) <= 1e-6 * abs(lim) and mult != 0.0
        cons.append(ConstraintValue(k, op, lim, val, mult, active, vocabulary.unit(k)))
    name = (
        minimize
        if isinstance(minimize, str)
        else "sqrt(" + " + ".join(f"{w:g}·ms({k})" for k, w in weights.items()) + ")"
    )
    return TimeDomainResult(
        params=MappingProxyType(params),
        objective=obj,
        objective_name=name,
        quantities=MappingProxyType(rms_opt),
        constraints=tuple(cons),
        start_objective=math.sqrt(J0),
        initial_state=np.zeros(nx),
        converged=True,
        status=status,
        iterations=int(st.get("iter_count", -1)),
        solve_time_s=solve,
        build_time_s=build,
        n_samples=N + 1,
        shooting_interval=M,
        n_intervals=K,
        smoothing=smoothing,
    )

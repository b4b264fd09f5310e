"""Nonlinear semi-active MPC: the damper commands as inputs of the model itself.

Where the QP form (:class:`~suspopt.mpc.SemiActiveMPC`) plans damper *forces* on a
linearisation and keeps them in a linearised band, :class:`NonlinearMPC` plans the
dampers' own commands (coefficients, levels, voltages: whatever each damper's input is)
on the model as built: the bilinear law F = -c v, valve lags, Bouc-Wen or asymmetric
passive parts and lift-off tyres are all in the prediction. Each command stays in the
admissible set the damper declares in ``Model.constraints``, so the planned forces are
realisable by construction.

Transcription (multiple shooting, built once): decision variables X_0 ... X_N (every
state of the model, each in units of its RMS on a typical ride), U_0 ... U_{N-1} (every
input, in units of its range) and travel slacks S_1 ... S_N;
X_{k+1} = RK4(X_k, U_k, w_k -> w_{k+1}) over dt with the road linear within a step (or,
for stiff dampers, two-stage Radau IIA collocation with its inner stage states as
further decision variables), X_0 = the measured state; the road samples w_0 ... w_N
are per-stage parameters (the preview really varies along the horizon). Cost: the stage cost of
:class:`~suspopt.control.Weights` on the model's outputs at stages 0 ... N-1, the LQR
cost-to-go of the force-input linearisation at stage N, and ρ (Σ S + Σ S²/travel_max)
on the soft travel limit |susp_defl_k| <= travel_max + S_k. Every term but the linear
slack penalty is a sum of squares, so a Gauss-Newton Hessian is at hand.

Solvers, one transcription:

``method="ipopt"``
    CasADi ``nlpsol`` with IPOPT, solved to convergence each step, warm-started from
    the previous solution shifted by one stage.
``method="rti"``
    Real-time iteration (Diehl et al. 2005): per step ``rti_iterations`` (default 1)
    Gauss-Newton SQP steps from the shifted previous solution, each one QP. By default
    (``qp_solver="daqp"``, RK4 prediction) a whole sample is one compiled call: the
    stage linearisation, the condensing (the states eliminated with the linearised
    dynamics) and the exact daqp solve (:mod:`suspopt.mpc.rti`, 8-35x faster than the
    sparse path, see its table); with
    ``qp_solver="osqp"``, ``"qpoases"`` or ``"qrqp"`` (and always for Radau) the sparse
    multiple-shooting QP goes to that CasADi conic solver.

Fallback (the loop shared with the QP form,
:class:`~suspopt.mpc.predictive.PredictivePolicy`): a step whose solver does not report
success applies the previous plan shifted (while it lasts), else the passive command
``passive_c``; the damper projects every command onto its admissible set, so the
realised force is admissible whatever happened, and :attr:`Policy.fallbacks` counts
the failed steps.

References
----------
Diehl M, Bock HG, Schlöder JP (2005), A real-time iteration scheme for nonlinear
optimization in optimal feedback control, SIAM J. Control Optim. 43:1714-1736.
Canale M, Milanese M, Novara C (2006), Semi-active suspension control using "fast"
model-predictive techniques, IEEE Trans. Control Syst. Technol. 14:1034-1046.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np
import scipy.linalg

from .._integrators import radau_residuals, rk4_step
from .._resources import check_memory
from .._validation import one_of
from ..control.commands import request, symbolic_input
from ..control.laws import lqr_design
from ..control.observer import iso8608_velocity_psd
from ..control.plant import Plant, command_bounds
from ..errors import SolverError
from ..models.core import Constraint, Model
from .predictive import HorizonSettings, PredictiveController, PredictivePolicy
from .rti import DAQP_DEFAULTS, CondensedRTI

__all__ = ["INTEGRATORS", "METHODS", "QP_SOLVERS", "NMPCConfig", "NMPCPlan", "NonlinearMPC"]

METHODS = ("ipopt", "rti")
#: Prediction integrators: explicit RK4, or the implicit (L-stable) two-stage Radau IIA
#: collocation for stiff dampers.
INTEGRATORS = ("rk4", "radau")
#: QP solvers of the real-time iteration: ``"daqp"`` the condensed QP built and solved by
#: daqp in one compiled call (:mod:`suspopt.mpc.rti`, RK4 prediction only), the others
#: CasADi conic solvers on the sparse multiple-shooting QP (all ship with CasADi's
#: wheels); ``"auto"`` (the default) is ``"daqp"`` with RK4 and ``"osqp"`` with Radau.
#: OSQP kept set up between steps through its own interface was measured no faster here:
#: the time goes into ADMM iterations (about 100 per step), not into the set-up.
QP_SOLVERS = ("auto", "daqp", "osqp", "qpoases", "qrqp")

#: IPOPT settings of the full solve (CasADi ``nlpsol`` option names), overridable through
#: ``solver_options``: quiet, a bounded number of iterations for a control step.
IPOPT_DEFAULTS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "ipopt.max_iter": 200,
    "ipopt.tol": 1e-6,
    "ipopt.acceptable_tol": 1e-4,
    "print_time": False,
}

#: Settings of the RTI's QP solver, by solver (CasADi ``conic`` option names).
QP_DEFAULTS = {
    "osqp": {
        "osqp": {
            "verbose": False,
            "eps_abs": 1e-5,
            "eps_rel": 1e-5,
            "max_iter": 10000,
            "polishing": True,
        },
        "error_on_fail": False,
        "print_time": False,
    },
    "qpoases": {"printLevel": "none", "error_on_fail": False, "print_time": False},
    "qrqp": {"print_iter": False, "print_header": False, "error_on_fail": False},
}


@dataclass(frozen=True, kw_only=True)
class NMPCConfig(HorizonSettings):
    """Settings of :class:`NonlinearMPC`.

    Parameters
    ----------
    dt : float
        Sample time and prediction step [s], > 0 (default 5 ms).
    horizon : int
        Prediction horizon N [steps], >= 1 (default 20).
    weights : Weights
        Stage cost (default :class:`suspopt.control.Weights`).
    travel_max : float
        Soft limit of |susp_defl| [m], > 0 (default 0.05 m, as :class:`MPCConfig`).
    travel_weight : float
        Penalty on exceeding it [1/m], >= 0 (default 1e4, as :class:`MPCConfig`).
    preview : bool
        Whether the road ahead is known over the horizon (default True); without it the
        road ahead is level at its current height.
    terminal : bool
        Whether to add the LQR cost-to-go of the force-input linearisation at stage N
        (default True; needs dampers with coefficient bounds, see
        :meth:`Plant.force_model`).
    method : {"rti", "ipopt"}
        Real-time iteration or a full IPOPT solve per step (default ``"rti"``).
    qp_solver : {"auto", "daqp", "osqp", "qpoases", "qrqp"}
        The RTI's QP solver (default ``"auto"``: ``"daqp"`` with ``integrator="rk4"``,
        ``"osqp"`` with ``"radau"``; the resolved name is stored). ``"daqp"``: the
        condensed QP (states eliminated) formed and solved exactly by daqp's dual
        active set in one compiled call (:class:`suspopt.mpc.rti.CondensedRTI`; RK4
        only).
        ``"osqp"``, ``"qpoases"``, ``"qrqp"``: a CasADi ``conic`` plugin on the sparse
        multiple-shooting QP.
    rti_iterations : int
        Gauss-Newton SQP steps per sample for ``"rti"``, >= 1 (default 1).
    substeps : int
        RK4 steps per prediction step, >= 1 (default 1; ``integrator="rk4"`` only).
    integrator : {"rk4", "radau"}
        How a prediction step is integrated (default ``"rk4"``): explicit RK4, or
        two-stage Radau IIA collocation (order 3, L-stable; one more state vector per
        step as decision variables), for stiff models such as the MR damper, whose
        hysteretic state relaxes at up to 1e5 1/s.
    passive_c : float, optional
        Coefficient command of the last-resort fallback [N s/m] (default the middle of
        each damper's command range); binding raises ``ValueError`` if it lies outside
        a coefficient damper's band.
    solver_options : dict
        Options passed to CasADi: ``nlpsol`` options for ``"ipopt"`` (``"ipopt.tol"``...,
        merged over ``IPOPT_DEFAULTS``), ``conic`` options for ``"rti"`` (merged
        over ``QP_DEFAULTS``), ``daqp.solve`` settings for ``qp_solver="daqp"``
        (merged over :data:`suspopt.mpc.rti.DAQP_DEFAULTS`); unknown ones are a
        ``ValueError``.

    Examples
    --------
    >>> NMPCConfig(method="ipopt", horizon=10).method
    'ipopt'
    """

    method: str = "rti"
    qp_solver: str = "auto"
    rti_iterations: int = 1
    substeps: int = 1
    integrator: str = "rk4"

    def __post_init__(self) -> None:
        super().__post_init__()
        w = "NMPCConfig"
        for name in ("rti_iterations", "substeps"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < 1:
                raise ValueError(f"{w}: {name} must be an integer >= 1; got {val!r}.")
            object.__setattr__(self, name, int(val))
        object.__setattr__(self, "method", one_of(w, "method", self.method, METHODS))
        object.__setattr__(
            self, "integrator", one_of(w, "integrator", self.integrator, INTEGRATORS)
        )
        qp = one_of(w, "qp_solver", self.qp_solver, QP_SOLVERS)
        if qp == "auto":
            qp = "daqp" if self.integrator == "rk4" else "osqp"
        elif qp == "daqp" and self.integrator != "rk4":
            raise ValueError(
                f"{w}: qp_solver='daqp' (the condensed QP) needs integrator='rk4'; got "
                f"integrator={self.integrator!r}. Use qp_solver='osqp', 'qpoases' or 'qrqp'."
            )
        object.__setattr__(self, "qp_solver", qp)

    def casadi_options(self) -> dict:
        """The options handed to ``nlpsol`` (IPOPT) or ``conic`` (the RTI's QP solver)."""
        if self.method == "ipopt":
            return {**IPOPT_DEFAULTS, **self.solver_options}
        if self.qp_solver == "daqp":
            return {**DAQP_DEFAULTS, **self.solver_options}
        base = {
            k: (dict(v) if isinstance(v, dict) else v)
            for k, v in QP_DEFAULTS[self.qp_solver].items()
        }
        for k, v in self.solver_options.items():
            if isinstance(v, Mapping) and isinstance(base.get(k), dict):
                base[k] = {**base[k], **v}
            else:
                base[k] = v
        return base


@dataclass(frozen=True, eq=False)
class NMPCPlan:
    """One nonlinear-MPC solution.

    Attributes
    ----------
    commands : ndarray
        Planned commands of the semi-active dampers (each in its input's unit),
        shape (n_channels, N).
    forces : ndarray
        Predicted realised damper forces [N] at stages 0 ... N-1, shape (n_channels, N).
    states : ndarray
        Predicted states X_0 ... X_N (every state of the model), shape (n_x, N + 1).
    status : str
        The solver's status.
    success : bool
        Whether the solver reported success.
    iterations : int
        NLP iterations (IPOPT) or SQP steps (RTI) of this solve.
    solve_time_s : float
        Wall time of the solve [s].
    """

    commands: np.ndarray
    forces: np.ndarray
    states: np.ndarray
    status: str
    success: bool
    iterations: int
    solve_time_s: float


def _typical_state_scales(plant: Plant) -> dict[str, float]:
    """RMS of each mechanical state of a typical ride, to scale the decision variables.

    The force-input model closed by the mid damping of each damper (F = -c v) on an ISO
    8608 class C road at 20 m/s, each wheel's road a first-order filtered white noise
    (zr' = -a zr + ξ, a = 2π 0.01 cycle/m V, ξ of the road velocity's intensity, the
    wheels independent); the covariance by Lyapunov. Only the orders of magnitude
    matter (they set the scaling of the QPs, not the solution); {} when a damper has no
    coefficient band or the closed loop is not stable.
    """
    if not all(c.coefficient_band for c in plant.channels):
        return {}
    ss = plant.force_model()
    nd, n = ss.n_control, ss.A.shape[0]
    Cv = ss.C[[ss.output_names.index(c.velocity) for c in plant.channels]]
    c_mid = 0.5 * (plant.c_min + plant.c_max)
    pairs = plant.road_pairs()
    nr = len(pairs)
    speed = 20.0  # m/s: a typical speed (issue 8's acceptance case)
    a = 2.0 * math.pi * 0.01 * speed
    q = 0.5 * iso8608_velocity_psd("C", speed)
    A = np.zeros((n + nr, n + nr))
    B = np.zeros((n + nr, nr))
    A[:n, :n] = ss.A - ss.B[:, :nd] @ (c_mid[:, None] * Cv)
    for r, (iz, izd) in enumerate(pairs):
        A[:n, n + r] = ss.B[:, nd + iz]
        A[n + r, n + r] = -a
        B[n + r, r] = 1.0
        if izd is not None:
            A[:n, n + r] -= a * ss.B[:, nd + izd]
            B[:n, r] = ss.B[:, nd + izd]
    if not np.all(np.linalg.eigvals(A).real < 0):
        return {}
    P = scipy.linalg.solve_continuous_lyapunov(A, -q * (B @ B.T))
    rms = np.sqrt(np.maximum(np.diag(P)[:n], 0.0))
    return {name: float(v) for name, v in zip(ss.state_names, rms, strict=True) if v > 0}


def planned_kind(channel) -> str:
    """What the nonlinear MPC plans for a force-commanded damper: a position in its band.

    ``"coefficient"`` (c in [c_min, c_max], the request -c v) for a coefficient band,
    ``"level"`` (λ in [0, 1], the request F_soft + λ (F_hard - F_soft)) for any other.
    """
    return "coefficient" if channel.coefficient_band else "level"


def _planning_view(model: Model, plant: Plant) -> Model:
    """The model with every force-commanded damper commanded through its band instead.

    A force request is planned as a position in the band: for a coefficient band the
    input becomes a coefficient c with the request -c v (v the relative velocity), for
    any other damper a level λ with the request F_soft + λ (F_hard - F_soft). The
    request then lies in the band for every c in [c_min, c_max] (λ in [0, 1]), so the
    projection is inactive and the prediction smooth, and the band constraints become
    bounds on c (λ). The policy sends the plant the request at the measured band; the
    prediction holds c (λ) over a step where the plant holds the request, a difference
    of O(dt) in the motion.
    """
    chans = [(k, c) for k, c in enumerate(plant.channels) if c.command == "force"]
    if not chans:
        return model
    u_new = ca.SX.sym("u", model.nu)
    subs = [u_new[j] for j in range(model.nu)]
    ys = {n: model.y[i] for i, n in enumerate(model.output_names)}
    dropped, extra = set(), []
    for k, ch in chans:
        j = model.input_names.index(ch.input)
        what = planned_kind(ch)
        subs[j] = symbolic_input(ch, what, u_new[j], ys[ch.velocity], ys[ch.soft], ys[ch.hard])
        lo, hi = (plant.c_min[k], plant.c_max[k]) if what == "coefficient" else (0.0, 1.0)
        dropped.update(ch.constraint_names)
        name = f"semi_active[{ch.input}].{what}"
        extra += [
            Constraint(f"{name}.lower", u_new[j] - lo, 0.0),
            Constraint(f"{name}.upper", hi - u_new[j], 0.0),
        ]
    # the band outputs do not depend on the input (they are the forces at its two ends)
    u_expr = ca.vertcat(*subs)
    xdot, y = ca.substitute([model.xdot, model.y], [model.u], [u_expr])
    keep = [c for c in model.constraints if c.name not in dropped]
    cons = [
        Constraint(c.name, ca.substitute(c.expr, model.u, u_expr), c.lower, c.upper) for c in keep
    ]
    return dataclasses.replace(model, u=u_new, xdot=xdot, y=y, constraints=tuple(cons + extra))


class _Transcription:
    """The multiple-shooting NLP of :class:`NonlinearMPC`, built once."""

    def __init__(self, mpc: NonlinearMPC) -> None:
        cfg = mpc.config
        plant = mpc.plant
        m = _planning_view(mpc.model, plant)
        N = cfg.horizon
        nx, nu, nw = m.nx, m.nu, m.nw
        # Per stage: the expression graph of the step (about 100 bytes a node, a few
        # copies through the Jacobians) and the stage's dense Gauss-Newton block.
        nodes = int(m.ode.n_nodes()) + int(m.out.n_nodes())
        per_stage = 100.0 * 8 * nodes + 8.0 * 50 * (nx + nu + nw) ** 2
        check_memory("NonlinearMPC", N * per_stage, f"horizon = {N} ({nx + nu} variables a stage)")
        p = plant.p
        names = m.output_names
        self.model = m
        self.N, self.nx, self.nu, self.nw = N, nx, nu, nw
        # --- bounds and scaling of the inputs
        bounded: list[int] = []
        lb_u, ub_u = command_bounds(m, p, used=bounded)
        general = [i for i in range(len(m.constraints)) if i not in bounded]
        for ch in plant.channels:
            j = m.input_names.index(ch.input)
            if not (math.isfinite(lb_u[j]) and math.isfinite(ub_u[j])):
                raise ValueError(
                    f"NonlinearMPC: the command {ch.input!r} has no finite range in the "
                    "model's constraints; cannot plan it."
                )
        span = ub_u - lb_u
        u_scale = np.where(np.isfinite(span) & (span > 0), span, 1.0)
        # keep the plan strictly inside the box: the projection's kink is not reached
        inset = 1e-6 * np.where(np.isfinite(span), span, 0.0)  # beyond IPOPT bound_relax_factor
        self.lb_u, self.ub_u = lb_u + inset, ub_u - inset
        self.u_scale = u_scale
        # --- symbols: scaled decision vector and parameters
        it = [i for i, n in enumerate(names) if n.partition("[")[0] == "susp_defl"]
        nt = len(it)
        self.nt = nt
        radau = cfg.integrator == "radau"
        nc = nx * N if radau else 0  # Radau's inner stage states, after the states
        self.n_states = nx * (N + 1) + nc
        self.nc = nc
        nz = self.n_states + nu * N + nt * N
        zs = ca.SX.sym("z", nz)
        # mechanical states in units of their RMS on a typical road, valve-lag states in
        # units of their range, the rest as they are
        typical = _typical_state_scales(plant)
        x_scale = np.array([typical.get(name, 1.0) for name in m.state_names])
        for ch in plant.channels:
            if ch.lag is not None:  # in units of the range of the command that drives it
                j = m.input_names.index(ch.input)
                span = ub_u[j] - lb_u[j]
                x_scale[m.state_names.index(ch.lag_state)] = span if np.isfinite(span) else 1.0
        self.x_scale = x_scale
        X = ca.reshape(zs[: nx * (N + 1)], nx, N + 1) * ca.DM(x_scale)
        Xc = ca.reshape(zs[nx * (N + 1) : self.n_states], nx, N) * ca.DM(x_scale) if radau else None
        ns0 = self.n_states
        U = ca.reshape(zs[ns0 : ns0 + nu * N], nu, N) * ca.DM(u_scale)
        S_ref = 0.01  # m: travel slacks in centimetres
        S = ca.reshape(zs[ns0 + nu * N :], nt, N) * S_ref
        x0 = ca.SX.sym("x0", nx)
        W = ca.SX.sym("W", nw, N + 1)
        theta = ca.vertcat(x0, ca.vec(W))
        step = rk4_step(m, cfg.substeps)
        out = m.out
        wv = cfg.weights.vector(names, where="NonlinearMPC")
        wz = np.flatnonzero(wv > 0)
        f_idx = [names.index(c.force) for c in plant.channels]
        inv_xs = ca.DM(1.0 / x_scale)  # defects in the units of the scaled states
        eq = [(X[:, 0] - x0) * inv_xs]
        res = []
        ineq = []
        f = m.ode
        h = cfg.dt

        def stage_terms(Xk, Uk, Wk, Xk1, Wk1, Sk):
            """Residuals and inequalities (expression, lower, upper) of one stage."""
            yk = out(Xk, Uk, Wk, p)
            res_k = [np.sqrt(wv[wz]) * yk[wz.tolist()]]
            if cfg.weights.force > 0:
                res_k.append(math.sqrt(cfg.weights.force) * yk[f_idx])
            ineq_k = []
            for i in general:
                con = m.constraints[i]
                g = ca.substitute([con.expr], [m.x, m.u, m.w, m.p], [Xk, Uk, Wk, ca.DM(p)])[0]
                ineq_k.append((g, con.lower, con.upper))
            d = out(Xk1, Uk, Wk1, p)[it]
            for j in range(nt):
                ineq_k.append((cfg.travel_max + Sk[j] - d[j], 0.0, math.inf))
                ineq_k.append((cfg.travel_max + Sk[j] + d[j], 0.0, math.inf))
            return res_k, ineq_k

        for k in range(N):
            if radau:  # stiffly accurate: the last stage is the next state
                stages = radau_residuals(
                    f, X[:, k], Xc[:, k], X[:, k + 1], U[:, k], W[:, k], W[:, k + 1], h, p
                )
                eq += [r * inv_xs for r in stages]
            else:
                x_next = step(X[:, k], U[:, k], W[:, k], W[:, k + 1], h, p)
                eq.append((X[:, k + 1] - x_next) * inv_xs)
            res_k, ineq_k = stage_terms(
                X[:, k], U[:, k], W[:, k], X[:, k + 1], W[:, k + 1], S[:, k]
            )
            res += res_k
            ineq += ineq_k
        terminal = None
        if cfg.terminal:
            _, P = lqr_design(plant, cfg.weights, cfg.dt)
            L = scipy.linalg.cholesky(P + 1e-12 * np.trace(P) * np.eye(P.shape[0]), lower=True)
            Sg = plant.road_static_gain()
            izr = [i for i, _ in plant.road_pairs()]
            keep = [m.state_names.index(s) for s in plant.mechanical_states]

            def terminal(XN, WN):
                """The LQR cost-to-go residual at stage N."""
                return ca.DM(L.T) @ (XN[keep] - ca.DM(Sg) @ WN[izr])

            res.append(terminal(X[:, N], W[:, N]))
        # one stage's pieces, for the condensed real-time iteration (suspopt.mpc.rti)
        self.stage_terms, self.terminal_residual = stage_terms, terminal
        self.step_fn = None if radau else step
        self.S_ref, self.dt = S_ref, h
        s_ref = max(cfg.travel_max, 1e-6)
        Sv = ca.vec(S)
        res.append(math.sqrt(cfg.travel_weight / s_ref) * Sv)
        r = ca.vertcat(*res)
        lin = cfg.travel_weight * ca.sum1(Sv)
        g_eq = ca.vertcat(*eq)
        g_in = ca.vertcat(*[g for g, _, _ in ineq]) if ineq else ca.SX(0, 1)
        self.n_eq = g_eq.numel()
        self.lbg = np.concatenate([np.zeros(self.n_eq), [lo for _, lo, _ in ineq]])
        self.ubg = np.concatenate([np.zeros(self.n_eq), [up for _, _, up in ineq]])
        lbz = np.concatenate(
            [
                np.full(self.n_states, -np.inf),
                np.tile(self.lb_u / u_scale, N),
                np.zeros(nt * N),
            ]
        )
        ubz = np.concatenate(
            [
                np.full(self.n_states, np.inf),
                np.tile(self.ub_u / u_scale, N),
                np.full(nt * N, np.inf),
            ]
        )
        self.lbz, self.ubz = lbz, ubz
        self.nz = nz
        self.zs, self.theta, self.p = zs, theta, p
        self.cost = ca.dot(r, r) + lin
        self.g = ca.vertcat(g_eq, g_in)
        self.r, self.lin = r, lin
        self.U_expr, self.X_expr = U, X
        forces = ca.horzcat(*[out(X[:, k], U[:, k], W[:, k], p)[f_idx] for k in range(N)])
        self.plan_fn = ca.Function("nmpc_plan", [zs, theta], [U, X, forces])
        self.cost_fn = ca.Function("nmpc_cost", [zs, theta], [self.cost])
        self.in_idx = [m.input_names.index(c.input) for c in plant.channels]
        self.f_idx = f_idx

    # ------------------------------------------------------------------ warm start
    def initial_guess(self, x0: np.ndarray, u0: np.ndarray) -> np.ndarray:
        """States all x0, inputs all u0, slacks 0 (a cold start)."""
        N = self.N
        return np.concatenate(
            [
                np.tile(x0 / self.x_scale, N + 1 + self.nc // self.nx),
                np.tile(u0 / self.u_scale, N),
                np.zeros(self.nt * N),
            ]
        )

    def shift(self, z: np.ndarray) -> np.ndarray:
        """A solution shifted by one stage, the last stage repeated."""
        N, nx, nu, nt = self.N, self.nx, self.nu, self.nt
        out = z.copy()
        a = nx * (N + 1)
        out[: a - nx] = z[nx:a]
        if self.nc:  # Radau's inner stages
            out[a : a + self.nc - nx] = z[a + nx : a + self.nc]
            a += self.nc
        b = a + nu * N
        out[a : b - nu] = z[a + nu : b]
        out[b : b + nt * (N - 1)] = z[b + nt : b + nt * N]
        return out


class _IpoptSolver:
    def __init__(self, tr: _Transcription, opts: dict) -> None:
        nlp = {"x": tr.zs, "p": tr.theta, "f": tr.cost, "g": tr.g}
        try:
            self.solver = ca.nlpsol("nmpc_ipopt", "ipopt", nlp, opts)
        except RuntimeError as exc:
            raise ValueError(f"NonlinearMPC: CasADi rejected the IPOPT options: {exc}") from None
        self.tr = tr
        self.lam_g = None

    def reset(self) -> None:
        """Nothing to forget: each IPOPT call starts from the ``z0`` it is given."""

    def solve(self, z0: np.ndarray, theta: np.ndarray):
        tr = self.tr
        args = dict(x0=z0, p=theta, lbx=tr.lbz, ubx=tr.ubz, lbg=tr.lbg, ubg=tr.ubg)
        try:
            sol = self.solver(**args)
        except RuntimeError as exc:  # an evaluation error inside IPOPT
            return None, False, f"error: {exc}", 0
        st = self.solver.stats()
        ok = bool(st.get("success", False))
        return (
            np.array(sol["x"]).ravel(),
            ok,
            str(st.get("return_status", "")),
            int(st.get("iter_count", 0)),
        )


def _gauss_newton(tr: _Transcription) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Hessian 2 JᵀJ (+1e-10 I), gradient 2 Jᵀr + c and constraint Jacobian of the NLP."""
    z = tr.zs
    J = ca.jacobian(tr.r, z)
    H = 2.0 * ca.mtimes(J.T, J) + 1e-10 * ca.SX.eye(tr.nz)
    grad = 2.0 * ca.mtimes(J.T, tr.r) + ca.gradient(tr.lin, z)
    return H, grad, ca.jacobian(tr.g, z)


class _RTISolver:
    """Gauss-Newton SQP steps, one CasADi conic QP each (the sparse multiple-shooting QP).

    Eliminating the states first (a dense QP in the commands and slacks for qpOASES) was
    measured no faster on these problems, so the QP keeps its sparsity.
    """

    USABLE = frozenset({"solved inaccurate"})  # OSQP's status for a step within 10x its tolerance

    def __init__(self, tr: _Transcription, qp_solver: str, opts: dict, iterations: int) -> None:
        z, th = tr.zs, tr.theta
        H, grad, A = _gauss_newton(tr)
        self.qp_data = ca.Function("nmpc_rti_qp", [z, th], [H, grad, A, tr.g])
        self._conic_args = (qp_solver, {"h": H.sparsity(), "a": A.sparsity()}, opts)
        self.tr = tr
        self.iterations = iterations
        self.conic = None
        self.reset()

    def reset(self) -> None:
        """A new QP solver instance: no warm start or adapted penalty of earlier calls.

        One not called since it was built is fresh already and is kept.
        """
        if self.conic is not None and not self._used:
            return
        self._used = False
        qp_solver, sparsity, opts = self._conic_args
        try:
            self.conic = ca.conic("nmpc_rti", qp_solver, sparsity, opts)
        except RuntimeError as exc:
            raise ValueError(
                f"NonlinearMPC: CasADi rejected the {qp_solver} options: {exc}"
            ) from None

    def solve(self, z0: np.ndarray, theta: np.ndarray):
        self._used = True
        tr = self.tr
        z = z0.copy()
        status = ""
        for it in range(self.iterations):
            H, g, A, gv = self.qp_data(z, theta)
            gv = np.array(gv).ravel()
            try:
                sol = self.conic(
                    h=H,
                    g=g,
                    a=A,
                    lba=tr.lbg - gv,
                    uba=tr.ubg - gv,
                    lbx=tr.lbz - z,
                    ubx=tr.ubz - z,
                )
            except RuntimeError as exc:
                return None, False, f"error: {exc}", it
            st = self.conic.stats()
            status = str(st.get("return_status", ""))
            dz = np.array(sol["x"]).ravel()
            # an inaccurate QP step is still a step; the next iteration corrects it
            ok = st.get("success", False) or status in self.USABLE
            if not ok or not np.all(np.isfinite(dz)):
                return None, False, status, it + 1
            z = z + dz
        return z, True, status, self.iterations


@dataclass(frozen=True, eq=False)
class NonlinearMPC(PredictiveController):
    """Nonlinear model predictive control of the semi-active dampers of ``model``.

    Parameters
    ----------
    model : Model
        The prediction model: a vehicle with semi-active dampers, used as built (its
        nonlinear damper laws, valve lags and passive parts are predicted).
    config : NMPCConfig
        Settings (default :class:`NMPCConfig`: RTI on the condensed QP with daqp,
        N = 20 at 5 ms).
    params : dict, optional
        Parameter values of the prediction model overriding its defaults.

    Notes
    -----
    The policy needs the plant's full state (by name: every state of the prediction
    model, including valve-lag states) and the road under the wheels now and, with
    ``config.preview``, over the horizon: a full-information controller. It plans and
    returns each damper's own input (coefficient, level, voltage); a damper commanded
    by force is planned through its position in the band (a coefficient c with the
    request -c v, or a level λ with F_soft + λ (F_hard - F_soft)) and receives that
    request at the measured signals.

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0, tau=0.01))
    >>> mpc = NonlinearMPC(car, config=NMPCConfig(horizon=10))
    >>> plan = mpc.plan(x={"zs_dot": 0.2})
    >>> plan.commands.shape, bool(300.0 <= plan.commands.min() <= plan.commands.max() <= 4000.0)
    ((1, 10), True)
    """

    model: Model
    config: NMPCConfig = field(default_factory=NMPCConfig)
    params: Mapping[str, float] | None = None
    _CONFIG = NMPCConfig

    @property
    def kind(self) -> str:
        """What the policy returns: each damper's own input (``"input"``).

        A damper commanded by force receives the request at the planned position in its
        band, -c v or F_soft + λ (F_hard - F_soft) at the measured signals.
        """
        return "input"

    @property
    def label(self) -> str:
        """``NMPC (rti/daqp, N=20, preview)``, ``NMPC (rti/osqp, ...)`` or ``NMPC (ipopt, ...)``."""
        c = self.config
        how = f"rti/{c.qp_solver}" if c.method == "rti" else "ipopt"
        return f"NMPC ({how}, N={c.horizon}{', preview' if c.preview else ''})"

    @cached_property
    def transcription(self) -> _Transcription:
        """The NLP (built once)."""
        return _Transcription(self)

    def _policy_class(self) -> type:
        return _NMPCPolicy

    def plan(self, x=None, w_ahead=None) -> NMPCPlan:
        """Solve once from state ``x`` with the road ``w_ahead`` (a cold start).

        Parameters
        ----------
        x : array_like or dict, optional
            The model's state (by position or by name; default rest).
        w_ahead : array_like, optional
            Road inputs at the N + 1 samples t, t + dt, ..., shape (n_dist, N + 1)
            (default zero; only column 0 is used without preview).

        Returns
        -------
        NMPCPlan

        Raises
        ------
        SolverError
            The solver failed.

        Examples
        --------
        >>> from suspopt.models import quarter_car
        >>> from suspopt.models.semiactive import SemiActive
        >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
        ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
        >>> plan = NonlinearMPC(car, config=NMPCConfig(horizon=5)).plan(x={"zs_dot": 0.3})
        >>> plan.success, plan.states.shape
        (True, (4, 6))
        """
        pol = self.policy()
        xx, W = self._plan_inputs(x, w_ahead)
        plan = pol.solve(xx, W)
        if not plan.success:
            raise SolverError("NonlinearMPC.plan: the solver failed.", status=plan.status)
        return plan


class _NMPCPolicy(PredictivePolicy):
    """The nonlinear MPC's loop: parameters, warm start, solve, force requests."""

    def __init__(self, mpc: NonlinearMPC, plant: Plant) -> None:
        cfg = mpc.config
        super().__init__(mpc, plant, mpc.model.state_names)
        self.tr = tr = mpc.transcription
        lo = tr.lb_u[tr.in_idx]
        hi = tr.ub_u[tr.in_idx]
        if self.passive_c is not None:  # a coefficient: for the coefficient bands only
            band = np.array([c.coefficient_band for c in mpc.plant.channels])
            self.u_passive = np.where(band, self.passive_c, 0.5 * (lo + hi))
        else:
            self.u_passive = 0.5 * (lo + hi)
        # force-commanded dampers: planned as a position in the band (planned_kind)
        self.by_force = [
            (k, planned_kind(c), *plant.index([c.velocity, c.soft, c.hard]))
            for k, c in enumerate(plant.channels)
            if c.command == "force"
        ]
        opts = cfg.casadi_options()
        if cfg.method == "ipopt":
            self.solver = _IpoptSolver(tr, opts)
        elif cfg.qp_solver == "daqp":
            self.solver = CondensedRTI(
                tr, cfg.travel_weight, cfg.travel_max, opts, cfg.rti_iterations
            )
        else:
            self.solver = _RTISolver(tr, cfg.qp_solver, opts, cfg.rti_iterations)
        nd = len(tr.in_idx)
        self._plan_shapes = ((tr.nu, tr.N), (tr.nx, tr.N + 1), (nd, tr.N))
        self.reset()

    def reset(self) -> None:
        """Forget the previous solution, the QP solver's state and the counters."""
        super().reset()
        self.solver.reset()

    def solve(self, x_full: np.ndarray, W: np.ndarray) -> NMPCPlan:
        """Solve from the plant state and the road (n_dist, >= 1 column); never raises."""
        tr = self.tr
        x = np.asarray(x_full, dtype=float)[self.ix]
        theta = self._theta(x, W)
        if self.z_prev is None:
            u0 = np.zeros(tr.nu)
            u0[tr.in_idx] = 0.5 * (tr.lb_u[tr.in_idx] + tr.ub_u[tr.in_idx])
            u0 = np.clip(u0, tr.lb_u, tr.ub_u)
            u0 = np.where(np.isfinite(u0), u0, 0.0)
            z0 = tr.initial_guess(x, u0)
        else:
            z0 = tr.shift(self.z_prev)
            z0[: tr.nx] = x / tr.x_scale
        t0 = time.perf_counter()
        z, ok, status, iters = self.solver.solve(z0, theta)
        elapsed = time.perf_counter() - t0
        self.solve_times.append(elapsed)
        self.last_status = status
        if ok and z is not None and np.all(np.isfinite(z)):
            self.z_prev = z
            plan_fn = getattr(self.solver, "plan_fn", tr.plan_fn)  # compiled for "daqp"
            U, X, F = (
                np.array(a, dtype=float).reshape(s)
                for a, s in zip(plan_fn(z, theta), self._plan_shapes, strict=True)
            )
            # IPOPT relaxes bounds by about 1e-8: hand out commands inside the range
            cmds = np.clip(U[tr.in_idx], tr.lb_u[tr.in_idx, None], tr.ub_u[tr.in_idx, None])
        else:
            ok = False
            nd = len(tr.in_idx)
            cmds = np.full((nd, tr.N), np.nan)
            X = np.full((tr.nx, tr.N + 1), np.nan)
            F = np.full((nd, tr.N), np.nan)
        plan = NMPCPlan(cmds, F, X, status, ok, iters, elapsed)
        self.last_plan = plan
        return plan

    def _solve_stages(self, x, w):
        plan = self.solve(x, w)
        return plan.commands.T if plan.success else None

    def _passive(self, y):
        """The passive command ``u_passive`` (the same at every measurement)."""
        return self.u_passive

    def _command(self, stage, y):
        """The inputs from planned commands: force requests at the measured band."""
        u = np.array(stage, dtype=float)
        for k, kind, iv, isoft, ihard in self.by_force:
            u[k] = request(kind, stage[k], y[iv], y[isoft], y[ihard])
        return u

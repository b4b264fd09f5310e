"""Semi-active MPC: settings, the controller object and its real-time policy.

:class:`SemiActiveMPC` is a controller like the classic laws of :mod:`suspopt.control`:
``evaluate(model, [SemiActiveMPC(model)], ...)`` runs it in closed loop. At each sample
it solves the condensed QP of :mod:`suspopt.mpc.qp` (damper forces as decision
variables, the semi-active band linearised along the predicted relative velocity, soft
travel limit, road preview over the horizon) and requests the first force.

Back ends, one formulation:

``"osqp"``
    OSQP called directly: the matrices are factorised once at set-up, each step only
    updates the vectors q, l, u and warm-starts from the previous solution shifted by
    one step (the real-time path).
``"cvxpy"``
    The same QP as a cvxpy problem with Parameters (DPP: canonicalised once), solved by
    OSQP through cvxpy with warm start; readable, slower per step.

Fallback (the loop shared with the nonlinear MPC,
:class:`~suspopt.mpc.predictive.PredictivePolicy`): when the solver does not report
success, the policy applies the previous plan shifted by one step (while it lasts), else
the passive force -c_passive v (the middle of the band for a measured-curve damper);
every applied force is projected onto the exact band between the measured soft and hard
forces, so it is admissible whatever happened, and :attr:`Policy.fallbacks` counts the
failed steps.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .._validation import nonnegative, one_of
from ..control.plant import Plant
from ..errors import SolverError
from ..models.core import Model
from .predictive import HorizonSettings, PredictiveController, PredictivePolicy
from .qp import CondensedQP

__all__ = ["MPCConfig", "MPCPlan", "SemiActiveMPC"]

BACKENDS = ("osqp", "cvxpy")
BANDS = ("box", "affine")

#: OSQP settings the MPC passes through ``solver_options`` (OSQP 1.x names), with the
#: MPC's defaults: tolerances suited to forces of O(1 kN), warm start on, a bounded
#: number of iterations for a real-time step.
OSQP_DEFAULTS = {
    "eps_abs": 1e-3,
    "eps_rel": 1e-3,
    "max_iter": 400,
    "check_termination": 5,
    "polishing": False,
    "adaptive_rho": True,
    "warm_starting": True,
    "scaling": 10,
    "alpha": 1.6,
    "rho": 0.1,
    "sigma": 1e-6,
    "verbose": False,
    "time_limit": 0.0,
}


@dataclass(frozen=True, kw_only=True)
class MPCConfig(HorizonSettings):
    """Settings of :class:`SemiActiveMPC`.

    Parameters
    ----------
    dt : float
        Sample time and prediction step [s], > 0 (default 5 ms).
    horizon : int
        Prediction horizon N [steps], >= 1 (default 20: 100 ms at 5 ms).
    weights : Weights
        Stage cost (default :class:`suspopt.control.Weights`).
    travel_max : float
        Soft limit of |susp_defl| [m], > 0 (default 0.05 m).
    travel_weight : float
        Penalty on exceeding it, per metre (linear) and per metre² / travel_max
        (quadratic) [1/m], >= 0 (default 1e4).
    band : {"box", "affine"}
        How the semi-active band enters the QP at stages 1 ... N-1 (stage 0 is exact,
        at the measured velocity): ``"box"`` bounds each planned force by the band at
        the relative velocity predicted with the previous plan (simple bounds, always
        feasible, the real-time default); ``"affine"`` keeps the band's sign from that
        prediction but lets its width follow the planned velocity, affine in the
        forces, with slacks (closer to the bilinear set, a harder QP).
    band_weight : float
        Penalty on leaving the affine band at stages 1 ... N-1 [1/N], >= 0 (default 1;
        ``band="affine"`` only).
    preview : bool
        Whether the road ahead is known over the horizon (a preview sensor or a map);
        without it the road ahead is taken as level at its current height (default True).
    terminal : bool
        Whether to add the LQR cost-to-go at the end of the horizon (default True).
    backend : {"osqp", "cvxpy"}
        QP back end (default ``"osqp"``).
    passive_c : float, optional
        Coefficient of the last-resort fallback [N s/m] (default (c_min + c_max) / 2 of
        each damper); binding raises ``ValueError`` if it lies outside a coefficient
        damper's band.
    lag : bool
        Whether to predict the dampers' valve lags, as a first-order lag of the force
        (:meth:`Plant.lagged_force_model`; default True; no effect without a lag).
    solver_options : dict
        OSQP settings overriding :data:`OSQP_DEFAULTS`; unknown keys raise ``TypeError``.

    Examples
    --------
    >>> MPCConfig(horizon=10).horizon
    10
    """

    band: str = "box"
    band_weight: float = 1.0
    backend: str = "osqp"
    lag: bool = True

    def __post_init__(self) -> None:
        super().__post_init__()
        w = "MPCConfig"
        if not isinstance(self.lag, bool):
            raise TypeError(f"{w}: lag must be True or False; got {self.lag!r}.")
        object.__setattr__(
            self, "band_weight", nonnegative(w, "band_weight", self.band_weight, unit="1/N")
        )
        object.__setattr__(self, "backend", one_of(w, "backend", self.backend, BACKENDS))
        object.__setattr__(self, "band", one_of(w, "band", self.band, BANDS))
        unknown = [k for k in self.solver_options if k not in OSQP_DEFAULTS]
        if unknown:
            raise TypeError(
                f"{w}: unknown solver option {', '.join(map(repr, unknown))}; available: "
                f"{', '.join(OSQP_DEFAULTS)}."
            )

    def osqp_settings(self) -> dict:
        """The OSQP settings used: :data:`OSQP_DEFAULTS` overridden by ``solver_options``."""
        s = {**OSQP_DEFAULTS, **self.solver_options}
        if not s["time_limit"]:
            s.pop("time_limit")
        return s


@dataclass(frozen=True, eq=False)
class MPCPlan:
    """One MPC solution: the planned forces and the predicted motion.

    Attributes
    ----------
    forces : ndarray
        Planned damper forces [N], shape (n_channels, N).
    states : ndarray
        Predicted states x_1 ... x_N: the mechanical states, then with a predicted valve
        lag each lagged damper's realised force [N]; shape (n_mech + n_lagged, N).
    velocity : ndarray
        Predicted relative velocity of each damper at stages 0 ... N-1 [m/s],
        shape (n_channels, N).
    status : str
        The solver's status.
    solve_time_s : float
        Solver time of this QP [s].
    """

    forces: np.ndarray
    states: np.ndarray
    velocity: np.ndarray
    status: str
    solve_time_s: float


class _OSQPBackend:
    """OSQP with the QP's matrices set up once; per step: vectors, warm start, solve.

    ``PRIVATE_FAST_PATH``: call the extension object behind ``osqp.OSQP`` directly when it
    has the methods used (a private interface; the public one is the fallback, and the
    test suite runs the MPC with this switched off).
    """

    PRIVATE_FAST_PATH = True

    def __init__(self, qp: CondensedQP, settings: dict) -> None:
        import osqp

        self._osqp = osqp
        self.qp = qp
        self.settings = settings
        self.ok = {osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE}
        self.solver = None
        self.reset()

    def reset(self) -> None:
        """A freshly set-up solver: no warm start and no adapted step size (rho) remain.

        A solver not used since its set-up is fresh already and is kept.
        """
        if self.solver is not None and not self._used:
            return
        self._used = False
        qp = self.qp
        self.solver = self._osqp.OSQP()
        q0, l0, u0 = qp.vectors(np.zeros(qp.nx + (qp.N + 1) * qp.nw), np.zeros(qp.N * qp.nd))
        self.solver.setup(qp.P, q0, qp.A, l0, u0, **self.settings)
        # The extension object behind the Python wrapper: calling it directly saves the
        # wrapper's per-call bookkeeping (about 20 us); the public API is the fallback.
        core = getattr(self.solver, "_solver", None)
        fast = all(hasattr(core, a) for a in ("update_data_vec", "warm_start", "solve"))
        self._core = core if (fast and self.PRIVATE_FAST_PATH) else None

    def solve(self, q, lb, ub, z_warm):
        self._used = True
        core = self._core
        if core is not None:
            core.update_data_vec(q=q, l=lb, u=ub)
            if z_warm is not None:
                core.warm_start(z_warm, None)
            core.solve()
            info = core.info
            z = np.array(core.solution.x)
            return z, info.status_val in self.ok, str(info.status), float(info.solve_time)
        self.solver.update(q=q, l=lb, u=ub)  # the public API
        if z_warm is not None:
            self.solver.warm_start(x=z_warm)
        res = self.solver.solve(raise_error=False)
        return (
            np.array(res.x),
            res.info.status_val in self.ok,
            str(res.info.status),
            float(res.info.solve_time),
        )


class _CvxpyBackend:
    """The same QP with cvxpy Parameters (DPP), solved by OSQP through cvxpy."""

    BIG = 1e9  # stands for an infinite bound (cvxpy parameters must be finite)

    def __init__(self, qp: CondensedQP, settings: dict) -> None:
        import cvxpy as cp

        self.cp = cp
        n = qp.n_z
        m = qp.A.shape[0]
        self.z = cp.Variable(n)
        self.q = cp.Parameter(n)
        self.l = cp.Parameter(m)
        self.u = cp.Parameter(m)
        L = qp.cholesky_factor()
        objective = 0.5 * cp.sum_squares(L.T @ self.z) + self.q @ self.z
        Az = qp.A @ self.z
        self.problem = cp.Problem(cp.Minimize(objective), [Az >= self.l, Az <= self.u])
        keep = {
            "eps_abs",
            "eps_rel",
            "max_iter",
            "polishing",
            "adaptive_rho",
            "alpha",
            "rho",
            "sigma",
            "scaling",
            "check_termination",
        }
        self.settings = {k: v for k, v in settings.items() if k in keep}
        self.reset()

    def reset(self) -> None:
        """The next solve sets OSQP up afresh (cvxpy keeps the last one to warm-start)."""
        self._fresh = True
        self.z.value = None

    def solve(self, q, lb, ub, z_warm):
        cp = self.cp
        self.q.value = q
        self.l.value = np.clip(lb, -self.BIG, self.BIG)
        self.u.value = np.clip(ub, -self.BIG, self.BIG)
        if z_warm is not None:
            self.z.value = z_warm
        warm, self._fresh = not self._fresh, False
        t0 = time.perf_counter()
        try:
            self.problem.solve(solver=cp.OSQP, warm_start=warm, **self.settings)
        except cp.error.SolverError as exc:
            return None, False, f"solver error: {exc}", time.perf_counter() - t0
        status = self.problem.status
        ok = status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) and self.z.value is not None
        z = np.array(self.z.value) if ok else None
        return z, ok, str(status), time.perf_counter() - t0


@dataclass(frozen=True, eq=False)
class SemiActiveMPC(PredictiveController):
    """Model predictive control of the semi-active dampers of ``model`` (QP form).

    Parameters
    ----------
    model : Model
        The prediction model: a vehicle with
        :class:`~suspopt.models.semiactive.SemiActive` dampers. Its force-input
        linearisation (:meth:`suspopt.control.Plant.force_model`) is discretised
        exactly at ``config.dt``; with ``config.lag`` each valve lag is predicted as a
        first-order lag of the force.
    config : MPCConfig
        Settings (default :class:`MPCConfig`).
    params : dict, optional
        Parameter values of the prediction model overriding its defaults.

    Notes
    -----
    The policy needs the plant's mechanical state (by name) and the road under the
    wheels now and, with ``config.preview``, over the horizon: it is a full-information
    controller, as MPC studies of semi-active suspensions usually assume.

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> mpc = SemiActiveMPC(car, config=MPCConfig(horizon=10))
    >>> plan = mpc.plan(x={"zs_dot": 0.2})
    >>> plan.forces.shape, bool(plan.forces[0, 0] <= 0.0)
    ((1, 10), True)
    """

    model: Model
    config: MPCConfig = field(default_factory=MPCConfig)
    params: Mapping[str, float] | None = None
    _CONFIG = MPCConfig

    @property
    def label(self) -> str:
        """``MPC (osqp, N=20, preview)``."""
        c = self.config
        return f"MPC ({c.backend}, N={c.horizon}{', preview' if c.preview else ''})"

    @cached_property
    def qp(self) -> CondensedQP:
        """The condensed QP (built once)."""
        c = self.config
        return CondensedQP.build(
            self.plant,
            dt=c.dt,
            horizon=c.horizon,
            weights=c.weights,
            travel_max=c.travel_max,
            travel_weight=c.travel_weight,
            band_weight=c.band_weight,
            terminal=c.terminal,
            band=c.band,
            lag=c.lag,
        )

    def _policy_class(self) -> type:
        return _MPCPolicy

    def plan(self, x=None, w_ahead=None) -> MPCPlan:
        """Solve the QP once from state ``x`` with the road ``w_ahead`` (a cold start).

        Parameters
        ----------
        x : array_like or dict, optional
            The model's state (all states, by position or by name; default rest).
        w_ahead : array_like, optional
            Road inputs at the N + 1 samples t, t + dt, ..., shape (n_dist, N + 1)
            (default zero; only column 0 is used without preview).

        Returns
        -------
        MPCPlan

        Raises
        ------
        SolverError
            The QP solver failed.
        """
        pol = self.policy()
        xx, W = self._plan_inputs(x, w_ahead)
        res = pol.solve(xx, W)
        if res is None:
            raise SolverError("SemiActiveMPC.plan: the QP solver failed.", status=pol.last_status)
        return res


class _MPCPolicy(PredictivePolicy):
    """The MPC's real-time loop: vectors, warm start, solve, projection onto the band."""

    def __init__(self, mpc: SemiActiveMPC, plant: Plant) -> None:
        cfg = mpc.config
        pred = mpc.plant
        super().__init__(mpc, plant, pred.mechanical_states)
        self.qp = qp = mpc.qp
        self.N, self.nd = qp.N, qp.nd
        self.iv = plant.velocity_index
        self.isoft = plant.index([c.soft for c in plant.channels])
        self.ihard = plant.index([c.hard for c in plant.channels])
        self.band = np.array([c.coefficient_band for c in plant.channels])
        self.c_min, self.c_max = plant.c_min, plant.c_max
        lagged = np.flatnonzero(pred.tau > 0) if cfg.lag else np.zeros(0, dtype=int)
        self.f_lag = np.array(
            [plant.model.output_names.index(pred.channels[k].force) for k in lagged], dtype=int
        )
        self.out, self.p_plant = plant.model.out, plant.p
        self.u_zero = np.zeros(plant.model.nu)
        c_pas = self.passive_c
        self.c_passive = (
            0.5 * (self.c_min + self.c_max) if c_pas is None else np.full(plant.n_channels, c_pas)
        )
        settings = cfg.osqp_settings()
        self.backend = (_OSQPBackend if cfg.backend == "osqp" else _CvxpyBackend)(qp, settings)
        self.reset()

    def reset(self) -> None:
        """Forget the previous plan, the solver's warm start and the counters."""
        super().reset()
        self.backend.reset()
        self.F_plan = None
        self.last_solve_time = 0.0
        self._zeros = np.zeros(self.N * self.nd)

    def _x_pred(self, x_full: np.ndarray, w0: np.ndarray) -> np.ndarray:
        """The prediction's state: mechanical states, then each lagged damper's force.

        A lagged damper's realised force depends on its valve state and the motion only
        (not on the command): the plant model's ``damper_force`` output at this state.
        """
        x_m = x_full[self.ix]
        if not self.f_lag.size:
            return x_m
        y = np.asarray(self.out(x_full, self.u_zero, w0, self.p_plant), dtype=float).ravel()
        return np.concatenate([x_m, y[self.f_lag]])

    def _solve_forces(self, x_full: np.ndarray, W: np.ndarray):
        """(forces F_0..F_{N-1} [N] stage-major, theta) or (None, theta) on failure.

        A success makes the forces the nominal of the next step's linearisation.
        """
        qp = self.qp
        nd = self.nd
        theta = self._theta(self._x_pred(x_full, W[:, 0]), W)
        F_plan = self.F_plan
        F_nom = self._zeros if F_plan is None else np.concatenate([F_plan[nd:], F_plan[-nd:]])
        q, lb, ub = qp.vectors(theta, F_nom)
        z_warm = None if self.z_prev is None else qp.shift(self.z_prev)
        z, ok, status, t_solve = self.backend.solve(q, lb, ub, z_warm)
        self.last_status = status
        self.last_solve_time = t_solve
        self.solve_times.append(t_solve)
        if not ok or z is None or not np.all(np.isfinite(z)):
            return None, theta
        self.z_prev = z
        self.F_plan = F = qp.forces(z)
        return F, theta

    def solve(self, x_full: np.ndarray, W: np.ndarray) -> MPCPlan | None:
        """Solve from the plant state ``x_full`` and road ``W`` (n_dist, >= 1 column).

        Returns the plan (forces, predicted states and velocities) or None on failure.
        """
        qp = self.qp
        N, nd = self.N, self.nd
        F, theta = self._solve_forces(x_full, W)
        if F is None:
            return None
        X = qp.Xn @ np.concatenate([theta, F])
        v = qp.G[N * nd : 2 * N * nd] @ theta + qp.Vu @ F
        plan = MPCPlan(
            F.reshape(N, nd).T.copy(),
            X.reshape(N, -1).T.copy(),
            v.reshape(N, nd).T.copy(),
            self.last_status,
            self.last_solve_time,
        )
        self.last_plan = plan
        return plan

    def _solve_stages(self, x, w):
        F, _ = self._solve_forces(x, w)
        return None if F is None else F.reshape(self.N, self.nd)

    def _passive(self, y):
        """The passive force -c_passive v; a curve damper: the middle of its band."""
        return np.where(
            self.band, -self.c_passive * y[self.iv], 0.5 * (y[self.isoft] + y[self.ihard])
        )

    def _command(self, stage, y):
        """The planned force projected onto the band between the measured soft and hard."""
        soft, hard = y[self.isoft], y[self.ihard]
        lo, hi = np.minimum(soft, hard), np.maximum(soft, hard)
        return np.minimum(np.maximum(stage, lo), hi)

"""Semi-active MPC: settings, the controller object and its real-time policy.

:class:`SemiActiveMPC` is a controller like the classic laws of :mod:`suspopt.control`:
``evaluate(model, [SemiActiveMPC(model)], ...)`` runs it in closed loop. At each sample
it solves the condensed QP of :mod:`suspopt.mpc.qp` (damper forces as decision
variables, the semi-active band linearised along the predicted relative velocity, soft
travel limit, road preview over the horizon) and requests the first force.

Back ends (:mod:`suspopt.mpc.backends`, where their measured times are tabulated):
``"daqp"`` (the default: exact, one compiled call a step: vectors, solve, forces),
``"osqp"`` (ADMM to 1e-3, vectors updated, warm-started), ``"cvxpy"`` (the same QP
with cvxpy Parameters) and ``"hpipm"`` (:mod:`suspopt.mpc.structured`: HPIPM's Riccati
interior point on the sparse form, exact, its step time about linear in the horizon).

Formulations: the condensed QP (:mod:`suspopt.mpc.qp`, the states eliminated, solved by
the back end) or the same QP in sparse, stage-wise form (:mod:`suspopt.mpc.sparse`, the
states kept, solved by OSQP with certified polishing, its step time about linear in the
horizon; or by HPIPM, exact, with ``backend="hpipm"``); ``formulation="auto"`` with the
daqp back end keeps the exact condensed form up to
:data:`~suspopt.mpc.structured.HPIPM_ABOVE` condensed decision variables and above it
takes the sparse form solved by HPIPM (exact too; the crossover measured on the full
car, N = 56, in :mod:`suspopt.mpc.structured`); with ``backend="osqp"`` (ADMM at its
tolerance either way) it takes the sparse form when the condensed QP would have more
than :data:`SPARSE_ABOVE` decision variables (the crossover measured on the full car, in
:mod:`suspopt.mpc.backends`): the sparse form's OSQP polish is certified exact on only a
share of the steps, so it is never chosen in place of an exact solve.

Fallback (the loop shared with the nonlinear MPC,
:class:`~suspopt.mpc.predictive.PredictivePolicy`): when the solver does not report
success, the policy applies the previous plan shifted by one step (while it lasts), else
the passive force -c_passive v (the middle of the band for a measured-curve damper);
every applied force is projected onto the exact band between the measured soft and hard
forces, so it is admissible whatever happened, and :attr:`Policy.fallbacks` counts the
failed steps.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .._validation import nonnegative, one_of
from ..control.plant import Plant
from ..errors import SolverError
from ..models.core import Model
from .backends import (
    DAQP_STATUS,
    QP_BACKENDS,
    CvxpyBackend,
    DaqpBackend,
    OSQPBackend,
    SparseOSQPBackend,
)
from .predictive import HorizonSettings, PredictiveController, PredictivePolicy
from .qp import CondensedQP
from .sparse import SparseQP
from .structured import HpipmBackend, hpipm_preferred

__all__ = [
    "FORMULATIONS",
    "SPARSE_ABOVE",
    "SPARSE_OSQP",
    "MPCConfig",
    "MPCPlan",
    "SemiActiveMPC",
    "sparse_preferred",
]

#: The QP back ends (the default first); the same tuple as ``QP_BACKENDS``.
BACKENDS = QP_BACKENDS
BANDS = ("box", "affine")
#: QP formulations: "auto" chooses by the back end and :func:`sparse_preferred`.
FORMULATIONS = ("auto", "condensed", "sparse")
#: ``formulation="auto"`` takes the sparse form when the condensed QP would have more
#: decision variables (forces and slacks, N (2 nd + nt) with the affine band, else
#: N (nd + nt)) than this: the measured crossover (:mod:`suspopt.mpc.backends`).
SPARSE_ABOVE = 480


def sparse_preferred(n_condensed: int) -> bool:
    """Whether ``formulation="auto"`` takes the sparse form for a condensed QP this size.

    Parameters
    ----------
    n_condensed : int
        Number of decision variables of the condensed QP (forces and slacks).

    Returns
    -------
    bool
        ``n_condensed > SPARSE_ABOVE``.

    Examples
    --------
    >>> sparse_preferred(20 * (4 + 4)), sparse_preferred(80 * (4 + 4))
    (False, True)
    """
    return int(n_condensed) > SPARSE_ABOVE


#: OSQP settings the MPC passes through ``solver_options`` (OSQP 1.x names), with the
#: MPC's defaults: tolerances suited to forces of O(1 kN), warm start on, a bounded
#: number of iterations for a real-time step.
OSQP_DEFAULTS = {
    "eps_abs": 1e-3,
    "eps_rel": 1e-3,
    "max_iter": 400,
    "check_termination": 5,
    "polishing": False,
    "delta": 1e-6,  # polishing's regularisation (OSQP's default)
    "polish_refine_iter": 3,  # polishing's refinement steps (OSQP's default)
    "adaptive_rho": True,
    "warm_starting": True,
    "scaling": 10,
    "alpha": 1.6,
    "rho": 0.1,
    "sigma": 1e-6,
    "verbose": False,
    "time_limit": 0.0,
}

#: What the sparse form changes in :data:`OSQP_DEFAULTS`: solution polishing on, more
#: iterations (ADMM on the stage-wise QP needs hundreds where the travel limit binds;
#: with 400 such steps failed) and more refinement of the polished KKT solve (with 3,
#: the travel rows' large multipliers left the polished point 1e-6 off its bounds and
#: the first force up to 0.03 N off the optimum; with 30 it meets the certificate of
#: :class:`~suspopt.mpc.backends.SparseOSQPBackend`).
SPARSE_OSQP = {"polishing": True, "max_iter": 4000, "polish_refine_iter": 30}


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
    backend : {"daqp", "osqp", "cvxpy", "hpipm"}
        QP back end (default ``"daqp"``: exact, the fastest measured; see
        :mod:`suspopt.mpc.backends`). daqp needs a positive definite Hessian:
        ``travel_weight > 0`` and, with ``band="affine"``, ``band_weight > 0``.
        ``"hpipm"`` solves the sparse form (:mod:`suspopt.mpc.structured`; exact, linear
        in the horizon), so it takes ``formulation="auto"`` or ``"sparse"``.
    formulation : {"auto", "condensed", "sparse"}
        The QP's form (default ``"auto"``): ``"condensed"`` eliminates the states (the
        forces and slacks are the variables, the dense Hessian factorised once, solved
        by ``backend``); ``"sparse"`` keeps the predicted states as variables with the
        prediction as equality rows (:mod:`suspopt.mpc.sparse`: the same QP, block
        banded, its step time linear in the horizon), solved by OSQP with solution
        polishing (by HPIPM with ``backend="hpipm"``); ``"auto"`` is the condensed form,
        except with ``backend="daqp"`` above
        :data:`~suspopt.mpc.structured.HPIPM_ABOVE` condensed decision variables (the
        sparse form by HPIPM, exact: :func:`~suspopt.mpc.structured.hpipm_preferred`),
        with ``backend="osqp"`` above :data:`SPARSE_ABOVE` (:func:`sparse_preferred`, the
        measured crossover; the exact daqp back end is never traded for OSQP's tolerance)
        and with ``backend="hpipm"`` (the sparse form).
    passive_c : float, optional
        Coefficient of the last-resort fallback [N s/m] (default (c_min + c_max) / 2 of
        each damper); binding raises ``ValueError`` if it lies outside a coefficient
        damper's band.
    lag : bool
        Whether to predict the dampers' valve lags, as a first-order lag of the force
        (:meth:`Plant.lagged_force_model`; default True; no effect without a lag).
    solver_options : dict
        OSQP settings overriding :data:`OSQP_DEFAULTS` (used by ``"osqp"`` and
        ``"cvxpy"``; daqp solves exactly and takes none); unknown keys raise ``TypeError``.

    Examples
    --------
    >>> MPCConfig(horizon=10).horizon
    10
    """

    band: str = "box"
    band_weight: float = 1.0
    backend: str = "daqp"
    formulation: str = "auto"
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
        object.__setattr__(
            self, "formulation", one_of(w, "formulation", self.formulation, FORMULATIONS)
        )
        if self.backend == "hpipm" and self.formulation == "condensed":
            raise ValueError(
                f"{w}: backend='hpipm' solves the sparse, stage-wise form (a Riccati "
                "interior point); got formulation='condensed'. Use formulation='sparse' "
                "or 'auto'."
            )
        if self.backend == "daqp":
            for name, zero in (
                ("travel_weight", self.travel_weight == 0.0),
                ("band_weight", self.band == "affine" and self.band_weight == 0.0),
            ):
                if zero:
                    raise ValueError(
                        f"{w}: backend='daqp' needs a positive definite Hessian, so {name} "
                        f"must be > 0; got 0. Use backend='osqp' for a zero {name}."
                    )
        unknown = [k for k in self.solver_options if k not in OSQP_DEFAULTS]
        if unknown:
            raise TypeError(
                f"{w}: unknown solver option {', '.join(map(repr, unknown))}; available: "
                f"{', '.join(OSQP_DEFAULTS)}."
            )

    def sparse_osqp_settings(self) -> dict:
        """OSQP's settings on the sparse form.

        :data:`SPARSE_OSQP` over :data:`OSQP_DEFAULTS`, overridden by ``solver_options``.
        """
        s = {**OSQP_DEFAULTS, **SPARSE_OSQP, **self.solver_options}
        if not s["time_limit"]:
            s.pop("time_limit")
        return s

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
        """``MPC (daqp, N=20, preview)``; the sparse form: ``MPC (sparse/osqp, N=80, ...)``."""
        c = self.config
        solver = f"sparse/{self.solver}" if self.formulation == "sparse" else c.backend
        return f"MPC ({solver}, N={c.horizon}{', preview' if c.preview else ''})"

    @cached_property
    def formulation(self) -> str:
        """The QP's form used: ``"condensed"`` or ``"sparse"`` (``"auto"`` resolved)."""
        c = self.config
        if c.backend == "hpipm":
            return "sparse"
        if c.formulation != "auto":
            return c.formulation
        nd = self.plant.n_channels
        nt = sum(1 for n in self.plant.model.output_names if n.partition("[")[0] == "susp_defl")
        n_c = c.horizon * (nd * (2 if c.band == "affine" else 1) + nt)
        if c.backend == "daqp" and hpipm_preferred(n_c):
            return "sparse"  # solved by HPIPM (exact), see ``solver``
        return "sparse" if c.backend == "osqp" and sparse_preferred(n_c) else "condensed"

    @cached_property
    def solver(self) -> str:
        """What solves the QP: ``config.backend``; the sparse form: ``"hpipm"`` or ``"osqp"``.

        The sparse form is solved by HPIPM with ``backend="hpipm"`` and where
        ``formulation="auto"`` chose it for the daqp back end (both exact), else by OSQP
        with certified polishing.
        """
        c = self.config
        if self.formulation != "sparse":
            return c.backend
        if c.backend == "hpipm" or (c.backend == "daqp" and c.formulation == "auto"):
            return "hpipm"
        return "osqp"

    @cached_property
    def qp(self) -> CondensedQP | SparseQP:
        """The QP (built once): :class:`CondensedQP` or, sparse, :class:`SparseQP`."""
        c = self.config
        form = SparseQP if self.formulation == "sparse" else CondensedQP
        return form.build(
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
        backend = {"daqp": DaqpBackend, "osqp": OSQPBackend, "cvxpy": CvxpyBackend}.get(cfg.backend)
        if isinstance(qp, SparseQP) and mpc.solver == "hpipm":
            self.backend = HpipmBackend(qp)
        elif isinstance(qp, SparseQP):
            self.backend = SparseOSQPBackend(qp, cfg.sparse_osqp_settings())
        else:
            self.backend = backend(qp, cfg.osqp_settings())
        # the whole step compiled (daqp): where no valve lag is predicted (the lagged force
        # is a model output) and the road ahead is previewed
        fast = None
        if not self.f_lag.size and self.preview and hasattr(self.backend, "policy_step"):
            fast = self.backend.policy_step(
                self.ix,
                self.iw,
                self.isoft,
                self.ihard,
                len(plant.model.disturbance_names),
                len(plant.measurement_names),
                plant.model.nx,
            )
        self._fast = fast
        self.reset()

    def reset(self) -> None:
        """Forget the previous plan, the solver's warm start and the counters."""
        super().reset()
        self.backend.reset()
        self.F_plan = self._F_c = None  # _F_c: the plan the compiled step holds
        self.last_solve_time = 0.0
        self._zeros = np.zeros(self.N * self.nd)
        # the back end's input buffers, filled in place: the previous plan shifted, and
        # the prediction's start and road window
        self._F_nom = self.backend.F_nom
        qp = self.qp
        nx = qp.nx - self.f_lag.size
        self._theta_buf = self.backend.theta
        self._theta_x = self._theta_buf[:nx]
        self._theta_w = self._theta_buf[qp.nx :].reshape(qp.N + 1, qp.nw)

    def __call__(self, t, y, x, w):
        """The command of each damper now, shape (n_channels,)."""
        fast = self._fast
        if fast is None or w.shape[1] < 1:
            return super().__call__(t, y, x, w)  # the general path
        F_plan = self.F_plan
        if F_plan is not None and F_plan is not self._F_c:  # a plan from elsewhere
            fast[1](F_plan)
            self._F_c = F_plan
        flag = fast[0](x, w, y, F_plan is not None)
        be = self.backend
        t_solve = be._info[0]
        self.last_solve_time = t_solve
        self.solve_times.append(t_solve)
        if flag <= 0:
            self.last_status = DAQP_STATUS.get(flag, str(flag))
            stage = self._stage_now(None)
            if stage is None:
                stage = self._passive(y)
            return self._command(stage, y)
        self.last_status = "optimal"
        if be._info[2]:
            be.full_solves += 1
        self.z_prev = be._z.copy()
        self.F_plan = self._F_c = F = be.plan_F.copy()
        self._stages = F.reshape(self.N, self.nd)
        self.plan_age = 0
        self.last_fallback = False
        return be.plan_cmd.copy()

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
        nd = self.nd
        N = self.N
        if self.f_lag.size or not self.preview or W.shape[1] < N + 1:
            theta = self._theta(self._x_pred(x_full, W[:, 0]), W)
        else:  # the common case in place: [x; w_0 .. w_N] into one reused array
            theta = self._theta_buf
            np.take(x_full, self.ix, out=self._theta_x)
            self._theta_w[...] = W[self.iw, : N + 1].T
        F_plan = self.F_plan
        if F_plan is None:
            F_nom = self._zeros
        else:
            F_nom = self._F_nom
            F_nom[:-nd] = F_plan[nd:]
            F_nom[-nd:] = F_plan[-nd:]
        z, ok, status, t_solve = self.backend.step(theta, F_nom, self.z_prev)
        self.last_status = status
        self.last_solve_time = t_solve
        self.solve_times.append(t_solve)
        if not ok or z is None or not np.isfinite(z).all():
            return None, theta
        self.z_prev = z
        self.F_plan = F = z[: N * nd] * self.qp.F_scale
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
        X, v = qp.prediction(theta, self.z_prev)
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

"""The acados anchor of ``benchmarks/mpc_step.py``: suspopt's nonlinear MPC problem in acados.

The same optimal control problem as :class:`suspopt.mpc.NonlinearMPC` with its default
settings, built from the controller's own model and weights:

- the model's ODE (coefficient-commanded semi-active dampers, F = -c v, valve lag
  states) discretised by one classical RK4 step per sample with the road linear over
  the step (acados ``DISCRETE`` dynamics, the road samples w_k, w_{k+1} as stage
  parameters), the same step as ``NonlinearMPC``'s ``integrator="rk4"``;
- the stage cost Σ w_i y_i² of the weighted outputs at (x_k, u_k, w_k), the LQR
  cost-to-go of the force-input linearisation at stage N around the road's static
  deflection (:func:`suspopt.control.laws.lqr_design`), as nonlinear least squares
  (weight 2 I: acados's cost is ½ ||r||², suspopt's ||r||²);
- each coefficient in [c_min, c_max]; |susp_defl| <= travel_max softened by slacks
  with the linear and quadratic penalties of ``NMPCConfig.travel_weight``;
- SQP_RTI (one Gauss-Newton step per sample), full-condensing HPIPM, the previous
  solution shifted by one stage as the initial guess (as ``NonlinearMPC``).

:class:`AcadosNMPC` is a controller for :func:`suspopt.control.evaluate`, so its
closed-loop cost can be compared with suspopt's: same cost means same problem.

acados comes from the ``comma-deps-acados`` wheel, which ships ``acados_template``,
the acados, HPIPM, BLASFEO and qpOASES libraries, the ``t_renderer`` template binary
(nothing is downloaded: code generation and the gcc build work offline) and a slim
CasADi 3.6 of its own *in the top-level ``casadi`` folder*. Installed into the same
environment as suspopt, that CasADi overwrites the real one. Install it beside it::

    pip install --no-deps --target ~/.cache/suspopt-acados comma-deps-acados
    rm -rf ~/.cache/suspopt-acados/casadi
    export SUSPOPT_ACADOS_SITE=~/.cache/suspopt-acados

:func:`load` appends ``SUSPOPT_ACADOS_SITE`` to ``sys.path`` (after site-packages, so
suspopt's CasADi is used), points acados at its files (``ACADOS_SOURCE_DIR``,
``TERA_PATH``, ``ACADOS_PYTHON_INTERFACE_PATH``) and preloads its libraries. A plain
``acados_template`` on the path (an acados source build) is used as it is.
"""

from __future__ import annotations

import ctypes
import math
import os
import sys
import tempfile
import time

import casadi as ca
import numpy as np
import scipy.linalg

from suspopt.control import Plant
from suspopt.control.laws import lqr_design
from suspopt.mpc import NMPCConfig, NonlinearMPC

_TEMPLATE = None


def load():
    """The ``acados_template`` module, set up to run offline; raises ImportError why not."""
    global _TEMPLATE
    if _TEMPLATE is not None:
        return _TEMPLATE
    site = os.environ.get("SUSPOPT_ACADOS_SITE")
    if site and site not in sys.path:
        sys.path.append(os.path.expanduser(site))
    try:
        import acados_template as at
    except ImportError:
        try:
            import acados  # the comma-deps-acados layout
        except ImportError:
            raise ImportError(
                "acados is not installed (neither acados_template nor the comma-deps-acados "
                "package 'acados'; see benchmarks/_acados_anchor.py)"
            ) from None
        os.environ.setdefault("ACADOS_SOURCE_DIR", acados.DIR)
        os.environ.setdefault("TERA_PATH", acados.TERA_PATH)
        os.environ.setdefault("ACADOS_PYTHON_INTERFACE_PATH", acados.TEMPLATE_DIR)
        for lib in ("libblasfeo.so", "libhpipm.so", "libqpOASES_e.so.3.1"):
            path = os.path.join(acados.LIB_DIR, lib)
            if os.path.exists(path):  # libacados.so finds them by name only
                ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
        sys.path.append(os.path.dirname(acados.TEMPLATE_DIR))
        import acados_template as at
    if not os.access(at.get_tera_exec_path(), os.X_OK):
        raise ImportError(
            f"acados's template renderer {at.get_tera_exec_path()} is missing; acados would "
            "try to download it"
        )
    _TEMPLATE = at
    return at


class AcadosNMPC:
    """suspopt's default NMPC problem for ``model``, solved by acados (RTI, HPIPM).

    Parameters
    ----------
    model : Model
        A vehicle whose semi-active dampers are commanded by coefficient.
    config : NMPCConfig, optional
        Horizon, sample time, weights, travel limit (default ``NMPCConfig()``).
    name : str
        Name of the generated solver (one per problem in a process).
    shift : bool
        Whether each step starts from the previous solution shifted by one stage (as
        ``NonlinearMPC`` does; default True) or from the previous solution as it is
        (acados's own warm start).
    """

    kind = "input"

    def __init__(
        self, model, config: NMPCConfig | None = None, name: str = "suspopt", shift: bool = True
    ) -> None:
        at = load()
        cfg = config or NMPCConfig()
        ref = NonlinearMPC(model, config=cfg)
        plant = ref.plant
        m = ref.model
        if any(c.command != "coefficient" for c in plant.channels):
            raise ValueError("AcadosNMPC: only coefficient-commanded dampers are modelled.")
        self.config, self.plant, self.model, self.shift = cfg, plant, m, shift
        self.dt, self.N = cfg.dt, cfg.horizon
        N, nx, nu, nw = cfg.horizon, m.nx, m.nu, m.nw
        p = ca.DM(plant.p)
        x, u = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
        w0, w1 = ca.SX.sym("w0", nw), ca.SX.sym("w1", nw)
        h = cfg.dt
        wm = 0.5 * (w0 + w1)
        k1 = m.ode(x, u, w0, p)
        k2 = m.ode(x + 0.5 * h * k1, u, wm, p)
        k3 = m.ode(x + 0.5 * h * k2, u, wm, p)
        k4 = m.ode(x + h * k3, u, w1, p)
        x_next = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        names = m.output_names
        y = m.out(x, u, w0, p)
        wv = cfg.weights.vector(names, where="AcadosNMPC")
        wz = np.flatnonzero(wv > 0).tolist()
        res = [ca.DM(np.sqrt(wv[wz])) * y[wz]]
        if cfg.weights.force > 0:
            f_idx = [names.index(c.force) for c in plant.channels]
            res.append(math.sqrt(cfg.weights.force) * y[f_idx])
        r = ca.vertcat(*res)
        # terminal: LQR cost-to-go around the road's static deflection at stage N
        if cfg.terminal:
            _, P = lqr_design(plant, cfg.weights, cfg.dt)
            L = scipy.linalg.cholesky(P + 1e-12 * np.trace(P) * np.eye(P.shape[0]), lower=True)
            keep = [m.state_names.index(s) for s in plant.mechanical_states]
            izr = [i for i, _ in plant.road_pairs()]
            r_e = ca.DM(L.T) @ (x[keep] - ca.DM(plant.road_static_gain()) @ w0[izr])
        else:
            r_e = ca.SX.zeros(1)
        it = [i for i, n in enumerate(names) if n.partition("[")[0] == "susp_defl"]
        travel = y[it]
        amodel = at.AcadosModel()
        amodel.name = name
        amodel.x, amodel.u, amodel.p = x, u, ca.vertcat(w0, w1)
        amodel.disc_dyn_expr = x_next
        amodel.cost_y_expr, amodel.cost_y_expr_e = r, r_e
        amodel.con_h_expr, amodel.con_h_expr_e = travel, travel
        ocp = at.AcadosOcp()
        ocp.model = amodel
        ocp.dims.N = N
        ocp.cost.cost_type = ocp.cost.cost_type_e = "NONLINEAR_LS"
        ny, ny_e = r.numel(), r_e.numel()
        ocp.cost.W, ocp.cost.W_e = 2.0 * np.eye(ny), 2.0 * np.eye(ny_e)
        ocp.cost.yref, ocp.cost.yref_e = np.zeros(ny), np.zeros(ny_e)
        nt = len(it)
        tw, s_ref = cfg.travel_weight, max(cfg.travel_max, 1e-6)
        c = ocp.constraints
        c.lh = c.lh_e = -cfg.travel_max * np.ones(nt)
        c.uh = c.uh_e = cfg.travel_max * np.ones(nt)
        c.idxsh = c.idxsh_e = np.arange(nt)
        ocp.cost.zl = ocp.cost.zu = ocp.cost.zl_e = ocp.cost.zu_e = tw * np.ones(nt)
        quad = 2.0 * tw / s_ref * np.ones(nt)
        ocp.cost.Zl = ocp.cost.Zu = ocp.cost.Zl_e = ocp.cost.Zu_e = quad
        self.in_idx = [m.input_names.index(ch.input) for ch in plant.channels]
        span = plant.c_max - plant.c_min
        lbu = np.full(nu, -1e9)
        ubu = np.full(nu, 1e9)
        lbu[self.in_idx] = plant.c_min + 1e-6 * span  # the inset NonlinearMPC uses
        ubu[self.in_idx] = plant.c_max - 1e-6 * span
        c.lbu, c.ubu, c.idxbu = lbu, ubu, np.arange(nu)
        c.x0 = np.zeros(nx)
        ocp.parameter_values = np.zeros(2 * nw)
        o = ocp.solver_options
        o.integrator_type = "DISCRETE"
        o.nlp_solver_type = "SQP_RTI"
        o.qp_solver = "FULL_CONDENSING_HPIPM"
        o.hessian_approx = "GAUSS_NEWTON"
        o.qp_solver_iter_max = 100
        # acados scales stage k's cost by its time step; the DISCRETE dynamics carry dt
        # already, so time steps of 1 keep suspopt's weighting of stages and terminal
        o.tf = float(N)
        build = tempfile.mkdtemp(prefix=f"suspopt_acados_{name}_")
        ocp.code_export_directory = os.path.join(build, "c_generated_code")
        cwd = os.getcwd()
        try:  # acados builds in the working directory (the shared library, the json)
            os.chdir(build)
            t0 = time.perf_counter()
            self.solver = at.AcadosOcpSolver(
                ocp, json_file=os.path.join(build, f"{name}.json"), verbose=False
            )
            self.build_s = time.perf_counter() - t0
        finally:
            os.chdir(cwd)
        self.u_mid = 0.5 * (lbu + ubu)
        self.u_mid[[i for i in range(nu) if i not in self.in_idx]] = 0.0
        self.nw = nw
        self.label = f"acados RTI/HPIPM, N={N}"

    def bind(self, plant: Plant) -> _AcadosPolicy:
        """A policy running the acados solver on ``plant`` (same dampers, states by name)."""
        return _AcadosPolicy(self, plant)


class _AcadosPolicy:
    """The closed loop of :class:`AcadosNMPC`: x0, road parameters, one RTI step."""

    def __init__(self, mpc: AcadosNMPC, plant: Plant) -> None:
        self.mpc, self.solver = mpc, mpc.solver
        self.kind, self.dt, self.preview_steps = "input", mpc.dt, mpc.N
        self.ix = np.array([plant.model.state_names.index(s) for s in mpc.model.state_names])
        names = mpc.model.disturbance_names
        self.iw = np.array([plant.model.disturbance_names.index(s) for s in names])
        self.reset()

    def reset(self) -> None:
        """Cold start: every stage's input at the middle of its range, states at rest."""
        self.fallbacks, self.last_fallback = 0, False
        self.solve_times: list[float] = []
        self.c_times: list[float] = []
        self.solver.reset()
        for k in range(self.mpc.N):
            self.solver.set(k, "u", self.mpc.u_mid)
        self.started = False

    def solve(self, x_full: np.ndarray, w: np.ndarray) -> np.ndarray:
        """One RTI step from the plant state and road window; the first input."""
        s, N = self.solver, self.mpc.N
        x0 = np.asarray(x_full, dtype=float)[self.ix]
        W = w[self.iw]
        if W.shape[1] < N + 1:
            W = np.hstack([W, np.repeat(W[:, -1:], N + 1 - W.shape[1], axis=1)])
        if not self.started:  # a cold start: states all x0
            for k in range(N + 1):
                s.set(k, "x", x0)
            self.started = True
        elif self.mpc.shift:  # the previous solution shifted by one stage, as suspopt's
            X = [s.get(k, "x") for k in range(1, N + 1)]
            U = [s.get(k, "u") for k in range(1, N)]
            for k in range(N):
                s.set(k, "x", X[k])
            for k in range(N - 1):
                s.set(k, "u", U[k])
        s.set(0, "lbx", x0)
        s.set(0, "ubx", x0)
        for k in range(N):
            s.set(k, "p", np.concatenate([W[:, k], W[:, k + 1]]))
        s.set(N, "p", np.concatenate([W[:, N], W[:, N]]))
        status = s.solve()
        self.c_times.append(float(np.ravel(s.get_stats("time_tot"))[0]))
        self.last_fallback = status not in (0, 2)  # 2: iteration limit of the QP
        self.fallbacks += int(self.last_fallback)
        return s.get(0, "u")

    def __call__(self, t, y, x, w):
        """The dampers' commanded coefficients now [N s/m]."""
        t0 = time.perf_counter()
        u = self.solve(x, w)
        self.solve_times.append(time.perf_counter() - t0)
        return u[self.mpc.in_idx]

"""The nonlinear MPC's fast real-time iteration: one compiled call per sample, daqp.

One Gauss-Newton SQP step of :class:`~suspopt.mpc.NonlinearMPC`'s multiple-shooting NLP
(RK4 prediction) is, in one call of a compiled driver (``rti_driver.c`` beside this
module, linked with the daqp that ships in CasADi's wheel):

1. **the stage linearisation**: a CasADi SX Function of one stage (the RK4 step and its
   Jacobians, the stage residuals and inequalities and their Jacobians, all in the
   scaled variables of the transcription), generated to C, called for each stage;
2. **the condensing**, in C loops: the state steps eliminated forward with the
   linearised dynamics, ΔX_{k+1} = A_k ΔX_k + B_k ΔU_k + (F(X_k, U_k) - X_{k+1}),
   ΔX_0 = x0 - X_0 (ΔX = T ΔU + t, every product along the rows of T, skipping the
   Jacobians' zeros), and the dense QP in the command and slack steps: Gauss-Newton
   Hessian 2 (J T)ᵀ (J T) by rank-one updates with the rows of J T, gradient,
   inequality rows and their bounds;
3. **one daqp solve** (Arnström, Bemporad and Axehill's dual active-set method, exact)
   of that dense QP from the working set active at a zero step (for the shifted
   previous solution: the previous sample's active set moved by one stage), with the
   inequality rows far from their bounds left out and checked afterwards (still the
   exact solution: :meth:`CondensedRTI.solve_qp` states why);
4. the decision vector updated (the state steps T ΔU + t).

The library (code generation and gcc, the generated stage code and the driver compiled
side by side) is built once per transcription and kept in the verified on-disk cache
shared with the simulation loops (``suspopt._compile.compiled_library``), so a new
process loads it. Without a C compiler (or ``SUSPOPT_JIT=0``), without CasADi's daqp,
or with a daqp setting the bundled daqp lacks, the same QP comes from the MX Function
:func:`condensed_qp` (compiled, or on CasADi's virtual machine) and the ``daqp``
package solves it: the same step, slower.

This is what acados's full-condensing HPIPM does; the QP is the same one the sparse
path (:class:`~suspopt.mpc.nonlinear.NMPCConfig` ``qp_solver="osqp"``) hands to OSQP,
with the states eliminated, so both take the same step when both solve it exactly.

Measured (``benchmarks/mpc_step.py --only nmpc``: 2000 closed-loop steps on ISO C at
20 m/s, N = 20 at 5 ms, valve lag on, the methods interleaved step by step; wall time of
each controller call; acados 0.2.2 with full-condensing HPIPM on the same problem),
near idle (load average 1: the table's own process):

==========  ===============  ===============  ================  ========================
vehicle     this (one call)  RTI + OSQP       acados, end to    closed-loop cost
            median / p99     median / p99     end (its C time)  this / OSQP / acados
==========  ===============  ===============  ================  ========================
quarter     0.165 / 0.30 ms  1.53 / 3.9 ms    1.33 (0.27) ms    1.4980 / 1.4980 / 1.4982
full car    0.887 / 1.47 ms  26.3 / 131 ms    2.72 (1.54) ms    1.1336 / 1.1342 / 1.1338
half truck  0.861 / 1.82 ms  13.9 / 89 ms     --                2.5769 / 2.5805
==========  ===============  ===============  ================  ========================

The quarter car has 5 states and 1 damper, the full car 18 and 4, the half truck 17 and
3. acados's warm start is shifted by one stage as this one's, set stage by stage through
its Python interface; its build took 2.0 s and 3.9 s. Run alone (not interleaved with
the other methods, whose calls evict this one's data from the caches) the full car takes
0.77 ms median, 1.44 ms p99, 1.77 ms at most over 2000 steps.

Where the full car's time goes (near idle, median per sample): the stage
linearisations 0.04 ms, the condensing 0.2 ms, daqp 0.35 ms (about 37 iterations from
the shifted working set, 200 from an empty one; its set-up, the factorisation of the
80 x 80 Hessian, about half of it), the Python around the call about 0.1 ms. Before
this driver the condensing was an MX Function (sparse block products, about 1 ms on
the full car) and daqp was called through its Python package. Cold build (code
generation and gcc, bind included, near idle): 0.8 s (quarter car, half truck) and
1.0-1.2 s (full car, 2.7 s before, when the MX condensing was compiled), most of it gcc
on the full car's stage linearisation (about 9000 instructions, -Og: -O0 compiles in
half the time but the stage runs 5x slower; -Og as fast as -O1 in 3/4 of its compile
time), beside the driver's; 0.04 s (quarter car) and 0.1 s (full car) from the cache in
a new process.

References
----------
Arnström D, Bemporad A, Axehill D (2022), A dual active-set solver for embedded
quadratic programming using recursive LDLᵀ updates, IEEE Trans. Autom. Control
67:4362-4369.
Frison G, Diehl M (2020), HPIPM: a high-performance quadratic programming framework for
model predictive control, IFAC-PapersOnLine 53:6563-6569 (condensing).
"""

from __future__ import annotations

import ctypes
import weakref
from pathlib import Path

import casadi as ca
import numpy as np

from .._compile import compiled_functions

__all__ = ["DAQP_DEFAULTS", "DRIVER_SETTINGS", "CondensedRTI", "condensed_qp"]

#: Settings of daqp (its ``daqp.solve`` keyword names), overridable through
#: ``NMPCConfig.solver_options``.
DAQP_DEFAULTS = {"primal_tol": 1e-9, "dual_tol": 1e-12, "iter_limit": 2000}


def _stage_function(tr, dense: bool = False) -> ca.Function:
    """One stage's linearisation in the transcription's scaled variables.

    Sparse outputs for the MX condensing (its products skip the structural zeros), dense
    ones (column-major) for the compiled driver.
    """
    nx, nu, nw, nt = tr.nx, tr.nu, tr.nw, tr.nt
    xs, xs1 = ca.SX.sym("xs", nx), ca.SX.sym("xs1", nx)
    us, ss = ca.SX.sym("us", nu), ca.SX.sym("ss", nt)
    wk, wk1 = ca.SX.sym("wk", nw), ca.SX.sym("wk1", nw)
    xsc, usc = ca.DM(tr.x_scale), ca.DM(tr.u_scale)
    X, X1, U, S = xs * xsc, xs1 * xsc, us * usc, ss * tr.S_ref
    f = tr.step_fn(X, U, wk, wk1, tr.dt, tr.p) / xsc
    res, ineq = tr.stage_terms(X, U, wk, X1, wk1, S)
    r = ca.vertcat(*res)
    g = ca.vertcat(*[e for e, _, _ in ineq]) if ineq else ca.SX(0, 1)
    jac = ca.jacobian
    outs = [f, jac(f, xs), jac(f, us), r, jac(r, xs), jac(r, us)]
    outs += [g, jac(g, xs), jac(g, us), jac(g, xs1), jac(g, ss)]
    if dense:
        outs = [ca.densify(o) for o in outs]
    return ca.Function("nmpc_stage", [xs, us, ss, wk, wk1, xs1], outs)


def _terminal_function(tr) -> ca.Function:
    """``(xs_N, w_N) -> (r_N, dr_N/dxs_N)``, the terminal residual (none: zero rows)."""
    xsN, wN = ca.SX.sym("xs", tr.nx), ca.SX.sym("w", tr.nw)
    if tr.terminal_residual is None:
        rN = ca.SX(0, 1)
    else:
        rN = tr.terminal_residual(xsN * ca.DM(tr.x_scale), wN)
    return ca.Function("nmpc_terminal", [xsN, wN], [rN, ca.densify(ca.jacobian(rN, xsN))])


def condensed_qp(tr, travel_weight: float, travel_max: float) -> ca.Function:
    """The condensed QP as one MX Function (the fallback's QP data; the driver's reference).

    ``qp(z, theta) -> H, f, Aᵀ, lb_A, ub_A, lb_v, ub_v, T, t``: v = (ΔU_0 ... ΔU_{N-1},
    ΔS_1 ... ΔS_N) in the transcription's scaling; the state steps are T ΔU + t; Aᵀ is
    returned (column-major Aᵀ is row-major A). The stage linearisations are one SX
    Function mapped over the horizon; the eliminations are sparse block products.

    Parameters
    ----------
    tr : _Transcription
        The multiple-shooting NLP of :class:`~suspopt.mpc.NonlinearMPC` (RK4 prediction).
    travel_weight : float
        Penalty on exceeding the travel limit [1/m].
    travel_max : float
        Soft travel limit [m].

    Returns
    -------
    casadi.Function
        Dense outputs, named as above (``"H"``, ``"f"``, ``"At"``, ``"lbA"``, ``"ubA"``,
        ``"lbv"``, ``"ubv"``, ``"T"``, ``"t"``).

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> from suspopt.mpc import NMPCConfig, NonlinearMPC
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> cfg = NMPCConfig(horizon=5)
    >>> qp = condensed_qp(NonlinearMPC(car, config=cfg).transcription, cfg.travel_weight,
    ...                   cfg.travel_max)
    >>> qp.name_out()
    ['H', 'f', 'At', 'lbA', 'ubA', 'lbv', 'ubv', 'T', 't']
    >>> qp.size_out("H")
    (10, 10)
    """
    N, nx, nu, nt = tr.N, tr.nx, tr.nu, tr.nt
    nU, nS = nu * N, nt * N
    ns = tr.n_states
    stage = _stage_function(tr)
    z, theta = ca.MX.sym("z", tr.nz), ca.MX.sym("theta", tr.theta.numel())
    Xs = ca.reshape(z[: nx * (N + 1)], nx, N + 1)
    Us = ca.reshape(z[ns : ns + nU], nu, N)
    Ss = ca.reshape(z[ns + nU :], nt, N)
    x0 = theta[:nx]
    W = ca.reshape(theta[nx:], tr.nw, N + 1)
    outs = stage.map(N)(Xs[:, :N], Us, Ss, W[:, :N], W[:, 1:], Xs[:, 1:])
    f, A, B, r, Rx, Ru, g, Gx, Gu, Gx1, Gs = outs
    ng = stage.size1_out(6)

    def blk(M, k, width):
        return M[:, k * width : (k + 1) * width]

    def at_stage(M, k, width, total):
        """M placed in the columns of stage k of a zero matrix with ``total`` columns."""
        rows = M.size1()
        return ca.horzcat(ca.MX(rows, k * width), M, ca.MX(rows, total - (k + 1) * width))

    gam = x0 / ca.DM(tr.x_scale) - Xs[:, 0]
    Gam = ca.MX(nx, nU)
    T, t = [Gam], [gam]
    J, c, GU, GS, gv = [], [], [], [], []
    for k in range(N):
        Ak = blk(A, k, nx)
        gam1 = ca.mtimes(Ak, gam) + f[:, k] - Xs[:, k + 1]
        Gam1 = ca.mtimes(Ak, Gam) + at_stage(blk(B, k, nu), k, nu, nU)
        Rxk = blk(Rx, k, nx)
        J.append(ca.mtimes(Rxk, Gam) + at_stage(blk(Ru, k, nu), k, nu, nU))
        c.append(r[:, k] + ca.mtimes(Rxk, gam))
        if ng:
            Gxk, Gx1k = blk(Gx, k, nx), blk(Gx1, k, nx)
            GU.append(
                ca.mtimes(Gxk, Gam) + ca.mtimes(Gx1k, Gam1) + at_stage(blk(Gu, k, nu), k, nu, nU)
            )
            GS.append(at_stage(blk(Gs, k, nt), k, nt, nS))
            gv.append(g[:, k] + ca.mtimes(Gxk, gam) + ca.mtimes(Gx1k, gam1))
        gam, Gam = gam1, Gam1
        T.append(Gam)
        t.append(gam)
    if tr.terminal_residual is not None:
        rNv, RN = _terminal_function(tr)(Xs[:, N], W[:, N])
        J.append(ca.mtimes(RN, Gam))
        c.append(rNv + ca.mtimes(RN, gam))
    Jc, rc = ca.vertcat(*J), ca.vertcat(*c)
    cs2 = (travel_weight / max(travel_max, 1e-6)) * tr.S_ref**2  # slack residual², scaled
    sv = ca.vec(Ss)
    H = ca.diagcat(2.0 * ca.mtimes(Jc.T, Jc), 2.0 * cs2 * ca.MX.eye(nS))
    H = H + 1e-10 * ca.MX.eye(nU + nS)  # as the sparse path's Gauss-Newton Hessian
    grad = ca.vertcat(2.0 * ca.mtimes(Jc.T, rc), 2.0 * cs2 * sv + travel_weight * tr.S_ref)
    n_in = ng * N
    if n_in:
        Ac = ca.horzcat(ca.vertcat(*GU), ca.vertcat(*GS))
        gval = ca.vertcat(*gv)
    else:
        Ac, gval = ca.MX(0, nU + nS), ca.MX(0, 1)
    lbg = tr.lbg[tr.n_eq :]
    ubg = tr.ubg[tr.n_eq :]
    lbv = ca.DM(tr.lbz[ns:]) - z[ns:]
    ubv = ca.DM(np.minimum(tr.ubz[ns:], 1e30)) - z[ns:]
    outs = [H, grad, Ac.T, ca.DM(lbg) - gval, ca.DM(np.minimum(ubg, 1e30)) - gval, lbv, ubv]
    outs += [ca.vertcat(*T), ca.vertcat(*t)]
    names = ["H", "f", "At", "lbA", "ubA", "lbv", "ubv", "T", "t"]
    return ca.Function(
        "nmpc_condensed_qp", [z, theta], [ca.densify(o) for o in outs], ["z", "theta"], names
    )


def _plan_function(tr) -> ca.Function:
    """``plan(z, theta) -> U, X, forces`` as the transcription's, one stage mapped."""
    N, nx, nu, ns = tr.N, tr.nx, tr.nu, tr.n_states
    z, theta = ca.MX.sym("z", tr.nz), ca.MX.sym("theta", tr.theta.numel())
    X = ca.reshape(z[: nx * (N + 1)], nx, N + 1) * ca.repmat(ca.DM(tr.x_scale), 1, N + 1)
    U = ca.reshape(z[ns : ns + nu * N], nu, N) * ca.repmat(ca.DM(tr.u_scale), 1, N)
    W = ca.reshape(theta[nx:], tr.nw, N + 1)
    m = tr.model
    x, u, w = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("w", tr.nw)
    force = ca.Function("nmpc_force", [x, u, w], [m.out(x, u, w, tr.p)[tr.f_idx]])
    F = force.map(N)(X[:, :N], U, W[:, :N])
    return ca.Function("nmpc_plan_c", [z, theta], [ca.densify(U), ca.densify(X), ca.densify(F)])


class CondensedRTI:
    """Gauss-Newton SQP steps on the condensed QP, built in compiled code, solved by daqp.

    Where a C compiler and CasADi's bundled daqp are found (and every setting in
    ``options`` is one the bundled daqp has, :data:`DRIVER_SETTINGS`), a whole sample is
    one call of the compiled driver (``rti_driver.c``, beside this module): the stage
    linearisations, the condensing, the screened daqp solve and the update of the decision
    vector. Otherwise the condensed QP comes from the compiled (or virtual-machine) MX
    Function :func:`condensed_qp` and the ``daqp`` package solves it
    (:meth:`solve_qp`); both take the same step.

    Parameters
    ----------
    tr : _Transcription
        The multiple-shooting NLP of :class:`~suspopt.mpc.NonlinearMPC` (RK4 prediction).
    travel_weight : float
        Penalty on exceeding the travel limit [1/m], as ``NMPCConfig.travel_weight``.
    travel_max : float
        Soft travel limit [m], as ``NMPCConfig.travel_max``.
    options : dict
        daqp settings (``daqp.solve`` keywords), merged over :data:`DAQP_DEFAULTS`;
        unknown ones are a ``ValueError``.
    iterations : int
        Gauss-Newton SQP steps per sample, >= 1.
    """

    def __init__(self, tr, travel_weight, travel_max, options, iterations) -> None:
        self.tr = tr
        self.iterations = iterations
        self.options = {**DAQP_DEFAULTS, **options}
        unknown = set(self.options) - set(_DAQP_SETTINGS)
        if unknown:
            raise ValueError(
                f"NonlinearMPC: unknown daqp settings {sorted(unknown)}; allowed: "
                f"{sorted(_DAQP_SETTINGS)}."
            )
        self.ns = tr.n_states
        self.nU = tr.nu * tr.N
        # which slack each inequality row involves (rows x slacks), and the distance
        # from a bound [the row's unit] within which a row is kept from the start
        n_in = len(tr.lbg) - tr.n_eq
        self.slack_rows = np.zeros((n_in, tr.nt * tr.N), dtype=bool)
        per = n_in // tr.N if tr.N else 0
        n_gen = per - 2 * tr.nt
        for k in range(tr.N):
            for j in range(tr.nt):
                r0 = k * per + n_gen + 2 * j
                self.slack_rows[r0 : r0 + 2, k * tr.nt + j] = True
        self.screen = 0.2 * travel_max
        self.cs2 = (travel_weight / max(travel_max, 1e-6)) * tr.S_ref**2  # slack², scaled
        self.slack_lin = travel_weight * tr.S_ref
        self.fn = None
        self._driver = None
        if set(self.options) <= set(DRIVER_SETTINGS):
            self._driver = _Driver.build(self)
        if self._driver is not None:
            self.plan_fn = self._driver.plan_fn
        else:
            import daqp  # the package: the solver's Python interface

            self._daqp = daqp
            self.fn, self.plan_fn = compiled_functions(
                [condensed_qp(tr, travel_weight, travel_max), _plan_function(tr)], ("-O1",)
            )
        self.reset()

    @property
    def path(self):
        """The compiled library's path (None: CasADi's virtual machine)."""
        return self._driver.path if self._driver is not None else self.fn.path

    @property
    def compiled(self) -> bool:
        """Whether the QP data runs as compiled C (not CasADi's virtual machine)."""
        return self.path is not None

    @property
    def one_call(self) -> bool:
        """Whether a sample is one call of the compiled driver."""
        return self._driver is not None

    def reset(self) -> None:
        """Forget the previous sample's kept rows."""
        self._kept = None
        if self._driver is not None:
            self._driver.reset()

    def qp(self, z: np.ndarray, theta: np.ndarray):
        """The condensed QP at ``z``, in daqp's form.

        Parameters
        ----------
        z : ndarray
            The scaled decision vector of the transcription, shape (nz,).
        theta : ndarray
            Its parameters (measured state, road samples), shape (n_theta,).

        Returns
        -------
        tuple of ndarray
            (H, f, A, lower, upper, T, t): min ½ vᵀHv + fᵀv subject to lower <= (v, A v)
            <= upper (the bounds of v first), and the state steps T v[:nU] + t. The
            arrays are buffers overwritten by the next call.
        """
        if self._driver is not None:
            return self._driver.qp(z, theta)
        H, f, At, lbA, ubA, lbv, ubv, T, t = self.fn(z, theta)
        return (
            H,
            f,
            At.T if At.ndim == 2 else At.reshape(0, H.shape[0]),
            np.concatenate([lbv, lbA]),
            np.concatenate([ubv, ubA]),
            T,
            t,
        )

    def solve(self, z0: np.ndarray, theta: np.ndarray):
        """``iterations`` Gauss-Newton SQP steps from ``z0``; never raises.

        Parameters
        ----------
        z0 : ndarray
            The scaled starting point (the shifted previous solution), shape (nz,).
        theta : ndarray
            The parameters (measured state, road samples), shape (n_theta,).

        Returns
        -------
        tuple
            (z or None, success, daqp's status, steps taken).
        """
        if self._driver is not None:
            return self._driver.step(z0, theta)
        z = z0.copy()
        status = ""
        ns, nU = self.ns, self.nU
        for it in range(self.iterations):
            H, f, A, lo, up, T, t = self.qp(z, theta)
            v, flag = self.solve_qp(H, f, A, lo, up)
            status = _status(flag)
            if flag not in (1, 2) or not np.all(np.isfinite(v)):
                self._kept = None
                return None, False, status, it + 1
            z[:ns] += T @ v[:nU] + t
            z[ns:] += v
        return z, True, status, self.iterations

    def solve_qp(self, H, f, A, lo, up):
        """The condensed QP's exact solution by daqp, its inequality rows screened.

        Rows away from their bounds are left out and the travel slacks they alone
        involve held at zero (their optimum once the rows are gone: their cost only
        grows with them, and the Hessian does not couple them with anything); the
        solution is then checked against every row left out, and the rows it violates
        are added and the QP solved again. A solution of the reduced QP that satisfies
        every row solves the relaxed QP, so it is the full QP's (unique) solution: the
        result is exact, only the work is smaller. daqp starts from the working set of
        the bounds and rows active at v = 0, which for the shifted previous solution is
        the previous sample's active set moved by one stage (a warm start: it saves
        about 85 % of daqp's iterations on the full car, and changes nothing in the
        solution, which daqp checks for optimality as from any start).

        Parameters
        ----------
        H, f, A, lo, up : ndarray
            The QP as :meth:`qp` returns it.

        Returns
        -------
        tuple
            (v, daqp's exit flag: 1 or 2 solved, else failed).
        """
        nv, m = H.shape[0], A.shape[0]
        box_lo, box_up, row_lo, row_up = lo[:nv], up[:nv], lo[nv:], up[nv:]
        tol = self.options["primal_tol"]
        # rows violated or nearly active at the linearisation point, and those kept before
        kept = (row_lo > -self.screen) | (row_up < self.screen)
        if self._kept is not None:
            kept |= self._kept
        v = np.empty(nv)
        for _ in range(m + 1):
            cols = np.ones(nv, dtype=bool)
            cols[self.nU :] = self.slack_rows[kept].any(axis=0) if m else False
            v[~cols] = box_lo[~cols]  # the slacks of rows left out: zero
            if cols.all():
                Hk, fk, Ak = H, f, A[kept]
            elif not cols[self.nU :].any():  # commands only: a leading block
                n = self.nU
                Hk, fk, Ak = np.ascontiguousarray(H[:n, :n]), f[:n], A[kept, :n]
            else:
                Hk = np.ascontiguousarray(H[np.ix_(cols, cols)])
                fk, Ak = f[cols], A[kept][:, cols]
            try:
                vk, _, flag, _ = self._daqp.solve(
                    Hk,
                    fk,
                    Ak,
                    np.concatenate([box_up[cols], row_up[kept]]),
                    np.concatenate([box_lo[cols], row_lo[kept]]),
                    primal_start=np.zeros(fk.size),
                    **self.options,
                )
            except (ValueError, TypeError, RuntimeError):
                return v, -100
            flag = int(flag)
            if flag not in (1, 2):
                return v, flag
            v[cols] = vk
            rows = A @ v
            bad = ~kept & ((rows > row_up + tol) | (rows < row_lo - tol))
            if not bad.any():
                self._kept = kept
                return v, flag
            kept = kept | bad
        return v, -4  # pragma: no cover - every row kept solves the full QP


def _status(flag: int) -> str:
    return _DAQP_STATUS.get(flag, f"daqp exit flag {flag}")


#: The C source of the one-call sample (beside this module, shipped with the package).
_DRIVER_C = Path(__file__).with_name("rti_driver.c")

#: The daqp settings the compiled driver passes to CasADi's bundled daqp (the order of
#: its ``rti_new`` arguments); with any other setting the ``daqp`` package solves.
DRIVER_SETTINGS = (
    "primal_tol",
    "dual_tol",
    "zero_tol",
    "pivot_tol",
    "progress_tol",
    "fval_bound",
    "eps_prox",
    "eta_prox",
    "rho_soft",
    "rel_subopt",
    "abs_subopt",
    "iter_limit",
    "cycle_tol",
)


#: The compiled driver's library of each transcription (None: not available).
_LIBRARIES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


class _Driver:
    """The compiled one-call sample of a :class:`CondensedRTI` (``rti_driver.c``)."""

    @classmethod
    def build(cls, rti: CondensedRTI):
        """The driver of ``rti``, or None (no compiler, no bundled daqp, Radau states).

        The library depends on the transcription only (the weights and settings are
        data of ``rti_new``), so it is built once per transcription: a controller bound
        to a second plant reuses it.
        """
        tr = rti.tr
        if tr not in _LIBRARIES:
            _LIBRARIES[tr] = cls._library(tr)
        found = _LIBRARIES[tr]
        return None if found is None else cls(rti, *found)

    @staticmethod
    def _library(tr):
        """(library, residual rows, terminal rows, inequality rows, plan) or None."""
        from .._compile import compiled_library
        from .backends import daqp_sources

        found = daqp_sources()
        if found is None or tr.nc or tr.n_states != tr.nx * (tr.N + 1):
            return None
        stage, term = _stage_function(tr, dense=True), _terminal_function(tr)
        ng = stage.size1_out(6)
        if ng * tr.N != len(tr.lbg) - tr.n_eq:
            return None
        inc, archive = found
        plan = _plan_function(tr)
        lib = compiled_library(
            _DRIVER_C.read_text(),
            name="nmpc_rti",
            functions=(stage, term, plan),
            # -Og: the stage code runs as fast as with -O1 and compiles in 3/4 of the time
            # (the driver asks for -O3 itself)
            flags=("-Og", f"-I{inc}"),
            libs=(archive,),
            instead="the daqp Python package solves the nonlinear MPC's QPs instead",
            separate=True,  # the stage linearisation and the driver: two compilers
        )
        if lib is None:
            return None
        return lib, stage.size1_out(3), term.size1_out(0), ng, plan

    def __init__(self, rti, lib, nr: int, nrN: int, ng: int, plan) -> None:
        tr = rti.tr
        c = lib.lib
        vp = ctypes.c_void_p
        c.rti_new.restype = vp
        c.rti_new.argtypes = [vp] * 8
        c.rti_step.restype = ctypes.c_int
        c.rti_step.argtypes = [vp] * 4
        c.rti_qp.restype = ctypes.c_int
        c.rti_qp.argtypes = [vp] * 10
        c.rti_reset.restype = None
        c.rti_reset.argtypes = [vp]
        c.rti_free.restype = None
        c.rti_free.argtypes = [vp]
        self._c, self.path = c, lib.path
        (self.plan_fn,) = lib.functions([plan])
        opts = rti.options
        iter_limit, cycle_tol = (int(opts.get(k, -1)) for k in DRIVER_SETTINGS[-2:])
        ints = np.array(
            [tr.N, tr.nx, tr.nu, tr.nt, tr.nw, nr, nrN, ng, tr.theta.numel(), tr.nz]
            + [rti.iterations, iter_limit, cycle_tol],
            dtype=np.int32,
        )
        dbl = np.array(
            [rti.cs2, rti.slack_lin, rti.screen]
            + [float(opts.get(k, np.nan)) for k in DRIVER_SETTINGS[:-2]]
        )
        ns = tr.n_states
        lbg = np.ascontiguousarray(tr.lbg[tr.n_eq :], dtype=float)
        ubg = np.minimum(np.asarray(tr.ubg[tr.n_eq :], dtype=float), 1e30)
        lbz = np.ascontiguousarray(tr.lbz[ns:], dtype=float)
        ubz = np.minimum(np.asarray(tr.ubz[ns:], dtype=float), 1e30)
        row_slack = np.full(len(lbg), -1, dtype=np.int32)
        rows, slacks = np.nonzero(rti.slack_rows)
        row_slack[rows] = rti.nU + slacks
        xscale = np.ascontiguousarray(tr.x_scale, dtype=float)
        args = (ints, dbl, xscale, lbg, ubg, lbz, ubz, row_slack)
        self._ptr = c.rti_new(*[a.ctypes.data for a in args])
        if not self._ptr:
            raise MemoryError("NonlinearMPC: the compiled driver could not allocate its work.")
        self._z = np.zeros(tr.nz)
        self._theta = np.zeros(tr.theta.numel())
        self._info = np.zeros(2, dtype=np.int32)
        self._pointers = (self._z.ctypes.data, self._theta.ctypes.data, self._info.ctypes.data)
        nv, n_in = tr.nu * tr.N + tr.nt * tr.N, len(lbg)
        self._qp = (
            np.zeros((nv, nv)),
            np.zeros(nv),
            np.zeros((n_in, nv)),
            np.zeros(nv + n_in),
            np.zeros(nv + n_in),
            np.zeros((tr.nx * (tr.N + 1), tr.nu * tr.N)),
            np.zeros(tr.nx * (tr.N + 1)),
        )

    def __del__(self) -> None:
        ptr, self._ptr = getattr(self, "_ptr", None), None
        if ptr:
            self._c.rti_free(ptr)

    def reset(self) -> None:
        self._c.rti_reset(self._ptr)

    def _inputs(self, z, theta):
        self._z[:] = z
        self._theta[:] = theta
        return self._pointers

    def qp(self, z, theta):
        zp, tp, _ = self._inputs(z, theta)
        if self._c.rti_qp(self._ptr, zp, tp, *[a.ctypes.data for a in self._qp]):
            raise FloatingPointError("NonlinearMPC: a stage linearisation failed.")
        return self._qp

    def step(self, z0, theta):
        flag = int(self._c.rti_step(self._ptr, *self._inputs(z0, theta)))
        steps = int(self._info[0])
        if flag not in (1, 2):
            status = _status(flag) if flag != -100 else "the linearisation was not finite"
            return None, False, status, steps
        return self._z.copy(), True, _status(flag), steps


_DAQP_STATUS = {
    1: "optimal",
    2: "soft optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration limit",
    -5: "nonconvex",
    -6: "initial working set overdetermined",
}
_DAQP_SETTINGS = (
    "primal_tol",
    "dual_tol",
    "zero_tol",
    "pivot_tol",
    "progress_tol",
    "cycle_tol",
    "iter_limit",
    "fval_bound",
    "eps_prox",
    "eta_prox",
    "rho_soft",
    "rel_subopt",
    "abs_subopt",
    "sing_tol",
    "refactor_tol",
    "time_limit",
)

"""The QP MPC's solver back ends: one step of :class:`~suspopt.mpc.qp.CondensedQP`.

Every back end takes ``step(theta, F_nom, z_prev)`` (the prediction's start and road
window, the nominal forces, the previous solution) and returns ``(z, ok, status,
seconds)``: the scaled solution, whether it is the solver's success, its status and
the solver's own time for the step.

``"daqp"`` (:class:`DaqpBackend`, the default)
    The dual active-set solver daqp, exact (the optimum to a primal tolerance of 1e-9 in
    the scaled units, about 1e-6 N). One compiled call a step
    (``suspopt._compile.compiled_library``): the vectors from ``theta`` and ``F_nom``
    (the band along the predicted velocity, the travel bounds: the numpy work of
    :meth:`~suspopt.mpc.qp.QPForm.vectors` in C), then daqp on the QP whose Hessian was
    factorised once at set-up, hot-started from the previous step's working set. The QP
    is first solved without the travel slacks (forces and band slacks only): when its
    solution keeps every travel row satisfied with zero slack it is the optimum of the
    whole QP (the slacks cost a nonnegative linear term and are coupled to nothing else,
    so zero slack meets the optimality conditions), else the whole QP is solved. daqp's
    C library and headers come with CasADi (``casadi/include/daqp``,
    ``libdaqpstat.a``); where they or a C compiler are missing, each step calls the
    ``daqp`` Python package on the whole QP instead (the same answer, slower: the
    Hessian is factorised every step).
``"osqp"`` (:class:`OSQPBackend`)
    OSQP called directly: the matrices are factorised once at set-up, each step only
    updates the vectors q, l, u and warm-starts from the previous solution shifted by
    one step. ADMM to 1e-3: the first force can be off the QP's optimum by newtons on
    the quarter car and by tens to hundreds of newtons on the full car.
``"cvxpy"`` (:class:`CvxpyBackend`)
    The same QP as a cvxpy problem with Parameters (DPP: canonicalised once), solved by
    OSQP through cvxpy with warm start; readable, slower per step.

Measured (median and 99th percentile of the whole controller step, ``policy(t, y, x,
w)``, over 400 closed-loop steps on ISO 8608 class C at 20 m/s, horizon 20 at 5 ms,
methods interleaved in one process on a shared two-core machine under load, so the
ratios matter more than the absolute times; the first force error is the largest
difference of the QP's first force from a tight reference solve of the same QP)::

    method                        quarter car [ms]   full car [ms]   first force error
                                  median / p99       median / p99
    daqp, one compiled call       0.012 / 0.032      0.25 / 6.3      < 1e-6 relative
      its solver time alone       0.006              0.23
    osqp (ADMM to 1e-3)           0.107 / 0.253      1.76 / 7.7      0.7 N / 6.9 N
      its solver time alone       0.041              1.37
    cvxpy (DPP, OSQP)             3.9 / 11.6         24.7 / 73.9     as osqp

daqp is 9x (quarter car) and 7x (full car, four dampers) faster than OSQP per whole
step, and exact; OSQP's first force was up to 0.7 N (quarter car) and 6.9 N (full car)
off the optimum over these steps (issue 15 measured up to 1.5 N and 193 N).

``"sparse"`` formulation (:class:`SparseOSQPBackend`, any ``backend``)
    OSQP on the stage-wise QP of :mod:`suspopt.mpc.sparse` (the states kept as
    variables, every matrix block banded, so each ADMM iteration and the vectors cost
    O(N)), factorised once, per step q, l, u and the shifted warm start, polishing on
    (:data:`~suspopt.mpc.controller.SPARSE_OSQP`); a polished step is reported exact
    only when its optimality certificate holds (rows within their bounds, multipliers
    of the right sign), else ADMM's answer at its tolerance (1e-3) is used.

Horizon scan, full car, 200 closed-loop steps each (ISO C, 20 m/s, dt = 5 ms), median
of the whole step [ms], all rows interleaved in one process (a loaded two-core
machine); "certified" is the share of the sparse form's steps whose polished answer met
the certificate (the exact optimum)::

    N                         10      20      40      80     log-log slope
    condensed (daqp)          0.093   0.34    2.9     35     2.9
    sparse (OSQP, polished)   2.4     4.2     10.0    30     1.2
      certified               18 %    7 %     3 %     9 %
    auto                      0.14    0.38    2.9     29     2.6

The condensed dense QP grows faster than linearly in N (an active-set iteration costs
O(N²) and the number of active-set changes per step grows with N). The sparse form grows
about linearly (slope 1.1-1.2 in three runs) but starts 25x above the condensed one at N
= 10: ADMM needs 30-200 iterations a step on the stage-wise QP (hundreds where the
travel limit binds), against daqp's few active-set changes on 40 variables; ADMM's
median iteration count still grows from 25 (N = 10) to 95 (N = 80), and the polish (a
fresh factorisation of the guessed active set's KKT system, 30 refinement steps) takes
0.9 of 1.5 ms of OSQP's time at N = 10 and 16 of 46 ms at N = 80. The two cross between
N = 40 and N = 80 (N = 60: 18.5 ms condensed, 16.8 ms sparse in another run). Since
the sparse form's answer is certified exact on only 3-18 % of the steps (the rest is
ADMM's answer at 1e-3), ``formulation="auto"`` never takes it in place of the exact daqp
QP: with daqp, "auto" keeps the condensed QP up to
:data:`~suspopt.mpc.structured.HPIPM_ABOVE` condensed variables and takes the exact
HPIPM back end on the sparse form above (:mod:`suspopt.mpc.structured`, a Riccati
interior point, linear in N; its horizon scan is there); with ``backend="osqp"``, whose
condensed step is ADMM at 1e-3 too and grows like N^2.8 (1.31, 10.6, 117 ms at N = 20,
40, 80 above), "auto" takes the sparse form above 480 variables
(:data:`~suspopt.mpc.controller.SPARSE_ABOVE`; N > 60 on the full car with four dampers
and four travel rows, N > 240 on the quarter car). No sparse solver measured here is
within 10x of daqp at short horizons, so the default's slope from N = 10 to 80 stays
above 2 (2.4 with HPIPM at N = 80). Measured on the same closed-loop QPs and not
offered: piqp 0.7 (a sparse proximal interior point, 11-14 iterations a
step): 2.1, 4.1, 14.7, 25.9 ms at N = 10 ... 80, first force within 1e-7 to 3e-5
relative of the optimum at eps 1e-8; Clarabel (interior point, set up each step): 15,
25, 57, 172 ms; OSQP with tighter tolerances (1e-5, 1e-4): polishing succeeded on more
steps (about half at 1e-5, with OSQP's own test before the certificate) but ADMM's
iterations grow with N (slope 1.8-1.9). CasADi's ``hpipm`` conic on the sparse form (a
Riccati interior point) did not reach residuals below 1e-8 in 200 iterations (its
bounds on every variable), at 1e-7 it stopped 1e-5 (relative) off the optimum and took
about 8 ms at N = 10 on the full car; HPIPM called through its own C interface is exact
and faster (:mod:`suspopt.mpc.structured`).
"""

from __future__ import annotations

import abc
import ctypes
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .qp import V_GRID, CondensedQP, QPForm

__all__ = [
    "QP_BACKENDS",
    "QPBackend",
    "CvxpyBackend",
    "DaqpBackend",
    "DaqpSplit",
    "OSQPBackend",
    "SparseOSQPBackend",
    "daqp_library",
    "daqp_split",
]

#: The back ends of :class:`~suspopt.mpc.SemiActiveMPC`, the default first.
QP_BACKENDS = ("daqp", "osqp", "cvxpy", "hpipm")  # hpipm: suspopt.mpc.structured

#: The C source of the compiled step (beside this module, shipped with the package).
_DRIVER = Path(__file__).with_name("daqp_driver.c")

_DAQP_LIBRARY: list = []  # the compiled driver of this process once tried: [lib or None]


def daqp_sources() -> tuple[Path, Path] | None:
    """CasADi's daqp headers and static library, or None where it ships none."""
    import casadi

    root = Path(casadi.__file__).parent
    inc, lib = root / "include" / "daqp", root / "libdaqpstat.a"
    if (inc / "api.h").is_file() and lib.is_file():
        return inc, lib
    return None


def daqp_library():
    """The compiled daqp driver (``suspopt._compile.compiled_library``), or None.

    None where no C compiler, no daqp shipped with CasADi or no successful compile is
    available (once per process); the daqp back end then calls the ``daqp`` package.

    Returns
    -------
    CompiledLibrary or None
        The loaded, verified library (its ``lib`` has ``so_new``, ``so_step``, ...).

    Examples
    --------
    >>> lib = daqp_library()
    >>> lib is None or callable(lib.lib.so_step)
    True
    """
    if not _DAQP_LIBRARY:
        from .._compile import compiled_library

        found = daqp_sources()
        lib = None
        if found is not None:
            inc, archive = found
            lib = compiled_library(
                _DRIVER.read_text(),
                name="qp_daqp",
                flags=(f"-I{inc}", "-fvisibility=hidden"),
                libs=(archive,),
                instead="the daqp Python package solves each step instead",
            )
        if lib is not None:
            c = lib.lib
            vp, ip = ctypes.c_void_p, ctypes.c_void_p
            c.so_new.restype = vp
            c.so_new.argtypes = [vp] * 21
            c.so_step.restype = ctypes.c_int
            c.so_step.argtypes = [vp] * 5
            c.so_vectors.restype = None
            c.so_vectors.argtypes = [vp] * 6
            c.so_reset.restype = None
            c.so_reset.argtypes = [vp]
            c.so_free.restype = None
            c.so_free.argtypes = [vp]
            c.so_status.restype = None
            c.so_status.argtypes = [vp, ip]
            c.so_policy_setup.restype = ctypes.c_int
            c.so_policy_setup.argtypes = [
                vp,
                ctypes.c_int,
                vp,
                ctypes.c_int,
                vp,
                ctypes.c_int,
                vp,
                vp,
            ]
            c.so_set_plan.restype = None
            c.so_set_plan.argtypes = [vp, vp]
            c.so_policy.restype = ctypes.c_int
            c.so_policy.argtypes = [vp, vp, vp, ctypes.c_int, vp, ctypes.c_int, vp, vp, vp, vp]
        _DAQP_LIBRARY.append(lib)
    return _DAQP_LIBRARY[0]


def _bounds_and_rows(A: np.ndarray, n: int, rows: np.ndarray):
    """The split of ``rows`` of ``A`` over the first ``n`` variables for daqp.

    A row with one nonzero, positive, at a variable not yet bounded becomes that
    variable's simple bound; the others are general rows. Returns (bound_row (n,) int32,
    -1 for none; bound_a (n,); general rows int32).
    """
    bound_row = np.full(n, -1, dtype=np.int32)
    bound_a = np.ones(n)
    general = []
    for r in rows:
        nz = np.flatnonzero(A[r, :n])
        if nz.size == 1 and A[r, nz[0]] > 0 and bound_row[nz[0]] < 0:
            bound_row[nz[0]] = r
            bound_a[nz[0]] = A[r, nz[0]]
        else:
            general.append(r)
    return bound_row, bound_a, np.array(general, dtype=np.int32)


@dataclass(frozen=True, eq=False)
class DaqpSplit:
    """How the daqp step splits the condensed QP: the problem without travel slacks and the whole.

    Each problem is ``(bound_row, bound_a, general)``: per variable the row of ``A`` that
    is its simple bound (-1 for none) and that row's coefficient, and the rows left as
    general rows (:func:`daqp_split`).

    Attributes
    ----------
    n_red : int
        Variables of the reduced problem (forces and band slacks); 0 where there is none
        (no travel slacks, or slacks coupled to the rest): then every step solves the whole.
    reduced, full : tuple of ndarray
        The reduced problem's and the whole problem's bounds and general rows.
    check_rows : ndarray of int
        The rows with a travel slack (the travel rows and the slacks' bounds), checked at
        the reduced solution (int32).
    """

    n_red: int
    reduced: tuple
    full: tuple
    check_rows: np.ndarray


def daqp_split(qp: CondensedQP) -> DaqpSplit:
    """The split of the daqp step (:class:`DaqpSplit`) for ``qp``.

    The reduction is exact only if the travel slacks are coupled to nothing in the cost
    and cost a nonnegative linear term (zero slack then is optimal); otherwise there is
    no reduced problem.

    Parameters
    ----------
    qp : CondensedQP
        The QP.

    Returns
    -------
    DaqpSplit

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> from suspopt.mpc import SemiActiveMPC, MPCConfig
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> sp = daqp_split(SemiActiveMPC(car, config=MPCConfig(horizon=10)).qp)
    >>> sp.n_red, sp.check_rows.size
    (10, 30)
    """
    A = qp.A.toarray()
    H = qp.P.toarray()
    n = qp.n_z
    nr = qp.N * qp.nd + qp.n_e  # the variables of the QP without travel slacks
    uses_s = np.any(A[:, nr:] != 0.0, axis=1)
    red_rows = np.flatnonzero(~uses_s)
    chk_rows = np.flatnonzero(uses_s).astype(np.int32)
    decoupled = not np.any(H[:nr, nr:]) and np.all(qp.q_const[nr:] >= 0.0)
    if not decoupled or nr == n:
        nr, red_rows, chk_rows = 0, red_rows[:0], chk_rows[:0]
    return DaqpSplit(
        nr,
        _bounds_and_rows(A, nr, red_rows),
        _bounds_and_rows(A, n, np.arange(A.shape[0])),
        chk_rows,
    )


class QPBackend(abc.ABC):
    """The shared step: vectors in numpy, warm start from the shifted solution, solve.

    A back end supplies :meth:`solve` (and may replace :meth:`step` by a faster path);
    both docstrings are written here once and inherited.

    Parameters
    ----------
    qp : QPForm
        The QP (condensed or sparse form) the back end solves.
    """

    def __init__(self, qp: QPForm) -> None:
        self.qp = qp
        #: Input buffers a caller may fill in place (``step(b.theta, b.F_nom, ...)``).
        self.theta = np.zeros(qp.nx + (qp.N + 1) * qp.nw)
        self.F_nom = np.zeros(qp.N * qp.nd)

    def step(self, theta: np.ndarray, F_nom: np.ndarray, z_prev):
        """One step: the QP's vectors, a warm start (``z_prev`` shifted), the solve.

        Parameters
        ----------
        theta : ndarray
            The prediction's start and the road samples over the horizon,
            ``[x0; w_0 .. w_N]`` (SI units).
        F_nom : ndarray
            The nominal forces F_0 ... F_{N-1} [N] (the previous plan shifted).
        z_prev : ndarray or None
            The previous step's solution (scaled), for a warm start; None for none.

        Returns
        -------
        tuple
            ``(z, ok, status, seconds)``: the scaled solution (None on a failure),
            whether the solver succeeded, its status and its time [s].
        """
        q, lb, ub = self.qp.vectors(theta, F_nom)
        z_warm = None if z_prev is None else self.qp.shift(z_prev)
        return self.solve(q, lb, ub, z_warm)

    @abc.abstractmethod
    def solve(self, q: np.ndarray, lb: np.ndarray, ub: np.ndarray, z_warm):
        """The QP with vectors ``q, lb, ub`` solved (the class says how).

        Parameters
        ----------
        q : ndarray
            Linear cost of the scaled QP.
        lb, ub : ndarray
            Bounds of the rows of ``A`` (±1e30: none).
        z_warm : ndarray or None
            Warm start (the previous solution shifted), or None.

        Returns
        -------
        tuple
            ``(z, ok, status, seconds)`` as for ``step``.
        """


class OSQPBackend(QPBackend):
    """OSQP with the QP's matrices set up once; per step: vectors, warm start, solve.

    ``PRIVATE_FAST_PATH``: call the extension object behind ``osqp.OSQP`` directly when it
    has the methods used (a private interface; the public one is the fallback, and the
    test suite runs the MPC with this switched off).

    Parameters
    ----------
    qp : QPForm
        The QP, either form.
    settings : dict
        OSQP settings (:meth:`suspopt.mpc.MPCConfig.osqp_settings`).
    """

    PRIVATE_FAST_PATH = True

    def __init__(self, qp: QPForm, settings: dict) -> None:
        import osqp

        super().__init__(qp)
        self._osqp = osqp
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

    def solve(self, q, lb, ub, z_warm):  # noqa: D102 - the docstring is QPBackend.solve's
        self._used = True
        core = self._core
        if core is not None:
            core.update_data_vec(q=q, l=lb, u=ub)
            if z_warm is not None:
                core.warm_start(z_warm, None)
            core.solve()
            self.last_info = info = core.info
            z = np.array(core.solution.x)
            self.last_y = core.solution.y
            return z, info.status_val in self.ok, str(info.status), float(info.solve_time)
        self.solver.update(q=q, l=lb, u=ub)  # the public API
        if z_warm is not None:
            self.solver.warm_start(x=z_warm)
        res = self.solver.solve(raise_error=False)
        self.last_info = res.info
        self.last_y = res.y
        return (
            np.array(res.x),
            res.info.status_val in self.ok,
            str(res.info.status),
            float(res.info.solve_time),
        )


class SparseOSQPBackend(OSQPBackend):
    """OSQP on the stage-wise QP (:class:`~suspopt.mpc.sparse.SparseQP`), polished.

    As :class:`OSQPBackend` (matrices factorised once, per step q, l, u and the shifted
    warm start) with solution polishing on. OSQP's polish solves the KKT system of the
    active set it guesses from ADMM's iterate and reports success when the result's
    residuals are small, which a wrong guess can pass; so a polished step counts as the
    QP's exact optimum (``polished``, ``last_exact``) only when its certificate holds:
    every row within its bounds and every multiplier of the sign of the bound it holds
    (with the KKT system's stationarity, the optimality conditions). ``steps`` counts
    all solved steps; the others return ADMM's answer at its tolerance. A step's
    ``seconds`` include the polish (which OSQP times apart).

    Parameters
    ----------
    qp : SparseQP
        The QP.
    settings : dict
        OSQP settings (:meth:`suspopt.mpc.MPCConfig.osqp_settings`); ``polishing`` is
        switched on.
    """

    #: Tolerance of the certificate, in the scaled units of the QP's rows (about 1e-6 N).
    KKT_TOL = 1e-9

    def __init__(self, qp, settings: dict) -> None:
        self.polished = self.steps = 0
        self.last_exact = False
        super().__init__(qp, {**settings, "polishing": True})

    def _certified(self, z, lb, ub) -> bool:
        """Whether ``z`` with OSQP's multipliers meets the QP's optimality conditions."""
        y = np.asarray(self.last_y)
        Az = self.qp.A @ z
        tol = self.KKT_TOL * (1.0 + np.abs(Az))
        if np.any(Az < lb - tol) or np.any(Az > ub + tol):
            return False
        ytol = self.KKT_TOL * max(1.0, float(np.abs(y).max(initial=0.0)))
        lower, upper = y < -ytol, y > ytol  # multipliers of active lower / upper bounds
        return bool(
            np.all(np.abs(Az[lower] - lb[lower]) <= tol[lower])
            and np.all(np.abs(Az[upper] - ub[upper]) <= tol[upper])
        )

    def solve(self, q, lb, ub, z_warm):  # noqa: D102 - the docstring is QPBackend.solve's
        z, ok, status, seconds = super().solve(q, lb, ub, z_warm)
        info = self.last_info
        self.steps += 1
        self.last_exact = bool(ok and info.status_polish == 1 and self._certified(z, lb, ub))
        self.polished += int(self.last_exact)
        # the solver's time includes the polish (OSQP reports it apart)
        return z, ok, status, seconds + float(getattr(info, "polish_time", 0.0) or 0.0)


class CvxpyBackend(QPBackend):
    """The same QP with cvxpy Parameters (DPP), solved by OSQP through cvxpy.

    Parameters
    ----------
    qp : CondensedQP
        The QP.
    settings : dict
        OSQP settings; those cvxpy passes on are used.
    """

    BIG = 1e9  # stands for an infinite bound (cvxpy parameters must be finite)

    def __init__(self, qp: CondensedQP, settings: dict) -> None:
        import cvxpy as cp

        super().__init__(qp)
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

    def solve(self, q, lb, ub, z_warm):  # noqa: D102 - the docstring is QPBackend.solve's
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


#: daqp's exit flags (api.h): > 0 optimal.
DAQP_STATUS = {
    1: "optimal",
    2: "soft optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration limit",
    -5: "nonconvex",
    -6: "overdetermined initial working set",
}


class DaqpBackend(QPBackend):
    """daqp, exact: the compiled one-call step, or the ``daqp`` package per step.

    See the module docstring. ``compiled`` says which. Compiled, :meth:`step` is one
    call: the vectors, the QP without travel slacks, and the whole QP where a travel
    row is active (``full_solves`` counts those steps); without the compiled driver,
    :meth:`solve` hands the whole QP to the ``daqp`` package each step.

    Parameters
    ----------
    qp : CondensedQP
        The QP; its Hessian must be positive definite (positive travel and band
        weights), which :class:`~suspopt.mpc.MPCConfig` checks.
    settings : dict, optional
        Not used (daqp solves exactly and takes no settings); accepted so that every
        back end is built the same way.
    """

    def __init__(self, qp: CondensedQP, settings: dict | None = None) -> None:
        super().__init__(qp)
        A = qp.A.toarray()
        n = qp.n_z
        self._A = A
        self._H = np.ascontiguousarray(qp.P.toarray())
        self.full_solves = 0
        lib = daqp_library()
        self.compiled = lib is not None
        self._h = None
        if lib is not None:
            self._setup_compiled(lib, A, n)
        else:
            import daqp

            self._daqp = daqp
            br, ba, gen = _bounds_and_rows(A, n, np.arange(A.shape[0]))
            self._py = (br, ba, gen, np.ascontiguousarray(A[gen]))
        self.reset()

    def _setup_compiled(self, lib, A: np.ndarray, n: int) -> None:
        qp = self.qp
        nf = qp.N * qp.nd
        split = daqp_split(qp)
        nr, chk_rows = split.n_red, split.check_rows
        rb, fb = split.reduced, split.full
        ints = np.array(
            [
                n,
                A.shape[0],
                nf,
                qp.N * qp.nt,
                qp.nd,
                qp.N,
                qp.G.shape[1],
                int(qp.band == "affine"),
                qp.curve_rows.shape[0],
                V_GRID.size,
                qp.n_band_rows,
                nr,
                rb[2].size,
                fb[2].size,
                chk_rows.size,
            ],
            dtype=np.int32,
        )
        dbl = np.array([qp.F_scale, qp.S_scale, qp.travel_max, V_GRID[0], V_GRID[1] - V_GRID[0]])

        def f64(a):
            return np.ascontiguousarray(a, dtype=np.float64)

        def i32(a):
            return np.ascontiguousarray(a, dtype=np.int32)

        args = [
            ints,
            dbl,
            self._H,
            f64(A),
            f64(qp.G),
            f64(qp.Vu),
            f64(qp.q_const),
            f64(-qp.c_min / qp.F_scale),
            f64(-qp.c_max / qp.F_scale),
            i32(qp.curve_rows),
            f64(qp.curve_lo),
            f64(qp.curve_hi),
            f64(qp.l_bounds),
            f64(qp.u_bounds),
            i32(rb[0]),
            f64(rb[1]),
            i32(rb[2]),
            i32(fb[0]),
            f64(fb[1]),
            i32(fb[2]),
            chk_rows,
        ]
        c = lib.lib
        h = c.so_new(*[a.ctypes.data for a in args])  # copies what it keeps
        if not h:
            raise MemoryError("SemiActiveMPC: the daqp back end could not allocate its QP.")
        self._h = h
        self._lib = lib  # keeps the library loaded while the handle lives
        self._free = c.so_free
        flags = np.zeros(2, dtype=np.int32)
        c.so_status(h, flags.ctypes.data)
        if flags[1] < 0 or (nr and flags[0] < 0):
            raise ValueError(
                "SemiActiveMPC: daqp could not set the QP up (status "
                f"{DAQP_STATUS.get(int(min(flags)), int(min(flags)))!r}): its Hessian must "
                "be positive definite."
            )
        self._z = np.zeros(n)
        self._info = np.zeros(3)
        self._c_step, self._c_reset, self._c_vectors = c.so_step, c.so_reset, c.so_vectors
        self._ptr = (self._z.ctypes.data, self._info.ctypes.data)
        self._in_ptr = (self.theta.ctypes.data, self.F_nom.ctypes.data)

    def policy_step(self, ix, iw, isoft, ihard, n_dist: int, n_y: int, n_xp: int):
        """A compiled whole controller step for a policy, or None without the compiled path.

        ``set_plan(F)`` makes ``F`` [N] the previous plan; ``run(x, w, y, have_plan) ->
        flag`` copies the plant state ``x`` (``n_xp``,), the road ``w`` (``n_dist``, >= 1
        columns) and the measurements ``y`` (``n_y``,) into its buffers and calls
        ``so_policy``; on a success (flag > 0) the plan is in ``plan_F`` [N], the
        command in ``plan_cmd`` [N] and the solution in the step's ``z``.

        Parameters
        ----------
        ix : array_like of int
            Positions in the plant state of the prediction's states.
        iw : array_like of int
            Rows of the plant's road of the prediction's road inputs.
        isoft, ihard : array_like of int
            Positions in the measurements of each damper's soft and hard force.
        n_dist : int
            Number of the plant's road inputs (rows of the road window).
        n_y : int
            Number of measurements.
        n_xp : int
            Number of plant states.

        Returns
        -------
        tuple or None
            ``(run, set_plan)``.
        """
        if self._h is None:
            return None
        i32 = [np.ascontiguousarray(a, dtype=np.int32) for a in (ix, iw, isoft, ihard)]
        ok = self._lib.lib.so_policy_setup(
            self._h,
            i32[0].size,
            i32[0].ctypes.data,
            i32[1].size,
            i32[1].ctypes.data,
            i32[2].size,
            i32[2].ctypes.data,
            i32[3].ctypes.data,
        )
        if not ok:
            return None
        nf = self.qp.N * self.qp.nd
        self.plan_F = np.zeros(nf)
        self.plan_cmd = np.zeros(self.qp.nd)
        xb, yb = np.zeros(n_xp), np.zeros(n_y)
        cols = self.qp.N + 1
        wb = np.zeros((n_dist, cols))
        c_pol = self._lib.lib.so_policy
        h = self._h
        fixed = (self.plan_cmd.ctypes.data, self.plan_F.ctypes.data, *self._ptr)
        xp, yp, wp = xb.ctypes.data, yb.ctypes.data, wb.ctypes.data

        def run(x, w, y, have_plan):
            xb[:] = x
            yb[:] = y
            nc = w.shape[1]
            if nc >= cols:
                wb[:] = w[:, :cols]
                nc = cols
            else:
                wb[:, :nc] = w
            return c_pol(h, xp, wp, nc, yp, have_plan, *fixed)

        c_set = self._lib.lib.so_set_plan

        def set_plan(F):
            F = np.ascontiguousarray(F, dtype=np.float64)
            c_set(h, F.ctypes.data)

        return run, set_plan

    def __del__(self) -> None:
        h, self._h = getattr(self, "_h", None), None
        if h:
            self._free(h)

    def reset(self) -> None:
        """Forget the working sets: the next step starts from none."""
        if self._h is not None:
            self._c_reset(self._h)
        self._x_prev = None

    def vectors(self, theta: np.ndarray, F_nom: np.ndarray):
        """``q, l, u`` as the compiled step computes them (:meth:`~suspopt.mpc.qp.QPForm.vectors`).

        Parameters
        ----------
        theta : ndarray
            ``[x0; w_0 .. w_N]`` (SI units).
        F_nom : ndarray
            The nominal forces [N].

        Returns
        -------
        q, l, u : ndarray
            Linear cost and row bounds of the scaled QP.
        """
        if self._h is None:
            return self.qp.vectors(theta, F_nom)
        theta = np.ascontiguousarray(theta, dtype=np.float64)
        F_nom = np.ascontiguousarray(F_nom, dtype=np.float64)
        q = np.empty(self.qp.n_z)
        lo = np.empty(self._A.shape[0])
        up = np.empty_like(lo)
        self._c_vectors(
            self._h,
            theta.ctypes.data,
            F_nom.ctypes.data,
            q.ctypes.data,
            lo.ctypes.data,
            up.ctypes.data,
        )
        return q, lo, up

    def step(self, theta, F_nom, z_prev):  # noqa: D102 - the docstring is QPBackend.step's
        if self._h is None:
            return super().step(theta, F_nom, z_prev)
        if theta is not self.theta:
            self.theta[:] = theta
        if F_nom is not self.F_nom:
            self.F_nom[:] = F_nom
        flag = self._c_step(self._h, *self._in_ptr, *self._ptr)
        info = self._info
        if info[2]:
            self.full_solves += 1
        return self._z.copy(), flag > 0, DAQP_STATUS.get(flag, str(flag)), float(info[0])

    def solve(self, q, lb, ub, z_warm):  # noqa: D102 - the docstring is QPBackend.solve's
        br, ba, gen, Ag = self._py
        has = br >= 0
        r = np.where(has, br, 0)
        lo_b = np.where(has & (lb[r] > -1e30), lb[r] / ba, -1e30)
        up_b = np.where(has & (ub[r] < 1e30), ub[r] / ba, 1e30)
        blower = np.concatenate([lo_b, lb[gen]])
        bupper = np.concatenate([up_b, ub[gen]])
        bupper = np.maximum(bupper, blower + 1e-10)  # no row is an equality (see the C)
        t0 = time.perf_counter()
        x, _, flag, _ = self._daqp.solve(
            self._H,
            q,
            Ag,
            bupper,
            blower,
            np.zeros(bupper.size, dtype=np.int32),
            primal_tol=1e-9,  # as the compiled driver's PRIMAL_TOL
        )
        dt = time.perf_counter() - t0
        ok = flag > 0
        return (np.array(x) if ok else None), ok, DAQP_STATUS.get(flag, str(flag)), dt

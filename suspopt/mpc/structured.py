"""HPIPM on the MPC's stage-wise QP: an exact interior point whose cost grows linearly in N.

HPIPM (the high-performance interior point of acados; its library and BLASFEO ship with
CasADi, ``casadi/libhpipm.so``) solves QPs in optimal-control form, stage k = 0 ... N
with controls u_k and states x_k::

    min  Σ_k ½ [u_k; x_k]ᵀ [R_k S_k; S_kᵀ Q_k] [u_k; x_k] + r_kᵀ u_k + q_kᵀ x_k
    s.t. x_{k+1} = A_k x_k + B_k u_k + b_k,   lbu_k <= u_k[idxbu_k] <= ubu_k,
         lg_k <= C_k x_k + D_k u_k <= ug_k,

each interior-point iteration a Riccati recursion over the stages: O(N) work. The
sparse QP of :mod:`suspopt.mpc.sparse` is put in that form without changing it:
u_k = [F_k, e_k, s_k] (forces, band slacks, travel slacks), x_k the predicted state
(x_0 is not a variable: nx_0 = 0 and b_0 carries Φ x_0), the rows of one variable
become its bounds, the band rows (the affine band: F_k, e_k and v_k from x_k) stage k's
general rows, and the travel rows at x_{k+1}, which also hold s_k, are written in
stage k's variables by the prediction, x_{k+1} = Φ x_k + Γ F_k + b_k (so their bounds
move by the row's b_k part each step). A row bound of ±1e30 is absent (HPIPM's masks),
so no artificial bound enters. Per step only the vectors (q, r, b and the bounds)
change; they are copied into HPIPM with its per-stage setters, through ``ctypes`` (no
compiler needed), and HPIPM runs to 1e-10 on the constraints' and the complementarity
residuals and to 1e-8 on stationarity (mode "balance").

Measured (full car of ``benchmarks/mpc_step.py``, 400 closed-loop steps on ISO C at
20 m/s, dt = 5 ms, methods interleaved in one process on a loaded two-core machine:
ratios matter more than absolute times). Median of the whole controller step [ms]::

    N                               10      20      40      56      80    slope 10..80
    HPIPM (backend="hpipm")         1.66    3.10    7.41    11.1    17.3   1.14
    condensed daqp (the default)    0.108   0.272   2.29    10.9    38.0   2.85
    sparse OSQP, polished           1.55    3.47    9.99    16.7    25.0   1.36

HPIPM took 10-17 iterations a step (more with N), never failed, and its first force
was within 3e-7 (relative) of the condensed daqp QP's exact optimum at every step of
the scan; OSQP's is exact only where its polish is certified. Of HPIPM's step, the
solver call is 1.0, 2.5, 4.7, 11 ms at N = 10, 20, 40, 80 ("speed" mode, another run);
the rest is numpy (the sparse QP's vectors, about 0.1 ms) and the per-stage ``ctypes``
calls (about 1 µs each, 7 per stage). Its iteration costs about 10 µs per stage with
CasADi's BLASFEO, which is built without AVX: the same calls into acados's HPIPM and
BLASFEO (an AVX2 build) took 0.50, 1.05, 2.40, 5.34 ms, half. So HPIPM is exact and
about linear in N but slower than the condensed daqp QP up to N = 56 on the full car
and faster beyond (2.2x at N = 80); ``MPCConfig(formulation="auto")`` therefore takes
this back end on the sparse form above :data:`HPIPM_ABOVE` condensed decision variables
(:func:`hpipm_preferred`). CasADi's own ``conic("hpipm")`` plugin reaches the same
answers but boxes every variable (infinite bounds replaced by ``inf``: 1e8 stalls the
iteration at 1e-9, 1e4 converges) and allocates HPIPM's workspace each call: 2.3, 3.8,
8.6, 17.3 ms a call at N = 10 ... 80, so it is not used.
"""

from __future__ import annotations

import ctypes
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from .backends import QPBackend
from .sparse import SparseQP

__all__ = ["HPIPM_ABOVE", "HPIPM_STATUS", "HpipmBackend", "hpipm_library", "hpipm_preferred"]

#: ``formulation="auto"`` with the daqp back end takes HPIPM on the sparse form when the
#: condensed QP would have more decision variables than this (N (nd + nt) with the box
#: band): the crossover with the condensed daqp QP measured on the full car (equal step
#: times at N = 56 with four dampers and four travel rows; see the module docstring).
HPIPM_ABOVE = 448

#: HPIPM's exit flags (``d_ocp_qp_ipm_get_status``).
HPIPM_STATUS = {
    0: "optimal",
    1: "iteration limit",
    2: "minimum step length",
    3: "NaN in the computation",
    4: "inconsistent equality constraints",
}

#: HPIPM's mode (enum hpipm_mode: speed_abs, speed, balance, robust), its tolerances on
#: the residuals (equalities, inequalities, complementarity; stationarity, whose scale
#: is the cost's gradient: up to 1e4 on the travel slacks, where 1e-10 is below rounding
#: and the iteration stalls at 1e-10 to 6e-10) and its iteration limit.
MODE = 2  # balance: "speed" stalled on some affine-band QPs that this solves in 16 iterations
TOL = 1e-10
TOL_STAT = 1e-8
ITER_MAX = 100

_BIG = 1e29  # a bound at or beyond it (the QP's ±1e30) is absent
_LIB: list = []  # HPIPM of this process once loaded: [CDLL or None]


def hpipm_library():
    """CasADi's HPIPM library loaded through ``ctypes``, or None where it is missing.

    Returns
    -------
    ctypes.CDLL or None
        The library with the functions used typed (once per process).

    Examples
    --------
    >>> lib = hpipm_library()
    >>> lib is None or callable(lib.d_ocp_qp_ipm_solve)
    True
    """
    if not _LIB:
        _LIB.append(_load())
    return _LIB[0]


def _load():
    try:
        import casadi
    except ImportError:  # pragma: no cover - casadi is a dependency
        return None
    root = Path(casadi.__file__).parent
    try:
        ctypes.CDLL(str(root / "libblasfeo.so"), mode=ctypes.RTLD_GLOBAL)
        lib = ctypes.CDLL(str(root / "libhpipm.so"))
    except OSError:
        return None
    vp, i, sz = ctypes.c_void_p, ctypes.c_int, ctypes.c_size_t
    typed = {
        "d_ocp_qp_dim_strsize": (sz, []),
        "d_ocp_qp_dim_memsize": (sz, [i]),
        "d_ocp_qp_dim_create": (None, [i, vp, vp]),
        "d_ocp_qp_strsize": (sz, []),
        "d_ocp_qp_memsize": (sz, [vp]),
        "d_ocp_qp_create": (None, [vp, vp, vp]),
        "d_ocp_qp_sol_strsize": (sz, []),
        "d_ocp_qp_sol_memsize": (sz, [vp]),
        "d_ocp_qp_sol_create": (None, [vp, vp, vp]),
        "d_ocp_qp_ipm_arg_strsize": (sz, []),
        "d_ocp_qp_ipm_arg_memsize": (sz, [vp]),
        "d_ocp_qp_ipm_arg_create": (None, [vp, vp, vp]),
        "d_ocp_qp_ipm_arg_set_default": (None, [i, vp]),
        "d_ocp_qp_ipm_ws_strsize": (sz, []),
        "d_ocp_qp_ipm_ws_memsize": (sz, [vp, vp]),
        "d_ocp_qp_ipm_ws_create": (None, [vp, vp, vp, vp]),
        "d_ocp_qp_ipm_solve": (None, [vp, vp, vp, vp]),
        "d_ocp_qp_ipm_get_status": (None, [vp, vp]),
        "d_ocp_qp_ipm_get_iter": (None, [vp, vp]),
        "d_ocp_qp_sol_get_u": (None, [i, vp, vp]),
        "d_ocp_qp_sol_get_x": (None, [i, vp, vp]),
    }
    for f in ("nx", "nu", "nbx", "nbu", "ng"):
        typed[f"d_ocp_qp_dim_set_{f}"] = (None, [i, i, vp])
    for f in ("tol_stat", "tol_eq", "tol_ineq", "tol_comp", "iter_max", "warm_start"):
        typed[f"d_ocp_qp_ipm_arg_set_{f}"] = (None, [vp, vp])
    for f in ("A", "B", "b", "Q", "S", "R", "q", "r", "C", "D", "idxbu"):
        typed[f"d_ocp_qp_set_{f}"] = (None, [i, vp, vp])
    for f in ("lbu", "ubu", "lg", "ug"):
        typed[f"d_ocp_qp_set_{f}"] = (None, [i, vp, vp])
        typed[f"d_ocp_qp_set_{f}_mask"] = (None, [i, vp, vp])
    try:
        for name, (res, args) in typed.items():
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = res, args
    except AttributeError:  # another HPIPM without these functions
        return None
    return lib


def hpipm_preferred(n_condensed: int) -> bool:
    """Whether ``formulation="auto"`` takes HPIPM on the sparse form (the daqp back end).

    Parameters
    ----------
    n_condensed : int
        Number of decision variables of the condensed QP (forces and slacks).

    Returns
    -------
    bool
        ``n_condensed > HPIPM_ABOVE`` and HPIPM loads.

    Examples
    --------
    >>> hpipm_preferred(20 * (4 + 4))
    False
    """
    return int(n_condensed) > HPIPM_ABOVE and hpipm_library() is not None


class _Buffer:
    """Memory for one HPIPM object: its struct and its own memory, kept alive together."""

    def __init__(self, strsize: int, memsize: int) -> None:
        self.struct = ctypes.create_string_buffer(max(int(strsize), 1))
        self.mem = ctypes.create_string_buffer(max(int(memsize), 1))


def _ptr(a: np.ndarray, offset: int = 0):
    return ctypes.c_void_p(a.ctypes.data + 8 * int(offset))


class HpipmBackend(QPBackend):
    """HPIPM on a :class:`~suspopt.mpc.sparse.SparseQP` (see the module docstring).

    ``step(theta, F_nom, z_prev)`` is the back ends' shared one
    (:class:`~suspopt.mpc.backends.QPBackend`): ``z`` the sparse QP's scaled solution; the
    interior point starts afresh each step (the warm start is not used). ``iterations``
    holds the last step's count.

    Parameters
    ----------
    qp : SparseQP
        The QP.
    settings : dict, optional
        Not used (HPIPM's tolerances are fixed: ``TOL``, ``TOL_STAT``);
        accepted so that every back end is built alike.

    Raises
    ------
    ImportError
        CasADi's HPIPM library is not found.
    """

    def __init__(self, qp: SparseQP, settings: dict | None = None) -> None:
        lib = hpipm_library()
        if lib is None:
            raise ImportError(
                "SemiActiveMPC: backend='hpipm' needs HPIPM's library as CasADi ships it "
                "(libhpipm.so and libblasfeo.so beside the casadi package); not found."
            )
        super().__init__(qp)
        self.lib = lib
        self.iterations = 0
        self._layout(qp)
        self._setup()
        self.reset()

    # -------------------------------------------------------------- the stage form
    def _layout(self, qp: SparseQP) -> None:
        """Stage order of the variables and rows, the stage matrices, the index maps."""
        N, nd, nt, nx = qp.N, qp.nd, qp.nt, qp.nx
        nf, ne = N * nd, qp.n_e
        nu = nd + (nd if ne else 0) + nt
        # y (the sparse QP's variables) in stage order v = [u_0, x_1, u_1, ..., x_N]
        perm = []
        for k in range(N):
            if k > 0:
                perm.extend(qp.n_c + (k - 1) * nx + np.arange(nx))
            perm.extend(k * nd + np.arange(nd))
            if ne:
                perm.extend(nf + k * nd + np.arange(nd))
            perm.extend(nf + ne + k * nt + np.arange(nt))
        perm.extend(qp.n_c + (N - 1) * nx + np.arange(nx))
        perm = np.array(perm)
        ny = qp.n_z
        pos = np.empty(ny, dtype=int)  # position in v of each variable of y
        pos[perm] = np.arange(ny)
        self.nxs = np.array([0] + [nx] * N)
        self.nus = np.array([nu] * N + [0])
        self.x_off = np.array([0] + [nu + (k - 1) * (nx + nu) for k in range(1, N + 1)])
        self.u_off = self.x_off + self.nxs
        stage_of = np.empty(ny, dtype=int)  # stage of each position in v
        for k in range(N + 1):
            stage_of[self.x_off[k] : self.u_off[k] + self.nus[k]] = k
        A = qp.A.tocsr()
        m_eq = N * nx
        m_in = A.shape[0] - m_eq
        Ain = A[:m_in]
        M = A[m_in:]  # x_{k+1} - Φ x_k - Γ F_k = rhs_k (scaled), rows of x_{k+1}
        # rows of one variable: its bounds (the first such row; any other is general)
        box_rows, box_var, box_a, gen = [], [], [], []
        seen = set()
        for r in range(m_in):
            lo, hi = Ain.indptr[r], Ain.indptr[r + 1]
            j = int(Ain.indices[lo]) if hi - lo == 1 else -1
            if j >= 0 and Ain.data[lo] > 0 and j not in seen:
                seen.add(j)
                box_rows.append(r)
                box_var.append(pos[j])
                box_a.append(Ain.data[lo])
            else:
                gen.append(r)
        box_var = np.array(box_var, dtype=int)
        if box_var.size and np.any(stage_of[box_var] == N):
            raise ValueError("SemiActiveMPC: HPIPM's stage form has no bounds on x_N.")
        order = np.lexsort((box_var, stage_of[box_var])) if box_var.size else np.zeros(0, int)
        self.box_rows = np.array(box_rows, dtype=int)[order]
        self.box_a = np.array(box_a)[order]
        box_var = box_var[order]
        self.nbu = np.bincount(stage_of[box_var], minlength=N + 1)
        self.idxbu = np.ascontiguousarray(box_var - self.u_off[stage_of[box_var]], dtype=np.int32)
        # the stage blocks: stage k's columns of v are x_k then u_k, contiguous
        width = self.nxs + self.nus

        def cols(k):
            return slice(self.x_off[k], self.x_off[k] + width[k])

        Mv = M[:, perm].tocsr()
        Mk = [Mv[k * nx : (k + 1) * nx][:, cols(k)].toarray() for k in range(N)]
        # general rows, each in its stage's columns; a row on x_{k+1} and u_k (a travel
        # row) has x_{k+1} replaced by the prediction, c x_{k+1} = c (rhs_k - Mk [x_k; u_k])
        G = Ain[gen][:, perm].tocsr()
        rows, stages, sh_r, sh_c, sh_v = [], [], [], [], []
        for i in range(G.shape[0]):
            idx = G.indices[G.indptr[i] : G.indptr[i + 1]]
            val = G.data[G.indptr[i] : G.indptr[i + 1]]
            st = stage_of[idx]
            k = int(st.min())
            local = np.zeros(width[k])
            here = st == k
            local[idx[here] - self.x_off[k]] = val[here]
            if not here.all():
                nxt = idx[~here] - self.x_off[k + 1]
                if np.any(st[~here] != k + 1) or np.any(nxt >= nx):
                    raise ValueError("SemiActiveMPC: a QP row could not be put in stage form.")
                c = np.zeros(nx)
                c[nxt] = val[~here]
                local -= c @ Mk[k]
                sh_r.extend([i] * nx)
                sh_c.extend(k * nx + np.arange(nx))
                sh_v.extend(c)
            rows.append(local)
            stages.append(k)
        stages = np.array(stages, dtype=int)
        gorder = np.argsort(stages, kind="stable")
        rank = np.empty_like(gorder)
        rank[gorder] = np.arange(gorder.size)
        self.gen_rows = np.array(gen, dtype=int)[gorder]
        self.gen_shift = sp.csr_matrix(
            (sh_v, (rank[np.array(sh_r, dtype=int)], sh_c)), shape=(len(gen), m_eq)
        )
        self.ngs = np.bincount(stages, minlength=N + 1)
        self.g_off = np.concatenate([[0], np.cumsum(self.ngs)])
        self.b_off = np.concatenate([[0], np.cumsum(self.nbu)])
        self.perm, self.m_in, self.N, self.nx, self.nu = perm, m_in, N, nx, nu
        # stage matrices (column-major for HPIPM); the Hessian is block diagonal by stage
        P = qp.P.tocsr()[perm][:, perm].tocsr()
        Pk = [P[cols(k)][:, cols(k)].toarray() for k in range(N + 1)]
        if not np.isclose(sum(np.abs(b).sum() for b in Pk), np.abs(P).sum(), rtol=1e-12):
            raise ValueError("SemiActiveMPC: the QP's cost couples two stages.")

        def fo(a):
            return np.asfortranarray(a, dtype=np.float64)

        mats = {}
        for k in range(N + 1):
            n_x = self.nxs[k]
            if k < N:
                if n_x:
                    mats["A", k] = fo(-Mk[k][:, :n_x])
                mats["B", k] = fo(-Mk[k][:, n_x:])
            if n_x:
                mats["Q", k] = fo(Pk[k][:n_x, :n_x])
            if self.nus[k]:
                mats["R", k] = fo(Pk[k][n_x:, n_x:])
                if n_x:
                    mats["S", k] = fo(Pk[k][n_x:, :n_x])
            if self.ngs[k]:
                Lk = np.array([rows[j] for j in gorder[self.g_off[k] : self.g_off[k + 1]]])
                if n_x:
                    mats["C", k] = fo(Lk[:, :n_x])
                if self.nus[k]:
                    mats["D", k] = fo(Lk[:, n_x:])
        self._mats = mats

    def _setup(self) -> None:
        """HPIPM's dimensions, QP, solution, arguments and workspace, the matrices set."""
        lib, N = self.lib, self.N
        dim = _Buffer(lib.d_ocp_qp_dim_strsize(), lib.d_ocp_qp_dim_memsize(N))
        lib.d_ocp_qp_dim_create(N, dim.struct, dim.mem)
        for k in range(N + 1):
            lib.d_ocp_qp_dim_set_nx(k, int(self.nxs[k]), dim.struct)
            lib.d_ocp_qp_dim_set_nu(k, int(self.nus[k]), dim.struct)
            lib.d_ocp_qp_dim_set_nbx(k, 0, dim.struct)
            lib.d_ocp_qp_dim_set_nbu(k, int(self.nbu[k]), dim.struct)
            lib.d_ocp_qp_dim_set_ng(k, int(self.ngs[k]), dim.struct)
        d = dim.struct
        qp = _Buffer(lib.d_ocp_qp_strsize(), lib.d_ocp_qp_memsize(d))
        lib.d_ocp_qp_create(d, qp.struct, qp.mem)
        sol = _Buffer(lib.d_ocp_qp_sol_strsize(), lib.d_ocp_qp_sol_memsize(d))
        lib.d_ocp_qp_sol_create(d, sol.struct, sol.mem)
        arg = _Buffer(lib.d_ocp_qp_ipm_arg_strsize(), lib.d_ocp_qp_ipm_arg_memsize(d))
        lib.d_ocp_qp_ipm_arg_create(d, arg.struct, arg.mem)
        lib.d_ocp_qp_ipm_arg_set_default(MODE, arg.struct)
        for f, v in (("tol_stat", TOL_STAT), ("tol_eq", TOL), ("tol_ineq", TOL), ("tol_comp", TOL)):
            getattr(lib, f"d_ocp_qp_ipm_arg_set_{f}")(ctypes.byref(ctypes.c_double(v)), arg.struct)
        it, cold = ctypes.c_int(ITER_MAX), ctypes.c_int(0)
        lib.d_ocp_qp_ipm_arg_set_iter_max(ctypes.byref(it), arg.struct)
        lib.d_ocp_qp_ipm_arg_set_warm_start(ctypes.byref(cold), arg.struct)
        ws = _Buffer(lib.d_ocp_qp_ipm_ws_strsize(), lib.d_ocp_qp_ipm_ws_memsize(d, arg.struct))
        lib.d_ocp_qp_ipm_ws_create(d, arg.struct, ws.struct, ws.mem)
        self._objs = (dim, qp, sol, arg, ws)
        self._qp, self._sol, self._arg, self._ws = qp.struct, sol.struct, arg.struct, ws.struct
        for (name, k), a in self._mats.items():
            getattr(lib, f"d_ocp_qp_set_{name}")(k, _ptr(a), self._qp)
        for k in range(N + 1):
            if self.nbu[k]:
                lib.d_ocp_qp_set_idxbu(
                    k, ctypes.c_void_p(self.idxbu.ctypes.data + 4 * int(self.b_off[k])), self._qp
                )
        # per-step buffers, stage after stage, and the pointers into them
        n_v = self.perm.size
        nb, ng = int(self.b_off[-1]), int(self.g_off[-1])
        self._g = np.zeros(n_v)
        self._b = np.zeros(N * self.nx)
        self._v = np.zeros(n_v)
        self._bounds = {n: np.zeros(nb) for n in ("lbu", "ubu")}
        self._bounds.update({n: np.zeros(ng) for n in ("lg", "ug")})
        self._masks = {n: np.ones_like(a) for n, a in self._bounds.items()}
        self._mask_set = None
        self._status, self._iter = ctypes.c_int(0), ctypes.c_int(0)
        calls = []
        for k in range(N + 1):
            if k < N:
                calls.append((lib.d_ocp_qp_set_b, k, _ptr(self._b, k * self.nx)))
            if self.nxs[k]:
                calls.append((lib.d_ocp_qp_set_q, k, _ptr(self._g, self.x_off[k])))
            if self.nus[k]:
                calls.append((lib.d_ocp_qp_set_r, k, _ptr(self._g, self.u_off[k])))
            for name, off in (("lbu", self.b_off), ("ubu", self.b_off)):
                if self.nbu[k]:
                    calls.append(
                        (getattr(lib, f"d_ocp_qp_set_{name}"), k, _ptr(self._bounds[name], off[k]))
                    )
            for name in ("lg", "ug"):
                if self.ngs[k]:
                    calls.append(
                        (
                            getattr(lib, f"d_ocp_qp_set_{name}"),
                            k,
                            _ptr(self._bounds[name], self.g_off[k]),
                        )
                    )
        self._set_calls = calls
        gets = []
        for k in range(N + 1):
            if self.nus[k]:
                gets.append((lib.d_ocp_qp_sol_get_u, k, _ptr(self._v, self.u_off[k])))
            if self.nxs[k]:
                gets.append((lib.d_ocp_qp_sol_get_x, k, _ptr(self._v, self.x_off[k])))
        self._get_calls = gets

    def reset(self) -> None:
        """Nothing to forget: each step's interior point starts afresh."""
        self.iterations = 0

    # -------------------------------------------------------------- the step
    def _fill(self, name: str, v: np.ndarray, absent: np.ndarray) -> None:
        self._bounds[name][:] = np.where(absent, 0.0, v)
        self._masks[name][:] = ~absent

    def solve(self, q: np.ndarray, lo: np.ndarray, up: np.ndarray, z_warm=None):
        """The sparse QP of the vectors ``q, lo, up`` by HPIPM.

        The vectors are :meth:`~suspopt.mpc.qp.QPForm.vectors`'s.

        Parameters
        ----------
        q : ndarray
            Linear cost of the scaled sparse QP.
        lo, up : ndarray
            Bounds of the rows of its ``A`` (±1e30: none).
        z_warm : ndarray or None
            Not used (the interior point starts afresh).

        Returns
        -------
        tuple
            ``(z, ok, status, seconds)`` as for ``step``.
        """
        lib, qp_s = self.lib, self._qp
        np.take(q, self.perm, out=self._g)
        rhs = lo[self.m_in :]
        self._b[:] = rhs
        blo, bup = lo[self.box_rows], up[self.box_rows]
        self._fill("lbu", blo / self.box_a, blo <= -_BIG)
        self._fill("ubu", bup / self.box_a, bup >= _BIG)
        shift = self.gen_shift @ rhs
        glo, gup = lo[self.gen_rows], up[self.gen_rows]
        self._fill("lg", glo - shift, glo <= -_BIG)
        self._fill("ug", gup - shift, gup >= _BIG)
        for fn, k, p in self._set_calls:
            fn(k, p, qp_s)
        self._set_masks()
        t0 = time.perf_counter()
        lib.d_ocp_qp_ipm_solve(qp_s, self._sol, self._arg, self._ws)
        seconds = time.perf_counter() - t0
        lib.d_ocp_qp_ipm_get_status(self._ws, ctypes.byref(self._status))
        lib.d_ocp_qp_ipm_get_iter(self._ws, ctypes.byref(self._iter))
        self.iterations = self._iter.value
        flag = self._status.value
        status = HPIPM_STATUS.get(flag, str(flag))
        if flag != 0:
            return None, False, status, seconds
        for fn, k, p in self._get_calls:
            fn(k, self._sol, p)
        z = np.empty_like(self._v)
        z[self.perm] = self._v
        return z, bool(np.isfinite(z).all()), status, seconds

    def _set_masks(self) -> None:
        """HPIPM's masks (1: the bound holds, 0: absent) for the stages whose masks changed."""
        old = self._mask_set
        if old is not None and all(np.array_equal(old[n], m) for n, m in self._masks.items()):
            return  # the usual case: the same bounds present as in the last step
        new = {n: m.copy() for n, m in self._masks.items()}
        for name, off, counts in (
            ("lbu", self.b_off, self.nbu),
            ("ubu", self.b_off, self.nbu),
            ("lg", self.g_off, self.ngs),
            ("ug", self.g_off, self.ngs),
        ):
            setter = getattr(self.lib, f"d_ocp_qp_set_{name}_mask")
            m = new[name]
            for k in np.flatnonzero(counts):
                s = slice(off[k], off[k + 1])
                if old is None or not np.array_equal(old[name][s], m[s]):
                    setter(int(k), _ptr(m, off[k]), self._qp)
        self._mask_set = new

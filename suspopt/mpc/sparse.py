"""The sparse, stage-wise QP of the semi-active MPC: the states kept as decision variables.

The same QP as :class:`~suspopt.mpc.qp.CondensedQP` (the same cost, band rows, slacks
and travel rows) with the predicted states x_1 ... x_N not eliminated: the decision
vector is y = [F (N nd), e, s (N nt), x_1 ... x_N (N nx)], its first block the condensed
QP's z, and the prediction enters as equality rows

    x_{k+1} - Φ x_k - Γ F_k = Γ0 w_k + Γ1 (w_{k+1} - w_k)     (+ Φ x_0 at k = 0).

Every matrix is block banded: its number of nonzeros, and so the cost of each ADMM
iteration and of the vectors (sparse matrix products and one banded triangular solve
for the velocities predicted with the nominal forces), grows linearly in N, where the
condensed form's dense Hessian grows like N². Solved by OSQP (the matrices factorised
once, per step only q, l, u change, warm-started from the shifted solution) with
solution polishing: OSQP guesses the active set from its ADMM iterate and solves that
set's KKT system, so a successful polish is the QP's exact optimum; measured times and
polish rates are in :mod:`suspopt.mpc.backends`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .._resources import check_memory
from .qp import QPForm

__all__ = ["SparseQP"]


@dataclass(frozen=True, eq=False, kw_only=True)
class SparseQP(QPForm):
    """The MPC's QP in stage-wise form (see the module docstring).

    Build with :meth:`~suspopt.mpc.qp.QPForm.build`. The decision vector is y = [F, e,
    s, x_1 ... x_N]: the condensed QP's forces and slacks (the first
    :attr:`~suspopt.mpc.qp.QPForm.n_c` entries), then the predicted states in SI units;
    the rows of ``A`` end with the N nx equality rows of the prediction. The fields
    both forms share are :class:`~suspopt.mpc.qp.QPForm`'s.

    Attributes
    ----------
    Qth : scipy.sparse.csr_matrix
        The linear cost's dependence on ``theta = [x0; w_0 .. w_N]`` (scaled).
    Eth : scipy.sparse.csr_matrix
        Right-hand side of the equality rows, ``Eth @ theta``.
    BF : scipy.sparse.csr_matrix
        ``Γ F_k`` into the rows of x_{k+1}: the forces' part of the prediction [per N].
    Vx, Vth : scipy.sparse.csr_matrix
        Relative velocities at stages 0 ... N-1, ``Vx @ [x_1..x_N] + Vth @ theta``.
    Tth : scipy.sparse.csr_matrix
        The road's part of the travel at stages 1 ... N, ``Tth @ theta`` [m].
    """

    Qth: sp.csr_matrix
    Eth: sp.csr_matrix
    BF: sp.csr_matrix
    Vx: sp.csr_matrix
    Vth: sp.csr_matrix
    Tth: sp.csr_matrix

    @classmethod
    def _assemble(cls, st, shared, *, weights, slack_hessian, slack_cost):
        N, nd, nx, nw, nt = shared["N"], st.nd, st.nx, st.nw, st.nt
        band = shared["band"]
        per_stage = 3 * nx * nx + 4 * nx * nd + 4 * nx * nw + 2 * nt * nx + 8 * nd
        check_memory(
            "SemiActiveMPC",
            100.0 * N * per_stage,  # the stage blocks' nonzeros while the matrices are built
            f"horizon = {N} (the sparse QP: {N * (nx + 2 * nd + nt)} variables)",
        )
        nf = N * nd
        ne = nf if band == "affine" else 0
        ns = N * nt
        n_c = nf + ne + ns
        ny = n_c + N * nx
        ntheta = nx + (N + 1) * nw
        W = np.diag(st.Wv[st.wz])
        Cz, Dz, Dzw = st.Cz, st.Dz, st.Dzw
        r = weights.force

        def fcol(k):  # column of F_k
            return k * nd

        def xcol(k):  # column of x_k, k = 1 .. N
            return n_c + (k - 1) * nx

        def wcol(k):  # column of w_k in theta
            return nx + k * nw

        # Hessian (unscaled, upper and lower blocks both) and the linear cost in theta
        H = sp.lil_matrix((ny, ny))
        Q = sp.lil_matrix((ny, ntheta))
        HFF = 2.0 * (Dz.T @ W @ Dz + r * np.eye(nd))
        HXX = 2.0 * Cz.T @ W @ Cz
        HXF = 2.0 * Cz.T @ W @ Dz
        QFw = 2.0 * Dz.T @ W @ Dzw
        QXw = 2.0 * Cz.T @ W @ Dzw
        for k in range(N):
            f = fcol(k)
            H[f : f + nd, f : f + nd] = HFF
            Q[f : f + nd, wcol(k) : wcol(k) + nw] = QFw
            if k == 0:
                Q[f : f + nd, :nx] = 2.0 * Dz.T @ W @ Cz
            else:
                x = xcol(k)
                H[x : x + nx, x : x + nx] = HXX
                H[x : x + nx, f : f + nd] = HXF
                H[f : f + nd, x : x + nx] = HXF.T
                Q[x : x + nx, wcol(k) : wcol(k) + nw] = QXw
        if st.Pn is not None:  # the terminal cost
            x = xcol(N)
            H[x : x + nx, x : x + nx] = H[x : x + nx, x : x + nx].toarray() + 2.0 * st.Pn
            Q[x : x + nx, wcol(N) : wcol(N) + nw] = -2.0 * st.Pn @ st.Sr
        H.setdiag(np.concatenate([H.diagonal()[:nf], slack_hessian, H.diagonal()[n_c:]]))
        F_scale, S_scale = shared["F_scale"], shared["S_scale"]
        y_scale = np.concatenate([np.full(nf + ne, F_scale), np.full(ns, S_scale), np.ones(N * nx)])
        Dy = sp.diags(y_scale)
        P = (Dy @ H.tocsc() @ Dy).tocsc()
        P = (0.5 * (P + P.T)).tocsc()
        q_const = np.concatenate([np.zeros(nf), slack_cost, np.zeros(N * nx)])
        q_const = q_const * y_scale
        Qth = (Dy @ Q.tocsr()).tocsr()

        # the prediction: M X = Eth theta + BF F
        Mx = sp.lil_matrix((N * nx, ny))
        Eth = sp.lil_matrix((N * nx, ntheta))
        BF = sp.lil_matrix((N * nx, nf))
        for k in range(N):
            row = k * nx
            Mx[row : row + nx, xcol(k + 1) : xcol(k + 1) + nx] = np.eye(nx)
            Mx[row : row + nx, fcol(k) : fcol(k) + nd] = -st.Gam
            BF[row : row + nx, fcol(k) : fcol(k) + nd] = st.Gam
            if k == 0:
                Eth[row : row + nx, :nx] = st.Phi
            else:
                Mx[row : row + nx, xcol(k) : xcol(k) + nx] = -st.Phi
            Eth[row : row + nx, wcol(k) : wcol(k) + nw] = st.G0 - st.G1
            Eth[row : row + nx, wcol(k + 1) : wcol(k + 1) + nw] = st.G1
        # velocities at stages 0 .. N-1 and travel at stages 1 .. N
        Vx = sp.lil_matrix((nf, N * nx))
        Vth = sp.lil_matrix((nf, ntheta))
        Tx = sp.lil_matrix((ns, ny))
        Tth = sp.lil_matrix((ns, ntheta))
        for k in range(N):
            f = fcol(k)
            Vth[f : f + nd, wcol(k) : wcol(k) + nw] = st.Dvw
            if k == 0:
                Vth[f : f + nd, :nx] = st.Cv
            else:
                Vx[f : f + nd, (k - 1) * nx : k * nx] = st.Cv
            t = k * nt
            Tx[t : t + nt, xcol(k + 1) : xcol(k + 1) + nx] = st.Ct
            Tth[t : t + nt, wcol(k + 1) : wcol(k + 1) + nw] = st.Dtw

        c_min, c_max = shared["c_min"], shared["c_max"]
        I_F = sp.eye(nf, ny, format="lil")
        blocks, row_scale = [], []
        if band == "affine":
            VxY = sp.hstack([sp.csr_matrix((nf, n_c)), Vx.tocsr()])
            for c, sgn in ((c_min, -1), (c_min, 1), (c_max, 1), (c_max, -1)):
                Ecol = sp.csr_matrix(
                    (np.full(nf, float(sgn)), (np.arange(nf), nf + np.arange(nf))), shape=(nf, ny)
                )
                blocks.append(I_F.tocsr() + sp.diags(c) @ VxY + Ecol)
            row_scale.append(np.full(4 * nf, 1.0 / F_scale))
        else:
            blocks.append(I_F.tocsr())
            row_scale.append(np.full(nf, 1.0 / F_scale))
        n_band_rows = sum(b.shape[0] for b in blocks)
        S_cols = sp.csr_matrix((np.ones(ns), (np.arange(ns), nf + ne + np.arange(ns))), (ns, ny))
        blocks.append(Tx.tocsr() - S_cols)
        blocks.append(Tx.tocsr() + S_cols)
        row_scale.append(np.full(2 * ns, 1.0 / S_scale))
        nb = ne + ns
        Bnd = sp.csr_matrix((np.ones(nb), (np.arange(nb), nf + np.arange(nb))), (nb, ny))
        blocks.append(Bnd)
        row_scale.append(1.0 / y_scale[nf : nf + nb])
        blocks.append(Mx.tocsr())
        row_scale.append(np.ones(N * nx))
        rs = np.concatenate(row_scale)
        A = (sp.diags(rs) @ sp.vstack(blocks).tocsr() @ Dy).tocsc()
        A.eliminate_zeros()
        return cls(
            **shared,
            P=P,
            A=A,
            q_const=q_const,
            n_band_rows=n_band_rows,
            Qth=Qth,
            Eth=Eth.tocsr(),
            BF=BF.tocsr(),
            Vx=Vx.tocsr(),
            Vth=Vth.tocsr(),
            Tth=Tth.tocsr(),
        )

    @cached_property
    def _lu(self):
        """The prediction's block bidiagonal matrix (states only), factorised."""
        return spla.splu(self.A[-self.N * self.nx :, self.n_c :].tocsc())

    def nominal_states(self, theta: np.ndarray, F: np.ndarray) -> np.ndarray:
        """The predicted states x_1 ... x_N stacked for the forces ``F`` [N], (N nx,).

        Parameters
        ----------
        theta : ndarray
            ``[x0; w_0 .. w_N]`` (SI units).
        F : ndarray
            Forces F_0 ... F_{N-1} [N], stage-major.

        Returns
        -------
        ndarray
        """
        return self._lu.solve(self.Eth @ theta + self.BF @ F)

    def _vector_parts(self, theta, F_nom):
        q = self.q_const + self.Qth @ theta
        vth = self.Vth @ theta
        v_hat = vth + self.Vx @ self.nominal_states(theta, F_nom)
        return q, vth, v_hat, self.Tth @ theta

    def _equality_rhs(self, theta):
        return self.Eth @ theta

    def prediction(self, theta, z):  # noqa: D102 - the docstring is QPForm.prediction's
        X = z[self.n_c :]
        return X.copy(), self.Vth @ theta + self.Vx @ X

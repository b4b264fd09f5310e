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
from ..control.cost import Weights
from ..control.plant import Plant
from .qp import BIG, V_GRID, stage_model

__all__ = ["SparseQP"]


@dataclass(frozen=True, eq=False)
class SparseQP:
    """The MPC's QP in stage-wise form (see the module docstring); build with ``SparseQP.build``.

    Scaled as the condensed QP: forces and band slacks in units of ``F_scale``, travel
    slacks in units of ``S_scale``, the states in SI units.

    Attributes
    ----------
    N, nd, nt, nx, nw : int
        Horizon, dampers, travel outputs, prediction states, road inputs.
    band : {"box", "affine"}
        How the damper band is imposed (as :class:`~suspopt.mpc.qp.CondensedQP`).
    P, A : scipy.sparse.csc_matrix
        Hessian (positive semidefinite) and constraint matrix of the scaled QP; rows of
        ``A``: band rows, travel rows (upper, lower), slack bounds, then the N nx
        equality rows of the prediction.
    n_c : int
        Length of the condensed QP's decision vector (forces and slacks), the first
        block of y.
    Qth : scipy.sparse.csr_matrix
        The linear cost's dependence on ``theta = [x0; w_0 .. w_N]`` (scaled).
    q_const : ndarray
        The linear cost that does not depend on theta (the slacks' penalties, scaled).
    Eth : scipy.sparse.csr_matrix
        Right-hand side of the equality rows, ``Eth @ theta``.
    BF : scipy.sparse.csr_matrix
        ``Γ F_k`` into the rows of x_{k+1}: the forces' part of the prediction [per N].
    Vx, Vth : scipy.sparse.csr_matrix
        Relative velocities at stages 0 ... N-1, ``Vx @ [x_1..x_N] + Vth @ theta``.
    Tth : scipy.sparse.csr_matrix
        The road's part of the travel at stages 1 ... N, ``Tth @ theta`` [m].
    c_min, c_max, l_bounds, u_bounds : ndarray
        As :class:`~suspopt.mpc.qp.CondensedQP`.
    travel_max, F_scale, S_scale : float
        As :class:`~suspopt.mpc.qp.CondensedQP`.
    n_band_rows : int
        As :class:`~suspopt.mpc.qp.CondensedQP`.
    curve_rows, curve_lo, curve_hi : ndarray
        As :class:`~suspopt.mpc.qp.CondensedQP`.
    """

    N: int
    nd: int
    nt: int
    nx: int
    nw: int
    band: str
    P: sp.csc_matrix
    A: sp.csc_matrix
    n_c: int
    Qth: sp.csr_matrix
    q_const: np.ndarray
    Eth: sp.csr_matrix
    BF: sp.csr_matrix
    Vx: sp.csr_matrix
    Vth: sp.csr_matrix
    Tth: sp.csr_matrix
    c_min: np.ndarray
    c_max: np.ndarray
    travel_max: float
    F_scale: float
    S_scale: float
    n_band_rows: int
    l_bounds: np.ndarray
    u_bounds: np.ndarray
    curve_rows: np.ndarray
    curve_lo: np.ndarray
    curve_hi: np.ndarray

    @property
    def n_z(self) -> int:
        """Number of decision variables (forces, slacks and states)."""
        return self.P.shape[0]

    @property
    def n_e(self) -> int:
        """Number of band slacks (0 for ``band="box"``)."""
        return self.N * self.nd if self.band == "affine" else 0

    @classmethod
    def build(
        cls,
        plant: Plant,
        *,
        dt: float,
        horizon: int,
        weights: Weights,
        travel_max: float,
        travel_weight: float,
        band_weight: float,
        terminal: bool = True,
        band: str = "box",
        lag: bool = False,
    ) -> SparseQP:
        """Form the stage-wise QP for ``plant``.

        The parameters are those of :meth:`CondensedQP.build
        <suspopt.mpc.qp.CondensedQP.build>`.

        Parameters
        ----------
        plant : Plant
            The vehicle.
        dt : float
            Step of the prediction [s], > 0.
        horizon : int
            Number of steps N, >= 1.
        weights : Weights
            Stage cost of outputs and forces.
        travel_max : float
            Soft limit on |susp_defl| [m], > 0.
        travel_weight : float
            ρ_s, penalty on the travel slacks [per m], >= 0.
        band_weight : float
            ρ_e, penalty on the band slacks of ``band="affine"`` [per N], >= 0.
        terminal : bool
            Add the LQR cost-to-go of the final state (default True).
        band : {"box", "affine"}
            How the damper band is imposed (default ``"box"``).
        lag : bool
            Predict with :meth:`Plant.lagged_force_model` (default False).

        Returns
        -------
        SparseQP

        Raises
        ------
        ValueError
            A damper of a kind the QP cannot take (as the condensed QP).
        """
        st = stage_model(plant, dt=dt, weights=weights, terminal=terminal, lag=lag, band=band)
        nd, nx, nw, nt = st.nd, st.nx, st.nw, st.nt
        N = int(horizon)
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
        if terminal:
            x = xcol(N)
            H[x : x + nx, x : x + nx] = H[x : x + nx, x : x + nx].toarray() + 2.0 * st.Pn
            Q[x : x + nx, wcol(N) : wcol(N) + nw] = -2.0 * st.Pn @ st.Sr
        s_ref = max(float(travel_max), 1e-6)
        Hs = np.concatenate(
            [np.full(ne, 2.0 * band_weight / 1e3), np.full(ns, 2.0 * travel_weight / s_ref)]
        )
        H.setdiag(np.concatenate([H.diagonal()[:nf], Hs, H.diagonal()[n_c:]]))
        F_scale, S_scale = st.F_scale, 0.01
        y_scale = np.concatenate([np.full(nf + ne, F_scale), np.full(ns, S_scale), np.ones(N * nx)])
        Dy = sp.diags(y_scale)
        P = (Dy @ H.tocsc() @ Dy).tocsc()
        P = (0.5 * (P + P.T)).tocsc()
        q_const = np.concatenate(
            [np.zeros(nf), np.full(ne, band_weight), np.full(ns, travel_weight), np.zeros(N * nx)]
        )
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

        c_min = np.tile(np.where(st.curved, 0.0, plant.c_min), N)
        c_max = np.tile(np.where(st.curved, 0.0, plant.c_max), N)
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
        l_bounds = np.zeros(nb)
        u_bounds = np.full(nb, BIG)
        if ne:
            u_bounds[:nd] = 0.0  # e_0 = 0: the band is exact at the measured velocity
        return cls(
            N,
            nd,
            nt,
            nx,
            nw,
            band,
            P,
            A,
            n_c,
            Qth,
            q_const,
            Eth.tocsr(),
            BF.tocsr(),
            Vx.tocsr(),
            Vth.tocsr(),
            Tth.tocsr(),
            c_min,
            c_max,
            float(travel_max),
            F_scale,
            S_scale,
            n_band_rows,
            l_bounds,
            u_bounds,
            np.flatnonzero(st.curved)[:, None] + nd * np.arange(N)[None, :],
            st.tab_lo[st.curved] / F_scale,
            st.tab_hi[st.curved] / F_scale,
        )

    @cached_property
    def _lu(self):
        """The prediction's block bidiagonal matrix (states only), factorised."""
        return spla.splu(self.A[-self.N * self.nx :, self.n_c :].tocsc())

    @cached_property
    def _neg_cmin_s(self) -> np.ndarray:
        return -self.c_min / self.F_scale

    @cached_property
    def _neg_cmax_s(self) -> np.ndarray:
        return -self.c_max / self.F_scale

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

    def vectors(self, theta: np.ndarray, F_nom: np.ndarray):
        """Scaled ``q, l, u`` for ``theta = [x0; w_0..w_N]`` and the nominal forces [N].

        As :meth:`CondensedQP.vectors <suspopt.mpc.qp.CondensedQP.vectors>`: the band
        follows the velocity predicted with ``F_nom``; infinite bounds are ±1e30.

        Parameters
        ----------
        theta : ndarray
            (nx + (N + 1) nw,) [SI units].
        F_nom : ndarray
            Nominal forces [N], stage-major, (N nd,).

        Returns
        -------
        q : ndarray
            Linear cost, (n_z,).
        l, u : ndarray
            Lower and upper bounds of the rows of ``A``.
        """
        nf = self.N * self.nd
        q = self.q_const + self.Qth @ theta
        vth = self.Vth @ theta
        v_hat = vth + self.Vx @ self.nominal_states(theta, F_nom)
        m = self.A.shape[0]
        lo = np.empty(m)
        up = np.empty(m)
        nb = self.n_band_rows
        if self.band == "affine":
            pos = v_hat >= 0.0
            a_off = self._neg_cmin_s * vth
            c_off = self._neg_cmax_s * vth
            lo[:nf] = -BIG
            up[:nf] = np.where(pos, a_off, BIG)
            lo[nf : 2 * nf] = np.where(pos, -BIG, a_off)
            up[nf : 2 * nf] = BIG
            lo[2 * nf : 3 * nf] = np.where(pos, c_off, -BIG)
            up[2 * nf : 3 * nf] = BIG
            lo[3 * nf : 4 * nf] = -BIG
            up[3 * nf : 4 * nf] = np.where(pos, BIG, c_off)
        else:
            vp = np.maximum(v_hat, 0.0)
            vn = v_hat - vp
            lo[:nf] = self._neg_cmax_s * vp + self._neg_cmin_s * vn
            up[:nf] = self._neg_cmin_s * vp + self._neg_cmax_s * vn
            for i, r in enumerate(self.curve_rows):
                lo[r] = np.interp(v_hat[r], V_GRID, self.curve_lo[i])
                up[r] = np.interp(v_hat[r], V_GRID, self.curve_hi[i])
        dc = self.Tth @ theta
        ns = dc.size
        Ss = self.S_scale
        lo[nb : nb + ns] = -BIG
        up[nb : nb + ns] = (self.travel_max - dc) / Ss
        lo[nb + ns : nb + 2 * ns] = (-self.travel_max - dc) / Ss
        up[nb + ns : nb + 2 * ns] = BIG
        k = nb + 2 * ns
        nsl = self.l_bounds.size
        lo[k : k + nsl] = self.l_bounds
        up[k : k + nsl] = self.u_bounds
        lo[k + nsl :] = up[k + nsl :] = self.Eth @ theta
        return q, lo, up

    def forces(self, z: np.ndarray) -> np.ndarray:
        """The forces F_0 ... F_{N-1} [N] of a (scaled) solution, stage-major.

        Parameters
        ----------
        z : ndarray
            A solution of the scaled QP, (n_z,).

        Returns
        -------
        ndarray
            (N nd,) [N].
        """
        return z[: self.N * self.nd] * self.F_scale

    def prediction(self, theta: np.ndarray, z: np.ndarray):
        """Predicted states x_1 ... x_N stacked (N nx,) and velocities at 0 ... N-1 (N nd,).

        Parameters
        ----------
        theta : ndarray
            ``[x0; w_0 .. w_N]`` of the solve.
        z : ndarray
            Its (scaled) solution.

        Returns
        -------
        X, v : ndarray
        """
        X = z[self.n_c :]
        return X.copy(), self.Vth @ theta + self.Vx @ X

    def shift(self, z: np.ndarray) -> np.ndarray:
        """A solution shifted by one stage (the last stage repeated), block by block.

        Parameters
        ----------
        z : ndarray
            A solution of the scaled QP, (n_z,).

        Returns
        -------
        ndarray
        """
        out = z.copy()
        nf, ne, nd, nt, nx = self.N * self.nd, self.n_e, self.nd, self.nt, self.nx
        bounds = ((0, nf, nd), (nf, nf + ne, nd), (nf + ne, self.n_c, nt), (self.n_c, z.size, nx))
        for a, b, s in bounds:
            if s and b > a:
                out[a : b - s] = z[a + s : b]
        return out

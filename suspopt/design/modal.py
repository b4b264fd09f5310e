"""Random-road variances of a linear vehicle and their exact gradients, evaluated numerically.

The fast evaluator of :class:`~suspopt.design.DesignProblem`: the same two analyses as
``suspopt.design._analysis`` (covariance for one road input, the PSD integral with
wheelbase delays and two-track coherence for any vehicle), computed in numpy at a design
point with the exact derivative of every variance with respect to the decision
parameters. The derivatives of the state-space matrices (dA/dp, dB/dp, dC/dp, dD/dp) are
exact, from one CasADi function of the symbolic model; the rest is linear algebra.

``"psd"``: A = V Λ V⁻¹ is decomposed once per evaluation, so the resolvent is
R(ω) = (jωI - A)⁻¹ = V diag(1/(jω - λ)) V⁻¹ for every frequency at once, and the response
from the wheels' road displacements is h(ω) = C R (Bz + A Bv) + (Dz + C Bv) + jω Dv (road
velocity inputs folded in, as :func:`suspopt.linear.output_psd`). A variance is
σ² = Σ_f w_f Re(h K̃ hᴴ) with K̃ the wheels' cross-spectral matrix (delay phases and
coherence) and w_f the quadrature weights times the road PSD and the ISO weighting's
|W|²; its derivative is 2 Re Σ_f w_f (dh K̃ hᴴ), with dh = dC R B + C R dA R B + C R dB +
dD, evaluated by the adjoint: the matrices Σ_f (C R)ᵀ(R B g)... are formed once per
evaluation and contracted with each parameter's dA, dB, dC, dD. No eigenvector
derivative appears, so repeated eigenvalues are fine.

``"covariance"``: the Lyapunov equation A P + P Aᵀ + Q = 0 of the augmented system of
``_analysis`` (road low cut, weighting filters in series), solved in the modal basis
(P̃_kl = -Q̃_kl / (λ_k + λ̄_l)); the gradient of c P cᵀ by the adjoint equation
Aᵀ S + S A + cᵀ c = 0: dσ² = 2 dc P cᵀ + 2 ⟨dA, S P⟩ + tr(S dQ).

Defective or nearly defective A: when the eigenvector matrix is ill-conditioned
(κ(V) > :data:`MAX_CONDITION`, e.g. a repeated eigenvalue without a full set of
eigenvectors), the modal formulas would lose accuracy silently, so the evaluator falls
back to direct linear solves: one complex LU per frequency (PSD) or the Bartels-Stewart
Lyapunov solver of scipy (covariance), with the same adjoint formulas. Each evaluation
records which path it took (:attr:`ModalVariances.last_path`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import casadi as ca
import numpy as np
import scipy.linalg

from ..linear.spectra import WheelLayout, psd_quadrature
from ..linear.weighting import weighting as weighting_filter
from ..models.core import Model
from ..road.spectral import N0, iso8608_psd, isotropic_coherence

__all__ = ["MAX_CONDITION", "ModalVariances"]

#: Largest condition number (1-norm) of the eigenvector matrix for which the modal formulas
#: are used; above it the evaluator solves directly (module docstring).
MAX_CONDITION = 1e7
#: Frequencies per block of the PSD sums (keeps every matrix product small).
_CHUNK = 128


def _sym_matrices(model: Model, decision: Sequence[int]):
    """SX (A, B, C, D) at rest as expressions of p, and the symbols of the decision entries."""
    zero = ca.DM.zeros(model.nx + model.nu + model.nw)
    xuw = ca.vertcat(model.x, model.u, model.w)
    mats = [
        ca.jacobian(model.xdot, model.x),
        ca.jacobian(model.xdot, model.w),
        ca.jacobian(model.y, model.x),
        ca.jacobian(model.y, model.w),
    ]
    return ca.substitute(mats, [xuw], [zero])


def _with_jacobians(name: str, p, x, exprs: Sequence) -> ca.Function:
    """``f(p) -> v``: every entry of M_1 ... M_k, then of dM_1/dx ... dM_k/dx, in one dense
    column (each matrix column-major; dM_i is (rows*cols, n_x))."""
    jacs = [ca.jacobian(ca.vec(e), x) for e in exprs]
    parts = [ca.vec(ca.densify(m)) for m in (*exprs, *jacs)]
    return ca.Function(name, [p], [ca.vertcat(*parts)])


class ModalVariances:
    """Variances of RMS channels and their gradients by decision parameters, numerically.

    Parameters
    ----------
    model : Model
        A linear vehicle.
    channels : sequence of Channel
        The RMS channels (``suspopt.design._analysis.Channel``): output and weighting.
    road : Road
        Road and speed.
    decision : sequence of int
        Indices in ``model.p`` of the decision parameters (the gradient's columns).
    method : {"psd", "covariance"}
        The analysis (as ``DesignConfig.method``).
    n_freq : int
        Frequencies across the band of the PSD integral (its grid is
        :func:`suspopt.linear.spectra.psd_quadrature`'s).
    layout : WheelLayout
        The wheel layout (PSD).
    """

    def __init__(
        self,
        model: Model,
        channels: Sequence,
        road,
        decision: Sequence[int],
        method: str,
        n_freq: int,
        layout: WheelLayout,
    ) -> None:
        self.method = method
        self.n_ch = len(channels)
        self.last_path = None
        p = ca.SX.sym("p", model.p.numel())
        x = ca.vertcat(*[p[i] for i in decision]) if decision else ca.SX(0, 1)
        A, B, C, D = ca.substitute(_sym_matrices(model, decision), [model.p], [p])
        self.nx = model.nx
        self.npar = len(decision)
        if method == "psd":
            self._init_psd(model, channels, road, n_freq, layout, p, x, A, B, C, D)
        else:
            self._init_cov(model, channels, road, p, x, A, B, C, D)

    # ------------------------------------------------------------------ PSD
    def _init_psd(self, model, channels, road, n_freq, lay, p, x, A, B, C, D) -> None:
        V = road.speed_mps
        f, wts = psd_quadrature(road.band, V, n_freq, 2.0)
        omega = 2 * np.pi * f
        G = iso8608_psd(f / V, road.road_class, level=road.level, Gd0=road.Gd0, w=2.0) / V
        iz, iv = [], []
        for lab in lay.labels:
            sfx = "" if lab is None else f"[{lab}]"
            for name, lst in ((f"zr{sfx}", iz), (f"zr_dot{sfx}", iv)):
                if name not in model.disturbance_names:
                    raise ValueError(f"design: the model has no road input {name} for its layout.")
                lst.append(model.disturbance_names.index(name))
        d = np.asarray(lay.offsets_m, dtype=float)
        tr = np.asarray(lay.tracks)
        same = tr[:, None] == tr[None, :]
        rho = (
            np.sqrt(isotropic_coherence(f / V, lay.track_m, 2.0))
            if not same.all()
            else np.ones_like(f)
        )
        K = np.where(same[:, :, None], 1.0, rho[None, None, :])  # (nwh, nwh, nf)
        ph = np.exp(-1j * omega[None, :] * d[:, None] / V)  # (nwh, nf)
        # K̃_ij = e^{jφ_i} K_ij e^{-jφ_j}: h K̃ hᴴ is the PSD of the delayed wheel inputs
        self._Kt = ph[:, None, :] * K * ph.conj()[None, :, :]
        wch = []
        for ch in channels:
            if ch.weighting is None:
                wch.append(np.ones(f.size))
            else:
                wf = weighting_filter(ch.weighting)
                wch.append(np.abs(wf.freqresp(f, "a", "a_w")) ** 2)
        self._w = np.array(wch) * (G * wts)[None, :]  # (n_ch, nf)
        self._jw = 1j * omega
        outs = [model.output_names.index(ch.output) for ch in channels]
        Bz, Bv = B[:, iz], B[:, iv]
        Cs = ca.vertcat(*[C[o, :] for o in outs])
        Dz = ca.vertcat(*[D[o, iz] for o in outs])
        Dv = ca.vertcat(*[D[o, iv] for o in outs])
        # zr_dot = jω zr folded in: h = C R (Bz + A Bv) + (Dz + C Bv) + jω Dv
        Be = Bz + A @ Bv
        De = Dz + Cs @ Bv
        self._mats = _with_jacobians("psd_matrices", p, x, [A, Be, Cs, De, Dv])
        self.n_in = len(iz)

    # ----------------------------------------------------------- covariance
    def _init_cov(self, model, channels, road, p, x, A, B, C, D) -> None:
        if "zr" not in model.disturbance_names or "zr_dot" not in model.disturbance_names:
            raise ValueError(
                f"design: the covariance objective needs one road input zr, zr_dot; model "
                f"{model.name!r} has {', '.join(model.disturbance_names)}: use method='psd'."
            )
        V = road.speed_mps
        self._phi = (2 * math.pi * N0) ** 2 * road.gd0() * V
        wc = 2 * math.pi * road.band[0] * V
        n = model.nx
        iz, iv = model.disturbance_names.index("zr"), model.disturbance_names.index("zr_dot")
        blocks, m = [], n + 1
        for ch in channels:
            if ch.weighting is not None:
                filt = weighting_filter(ch.weighting)
                blocks.append((ch, filt, m))
                m += filt.A.shape[0]
        Aall = ca.SX.zeros(m, m)
        Aall[:n, :n] = A
        Aall[:n, n] = B[:, iz] - wc * B[:, iv]
        Aall[n, n] = -wc
        Gall = ca.SX.zeros(m, 1)
        Gall[:n] = B[:, iv]
        Gall[n] = 1.0
        Ca = ca.horzcat(C, D[:, iz] - wc * D[:, iv])
        Da = D[:, iv]
        rows = {}
        for ch in channels:
            o = model.output_names.index(ch.output)
            rows[ch.name] = ca.horzcat(Ca[o, :], ca.SX.zeros(1, m - n - 1))
        for ch, filt, k in blocks:
            o = model.output_names.index(ch.output)
            nf = filt.A.shape[0]
            Aall[k : k + nf, k : k + nf] = ca.DM(filt.A)
            Aall[k : k + nf, : n + 1] = ca.DM(filt.B[:, 0]) @ Ca[o, :]
            Gall[k : k + nf] = ca.DM(filt.B[:, 0]) * Da[o]
            c = ca.SX.zeros(1, m)
            c[k : k + nf] = ca.DM(filt.C[0]).T
            c[: n + 1] = c[: n + 1] + filt.D[0, 0] * Ca[o, :]
            rows[ch.name] = c
        Cm = ca.vertcat(*[rows[ch.name] for ch in channels])
        self._mats = _with_jacobians("cov_matrices", p, x, [Aall, Gall, Cm])
        self.m = m

    # ------------------------------------------------------------ evaluation
    def _unpack(self, pfull: np.ndarray, shapes):
        v = np.asarray(self._mats(pfull), dtype=float).ravel()
        mats, jacs, k = [], [], 0
        for r, c in shapes:
            mats.append(v[k : k + r * c].reshape(c, r).T)
            k += r * c
        for r, c in shapes:
            J = v[k : k + r * c * self.npar].reshape(self.npar, c, r)  # column-major blocks
            jacs.append(J.transpose(0, 2, 1))  # (npar, r, c)
            k += r * c * self.npar
        return mats, jacs

    def __call__(self, pfull: np.ndarray, gradient: bool = True):
        """Variances (n_ch,) and, if asked, their gradient (n_ch, n_decision) at ``pfull``.

        Raises
        ------
        ValueError
            The linear model is not asymptotically stable there (no stationary RMS).
        """
        if self.method == "psd":
            return self._psd(pfull, gradient)
        return self._cov(pfull, gradient)

    @staticmethod
    def _modes(A: np.ndarray):
        """(λ, V, V⁻¹) when the eigenvector matrix is well conditioned, else None."""
        lam, V = np.linalg.eig(A)
        try:
            Vi = np.linalg.inv(V)
        except np.linalg.LinAlgError:
            return lam, None, None
        kappa = np.linalg.norm(V, 1) * np.linalg.norm(Vi, 1)
        if not (math.isfinite(kappa) and kappa <= MAX_CONDITION):
            return lam, None, None
        return lam, V, Vi

    def _psd(self, pfull, gradient):
        n, nin, nch = self.nx, self.n_in, self.n_ch
        shapes = [(n, n), (n, nin), (nch, n), (nch, nin), (nch, nin)]
        (A, Be, C, De, Dv), (dA, dBe, dC, dDe, dDv) = self._unpack(pfull, shapes)
        jw = self._jw
        nf = jw.size
        lam, V, Vi = self._modes(A)
        if np.max(lam.real) >= 0:
            raise ValueError("design: the linear model is not asymptotically stable there.")
        if V is not None:
            self.last_path = "modal"
            r = 1.0 / (jw[None, :] - lam[:, None])  # (n, nf)
            Bt = Vi @ Be
            Cp = C @ V  # C in modal coordinates
            Rb = r[:, None, :] * Bt[:, :, None]  # R B, (n, nin, nf)
            Cr = Cp[:, :, None] * r[None, :, :]  # C R, (nch, n, nf)
            dAp, dBp, dCp = Vi @ dA @ V, Vi @ dBe, dC @ V
        else:
            self.last_path = "direct"
            Z = jw[:, None, None] * np.eye(n)[None] - A[None]  # (nf, n, n)
            Rb = np.linalg.solve(Z, np.broadcast_to(Be.astype(complex), (nf, n, nin)))
            Rb = Rb.transpose(1, 2, 0)
            CrT = np.linalg.solve(
                Z.transpose(0, 2, 1), np.broadcast_to(C.T.astype(complex), (nf, n, nch))
            )
            Cr = CrT.transpose(2, 1, 0)  # (nch, n, nf)
            Cp = C
            dAp, dBp, dCp = dA, dBe, dC
        var = np.zeros(nch)
        M = np.zeros((nch, n, n), complex)
        Q0 = np.zeros((nch, n, nin), complex)
        Pk = np.zeros((nch, n), complex)
        sg = np.zeros((nch, nin), complex)
        sjg = np.zeros((nch, nin), complex)
        # frequency chunks small enough that each product runs in one BLAS thread
        for s in range(0, nf, _CHUNK):
            e = min(s + _CHUNK, nf)
            rb, cr, jwc = Rb[:, :, s:e], Cr[:, :, s:e], jw[s:e]
            h = np.matmul(Cp, rb.reshape(n, -1)).reshape(nch, nin, e - s)
            h += De[:, :, None] + jwc[None, None, :] * Dv[:, :, None]
            # g_oi(f) = w_o(f) Σ_j K̃_ij conj(h_oj): σ²_o = Re Σ_f Σ_i h_oi g_oi
            hc = h.conj()
            Kt = self._Kt[:, :, s:e]
            g = Kt[None, :, 0, :] * hc[:, None, 0, :]
            for j in range(1, nin):
                g += Kt[None, :, j, :] * hc[:, None, j, :]
            g *= self._w[:, None, s:e]
            var += (h * g).real.sum(axis=(1, 2))
            if not gradient:
                continue
            Zg = np.matmul(rb.transpose(2, 0, 1), g.transpose(2, 1, 0))  # (f, n, nch)
            Zg = Zg.transpose(2, 1, 0)  # Σ_i (R B)_li g_oi, (nch, n, f)
            M += np.matmul(cr, Zg.transpose(0, 2, 1))  # Σ_f (C R)_ok (R B g)_l
            Q0 += np.matmul(cr, g.transpose(0, 2, 1))  # Σ_f (C R)_ok g_oi
            Pk += Zg.sum(axis=2)
            sg += g.sum(axis=2)
            sjg += (g * jwc[None, None, :]).sum(axis=2)
        if not gradient:
            return var, None
        t = (
            np.einsum("pkl,okl->op", dAp, M)
            + np.einsum("pki,oki->op", dBp, Q0)
            + np.einsum("pok,ok->op", dCp, Pk)
            + np.einsum("poi,oi->op", dDe, sg)
            + np.einsum("poi,oi->op", dDv, sjg)
        )
        return var, 2.0 * t.real

    def _cov(self, pfull, gradient):
        m, nch = self.m, self.n_ch
        (A, Gv, C), (dA, dG, dC) = self._unpack(pfull, [(m, m), (m, 1), (nch, m)])
        q = self._phi / 2.0
        lam, V, Vi = self._modes(A)
        if np.max(lam.real) >= 0:
            raise ValueError("design: the linear model is not asymptotically stable there.")
        if V is not None:
            self.last_path = "modal"
            L = 1.0 / (lam[:, None] + lam.conj()[None, :])  # 1/(λ_k + λ̄_l)
            gt = (Vi @ Gv)[:, 0]
            P = -(V * 1.0) @ ((q * np.outer(gt, gt.conj())) * L) @ V.conj().T
            P = P.real
        else:
            self.last_path = "direct"
            L = None
            P = scipy.linalg.solve_continuous_lyapunov(A, -q * (Gv @ Gv.T))
        P = 0.5 * (P + P.T)
        var = np.einsum("ok,kl,ol->o", C, P, C)
        if not gradient:
            return var, None
        grad = np.empty((nch, self.npar))
        for o in range(nch):
            c = C[o]
            if L is not None:  # Aᵀ S + S A + cᵀc = 0 with Aᵀ = V⁻ᵀ Λ Vᵀ
                ct = c @ V
                S = -(Vi.T @ ((np.outer(ct, ct.conj())) * L) @ Vi.conj()).real
            else:
                S = scipy.linalg.solve_continuous_lyapunov(A.T, -np.outer(c, c))
            S = 0.5 * (S + S.T)
            SP = S @ P
            SG = S @ Gv[:, 0]
            grad[o] = (
                2.0 * np.einsum("pk,k->p", dC[:, o, :], P @ c)
                + 2.0 * np.einsum("pkl,kl->p", dA, SP)
                + 2.0 * q * np.einsum("pk,k->p", dG[:, :, 0], SG)
            )
        return var, grad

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
|W|² (the products w K̃ are formed once, at construction); its derivative is
2 Re Σ_f w_f (dh K̃ hᴴ), with dh = dC R B + C R dA R B + C R dB + dD, evaluated by the
adjoint: with g = w K̃ hᴴ, the sums Σ_f (C R)ᵀ (R B g)ᵀ, Σ_f (C R)ᵀ gᵀ, Σ_f R B g, Σ_f g
and Σ_f jω g are formed once per evaluation and contracted with each parameter's dA, dB,
dC, dD (in modal coordinates V⁻¹ dA V, V⁻¹ dB, dC V). No eigenvector derivative
appears, so repeated eigenvalues with a full set of eigenvectors are fine. In modal
coordinates the double sum Σ_f r_k r_l (B̃ g)_l needs only the single sums Σ_f r_k g and
Σ_f r_k² g, by the partial fractions r_k r_l = (r_k - r_l) / (λ_k - λ_l); pairs of
eigenvalues closer than ``_CLOSE`` relative (repeated ones among them) are summed
directly. So one evaluation is a handful of products over all frequencies at once
(the resolvent of the modes, the responses, two sums against g), inside one BLAS thread
(``_one_blas_thread``; a solve sets it once, :meth:`ModalVariances.single_thread`), and
the CasADi function of the matrices is called through preallocated buffers
(:class:`DenseCall`).

``"covariance"``: the Lyapunov equation A P + P Aᵀ + Q = 0 of the augmented system of
``_analysis`` (road low cut, weighting filters in series). Up to
:data:`KRONECKER_MAX_STATES` states (the quarter car's 13 with one ISO weighting) it is
one linear system in the m (m + 1) / 2 entries of the symmetric P, E (I ⊗ A + A ⊗ I) D,
assembled by a CasADi function of p and factorised by LAPACK: the weighting filters'
block of A is constant and feeds nothing back, so the operator is block lower
triangular with a constant trailing block (inverted once) and only the other blocks'
unknowns are factorised per evaluation. The same factors solve A X + X Aᵀ = -I, whose
solution is positive definite (a Cholesky factorisation exists) exactly when A is
asymptotically stable, and the forward sensitivities of vech P for the gradient, with
the partial derivatives of the residual and of the variances exact from a second CasADi
function (``ModalVariances._cov_vech``). Larger systems: the modal basis
(P̃_kl = -Q̃_kl / (λ_k + λ̄_l)), the gradient of c P cᵀ by the adjoint equation
Aᵀ S + S A + cᵀ c = 0: dσ² = 2 dc P cᵀ + 2 ⟨dA, S P⟩ + tr(S dQ).

Defective or nearly defective A: when the eigenvector matrix is ill-conditioned
(κ(V) > :data:`MAX_CONDITION`, e.g. a repeated eigenvalue without a full set of
eigenvectors), the modal formulas would lose accuracy silently, so the evaluator falls
back to direct linear solves: one complex LU per frequency (PSD) or the Bartels-Stewart
Lyapunov solver of scipy (covariance), with the same adjoint formulas. Each evaluation
records which path it took (``ModalVariances.last_path``: ``"modal"``, ``"direct"``,
``"kronecker"`` (the one-LU covariance path, which needs no eigenvectors and so no
fallback), or ``"unstable"`` where A has an eigenvalue with a real part >= 0 and the
variances are NaN: no stationary RMS, and a solver steps back).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from contextlib import contextmanager

import casadi as ca
import numpy as np
import scipy.linalg
from scipy.linalg import lapack

from ..linear.spectra import WheelLayout, psd_quadrature
from ..linear.weighting import weighting as weighting_filter
from ..models.core import Model
from ..road.spectral import iso8608_psd, isotropic_coherence
from ._analysis import road_filter_system

__all__ = ["KRONECKER_MAX_STATES", "MAX_CONDITION", "DenseCall", "ModalVariances"]

#: Eigenvalue pairs closer than this relative to their modulus get their PSD double sums
#: directly rather than by partial fractions (``ModalVariances._double_sums``).
_CLOSE = 1e-3
#: Largest condition number (1-norm) of the eigenvector matrix for which the modal formulas
#: are used; above it the evaluator solves directly (module docstring).
MAX_CONDITION = 1e7
#: Largest augmented state count for which the covariance path solves the Lyapunov
#: equation as a linear system in the m (m + 1) / 2 entries of the symmetric P (one LU)
#: rather than in the modal basis; measured crossover on this kind of machine: about 21
#: states (the quarter car with one ISO weighting has 13: 100 µs against 260 µs an
#: evaluation with its gradient).
KRONECKER_MAX_STATES = 20


_CONTROLLER: list = []
_DEPTH = [0]


@contextmanager
def _one_blas_thread():
    """Run the block inside one BLAS thread (threadpoolctl); re-entrant.

    The evaluator's matrix products are small (tens of thousands of multiply-adds): a
    second BLAS thread gains nothing on them and, on a machine whose cores are busy,
    waiting for it costs ten to a hundred times the product itself. Setting the limit
    costs tens of microseconds, so a caller that evaluates many times (a solve) enters it
    once (:meth:`ModalVariances.single_thread`) and the evaluations inside skip it.
    """
    if _DEPTH[0]:
        _DEPTH[0] += 1
        try:
            yield
        finally:
            _DEPTH[0] -= 1
        return
    if not _CONTROLLER:
        from threadpoolctl import ThreadpoolController

        _CONTROLLER.append(ThreadpoolController())
    with _CONTROLLER[0].limit(limits=1, user_api="blas"):
        _DEPTH[0] += 1
        try:
            yield
        finally:
            _DEPTH[0] -= 1


class DenseCall:
    """A CasADi Function of dense vectors called through preallocated buffers.

    ``Function.__call__`` converts every argument and result between numpy and DM (about
    0.1 ms a call); the Function's buffer interface reads the inputs from and writes the
    results into fixed numpy arrays in place (microseconds). Every output of ``fn`` must
    be dense (``ca.densify``): the buffer holds the nonzeros only.

    Parameters
    ----------
    fn : casadi.Function
        Inputs and outputs dense, any shapes.

    Notes
    -----
    Not for concurrent use from several threads (one set of buffers per instance).
    """

    def __init__(self, fn: ca.Function) -> None:
        for i in range(fn.n_out()):
            if not fn.sparsity_out(i).is_dense():
                raise ValueError(f"DenseCall: output {i} of {fn.name()!r} is sparse; densify it.")
        self.fn = fn
        self._in = [np.zeros(fn.numel_in(i)) for i in range(fn.n_in())]
        self._out = [np.zeros(fn.numel_out(i)) for i in range(fn.n_out())]
        self._shapes = [(fn.size1_out(i), fn.size2_out(i)) for i in range(fn.n_out())]
        self._views = [o.reshape(c, r).T for o, (r, c) in zip(self._out, self._shapes, strict=True)]
        self._buf, self._eval = fn.buffer()
        for i, a in enumerate(self._in):
            self._buf.set_arg(i, memoryview(a))
        for i, a in enumerate(self._out):
            self._buf.set_res(i, memoryview(a))

    def __call__(self, *args) -> list[np.ndarray]:
        """Outputs (new arrays, column-major into each output's shape) at ``args``."""
        for dst, a in zip(self._in, args, strict=True):
            dst[:] = np.ravel(a, order="F")
        self._eval()
        return [o.reshape(c, r).T.copy() for o, (r, c) in zip(self._out, self._shapes, strict=True)]

    def views(self, *args) -> list[np.ndarray]:
        """Outputs at ``args`` as the buffers themselves, each in its output's shape.

        No copies: each array is column-major (Fortran-contiguous, as LAPACK takes it),
        valid until the next call, and may be overwritten by the caller (a factorisation
        in place).
        """
        for dst, a in zip(self._in, args, strict=True):
            dst[:] = np.ravel(a, order="F")
        self._eval()
        return self._views


def _sym_matrices(model: Model):
    """SX (A, B, C, D) of the model at rest, expressions of ``model.p``."""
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
    """``f(p) -> v``: the matrices and their Jacobians by ``x`` in one dense column.

    First every entry of M_1 ... M_k, then of dM_1/dx ... dM_k/dx (each matrix
    column-major; dM_i is (rows*cols, n_x)).
    """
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
        ``suspopt.linear.spectra.psd_quadrature``'s).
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
        A, B, C, D = ca.substitute(_sym_matrices(model), [model.p], [p])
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
        # w_o K̃_ij for every channel, (j, i, o, f): the one product g needs per evaluation
        self._WK = np.ascontiguousarray(
            (self._Kt[:, :, None, :] * self._w[None, None, :, :]).transpose(1, 0, 2, 3)
        )
        self._jw = 1j * omega
        outs = [model.output_names.index(ch.output) for ch in channels]
        Bz, Bv = B[:, iz], B[:, iv]
        Cs = ca.vertcat(*[C[o, :] for o in outs])
        Dz = ca.vertcat(*[D[o, iz] for o in outs])
        Dv = ca.vertcat(*[D[o, iv] for o in outs])
        # zr_dot = jω zr folded in: h = C R (Bz + A Bv) + (Dz + C Bv) + jω Dv
        Be = Bz + A @ Bv
        De = Dz + Cs @ Bv
        self._mats = DenseCall(_with_jacobians("psd_matrices", p, x, [A, Be, Cs, De, Dv]))
        self.n_in = len(iz)

    # ----------------------------------------------------------- covariance
    def _init_cov(self, model, channels, road, p, x, A, B, C, D) -> None:
        self._phi, Aall, Gall, Cm = road_filter_system(model, channels, road, A, B, C, D)
        m = Aall.shape[0]
        self._mats = DenseCall(_with_jacobians("cov_matrices", p, x, [Aall, Gall, Cm]))
        self.m = m
        self._cov_sx = (p, x, model.nx + 1, ca.sparsify(Aall), Gall, Cm)
        self._lyap = None  # the functions of the one-LU path, built when it is first taken

    def _build_vech(self) -> None:
        """The one-LU covariance path's functions of p (``_cov_vech``).

        The filters' states (after the vehicle's and the road's) feed nothing back and their
        block of A is constant: the operator is then block lower triangular with a constant
        trailing block (inverted here once), and the unknowns of P's other blocks are
        solved alone (where A has no such structure, all unknowns are solved together).
        """
        p, x, lead, Aall, Gall, Cm = self._cov_sx
        m = self.m
        if Aall[:lead, lead:].nnz() or ca.depends_on(Aall[lead:, lead:], p):
            lead = m
        for split in (lead, m):
            vl = _VechLyapunov(m, split)
            E, Dup = vl.selection(), vl.duplication()
            K = E @ (ca.kron(ca.SX.eye(m), Aall) + ca.kron(Aall, ca.SX.eye(m))) @ Dup
            nl = vl.n_lead
            if K[:nl, nl:].nnz() == 0:  # block lower triangular (always so for lead = m)
                try:
                    inv = np.linalg.inv(np.array(ca.evalf(K[nl:, nl:]), dtype=float))
                except np.linalg.LinAlgError:  # some λ_i + λ_j = 0 in the filters
                    continue
                break
        self._vech, self._k_tt_inv = vl, inv
        q = self._phi / 2.0
        self._lyap = DenseCall(
            ca.Function(
                "cov_operator",
                [p],
                [ca.densify(K[:, :nl]), ca.densify(-q * E @ ca.vec(Gall @ Gall.T))],
            )
        )
        pv = ca.SX.sym("pv", vl.n)
        P = ca.reshape(Dup @ pv, m, m)
        res = E @ ca.vec(Aall @ P + P @ Aall.T + q * (Gall @ Gall.T))
        var = ca.sum2((Cm @ P) * Cm)
        self._lyap_var = DenseCall(
            ca.Function(
                "cov_variances",
                [p, pv],
                [
                    ca.densify(e)
                    for e in (ca.jacobian(res, x), var, ca.jacobian(var, x), ca.jacobian(var, pv))
                ],
            )
        )

    # ------------------------------------------------------------ evaluation
    def _unpack(self, pfull: np.ndarray, shapes):
        v = self._mats(pfull)[0].ravel()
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

        NaN where the linear model is not asymptotically stable (no stationary RMS).
        """
        with _one_blas_thread():
            if self.method == "psd":
                return self._psd(pfull, gradient)
            return self._cov(pfull, gradient)

    @staticmethod
    def single_thread():
        """Context manager: one BLAS thread for every evaluation inside (a whole solve).

        Each call of the evaluator limits BLAS to one thread on its own; inside this block
        the limit is set once, which saves tens of microseconds an evaluation.
        """
        return _one_blas_thread()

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
        lam, V, Vi = self._modes(A)
        if np.max(lam.real) >= 0:  # no stationary RMS: NaN, so a solver steps back
            self.last_path = "unstable"
            return np.full(nch, np.nan), np.full((nch, self.npar), np.nan) if gradient else None
        if V is None:
            self.last_path = "direct"
            return self._psd_direct(A, Be, C, De, Dv, dA, dBe, dC, dDe, dDv, gradient)
        self.last_path = "modal"
        jw, r = self._jw, None
        Bt = Vi @ Be  # modal coordinates: h = Cp diag(r) Bt + De + jω Dv
        Cp = C @ V
        CB = (Bt.T[:, None, :] * Cp[None, :, :]).reshape(nin * nch, n)  # (i, o) rows: Cp_ok Bt_ki
        r = 1.0 / (jw[None, :] - lam[:, None])  # (n, nf): the modes' resolvent
        h = (CB @ r).reshape(nin, nch, -1)  # h[i, o, f]
        h += De.T[:, :, None]
        if Dv.any():
            h += jw[None, None, :] * Dv.T[:, :, None]
        # g_io(f) = w_o(f) Σ_j K̃_ij conj(h_jo): σ²_o = Re Σ_f Σ_i h_io g_io
        hc = h.conj()
        WK = self._WK
        g = WK[0] * hc[0]
        for j in range(1, nin):
            g += WK[j] * hc[j]
        var = np.einsum("iof,iof->o", h, g).real
        if not gradient:
            return var, None
        # Σ_f r_k g_io and Σ_f r_k² g_io: the only sums over frequencies the gradient needs
        rr = np.empty((2 * n, r.shape[1]), complex)
        rr[:n] = r
        np.multiply(r, r, out=rr[n:])
        Q = (rr @ g.reshape(nin * nch, -1).T).reshape(2, n, nin, nch)
        Q0 = Q[0]
        X = np.einsum("li,kio->klo", Bt, Q0)  # Σ_f r_k (R B g)_lo / r_l
        Pk = np.einsum("kko->ok", X)  # Σ_f (R B g)_ko
        M0 = self._double_sums(lam, r, Bt, g, X, np.einsum("ki,kio->ko", Bt, Q[1]))
        sg = g.sum(axis=2)
        sjg = g @ jw
        # C R dA R B = Cp diag(r) (V⁻¹ dA V) diag(r) Bt; C R dB; dC R B
        dAt = (Vi @ dA @ V).reshape(self.npar, n * n)
        t = (
            (dAt @ (Cp.T[:, None, :] * M0).reshape(n * n, nch)).T
            + np.einsum("pki,kio->op", Vi @ dBe, Cp.T[:, None, :] * Q0)
            + np.einsum("pok,ok->op", dC @ V, Pk)
            + np.einsum("poi,io->op", dDe, sg)
            + np.einsum("poi,io->op", dDv, sjg)
        )
        return var, 2.0 * t.real

    @staticmethod
    def _double_sums(lam, r, Bt, g, X, diag):
        """M0_klo = Σ_f r_k r_l (Σ_i Bt_li g_io) from single sums, by partial fractions.

        r_k r_l = (r_k - r_l) / (λ_k - λ_l) for λ_k ≠ λ_l, so M0_klo = (X_klo - X_llo) /
        (λ_k - λ_l) with X_klo = Σ_f r_k (Σ_i Bt_li g_io); the diagonal is ``diag``
        (Σ_f r_k² ...). The difference loses about |jω - λ| / |λ_k - λ_l| in rounding, with
        |jω - λ| of the order of |λ| where the weighted response is large, so pairs with
        |λ_k - λ_l| <= ``_CLOSE`` max(|λ_k|, |λ_l|) (repeated eigenvalues among them)
        are summed over the frequencies directly.
        """
        n = lam.size
        dl = lam[:, None] - lam[None, :]
        mod = np.abs(lam)
        close = np.abs(dl) <= _CLOSE * np.maximum(mod[:, None], mod[None, :])
        np.fill_diagonal(close, True)
        M0 = (X - np.diagonal(X, axis1=0, axis2=1).T[None, :, :]) / np.where(close, 1.0, dl)[
            :, :, None
        ]
        idx = np.arange(n)
        M0[idx, idx, :] = diag
        for k, j in zip(*np.nonzero(close & ~np.eye(n, dtype=bool)), strict=True):
            M0[k, j, :] = np.einsum("f,i,iof->o", r[k] * r[j], Bt[j], g)
        return M0

    def _psd_direct(self, A, Be, C, De, Dv, dA, dBe, dC, dDe, dDv, gradient):
        """The PSD sums by one complex LU per frequency (A defective or nearly so)."""
        n, nin, nch = self.nx, self.n_in, self.n_ch
        jw = self._jw
        nf = jw.size
        Z = jw[:, None, None] * np.eye(n)[None] - A[None]  # (nf, n, n)
        Rb = np.linalg.solve(Z, np.broadcast_to(Be.astype(complex), (nf, n, nin)))
        Rb = Rb.transpose(1, 2, 0)  # R B, (n, nin, nf)
        CrT = np.linalg.solve(
            Z.transpose(0, 2, 1), np.broadcast_to(C.T.astype(complex), (nf, n, nch))
        )
        Cr = CrT.transpose(2, 1, 0)  # C R, (nch, n, nf)
        h = np.einsum("ok,kif->oif", C, Rb) + De[:, :, None] + jw[None, None, :] * Dv[:, :, None]
        g = self._w[:, None, :] * np.einsum("ijf,ojf->oif", self._Kt, h.conj())
        var = np.einsum("oif,oif->o", h, g).real
        if not gradient:
            return var, None
        Zg = np.einsum("lif,oif->olf", Rb, g)  # Σ_i (R B)_li g_oi
        M = np.einsum("okf,olf->okl", Cr, Zg)  # Σ_f (C R)_ok (R B g)_ol
        Q0 = np.einsum("okf,oif->oki", Cr, g)  # Σ_f (C R)_ok g_oi
        t = (
            np.einsum("pkl,okl->op", dA, M)
            + np.einsum("pki,oki->op", dBe, Q0)
            + np.einsum("pok,ok->op", dC, Zg.sum(axis=2))
            + np.einsum("poi,oi->op", dDe, g.sum(axis=2))
            + np.einsum("poi,oi->op", dDv, g @ jw)
        )
        return var, 2.0 * t.real

    def _cov(self, pfull, gradient):
        m, nch = self.m, self.n_ch
        if m <= KRONECKER_MAX_STATES:
            return self._cov_vech(pfull, gradient)
        (A, Gv, C), (dA, dG, dC) = self._unpack(pfull, [(m, m), (m, 1), (nch, m)])
        q = self._phi / 2.0
        lam, V, Vi = self._modes(A)
        if np.max(lam.real) >= 0:  # no stationary RMS: NaN, so a solver steps back
            self.last_path = "unstable"
            return np.full(nch, np.nan), np.full((nch, self.npar), np.nan) if gradient else None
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
        if L is not None:  # Aᵀ S + S A + cᵀc = 0 with Aᵀ = V⁻ᵀ Λ Vᵀ, all channels at once
            ct = C @ V
            X = ct[:, :, None] * ct.conj()[:, None, :] * L[None]
            S = -(Vi.T[None] @ X @ Vi.conj()[None]).real
        else:
            S = np.array([scipy.linalg.solve_continuous_lyapunov(A.T, -np.outer(c, c)) for c in C])
        S = 0.5 * (S + S.transpose(0, 2, 1))  # (nch, m, m)
        SP = S @ P
        SG = S @ Gv[:, 0]  # (nch, m)
        grad = (
            2.0 * np.einsum("pok,ok->op", dC, C @ P)
            + 2.0 * np.einsum("pkl,okl->op", dA, SP)
            + 2.0 * q * np.einsum("pk,ok->op", dG[:, :, 0], SG)
        )
        return var, grad

    def _cov_vech(self, pfull, gradient):
        """The covariance path by one LU of the Lyapunov operator on symmetric matrices.

        A P + P Aᵀ = -q g gᵀ in the m (m + 1) / 2 unknowns P_kl, k >= l
        (``_VechLyapunov``; the operator and the right-hand side from one CasADi
        function of p); the same factors solve A X + X Aᵀ = -I, whose solution is positive
        definite exactly when A is asymptotically stable (Lyapunov), and, for the gradient,
        the forward sensitivities: with r(x, vech P) = vech(A P + P Aᵀ + q g gᵀ) = 0,
        K d(vech P)/dx = -∂r/∂x, and dσ²/dx = ∂σ²/∂x + ∂σ²/∂(vech P) d(vech P)/dx (the
        partial derivatives exact, from a second CasADi function of p and vech P). No
        eigenvectors, so a defective A needs no special case.
        """
        if self._lyap is None:
            self._build_vech()
        vl = self._vech
        nl = vl.n_lead
        Kl, rhs0 = self._lyap.views(pfull)  # (N, nl): [K_ll; K_tl]
        lu, piv, info = lapack.dgetrf(Kl[:nl])
        if info != 0:  # singular: some λ_i + λ_j = 0, so A is not asymptotically stable
            return self._unstable(gradient)
        rhs = np.empty((vl.n, 2), order="F")
        rhs[:, 0] = rhs0[:, 0]
        rhs[:, 1] = vl.minus_identity
        sol = self._block_solve(lu, piv, Kl[nl:], rhs)
        _, not_pd = lapack.dpotrf(sol[vl.full, 1], overwrite_a=1)  # Cholesky of X: A stable?
        dres, var, dvar_x, dvar_p = self._lyap_var.views(pfull, sol[:, 0])
        var = var[:, 0].copy()
        if not_pd != 0 or not np.isfinite(var).all():
            return self._unstable(gradient)
        self.last_path = "kronecker"
        if not gradient:
            return var, None
        dp = self._block_solve(lu, piv, Kl[nl:], -dres)  # (N, npar)
        return var, dvar_x + dvar_p @ dp

    def _unstable(self, gradient):
        """No stationary RMS: NaN variances (and gradient), so a solver steps back."""
        self.last_path = "unstable"
        nan = np.full((self.n_ch, self.npar), np.nan) if gradient else None
        return np.full(self.n_ch, np.nan), nan

    def _block_solve(self, lu, piv, Ktl, b):
        """[K_ll 0; K_tl K_tt] y = b: y_l by the LU of K_ll, y_t by the constant K_tt⁻¹."""
        nl = self._vech.n_lead
        y = np.empty_like(b)
        y[:nl] = lapack.dgetrs(lu, piv, b[:nl])[0]
        y[nl:] = self._k_tt_inv @ (b[nl:] - Ktl @ y[:nl])
        return y


class _VechLyapunov:
    """The unknowns of A P + P Aᵀ = -Q for a symmetric m x m P: its entries P_kl, k >= l.

    ``rows``, ``cols``: the N = m (m + 1) / 2 unknowns, those with l < ``lead`` first, then
    the rest (both indices >= ``lead``), each group in row-major lower-triangle order;
    ``full`` maps each (i, j) of the m x m matrix to its unknown. ``selection()`` and
    ``duplication()`` are E and D with vech(X) = E vec(X) and vec(P) = D vech(P), so the
    operator on the unknowns is E (I ⊗ A + A ⊗ I) D. Where A is block lower triangular
    with its trailing block (indices >= ``lead``) constant, that operator is block lower
    triangular in this order, with a constant trailing block.
    """

    def __init__(self, m: int, lead: int) -> None:
        self.m, self.lead = m, lead
        ri, rj = np.tril_indices(m)
        first = rj < lead
        ri = np.concatenate([ri[first], ri[~first]])
        rj = np.concatenate([rj[first], rj[~first]])
        n = ri.size
        full = np.empty((m, m), dtype=np.intp)
        full[ri, rj] = np.arange(n)
        full[rj, ri] = np.arange(n)
        self.rows, self.cols, self.full, self.n = ri, rj, full, n
        self.n_lead = int(first.sum())
        self.minus_identity = -(ri == rj).astype(float)

    def selection(self) -> ca.DM:
        """E (N x m²): vech(X) = E vec(X), vec column-major."""
        cols = (self.cols * self.m + self.rows).tolist()
        sp = ca.Sparsity.triplet(self.n, self.m * self.m, list(range(self.n)), cols)
        return ca.DM(sp, 1.0)

    def duplication(self) -> ca.DM:
        """D (m² x N): vec(P) = D vech(P) for a symmetric P, vec column-major."""
        m = self.m
        sp = ca.Sparsity.triplet(m * m, self.n, list(range(m * m)), self.full.T.ravel().tolist())
        return ca.DM(sp, 1.0)

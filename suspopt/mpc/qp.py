"""The condensed QP of the semi-active MPC: built once, only vectors change per step.

What the condensed form (:class:`CondensedQP`) and the stage-wise one
(:class:`~suspopt.mpc.sparse.SparseQP`) share is written once here: the stage matrices
(:class:`StageModel`, :func:`stage_model`) and the QP's sizes, scaling, band and travel
rows, slack bounds, vectors, forces and shift (:class:`QPForm`, the base of both).

Prediction (exact discretisation of the force-input model at the MPC's step dt, forces
held, road linear between samples):

    x_{k+1} = Φ x_k + Γ F_k + Γ0 w_k + Γ1 (w_{k+1} - w_k),     k = 0 ... N-1,

so every predicted state is affine in the current state x_0, the stacked road samples
w_0 ... w_N (the preview) and the forces F_0 ... F_{N-1}. The decision vector is
z = [F (N n_d), e (N n_d), s (N n_t)]: forces [N], band slacks [N] and travel slacks [m].

Cost: Σ_k z_kᵀ W z_k + r |F_k|² over k = 0 ... N-1 with the weighted outputs
z_k = C x_k + D F_k + D_w w_k, plus the LQR cost-to-go (x_N - S zr_N)ᵀ P (x_N - S zr_N),
plus ρ_e (Σ e + Σ e²/e_ref) with e_ref = 1000 N and ρ_s (Σ s + Σ s²/s_ref) with
s_ref = travel_max.

Admissible set, sign-aware along the predicted relative velocity v_k = C_v x_k +
D_v w_k (affine in F): with σ = sign of the velocity predicted from the previous plan,

    σ = +1:  F + c_min v - e <= 0   and   F + c_max v + e >= 0,
    σ = -1:  F + c_min v + e >= 0   and   F + c_max v - e <= 0,

i.e. F between -c_max v and -c_min v on the predicted side. The four rows per stage and
channel are fixed; σ only chooses which two have finite bounds, so the constraint
matrix never changes. At k = 0 the velocity is measured, e_0 = 0: the band is exact.
Soft travel limit: |susp_defl_k| <= travel_max + s_k, k = 1 ... N.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from functools import cached_property
from typing import Self

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from .._resources import check_memory
from ..control.cost import Weights
from ..control.laws import lqr_design
from ..control.plant import Plant
from ..linear.statespace import discretize

__all__ = ["CondensedQP", "QPForm", "StageModel", "nominal_forces", "stage_model"]

INF = np.inf
#: OSQP's infinity: bounds beyond it are treated as absent.
BIG = 1e30


#: Relative velocities at which a measured-curve damper's band is tabulated [m/s]: the
#: curves are piecewise linear, sampled every 2.5 mm/s (beyond ±5 m/s: the end values).
V_GRID = np.linspace(-5.0, 5.0, 4001)


def _band_tables(plant: Plant, ss) -> tuple[np.ndarray, np.ndarray]:
    """Each channel's band, min and max of its soft and hard forces, on :data:`V_GRID`.

    Read from the model's own ``damper_force_soft`` / ``damper_force_hard`` outputs at
    states that give the channel that relative velocity (and the others none); shape
    (n_channels, n_grid) each.
    """
    m = plant.model
    keep = [m.state_names.index(n) for n in ss.state_names if n in m.state_names]
    rows = [ss.output_names.index(c.velocity) for c in plant.channels]
    Cv = ss.C[np.ix_(rows, range(len(keep)))]
    pinv = np.linalg.pinv(Cv)
    out = m.out.map(V_GRID.size)
    lo = np.empty((plant.n_channels, V_GRID.size))
    hi = np.empty_like(lo)
    for j, ch in enumerate(plant.channels):
        X = np.zeros((m.nx, V_GRID.size))
        X[keep] = np.outer(pinv[:, j], V_GRID)
        Y = np.asarray(
            out(X, np.zeros((m.nu, V_GRID.size)), np.zeros((m.nw, V_GRID.size)), plant.p),
            dtype=float,
        )
        soft = Y[m.output_names.index(ch.soft)]
        hard = Y[m.output_names.index(ch.hard)]
        lo[j], hi[j] = np.minimum(soft, hard), np.maximum(soft, hard)
    return lo, hi


@dataclass(frozen=True, eq=False)
class StageModel:
    """One stage of the MPC's prediction and cost, shared by the condensed and sparse QPs.

    ``x_{k+1} = Phi x_k + Gam F_k + G0 w_k + G1 (w_{k+1} - w_k)``; weighted outputs
    ``Cz x + Dz F + Dzw w`` (weights ``Wv[wz]``); relative velocities ``Cv x + Dvw w``;
    travel ``Ct x + Dtw w``; terminal cost ``(x_N - Sr w_N)ᵀ Pn (x_N - Sr w_N)`` (``Pn``
    None without one); each damper's band tabulated on ``V_GRID`` (``tab_lo``,
    ``tab_hi``), which dampers are measured curves (``curved``) and the force unit
    ``F_scale`` [N] (the mean hard-setting force at 0.25 m/s). Build with
    :func:`stage_model`.

    Attributes
    ----------
    nd, nx, nw, nt : int
        Dampers (force inputs), prediction states, road inputs, travel outputs.
    Phi, Gam, G0, G1 : ndarray
        The exact discretisation at the MPC's step.
    Wv : ndarray
        Weight of every output of the force model.
    wz : ndarray
        Positions of the weighted outputs (``Wv > 0``).
    Cz, Dz, Dzw : ndarray
        The weighted outputs' maps from the state, the forces and the road.
    iv : list
        Positions of the dampers' relative velocities among the outputs.
    Cv, Dvw : ndarray
        The relative velocities' maps from the state and the road.
    Ct, Dtw : ndarray
        The travel outputs' maps from the state and the road.
    Pn : ndarray or None
        The LQR cost-to-go (None without a terminal cost).
    Sr : ndarray or None
        The static state of the road at the last sample, per road input.
    tab_lo, tab_hi : ndarray
        (n_channels, n_grid): each damper's band on the velocity grid [N].
    curved : ndarray of bool
        Which dampers are measured curves.
    F_scale : float
        Force unit of the scaled QP [N].
    """

    nd: int
    nx: int
    nw: int
    nt: int
    Phi: np.ndarray
    Gam: np.ndarray
    G0: np.ndarray
    G1: np.ndarray
    Wv: np.ndarray
    wz: np.ndarray
    Cz: np.ndarray
    Dz: np.ndarray
    Dzw: np.ndarray
    iv: list
    Cv: np.ndarray
    Dvw: np.ndarray
    Ct: np.ndarray
    Dtw: np.ndarray
    Pn: np.ndarray | None
    Sr: np.ndarray | None
    tab_lo: np.ndarray
    tab_hi: np.ndarray
    curved: np.ndarray
    F_scale: float


def stage_model(
    plant: Plant, *, dt: float, weights: Weights, terminal: bool, lag: bool, band: str = "box"
) -> StageModel:
    """The stage matrices of the MPC's QP for ``plant`` (see :class:`StageModel`).

    Parameters
    ----------
    plant : Plant
        The vehicle.
    dt : float
        Step of the prediction [s] (exact discretisation, forces held, road linear).
    weights : Weights
        Stage cost of outputs and forces.
    terminal : bool
        Whether to compute the LQR cost-to-go ``Pn``.
    lag : bool
        Predict with :meth:`Plant.lagged_force_model`.
    band : {"box", "affine"}
        How the band enters the QP; the dampers must suit it.

    Returns
    -------
    StageModel

    Raises
    ------
    ValueError
        A damper of a kind the QP cannot take (an MR damper; measured curves with
        ``band="affine"``).

    Examples
    --------
    >>> from suspopt.control import Plant, Weights
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> st = stage_model(Plant(car), dt=0.005, weights=Weights(), terminal=True, lag=False)
    >>> st.nd, st.nx, st.Phi.shape, st.Gam.shape
    (1, 4, (4, 4), (4, 1))
    """
    m = plant.model
    if band == "box":  # the band tabulated against the velocity
        other = [c for c in plant.channels if not c.band_depends_on_velocity_only(m.p)]
        need = "a band that depends on the relative velocity only"
    else:  # the four sign-aware rows of a coefficient band
        other = [c for c in plant.channels if not c.coefficient_band]
        need = "a coefficient band, -c v for c in [c_min, c_max]"
    if other:
        raise ValueError(
            f"SemiActiveMPC: the QP form with band={band!r} takes dampers with {need}; "
            f"the {other[0].command!r}-commanded damper {other[0].input!r} has not (an MR "
            "damper's band depends on its internal state). Use suspopt.mpc.NonlinearMPC, "
            "which plans any damper's own command."
        )
    ss = plant.lagged_force_model() if lag else plant.force_model()
    nd = ss.n_control
    nx = ss.A.shape[0]
    nw = ss.B.shape[1] - nd
    Phi, Gam, G0, G1 = discretize(ss.A, ss.B[:, :nd], ss.B[:, nd:], dt)
    names = ss.output_names
    Wv = weights.vector(names, where="SemiActiveMPC")
    wz = np.flatnonzero(Wv > 0)
    iv = [names.index(c.velocity) for c in plant.channels]
    it = [i for i, n in enumerate(names) if n.partition("[")[0] == "susp_defl"]
    Pn = Sr = None
    if terminal:
        _, Pn = lqr_design(plant, weights, dt, model=ss)
        S = plant.road_static_gain(ss)
        izr = [i for i, _ in plant.road_pairs()]
        Ezr = np.zeros((len(izr), nw))
        Ezr[np.arange(len(izr)), izr] = 1.0
        Sr = S @ Ezr
    tab_lo, tab_hi = _band_tables(plant, ss)
    curved = np.array([not c.coefficient_band for c in plant.channels])
    hard_at = np.array([np.interp(0.25, V_GRID, -lo) for lo in tab_lo])
    F_scale = float(np.mean(np.where(curved, hard_at, plant.c_max * 0.25)))
    return StageModel(
        nd,
        nx,
        nw,
        len(it),
        Phi,
        Gam,
        G0,
        G1,
        Wv,
        wz,
        ss.C[wz],
        ss.D[wz, :nd],
        ss.D[wz, nd:],
        iv,
        ss.C[iv],
        ss.D[iv, nd:],
        ss.C[it],
        ss.D[it, nd:],
        Pn,
        Sr,
        tab_lo,
        tab_hi,
        curved,
        F_scale,
    )


def nominal_forces(F_plan: np.ndarray | None, N: int, nd: int) -> np.ndarray:
    """The nominal forces of the next step: the previous plan shifted one stage.

    The last stage is repeated; without a plan (the first step, or after a reset) the
    nominal is zero. The MPC policy applies the same rule in place on its buffers.

    Parameters
    ----------
    F_plan : ndarray or None
        The previous plan F_0 ... F_{N-1} [N], stage-major, (N nd,).
    N, nd : int
        Horizon and number of dampers.

    Returns
    -------
    ndarray
        (N nd,) [N].

    Examples
    --------
    >>> nominal_forces(np.array([1.0, 2.0, 3.0]), 3, 1).tolist()
    [2.0, 3.0, 3.0]
    """
    if F_plan is None:
        return np.zeros(N * nd)
    return np.concatenate([F_plan[nd:], F_plan[-nd:]])


@dataclass(frozen=True, eq=False, kw_only=True)
class QPForm(abc.ABC):
    """What both forms of the MPC's QP share: sizes, scaling, the band and travel rows.

    The condensed form (:class:`CondensedQP`, the states eliminated) and the stage-wise
    one (:class:`~suspopt.mpc.sparse.SparseQP`, the states kept) are the same QP (the
    module docstring's cost, band rows, slacks and travel rows, from one
    :class:`StageModel`); they differ in the variables after the forces and slacks and
    in how theta reaches the vectors. Build either with :meth:`build`; :meth:`vectors`
    gives ``q, l, u`` for a state, a preview and the nominal forces. The QP is stored
    *scaled* (forces and band slacks in units of ``F_scale``, travel slacks in units of
    ``S_scale``, states in SI units) so that OSQP's ADMM converges in a few tens of
    iterations; :meth:`forces` reads the forces [N] back from a solution.

    ``band="box"``: stage k's force lies in the band at the velocity predicted with the
    nominal forces (simple bounds; always feasible). ``band="affine"``: the four
    sign-aware rows of the module docstring with the velocity affine in the forces and
    slacks at stages 1 ... N-1 (tighter model, harder QP).

    The decision vector (length :attr:`n_z`) starts with [F (N nd), e (:attr:`n_e`),
    s (N nt)] (length :attr:`n_c`), stage-major within each block;
    ``theta = [x0; w_0 .. w_N]``, length nx + (N + 1) nw.

    Attributes
    ----------
    N : int
        Horizon [steps].
    nd : int
        Number of semi-active dampers (force inputs per stage).
    nt : int
        Number of suspension-travel outputs (``susp_defl`` rows) with a soft limit.
    nx, nw : int
        Number of states of the prediction model and of road inputs.
    band : {"box", "affine"}
        How the damper band is imposed (see above).
    P : scipy.sparse.csc_matrix
        Hessian of the scaled QP, (n_z, n_z), positive semidefinite (positive definite
        in the condensed form: every variable has a quadratic weight).
    A : scipy.sparse.csc_matrix
        Constraint matrix of the scaled QP; it never changes, only the bounds do. Its
        rows: the band rows, the travel rows (upper, then lower), the slack bounds and,
        in the stage-wise form, the N nx equality rows of the prediction.
    q_const : ndarray
        The scaled linear cost that does not depend on ``theta``: the slacks' linear
        penalties, (n_z,).
    c_min, c_max : ndarray
        Soft and hard coefficient of each damper at each stage [N s/m], (N nd,); 0 for a
        measured-curve damper, whose band is read from ``curve_lo`` / ``curve_hi``.
    travel_max : float
        Soft limit on |susp_defl| [m].
    F_scale : float
        Force unit of the scaled QP [N]: the mean hard-setting force at 0.25 m/s.
    S_scale : float
        Travel-slack unit of the scaled QP [m].
    n_band_rows : int
        Number of band rows at the top of ``A`` (nd N for ``"box"``, 4 nd N for
        ``"affine"``).
    l_bounds, u_bounds : ndarray
        Scaled bounds of the slack rows (slacks >= 0; e_0 = 0 for ``"affine"``).
    curve_rows : ndarray of int
        (n_curved, N): positions in F of each measured-curve damper's forces.
    curve_lo, curve_hi : ndarray
        (n_curved, n_grid): lower and upper end of each measured-curve damper's band on
        the velocity grid (-5 ... 5 m/s), in units of ``F_scale``.
    """

    #: Travel-slack unit of the scaled QP [m] (``S_scale``).
    S_UNIT = 0.01

    N: int
    nd: int
    nt: int
    nx: int
    nw: int
    band: str
    P: sp.csc_matrix
    A: sp.csc_matrix
    q_const: np.ndarray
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
        """Number of decision variables."""
        return self.P.shape[0]

    @property
    def n_e(self) -> int:
        """Number of band slacks (0 for ``band="box"``)."""
        return self.N * self.nd if self.band == "affine" else 0

    @property
    def n_c(self) -> int:
        """Number of forces and slacks: the condensed decision vector, the first block of any."""
        return self.N * (self.nd + self.nt) + self.n_e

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
    ) -> Self:
        """Form the QP for ``plant`` in this class's form (the module docstring's formulation).

        Parameters
        ----------
        plant : Plant
            The vehicle; its dampers must have a coefficient band (and, for
            ``band="box"``, may be measured curves).
        dt : float
            Step of the prediction [s], > 0 (the MPC's sample time).
        horizon : int
            Number of steps N, >= 1.
        weights : Weights
            Stage cost of outputs and forces.
        travel_max : float
            Soft limit on |susp_defl| [m], > 0.
        travel_weight : float
            ρ_s, penalty on the travel slacks s [per m] (linear plus quadratic
            s²/travel_max), >= 0.
        band_weight : float
            ρ_e, penalty on the band slacks e of ``band="affine"`` [per N] (linear plus
            quadratic e²/1000 N), >= 0.
        terminal : bool
            Add the LQR cost-to-go of the final state (default True).
        band : {"box", "affine"}
            How the damper band is imposed (default ``"box"``; see the class).
        lag : bool
            Predict with :meth:`Plant.lagged_force_model` (default False): the decision
            variables are the requested forces and each lagged damper's realised force
            is a state (first in theta after the mechanical states).

        Returns
        -------
        QPForm
            An instance of the class it is called on (:class:`CondensedQP`,
            :class:`~suspopt.mpc.sparse.SparseQP`).

        Raises
        ------
        ValueError
            A damper of a kind the QP cannot take (an MR damper; measured curves with
            ``band="affine"``), or matrices that would not fit in the memory budget
            (:func:`suspopt.memory_limit`).
        """
        st = stage_model(plant, dt=dt, weights=weights, terminal=terminal, lag=lag, band=band)
        N = int(horizon)
        nf, ns = N * st.nd, N * st.nt
        ne = nf if band == "affine" else 0
        s_ref = max(float(travel_max), 1e-6)
        slack_hessian = np.concatenate(
            [np.full(ne, 2.0 * band_weight / 1e3), np.full(ns, 2.0 * travel_weight / s_ref)]
        )
        slack_cost = np.concatenate([np.full(ne, band_weight), np.full(ns, travel_weight)])
        l_bounds = np.zeros(ne + ns)
        u_bounds = np.full(ne + ns, BIG)
        if ne:
            u_bounds[: st.nd] = 0.0  # e_0 = 0: the band is exact at the measured velocity
        shared = dict(
            N=N,
            nd=st.nd,
            nt=st.nt,
            nx=st.nx,
            nw=st.nw,
            band=band,
            c_min=np.tile(np.where(st.curved, 0.0, plant.c_min), N),
            c_max=np.tile(np.where(st.curved, 0.0, plant.c_max), N),
            travel_max=float(travel_max),
            F_scale=st.F_scale,
            S_scale=cls.S_UNIT,
            l_bounds=l_bounds,
            u_bounds=u_bounds,
            curve_rows=np.flatnonzero(st.curved)[:, None] + st.nd * np.arange(N)[None, :],
            curve_lo=st.tab_lo[st.curved] / st.F_scale,
            curve_hi=st.tab_hi[st.curved] / st.F_scale,
        )
        return cls._assemble(
            st, shared, weights=weights, slack_hessian=slack_hessian, slack_cost=slack_cost
        )

    @classmethod
    @abc.abstractmethod
    def _assemble(
        cls,
        st: StageModel,
        shared: dict,
        *,
        weights: Weights,
        slack_hessian: np.ndarray,
        slack_cost: np.ndarray,
    ) -> Self:
        """The QP of this form from the stage model and the ``shared`` fields.

        Forms ``P``, ``A``, ``q_const``, ``n_band_rows`` and the form's own fields; the
        slacks' Hessian diagonal and linear cost (unscaled) are given.
        """

    @abc.abstractmethod
    def _vector_parts(self, theta: np.ndarray, F_nom: np.ndarray):
        """What :meth:`vectors` needs of this form: ``(q, v_off, v_hat, dc)``.

        The linear cost (scaled), the velocities' part the band rows do not carry
        [m/s], the velocities predicted with ``F_nom`` [m/s] and the force-free travel
        at stages 1 ... N [m].
        """

    def _equality_rhs(self, theta: np.ndarray) -> np.ndarray:
        """Right-hand side of the rows after the slack bounds (none in the condensed form)."""
        return np.zeros(0)

    def vectors(self, theta: np.ndarray, F_nom: np.ndarray):
        """Scaled ``q, l, u`` for ``theta = [x0; w_0..w_N]`` and the nominal forces [N].

        The velocity signs (and, for ``band="box"``, the force bounds) come from the
        prediction with ``F_nom`` (the previous plan shifted); the velocity at stage 0
        does not depend on the forces, so stage 0 is exact. Infinite bounds are
        returned as ±1e30 (OSQP's infinity).

        Parameters
        ----------
        theta : ndarray
            The current state of the prediction model and the road samples over the
            horizon, stacked: (nx + (N + 1) nw,) [SI units].
        F_nom : ndarray
            Nominal forces F_0 ... F_{N-1} [N], stage-major, (N nd,).

        Returns
        -------
        q : ndarray
            Linear cost, (n_z,).
        l, u : ndarray
            Lower and upper bounds of the rows of ``A``.
        """
        nf = self.N * self.nd
        q, v_off, v_hat, dc = self._vector_parts(theta, F_nom)
        m = self.A.shape[0]
        lo = np.empty(m)
        up = np.empty(m)
        nb = self.n_band_rows
        if self.band == "affine":
            pos = v_hat >= 0.0
            a_off = self._neg_cmin_s * v_off
            c_off = self._neg_cmax_s * v_off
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
            for i, r in enumerate(self.curve_rows):  # measured curves: their tables
                lo[r] = np.interp(v_hat[r], V_GRID, self.curve_lo[i])
                up[r] = np.interp(v_hat[r], V_GRID, self.curve_hi[i])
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
        if k + nsl < m:
            lo[k + nsl :] = up[k + nsl :] = self._equality_rhs(theta)
        return q, lo, up

    @cached_property
    def _neg_cmin_s(self) -> np.ndarray:
        """-c_min in units of ``F_scale`` per m/s: the soft end of the band per velocity."""
        return -self.c_min / self.F_scale

    @cached_property
    def _neg_cmax_s(self) -> np.ndarray:
        """-c_max in units of ``F_scale`` per m/s: the hard end of the band per velocity."""
        return -self.c_max / self.F_scale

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

    @abc.abstractmethod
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

    def shift(self, z: np.ndarray) -> np.ndarray:
        """A solution shifted by one stage (the last stage repeated): a warm start.

        Parameters
        ----------
        z : ndarray
            A solution of the scaled QP, (n_z,); each block (forces, band slacks,
            travel slacks and, in the stage-wise form, states) is shifted on its own.

        Returns
        -------
        ndarray
            A new array, (n_z,).
        """
        out = z.copy()
        nf, ne, nc = self.N * self.nd, self.n_e, self.n_c
        blocks = ((0, nf, self.nd), (nf, nf + ne, self.nd), (nf + ne, nc, self.nt))
        for a, b, s in (*blocks, (nc, z.size, self.nx)):
            if s and b > a:
                out[a : b - s] = z[a + s : b]
        return out


@dataclass(frozen=True, eq=False, kw_only=True)
class CondensedQP(QPForm):
    """The MPC's QP with the predicted states eliminated: forces and slacks only.

    The decision vector z is [F (N nd), e (:attr:`QPForm.n_e`), s (N nt)] (so ``n_z`` is
    ``n_c``); the fields both forms share are :class:`QPForm`'s.

    Attributes
    ----------
    G : ndarray
        ``[q_F; v_c; d_c] = G @ theta`` (unscaled): the force part of the linear cost
        [1/N], the force-free velocities at stages 0 ... N-1 [m/s] and the force-free
        travel at stages 1 ... N [m].
    Vu : ndarray
        ``v = v_c + Vu F``: the velocities' dependence on the forces [m/s per N],
        (N nd, N nd).
    Xn : ndarray
        Predicted states ``[x_1 .. x_N] = Xn @ [theta; F]`` [SI units].
    z_scale : ndarray
        Unit of each decision variable (``F_scale`` or ``S_scale``), (n_z,).
    """

    G: np.ndarray
    Vu: np.ndarray
    Xn: np.ndarray
    z_scale: np.ndarray

    @classmethod
    def _assemble(cls, st, shared, *, weights, slack_hessian, slack_cost):
        N, nd, nx, nw, nt = shared["N"], st.nd, st.nx, st.nw, st.nt
        band = shared["band"]
        Phi, Gam, G0, G1 = st.Phi, st.Gam, st.G0, st.G1
        Wv, wz = st.Wv, st.wz
        Cz, Dz, Dzw = st.Cz, st.Dz, st.Dzw
        Cv, Dvw = st.Cv, st.Dvw
        Ct, Dtw = st.Ct, st.Dtw
        iv = st.iv
        # stacked prediction: Xall = [x_0 .. x_N] = T @ [x0; w_0..w_N; F_0..F_{N-1}]
        ntheta = nx + (N + 1) * nw
        ncol = ntheta + N * nd
        rows = (N + 1) * (nx + len(wz) + len(iv) + nt)
        check_memory(
            "SemiActiveMPC",
            8.0 * 4 * rows * ncol,  # the stacked prediction, the stacked outputs, temporaries
            f"horizon = {N} ({rows} stacked outputs by {ncol} decision and road variables)",
        )
        T = np.zeros(((N + 1) * nx, ncol))
        T[:nx, :nx] = np.eye(nx)
        for k in range(N):
            row = Phi @ T[k * nx : (k + 1) * nx]
            w0 = nx + k * nw
            row[:, w0 : w0 + nw] += G0 - G1
            row[:, w0 + nw : w0 + 2 * nw] += G1
            f0 = ntheta + k * nd
            row[:, f0 : f0 + nd] += Gam
            T[(k + 1) * nx : (k + 2) * nx] = row

        def sel_w(k):
            E = np.zeros((nw, ncol))
            E[:, nx + k * nw : nx + (k + 1) * nw] = np.eye(nw)
            return E

        def sel_f(k):
            E = np.zeros((nd, ncol))
            E[:, ntheta + k * nd : ntheta + (k + 1) * nd] = np.eye(nd)
            return E

        def xk(k):
            return T[k * nx : (k + 1) * nx]

        # weighted outputs of stages 0..N-1, velocities of stages 0..N-1, travel 1..N
        Z = np.vstack([Cz @ xk(k) + Dz @ sel_f(k) + Dzw @ sel_w(k) for k in range(N)])
        V = np.vstack([Cv @ xk(k) + Dvw @ sel_w(k) for k in range(N)])
        D = np.vstack([Ct @ xk(k) + Dtw @ sel_w(k) for k in range(1, N + 1)])
        wts = np.tile(Wv[wz], N)
        Zt, Zf = Z[:, :ntheta], Z[:, ntheta:]
        H = 2.0 * (Zf.T @ (wts[:, None] * Zf) + weights.force * np.eye(N * nd))
        Qf = 2.0 * Zf.T @ (wts[:, None] * Zt)
        if st.Pn is not None:  # the terminal cost
            Pn = st.Pn
            Xt = xk(N) - st.Sr @ sel_w(N)
            Xtt, Xtf = Xt[:, :ntheta], Xt[:, ntheta:]
            H += 2.0 * Xtf.T @ Pn @ Xtf
            Qf += 2.0 * Xtf.T @ Pn @ Xtt
        H = 0.5 * (H + H.T)
        nf = N * nd
        ne = nf if band == "affine" else 0
        ns = N * nt
        F_scale, S_scale = shared["F_scale"], shared["S_scale"]
        z_scale = np.concatenate([np.full(nf + ne, F_scale), np.full(ns, S_scale)])
        # cost in physical units, then scaled: slacks with linear and quadratic penalties
        q_const = np.concatenate([np.zeros(nf), slack_cost])
        P = sp.block_diag([sp.csc_matrix(H), sp.diags(slack_hessian)], format="csc")
        Dz_ = sp.diags(z_scale)
        P = (Dz_ @ P @ Dz_).tocsc()
        q_const = q_const * z_scale
        # constraint rows (physical), scaled by row below
        Vt, Vf = V[:, :ntheta], V[:, ntheta:]
        Dt_, Df = D[:, :ntheta], D[:, ntheta:]
        c_min, c_max = shared["c_min"], shared["c_max"]
        I_F = np.eye(nf)
        blocks, row_scale = [], []
        if band == "affine":
            Zs = np.zeros((nf, ns))
            for c, sgn in ((c_min, -1), (c_min, 1), (c_max, 1), (c_max, -1)):
                blocks.append(np.hstack([I_F + c[:, None] * Vf, sgn * np.eye(nf), Zs]))
            row_scale.append(np.full(4 * nf, 1.0 / F_scale))
        else:
            blocks.append(np.hstack([I_F, np.zeros((nf, ns))]))
            row_scale.append(np.full(nf, 1.0 / F_scale))
        n_band_rows = sum(b.shape[0] for b in blocks)
        blocks.append(np.hstack([Df, np.zeros((ns, ne)), -np.eye(ns)]))
        blocks.append(np.hstack([Df, np.zeros((ns, ne)), np.eye(ns)]))
        row_scale.append(np.full(2 * ns, 1.0 / S_scale))
        n_z = nf + ne + ns
        bound_idx = np.arange(nf, n_z)  # slacks >= 0
        Bnd = np.zeros((bound_idx.size, n_z))
        Bnd[np.arange(bound_idx.size), bound_idx] = 1.0
        blocks.append(Bnd)
        row_scale.append(1.0 / z_scale[bound_idx])
        r = np.concatenate(row_scale)
        A = sp.csc_matrix((r[:, None] * np.vstack(blocks)) * z_scale[None, :])
        A.eliminate_zeros()
        return cls(
            **shared,
            P=P,
            A=A,
            q_const=q_const,
            n_band_rows=n_band_rows,
            G=np.vstack([Qf, Vt, Dt_]),
            Vu=Vf,
            Xn=T[nx:],
            z_scale=z_scale,
        )

    def _vector_parts(self, theta, F_nom):
        nf = self.N * self.nd
        g = self.G @ theta
        q = self.q_const.copy()
        q[:nf] = g[:nf] * self.F_scale
        vc, dc = g[nf : 2 * nf], g[2 * nf :]
        return q, vc, vc + self.Vu @ F_nom, dc

    def prediction(self, theta, z):  # noqa: D102 - the docstring is QPForm.prediction's
        nf = self.N * self.nd
        F = self.forces(z)
        return self.Xn @ np.concatenate([theta, F]), self.G[nf : 2 * nf] @ theta + self.Vu @ F

    def cholesky_factor(self) -> np.ndarray:
        """L with P = L Lᵀ (P is positive definite: every variable has a quadratic weight)."""
        Pd = self.P.toarray()
        jitter = 1e-12 * np.trace(Pd) / Pd.shape[0]
        return scipy.linalg.cholesky(Pd + jitter * np.eye(Pd.shape[0]), lower=True)

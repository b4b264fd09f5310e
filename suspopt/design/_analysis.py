"""Random-road RMS of a linear vehicle as CasADi expressions of its parameters.

The symbolic transcription of the design problems (``DesignConfig(derivatives=
"symbolic")``, IPOPT with exact Hessians, and the sweeps' batched evaluation); the
default numeric evaluator, :mod:`suspopt.design.modal`, computes the same variances.
Also :class:`Road` and :func:`white_feedthrough`, which both paths use.

Two exact-derivative transcriptions of :func:`suspopt.linear.rms`, built from the model's
own Jacobians (``ca.jacobian(model.xdot, model.x)`` ... stay symbolic in ``p``):

``"covariance"`` (one road input, waviness 2)
    The road velocity is white with one-sided PSD Φ = (2π n0)² Gd(n0) V, passed through a
    first-order low cut at the band's lower edge; the ISO 2631-1 weighting filters of the
    weighted outputs are appended in series. The stationary covariance P solves
    A P + P Aᵀ + (Φ/2) G Gᵀ = 0, written on the n(n+1)/2 entries of the symmetric P
    (half-vectorisation of (I⊗A + A⊗I) vec P = -vec Q) and solved by a sparse linear
    solve in the CasADi graph, so first and second derivatives with respect to the
    parameters are exact. Output variances are c P cᵀ.
``"psd"`` (any vehicle: wheelbase delays, two tracks)
    The frequency response G(jω) = C (jωI - A)⁻¹ B + D on a fixed log-spaced grid,
    complex arithmetic split into real and imaginary parts ([[-A, -ωI], [ωI, -A]] x =
    b), the wheels' cross-spectral matrix G(f) K_ij(f) e^{-jω(d_i - d_j)/V} of
    :func:`suspopt.linear.output_psd`, and the trapezoidal integral of the output PSDs
    over the band (trapezoid in ln f on a log grid): the same grid and rule as
    ``rms(method="psd")``, differentiated exactly.

References
----------
Reference chapter "Dampers and Vehicle Modelling", eq. 2.33-2.36 (road PSD, output PSD).
ISO 8608:2016 (road classes); ISO 2631-1:1997 Annex A (weightings).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .._validation import one_of, positive
from ..linear.spectra import WheelLayout, psd_quadrature, wheel_layout
from ..linear.weighting import weighting as weighting_filter
from ..models.core import Model
from ..road.spectral import DEFAULT_BAND, N0, iso8608_psd, isotropic_coherence

__all__ = ["Channel", "Road", "DEFAULT_WEIGHTING", "road_filter_system", "white_feedthrough"]

#: ISO 2631-1 weightings used for ``<output>_w`` unless ``weighting=`` says otherwise:
#: Wk for vertical acceleration, We for rotational (Table A.2, §8.2).
DEFAULT_WEIGHTING: Mapping[str, str] = {
    "body_acc": "Wk",
    "trailer_acc": "Wk",
    "pitch_acc": "We",
    "roll_acc": "We",
    "trailer_pitch_acc": "We",
}


@dataclass(frozen=True)
class Road:
    """A random road of ISO 8608 and the speed it is driven at.

    Parameters
    ----------
    road_class : str or None
        ISO 8608 class ``"A"`` ... ``"H"`` (default ``"C"``); ignored when ``Gd0`` is given.
    speed_mps : float
        Forward speed [m/s], > 0 (default 20).
    level : {"mean", "lower", "upper"}
        Which Gd(n0) of the class (default its geometric mean).
    Gd0 : float, optional
        A custom Gd(n0) [m³], > 0.
    band : (float, float)
        Spatial band [cycle/m], 0 < low < high (default 0.01-10): the PSD objective
        integrates over it; the covariance objective uses its low edge as a first-order
        low cut (as :func:`suspopt.linear.rms`).

    Examples
    --------
    >>> Road("D", 25.0).temporal_band_hz()
    (0.25, 250.0)
    """

    road_class: str | None = "C"
    speed_mps: float = 20.0
    level: str = "mean"
    Gd0: float | None = None
    band: tuple[float, float] = DEFAULT_BAND

    def __post_init__(self) -> None:
        w = "Road"
        object.__setattr__(self, "speed_mps", positive(w, "speed_mps", self.speed_mps, unit="m/s"))
        one_of(w, "level", self.level, ("mean", "lower", "upper"))
        if self.Gd0 is not None:
            object.__setattr__(self, "Gd0", positive(w, "Gd0", self.Gd0, unit="m³"))
        try:
            lo, hi = (float(b) for b in self.band)
        except (TypeError, ValueError):
            raise ValueError(
                f"{w}: band must be (low, high) [cycle/m]; got {self.band!r}."
            ) from None
        if not (0 < lo < hi and math.isfinite(hi)):
            raise ValueError(
                f"{w}: band must satisfy 0 < low < high, finite [cycle/m]; got {self.band!r}."
            )
        object.__setattr__(self, "band", (lo, hi))
        self.gd0()  # unknown class -> ValueError here

    @classmethod
    def of(cls, road: Road | tuple | None, where: str) -> Road:
        """A Road from a Road, a ``(class, speed_mps)`` tuple or None (class C, 20 m/s).

        Parameters
        ----------
        road : Road, tuple or None
            A :class:`Road` (returned as it is), a ``(road_class, speed_mps)`` pair
            (``("D", 25.0)``: ISO 8608 class, forward speed [m/s]) or None for the
            default road.
        where : str
            Who is asking, for error messages.

        Returns
        -------
        Road

        Raises
        ------
        TypeError
            ``road`` is none of these.
        ValueError
            The pair's class or speed is not admissible (see :class:`Road`).
        """
        if road is None:
            return cls()
        if isinstance(road, Road):
            return road
        if isinstance(road, tuple) and len(road) == 2:
            return cls(road[0], road[1])
        raise TypeError(
            f"{where}: road must be a suspopt.design.Road or a (road_class, speed_mps) tuple; "
            f"got {road!r}."
        )

    def gd0(self) -> float:
        """Gd(n0) of this road [m³]."""
        return float(iso8608_psd(N0, self.road_class, level=self.level, Gd0=self.Gd0))

    def temporal_band_hz(self) -> tuple[float, float]:
        """The band in temporal frequency [Hz] at this speed."""
        return (self.band[0] * self.speed_mps, self.band[1] * self.speed_mps)

    def as_dict(self) -> dict:
        """Plain values for metadata files."""
        return {
            "road_class": self.road_class,
            "speed_mps": self.speed_mps,
            "level": self.level,
            "Gd0": self.Gd0,
            "band": list(self.band),
        }


# ---------------------------------------------------------------------- matrices
def linear_matrices(model: Model) -> ca.Function:
    """``(A, Bw, C, Dw) = f(p)``: the model's Jacobians at rest as functions of ``p``."""
    zero = ca.DM.zeros(model.nx + model.nu + model.nw)
    xuw = ca.vertcat(model.x, model.u, model.w)
    exprs = [
        ca.jacobian(model.xdot, model.x),
        ca.jacobian(model.xdot, model.w),
        ca.jacobian(model.y, model.x),
        ca.jacobian(model.y, model.w),
    ]
    exprs = ca.substitute(exprs, [xuw], [zero])
    return ca.Function("linear_matrices", [model.p], exprs, ["p"], ["A", "Bw", "C", "Dw"])


@dataclass(frozen=True)
class Channel:
    """One RMS channel: an output, optionally ISO-weighted."""

    name: str  # "body_acc" or "body_acc_w"
    output: str
    weighting: str | None


def _dup_indices(m: int):
    """Half-vectorisation: list of (i, j), i >= j, and the index of every (i, j)."""
    idx = [(i, j) for j in range(m) for i in range(j, m)]
    pos = {}
    for k, (i, j) in enumerate(idx):
        pos[(i, j)] = k
        pos[(j, i)] = k
    return idx, pos


def road_filter_system(model: Model, channels: Sequence[Channel], road: Road, A, B, C, D):
    """The vehicle driven by the first-order road filter, with each weighting filter.

    The road height is white road velocity through zr' = -wc zr + ξ (wc = 2π n0_band V,
    ξ of one-sided PSD φ); each weighted channel's output drives its own weighting
    filter. States [x, zr, filter states...].

    Parameters
    ----------
    model : Model
        The vehicle; one road input ``zr`` with its rate ``zr_dot``.
    channels : sequence of Channel
        The quantities (output and weighting of each).
    road : Road
        Class and speed.
    A, B, C, D : casadi.SX
        The model's linearisation (:func:`linear_matrices`), in any symbols.

    Returns
    -------
    phi : float
        One-sided PSD of the road velocity [(m/s)²/Hz]: (2π n0)² Gd(n0) V.
    Aall : casadi.SX
        (m, m) state matrix of the augmented system.
    Gall : casadi.SX
        (m, 1) input of the white road velocity.
    Cm : casadi.SX
        (n_channels, m) each channel's (weighted) output row.

    Raises
    ------
    ValueError
        The model has no single road input zr, zr_dot.
    """
    if "zr" not in model.disturbance_names or "zr_dot" not in model.disturbance_names:
        raise ValueError(
            f"design: the covariance objective needs one road input zr, zr_dot; model "
            f"{model.name!r} has {', '.join(model.disturbance_names)}: use method='psd'."
        )
    V = road.speed_mps
    phi = (2 * math.pi * N0) ** 2 * road.gd0() * V  # one-sided PSD of the road velocity
    wc = 2 * math.pi * road.band[0] * V
    n = model.nx
    iz, iv = model.disturbance_names.index("zr"), model.disturbance_names.index("zr_dot")
    # one filter block per weighted channel (each is driven by its own output)
    blocks, m = [], n + 1
    for ch in channels:
        if ch.weighting is not None:
            f = weighting_filter(ch.weighting)
            blocks.append((ch, f, m))
            m += f.A.shape[0]
    Aall = ca.SX.zeros(m, m)
    Aall[:n, :n] = A
    Aall[:n, n] = B[:, iz] - wc * B[:, iv]
    Aall[n, n] = -wc
    Gall = ca.SX.zeros(m, 1)
    Gall[:n] = B[:, iv]
    Gall[n] = 1.0
    Ca = ca.horzcat(C, D[:, iz] - wc * D[:, iv])  # rows over [x, r]
    Da = D[:, iv]
    rows = {}
    for ch in channels:
        o = model.output_names.index(ch.output)
        rows[ch.name] = ca.horzcat(Ca[o, :], ca.SX.zeros(1, m - n - 1))
    for ch, f, k in blocks:
        o = model.output_names.index(ch.output)
        nf = f.A.shape[0]
        Aall[k : k + nf, k : k + nf] = ca.DM(f.A)
        Aall[k : k + nf, : n + 1] = ca.DM(f.B[:, 0]) @ Ca[o, :]
        Gall[k : k + nf] = ca.DM(f.B[:, 0]) * Da[o]
        c = ca.SX.zeros(1, m)
        c[k : k + nf] = ca.DM(f.C[0]).T
        c[: n + 1] = c[: n + 1] + f.D[0, 0] * Ca[o, :]
        rows[ch.name] = c
    return phi, Aall, Gall, ca.vertcat(*[rows[ch.name] for ch in channels])


def covariance_variances(
    model: Model, channels: Sequence[Channel], road: Road
) -> tuple[ca.Function, ca.Function]:
    """Variances of the channels and their white-noise feedthroughs, as functions of p.

    Returns ``var(p) -> (n_ch,)`` (an MX Function with one sparse linear solve) and
    ``feed(p) -> (n_ch,)``, the direct white road-velocity term of each channel (its RMS
    is infinite unless it is zero).
    """
    phi, Aall, Gall, Cm = road_filter_system(
        model, channels, road, *linear_matrices(model)(model.p)
    )
    m = Aall.shape[0]
    rows = {ch.name: Cm[q, :] for q, ch in enumerate(channels)}
    idx, pos = _dup_indices(m)
    nh = len(idx)
    Q = (phi / 2.0) * (Gall @ Gall.T)
    # E (I⊗A + A⊗I) D on the half-vectorised P: (A P + P Aᵀ)_ij, i >= j
    M = ca.SX.zeros(nh, nh)
    for r, (i, j) in enumerate(idx):
        for k in range(m):
            if not Aall[i, k].is_zero():
                M[r, pos[(k, j)]] += Aall[i, k]
            if not Aall[j, k].is_zero():
                M[r, pos[(i, k)]] += Aall[j, k]
    rhs = ca.vertcat(*[-Q[i, j] for (i, j) in idx])
    # c P cᵀ = Σ_ij c_i c_j P_ij, on the half-vectorised P (off-diagonals twice)
    R = ca.SX.zeros(len(channels), nh)
    for q, ch in enumerate(channels):
        c = rows[ch.name]
        for k, (i, j) in enumerate(idx):
            if c[i].is_zero() or c[j].is_zero():
                continue
            R[q, k] = c[i] * c[j] * (1.0 if i == j else 2.0)
    parts = ca.Function("lyap_parts", [model.p], [M, rhs, R])
    p = ca.MX.sym("p", model.p.numel())
    Mm, rm, Rm = parts(p)
    h = ca.solve(Mm, rm, "lapacklu")  # LU inside the graph: exact derivatives of P(p)
    var = ca.Function("variances", [p], [Rm @ h], ["p"], ["var"])
    return var, white_feedthrough(model, channels)


def white_feedthrough(model: Model, channels: Sequence[Channel]) -> ca.Function:
    """``feed(p) -> (n_ch,)``: each channel's direct term in the white road velocity.

    On the covariance objective's white-velocity road a channel with a nonzero term has an
    infinite RMS (tyre force with tyre damping ct > 0).
    """
    D = linear_matrices(model)(model.p)[3]
    iv = model.disturbance_names.index("zr_dot")
    feeds = []
    for ch in channels:
        d = D[model.output_names.index(ch.output), iv]
        if ch.weighting is not None:
            d = weighting_filter(ch.weighting).D[0, 0] * d
        feeds.append(d)
    return ca.Function("feedthrough", [model.p], [ca.vertcat(*feeds)], ["p"], ["d"])


def psd_variances(
    model: Model,
    channels: Sequence[Channel],
    road: Road,
    n_freq: int,
    layout: WheelLayout | None = None,
    w: float = 2.0,
) -> ca.Function:
    """Variances of the channels by the PSD integral on a fixed grid, as a function of p."""
    lay = layout or wheel_layout(model)
    V = road.speed_mps
    f, wts = psd_quadrature(road.band, V, n_freq, w)  # the grid and weights of rms("psd")
    n_freq = f.size
    omega = 2 * np.pi * f
    G = iso8608_psd(f / V, road.road_class, level=road.level, Gd0=road.Gd0, w=w) / V
    nwh = len(lay.labels)
    iz, iv = [], []
    for lab in lay.labels:
        sfx = "" if lab is None else f"[{lab}]"
        for name, lst in ((f"zr{sfx}", iz), (f"zr_dot{sfx}", iv)):
            if name not in model.disturbance_names:
                raise ValueError(f"design: the model has no road input {name} for its layout.")
            lst.append(model.disturbance_names.index(name))
    d = np.asarray(lay.offsets_m)
    tr = np.asarray(lay.tracks)
    same = tr[:, None] == tr[None, :]
    rho = np.sqrt(isotropic_coherence(f / V, lay.track_m, w)) if not same.all() else np.ones_like(f)
    K = np.where(same[:, :, None], 1.0, rho[None, None, :])  # (nwh, nwh, n_f)
    phase = -omega[None, :] * d[:, None] / V  # (nwh, n_f)
    mag2 = []
    for ch in channels:
        if ch.weighting is None:
            mag2.append(np.ones(n_freq))
        else:
            Wf = weighting_filter(ch.weighting)
            mag2.append(np.abs(Wf.freqresp(f, "a", "a_w")) ** 2)
    mag2 = np.array(mag2)  # (n_ch, n_f)

    A, B, C, D = linear_matrices(model)(model.p)
    n = model.nx
    outs = [model.output_names.index(ch.output) for ch in channels]
    Bz = ca.horzcat(*[B[:, i] for i in iz])
    Bv = ca.horzcat(*[B[:, i] for i in iv])
    Cs = ca.vertcat(*[C[o, :] for o in outs])
    Dz = ca.vertcat(*[ca.horzcat(*[D[o, i] for i in iz]) for o in outs])
    Dv = ca.vertcat(*[ca.horzcat(*[D[o, i] for i in iv]) for o in outs])
    om = ca.SX.sym("omega")
    eye = ca.SX.eye(n)
    Mreal = ca.vertcat(ca.horzcat(-A, -om * eye), ca.horzcat(om * eye, -A))
    rhs = ca.vertcat(Bz, om * Bv)
    parts = ca.Function("freq_parts", [model.p, om], [Mreal, rhs, Cs, Dz, Dv])

    p = ca.MX.sym("p", model.p.numel())
    omx = ca.MX.sym("omega")
    cph = ca.MX.sym("cos_phase", nwh)
    sph = ca.MX.sym("sin_phase", nwh)
    Kx = ca.MX.sym("K", nwh, nwh)
    Mm, rm, Cm, Dzm, Dvm = parts(p, omx)
    X = ca.solve(Mm, rm, "lapacklu")  # (2n, nwh): real and imaginary parts of (jωI - A)⁻¹ b
    hr = Cm @ X[:n, :] + Dzm  # (n_ch, nwh)
    hi_ = Cm @ X[n:, :] + omx * Dvm
    # times e^{jφ}: (hr + j hi)(cos φ + j sin φ)
    cr = ca.repmat(cph.T, len(channels), 1)
    sr = ca.repmat(sph.T, len(channels), 1)
    pr = hr * cr - hi_ * sr
    pi_ = hr * sr + hi_ * cr
    S = ca.sum2((pr @ Kx) * pr) + ca.sum2((pi_ @ Kx) * pi_)  # Re(h K hᴴ) per channel
    one = ca.Function("S_one", [p, omx, cph, sph, Kx], [S])
    mapped = one.map(n_freq, "serial")
    Kflat = np.concatenate([K[:, :, k] for k in range(n_freq)], axis=1)  # (nwh, nwh n_f)
    S_all = mapped(
        ca.repmat(p, 1, n_freq),
        ca.DM(omega).T,
        ca.DM(np.cos(phase)),
        ca.DM(np.sin(phase)),
        ca.DM(Kflat),
    )  # (n_ch, n_f)
    weights = ca.DM(mag2 * (G * wts)[None, :])
    var = ca.sum2(S_all * weights)
    return ca.Function("variances", [p], [var], ["p"], ["var"])

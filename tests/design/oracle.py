"""Independent numpy/scipy covariance of the quarter car on an ISO 8608 road (not suspopt).

Eq. 2.7 from tests/oracles.py, a white road velocity of one-sided PSD (2π n0)² Gd(n0) V
(ISO 8608 with waviness 2: Gd(n) = Gd(n0) (n/n0)^-2) through a first-order low cut at
n_lo V, and the ISO 2631-1 Annex A Wk weighting built from its polynomials.
"""

import math

import numpy as np
import scipy.linalg
import scipy.signal

from tests.oracles import quarter_car_matrices

N0 = 0.1  # cycle/m, ISO 8608
GD0_C = 256e-6  # m³, class C geometric mean (ISO 8608 Table)
G = 9.80665


def wk_filter():
    """ISO 2631-1 Annex A Wk (f1 0.4, f2 100, f3 = f4 12.5 Q4 0.63, f5 2.37 Q5 0.91,
    f6 3.35 Q6 0.91) as (A, B, C, D): its four transfer functions, each realised by
    scipy.signal.tf2ss, in series (one 8th-order polynomial would be ill-conditioned)."""
    w1, w2, w3, w4, w5, w6 = (2 * math.pi * f for f in (0.4, 100.0, 12.5, 12.5, 2.37, 3.35))
    q4, q5, q6 = 0.63, 0.91, 0.91
    sections = [
        ([1, 0, 0], [1, math.sqrt(2) * w1, w1**2]),
        ([w2**2], [1, math.sqrt(2) * w2, w2**2]),
        ([1 / w3, 1], [1 / w4**2, 1 / (q4 * w4), 1]),
        (np.array([1 / w5**2, 1 / (q5 * w5), 1]) * (w5 / w6) ** 2, [1 / w6**2, 1 / (q6 * w6), 1]),
    ]
    A, B, C, D = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1))
    for num, den in sections:
        a, b, c, d = scipy.signal.tf2ss(num, den)
        n0, n1 = A.shape[0], a.shape[0]
        An = np.zeros((n0 + n1, n0 + n1))
        An[:n0, :n0], An[n0:, :n0], An[n0:, n0:] = A, b @ C, a
        A, B, C, D = An, np.vstack([B, b @ D]), np.hstack([d @ C, c]), d @ D
    return A, B, C, D


def quarter_car_rms(ms, mu, ks, cs, kt, *, speed=20.0, gd0=GD0_C, n_lo=0.01, weighted=False):
    """RMS body_acc (Wk-weighted if asked), susp_defl and tyre_force of eq. 2.7."""
    A, B = quarter_car_matrices(ms, mu, ks, cs, kt)
    phi = (2 * math.pi * N0) ** 2 * gd0 * speed
    wc = 2 * math.pi * n_lo * speed
    n = 4
    Aa = np.zeros((5, 5))
    Aa[:4, :4] = A
    Aa[:4, 4] = B[:, 0] - wc * B[:, 1]
    Aa[4, 4] = -wc
    Ga = np.r_[B[:, 1], 1.0]
    c_acc = np.r_[Aa[1, :]]
    c_defl = np.array([1.0, 0, -1.0, 0, 0])
    c_tyre = np.array([0, 0, -kt, 0, kt])
    if weighted:
        Af, Bf, Cf, Df = wk_filter()
        nf = Af.shape[0]
        Aw = np.zeros((5 + nf, 5 + nf))
        Aw[:5, :5] = Aa
        Aw[5:, :5] = np.outer(Bf[:, 0], c_acc)
        Aw[5:, 5:] = Af
        Gw = np.r_[Ga, np.zeros(nf)]
        cw = np.r_[Df[0, 0] * c_acc, Cf[0]]
        P = scipy.linalg.solve_continuous_lyapunov(Aw, -phi / 2 * np.outer(Gw, Gw))
        acc = math.sqrt(cw @ P @ cw)
        P = P[:5, :5]
    else:
        P = scipy.linalg.solve_continuous_lyapunov(Aa, -phi / 2 * np.outer(Ga, Ga))
        acc = math.sqrt(c_acc @ P @ c_acc)
    del n
    return {
        "body_acc": acc,
        "susp_defl": math.sqrt(c_defl @ P @ c_defl),
        "tyre_force": math.sqrt(c_tyre @ P @ c_tyre),
    }


def batch_unweighted(ms, mu, ks, cs, kt, *, speed=20.0, gd0=GD0_C, n_lo=0.01, chunk=8000):
    """Vectorised RMS body_acc and susp_defl over arrays ks, cs (vec-form Lyapunov)."""
    ks = np.asarray(ks, dtype=float).ravel()
    cs = np.asarray(cs, dtype=float).ravel()
    if ks.size > chunk:
        parts = [
            _batch(ms, mu, ks[i : i + chunk], cs[i : i + chunk], kt, speed, gd0, n_lo)
            for i in range(0, ks.size, chunk)
        ]
        return np.concatenate([a for a, _ in parts]), np.concatenate([d for _, d in parts])
    return _batch(ms, mu, ks, cs, kt, speed, gd0, n_lo)


def _batch(ms, mu, ks, cs, kt, speed, gd0, n_lo):
    N = ks.size
    phi = (2 * math.pi * N0) ** 2 * gd0 * speed
    wc = 2 * math.pi * n_lo * speed
    A = np.zeros((N, 5, 5))
    A[:, 0, 1] = 1.0
    A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = -ks / ms, -cs / ms, ks / ms, cs / ms
    A[:, 2, 3] = 1.0
    A[:, 3, 0], A[:, 3, 1] = ks / mu, cs / mu
    A[:, 3, 2], A[:, 3, 3] = -(ks + kt) / mu, -cs / mu
    A[:, 3, 4] = kt / mu
    A[:, 4, 4] = -wc
    g = np.zeros(5)
    g[4] = 1.0
    q = -(phi / 2) * np.outer(g, g).ravel()
    eye = np.eye(5)
    M = np.einsum("ij,nkl->nikjl", eye, A).reshape(N, 25, 25) + np.einsum(
        "nij,kl->nikjl", A, eye
    ).reshape(N, 25, 25)
    P = np.linalg.solve(M, np.broadcast_to(q, (N, 25))[..., None])[..., 0].reshape(N, 5, 5)
    c_acc = A[:, 1, :]
    acc = np.sqrt(np.einsum("ni,nij,nj->n", c_acc, P, c_acc))
    defl = np.sqrt(P[:, 0, 0] - 2 * P[:, 0, 2] + P[:, 2, 2])
    return acc, defl

"""Random roads by their spectra (seed §2.7, eq. 2.34-2.35).

ISO 8608 classes, generation, two correlated tracks, spectral estimation and
classification.

Conventions
-----------
Spectra are one-sided displacement PSDs in spatial frequency n [cycle/m], unit m³
(m² per cycle/m), as ISO 8608 writes them: Gd(n) = Gd(n0) (n/n0)^-w with n0 = 0.1
cycle/m and waviness w = 2 by default; the variance of the profile over a band is the
integral of Gd over that band. The classes' Gd(n0) are ISO 8608's geometric means
(A = 16e-6 ... H = 262144e-6 m³), each class spanning a factor 2 either side (its
bounds); some tools quote the lower bound or a two-sided PSD instead, a factor of 2 off.

At a forward speed V the temporal PSD is G(f) = Gd(f/V) / V, since n = f/V and the
variance ∫Gd(n) dn = ∫Gd(f/V) df / V must not change with the variable. The seed's
eq. 2.35, S(f) = (C / V^-n) f^-n, lacks that 1/V; with it, S(f) = C V^(n-1) f^-n.

References
----------
ISO 8608:2016, Mechanical vibration - Road surface profiles - Reporting of measured
data, Table 1 / Annex. Kamash K M A, Robson J D (1978) The application of isotropy in
road surface modelling, J. Sound Vib. 57(1), 89-100 (isotropic coherence). Shinozuka M,
Jan C-M (1972) Digital simulation of random processes and its applications, J. Sound
Vib. 25(1), 111-128 (sum of cosines with random phases).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.special

from .._validation import positive
from .profile import RoadProfile

__all__ = [
    "ISO8608_CLASSES",
    "Classification",
    "classify_iso8608",
    "iso8608",
    "iso8608_psd",
    "isotropic_coherence",
    "psd",
    "spatial_to_temporal",
    "two_tracks",
]

N0 = 0.1  # cycle/m, ISO 8608 reference spatial frequency
#: Gd(n0) [m³] of the ISO 8608 classes: (lower bound, geometric mean, upper bound).
ISO8608_CLASSES: dict[str, tuple[float, float, float]] = {
    c: (4.0**i * 8e-6, 4.0**i * 16e-6, 4.0**i * 32e-6) for i, c in enumerate("ABCDEFGH")
}
_LEVELS = {"lower": 0, "mean": 1, "upper": 2}
DEFAULT_BAND = (0.01, 10.0)  # cycle/m


def _gd0(where: str, road_class: str | None, level: str, Gd0: float | None) -> float:
    if Gd0 is not None:
        return positive(where, "Gd0", Gd0, unit="m³")
    if road_class is None:
        raise ValueError(f"{where}: give road_class (A-H) or Gd0 [m³].")
    key = str(road_class).upper()
    if key not in ISO8608_CLASSES:
        raise ValueError(
            f"{where}: unknown road_class {road_class!r}; available: {', '.join(ISO8608_CLASSES)}."
        )
    if level not in _LEVELS:
        raise ValueError(f"{where}: unknown level {level!r}; available: lower, mean, upper.")
    return ISO8608_CLASSES[key][_LEVELS[level]]


def iso8608_psd(
    n,
    road_class: str | None = "C",
    *,
    level: str = "mean",
    Gd0: float | None = None,
    w: float = 2.0,
) -> np.ndarray:
    """The ISO 8608 displacement PSD Gd(n) = Gd(n0) (n/n0)^-w [m³].

    Parameters
    ----------
    n : array_like
        Spatial frequencies [cycle/m], > 0.
    road_class : str, optional
        ISO 8608 class ``"A"`` ... ``"H"`` (ignored when ``Gd0`` is given).
    level : {"mean", "lower", "upper"}
        Which Gd(n0) of the class: its geometric mean (default) or a bound.
    Gd0 : float, optional
        A custom Gd(n0) [m³] (the C of eq. 2.34 at n0).
    w : float
        Waviness (the n of eq. 2.34), > 0 (default 2).

    Returns
    -------
    ndarray
        Gd at ``n`` [m³], shape of ``n``.

    Examples
    --------
    >>> float(iso8608_psd(0.1, "C"))
    0.000256
    """
    g0 = _gd0("iso8608_psd", road_class, level, Gd0)
    ww = positive("iso8608_psd", "w", w)
    nn = np.asarray(n, dtype=float)
    if np.any(~np.isfinite(nn)) or np.any(nn <= 0):
        raise ValueError("iso8608_psd: n must be finite and > 0 [cycle/m].")
    return g0 * (nn / N0) ** (-ww)


def _band(where: str, band, length_m: float, dx_m: float) -> tuple[float, float]:
    """The generation band, checked against what the grid supports."""
    lo_ok, hi_ok = 1.0 / length_m, 0.5 / dx_m
    if band is None:
        lo, hi = max(DEFAULT_BAND[0], lo_ok), min(DEFAULT_BAND[1], hi_ok)
    else:
        lo = positive(where, "band[0]", band[0], unit="cycle/m")
        hi = positive(where, "band[1]", band[1], unit="cycle/m")
        if hi > hi_ok * (1 + 1e-12):
            raise ValueError(
                f"{where}: dx_m={dx_m!r} m is too coarse for band[1]={hi!r} cycle/m "
                f"(Nyquist 1/(2 dx_m) = {hi_ok:g} cycle/m): use dx_m <= {0.5 / hi:g} m."
            )
        if lo < lo_ok * (1 - 1e-12):
            raise ValueError(
                f"{where}: length_m={length_m!r} m is too short for band[0]={lo!r} cycle/m "
                f"(needs length_m >= 1/band[0] = {1.0 / lo:g} m)."
            )
    if not lo < hi:
        raise ValueError(f"{where}: the band ({lo:g}, {hi:g}) cycle/m is empty for this grid.")
    return lo, hi


def _spectrum(where, road_class, length_m, dx_m, band, level, Gd0, w):
    L = positive(where, "length_m", length_m, unit="m")
    dx = positive(where, "dx_m", dx_m, unit="m")
    N = int(round(L / dx))
    if N < 16:
        raise ValueError(f"{where}: length_m / dx_m must be at least 16 samples; got {N}.")
    lo, hi = _band(where, band, N * dx, dx)
    g0 = _gd0(where, road_class, level, Gd0)
    ww = positive(where, "w", w)
    return N, dx, lo, hi, g0, ww


def _band_power(a, b, g0: float, w: float):
    """∫_a^b Gd(n) dn [m²] in closed form, for Gd = g0 (n/n0)^-w."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if abs(w - 1.0) < 1e-12:
        return g0 * N0 * np.log(b / a)
    return g0 * N0**w * (b ** (1 - w) - a ** (1 - w)) / (1 - w)


def _ifft_tracks(N, dx, lo, hi, g0, w, phases: np.ndarray, mix=None) -> np.ndarray:
    """Inverse FFT with the given phases (rows: tracks).

    Each bin carries the exact power of its share [n_k - Δn/2, n_k + Δn/2] of the band.
    """
    dn = 1.0 / (N * dx)
    k = np.arange(N // 2 + 1)
    n = k * dn
    a = np.clip(n - dn / 2, lo, hi)
    b = np.clip(n + dn / 2, lo, hi)
    inside = (b > a) & (k > 0) & (k < N / 2)
    amp = np.zeros(n.size)
    amp[inside] = np.sqrt(2.0 * _band_power(a[inside], b[inside], g0, w))
    spectra = np.exp(1j * phases[:, : n.size])
    if mix is not None:  # second track: coherent part of track 1 plus an independent part
        gamma = np.zeros(n.size)
        gamma[inside] = np.sqrt(np.clip(mix(n[inside]), 0.0, 1.0))
        spectra = np.vstack([spectra[0], gamma * spectra[0] + np.sqrt(1 - gamma**2) * spectra[1]])
    return np.fft.irfft(0.5 * N * amp * spectra, n=N, axis=-1)


def _cosines(N, dx, lo, hi, g0, w, n_waves, rng) -> np.ndarray:
    """Sum of cosines, frequencies jittered within log-spaced bands (non-periodic)."""
    # log-spaced bands, none narrower than 1/length (narrower ones would beat over the
    # record and make its variance scatter)
    ratio = (hi / lo) ** (1.0 / n_waves)
    width_min = 1.0 / (N * dx)
    edges = [lo]
    while edges[-1] < hi:
        edges.append(min(hi, edges[-1] + max(edges[-1] * (ratio - 1.0), width_min)))
    edges = np.array(edges)
    n_waves = edges.size - 1
    widths = np.diff(edges)
    # on the 1/length grid the cosines are orthogonal over the record (exact variance, as
    # the inverse FFT); wider bands get a random frequency inside (no common period)
    jitter = np.where(widths > 1.5 * width_min, rng.uniform(0.0, 1.0, n_waves), 0.0)
    n = edges[:-1] + jitter * widths
    amp = np.sqrt(2.0 * _band_power(edges[:-1], edges[1:], g0, w))
    phase = rng.uniform(0.0, 2 * np.pi, n_waves)
    x = np.arange(N) * dx
    z = np.zeros(N)
    for s in range(0, n_waves, 256):  # chunks keep memory at 256 x N
        sl = slice(s, s + 256)
        z += amp[sl] @ np.cos(2 * np.pi * n[sl, None] * x + phase[sl, None])
    return z


def iso8608(
    road_class: str | None,
    length_m: float,
    dx_m: float,
    seed: int | None = None,
    band: tuple[float, float] | None = None,
    method: str = "ifft",
    *,
    level: str = "mean",
    Gd0: float | None = None,
    w: float = 2.0,
    n_waves: int = 2000,
) -> RoadProfile:
    """A random road profile with the ISO 8608 spectrum of a class (or a custom one).

    Parameters
    ----------
    road_class : str or None
        ``"A"`` ... ``"H"``; None with ``Gd0`` for a custom level.
    length_m : float
        Length [m], > 0.
    dx_m : float
        Spacing [m], > 0.
    seed : int, optional
        Seed of the random phases (reproducible).
    band : (float, float), optional
        Spatial-frequency band [cycle/m] (default 0.01-10 cycle/m clipped to what the
        grid supports: 1/length to the Nyquist frequency 1/(2 dx)). An explicit band the
        grid cannot support raises ``ValueError``.
    method : {"ifft", "cosines"}
        ``"ifft"``: on the FFT grid n_k = k/length, amplitudes sqrt(2 ∫Gd dn) over each
        bin (so the variance is the band integral exactly) with random phases, inverse
        FFT (periodic over the length, fast).
        ``"cosines"``: up to ``n_waves`` cosines with random phases in log-spaced bands
        no narrower than 1/length; where the bands are that narrow (long wavelengths) the
        frequencies sit on the 1/length grid, elsewhere at a random point of their band,
        so the short-wave part has no common period (slower).
    level : {"mean", "lower", "upper"}
        Which Gd(n0) of the class: geometric mean (default) or a bound.
    Gd0 : float, optional
        Custom Gd(n0) [m³] at n0 = 0.1 cycle/m.
    w : float
        Waviness, > 0 (default 2).
    n_waves : int
        Number of cosines for ``method="cosines"``, >= 16.

    Returns
    -------
    RoadProfile
        One track on x = 0, dx, ... (length / dx samples), mean zero.

    Examples
    --------
    >>> p = iso8608("C", length_m=200.0, dx_m=0.05, seed=1)
    >>> p.label, p.x.size
    ('ISO 8608 class C', 4000)
    """
    where = "iso8608"
    N, dx, lo, hi, g0, ww = _spectrum(where, road_class, length_m, dx_m, band, level, Gd0, w)
    rng = np.random.default_rng(seed)
    if method == "ifft":
        z = _ifft_tracks(N, dx, lo, hi, g0, ww, rng.uniform(0, 2 * np.pi, (1, N // 2 + 1)))[0]
    elif method == "cosines":
        if isinstance(n_waves, bool) or not isinstance(n_waves, int) or n_waves < 16:
            raise ValueError(f"{where}: n_waves must be an integer >= 16; got {n_waves!r}.")
        z = _cosines(N, dx, lo, hi, g0, ww, n_waves, rng)
    else:
        raise ValueError(f"{where}: unknown method {method!r}; available: ifft, cosines.")
    label = f"ISO 8608 class {str(road_class).upper()}" if Gd0 is None else f"Gd0 = {g0:g} m³"
    return RoadProfile(np.arange(N) * dx, z, label)


def isotropic_coherence(n, track_m: float, w: float = 2.0) -> np.ndarray:
    """Coherence between two parallel tracks of a homogeneous isotropic road.

    For a road whose track PSD is Gd ∝ n^-w, isotropy gives the cross-spectrum of two
    tracks B apart as ρ(n) Gd(n) with ρ = 2^(1 - w/2) / Γ(w/2) (2π n B)^(w/2)
    K_{w/2}(2π n B) (Kamash and Robson 1978; K the modified Bessel function); the
    coherence is ρ². It is 1 at long wavelengths and falls off for wavelengths shorter
    than about the track width.

    Parameters
    ----------
    n : array_like
        Spatial frequencies [cycle/m], > 0.
    track_m : float
        Distance between the two wheel paths [m], > 0.
    w : float
        Waviness of the PSD, > 0 (default 2).

    Returns
    -------
    ndarray
        Coherence in [0, 1], shape of ``n``.

    Examples
    --------
    >>> round(float(isotropic_coherence(0.01, 1.5)), 3)
    0.974
    """
    B = positive("isotropic_coherence", "track_m", track_m, unit="m")
    nu = positive("isotropic_coherence", "w", w) / 2.0
    arg = 2 * np.pi * np.asarray(n, dtype=float) * B
    if np.any(~np.isfinite(arg)) or np.any(arg <= 0):
        raise ValueError("isotropic_coherence: n must be finite and > 0 [cycle/m].")
    rho = 2.0 ** (1 - nu) / scipy.special.gamma(nu) * arg**nu * scipy.special.kv(nu, arg)
    return np.clip(rho, 0.0, 1.0) ** 2


def two_tracks(
    road_class: str | None,
    length_m: float,
    dx_m: float,
    track_m: float = 1.5,
    *,
    coherence: str | Callable[[np.ndarray], np.ndarray] = "isotropic",
    seed: int | None = None,
    band: tuple[float, float] | None = None,
    level: str = "mean",
    Gd0: float | None = None,
    w: float = 2.0,
) -> RoadProfile:
    """Left and right wheel paths with the class PSD each and a given coherence.

    Both tracks are inverse FFTs on the same frequency grid: the left with random phases
    φ1, the right with γ e^{iφ1} + sqrt(1 - γ²) e^{iφ2} (φ2 independent, γ² the
    coherence), so each keeps Gd(n) and their coherence is γ²(n) in expectation.

    Parameters
    ----------
    road_class, length_m, dx_m, seed, band, level, Gd0, w
        As for :func:`iso8608`.
    track_m : float
        Distance between the wheel paths [m], > 0 (default 1.5 m).
    coherence : "isotropic" or callable
        ``"isotropic"`` (:func:`isotropic_coherence` for ``track_m`` and ``w``) or a
        function of spatial frequency [cycle/m] returning the coherence in [0, 1].

    Returns
    -------
    RoadProfile
        Two tracks (0: left, 1: right).

    Examples
    --------
    >>> two_tracks("C", 500.0, 0.05, seed=2).n_tracks
    2
    """
    where = "two_tracks"
    N, dx, lo, hi, g0, ww = _spectrum(where, road_class, length_m, dx_m, band, level, Gd0, w)
    B = positive(where, "track_m", track_m, unit="m")
    if isinstance(coherence, str):
        if coherence != "isotropic":
            raise ValueError(
                f"{where}: unknown coherence {coherence!r}; available: isotropic, or a callable."
            )
        coh = lambda n: isotropic_coherence(n, B, ww)  # noqa: E731
    elif callable(coherence):

        def coh(n):
            c = np.asarray(coherence(n), dtype=float)
            if c.shape != n.shape or np.any(~np.isfinite(c)) or np.any((c < 0) | (c > 1)):
                raise ValueError(
                    f"{where}: the coherence callable must return values in [0, 1], "
                    "one per frequency."
                )
            return c
    else:
        raise TypeError(f"{where}: coherence must be 'isotropic' or a callable; got {coherence!r}.")
    rng = np.random.default_rng(seed)
    z = _ifft_tracks(N, dx, lo, hi, g0, ww, rng.uniform(0, 2 * np.pi, (2, N // 2 + 1)), coh)
    label = f"ISO 8608 class {str(road_class).upper()}" if Gd0 is None else f"Gd0 = {g0:g} m³"
    return RoadProfile(np.arange(N) * dx, z, f"{label}, two tracks {B:g} m apart")


def psd(profile: RoadProfile, *, track: int = 0, nperseg: int | None = None):
    """Spatial displacement PSD of a profile by Welch's method (one-sided) [m³].

    Parameters
    ----------
    profile : RoadProfile
        The road.
    track : int
        Which track (default 0).
    nperseg : int, optional
        Samples per Welch segment (default: the power of two nearest length/8).

    Returns
    -------
    n : ndarray
        Spatial frequencies [cycle/m].
    G : ndarray
        PSD [m³] (m² per cycle/m).

    Examples
    --------
    >>> n, G = psd(iso8608("C", 500.0, 0.05, seed=0))
    >>> n[1] > 0 and G.shape == n.shape
    True
    """
    z = profile.track(track)
    if nperseg is None:
        nperseg = int(2 ** round(math.log2(max(16, z.size / 8))))
    import scipy.signal  # lazy: scipy.signal/ndimage take ~0.5 s to import
    n, G = scipy.signal.welch(z, fs=1.0 / profile.dx_m, nperseg=min(nperseg, z.size))
    return n, G


@dataclass(frozen=True)
class Classification:
    """An ISO 8608 classification of a profile.

    Attributes
    ----------
    road_class : str
        The class whose range contains ``Gd0``.
    Gd0 : float
        Fitted Gd(n0) [m³] (least squares in log-log with the given waviness).
    w : float
        The waviness used (2 unless fitted freely).
    band : (float, float)
        Band of the fit [cycle/m].
    """

    road_class: str
    Gd0: float
    w: float
    band: tuple[float, float]


def classify_iso8608(
    profile: RoadProfile,
    *,
    track: int = 0,
    band: tuple[float, float] = (0.011, 2.83),
    fit_w: bool = False,
) -> Classification:
    """Class of a profile by the Gd(n0) fitted to its Welch PSD.

    Parameters
    ----------
    profile : RoadProfile
        The road (long enough for the band: length >= 1/band[0]).
    track : int
        Which track (default 0).
    band : (float, float)
        Spatial-frequency band of the fit [cycle/m] (default ISO 8608's 0.011-2.83).
    fit_w : bool
        Fit the waviness too (default False: w = 2, as the classification uses).

    Returns
    -------
    Classification

    Examples
    --------
    >>> classify_iso8608(iso8608("D", 2000.0, 0.05, seed=3)).road_class
    'D'
    """
    if profile.length_m < 1.0 / band[0]:
        raise ValueError(
            f"classify_iso8608: the profile ({profile.length_m:g} m) is too short for the band "
            f"from {band[0]:g} cycle/m (needs >= {1.0 / band[0]:g} m); pass a narrower band."
        )
    n, G = psd(profile, track=track)
    sel = (n >= band[0]) & (n <= band[1]) & (G > 0)
    if sel.sum() < 4:
        raise ValueError(
            f"classify_iso8608: too few PSD points in the band {band} cycle/m; use a longer or "
            "finer profile."
        )
    ln, lg = np.log(n[sel] / N0), np.log(G[sel])
    if fit_w:
        slope, icpt = np.polyfit(ln, lg, 1)
        w = -float(slope)
    else:
        w = 2.0
        icpt = float(np.mean(lg + w * ln))
    g0 = float(np.exp(icpt))
    letters = list(ISO8608_CLASSES)
    idx = int(np.clip(np.floor(np.log(g0 / 8e-6) / np.log(4.0)), 0, len(letters) - 1))
    return Classification(letters[idx], g0, w, (float(band[0]), float(band[1])))


def spatial_to_temporal(n, G, speed_mps: float):
    """Spatial PSD Gd(n) [m³] to temporal PSD at a speed: f = n V, G(f) = Gd(n) / V.

    Parameters
    ----------
    n : array_like
        Spatial frequencies [cycle/m].
    G : array_like
        Spatial PSD [m³], shape of ``n``.
    speed_mps : float
        Forward speed V [m/s], > 0.

    Returns
    -------
    f : ndarray
        Temporal frequencies [Hz].
    Gt : ndarray
        Temporal PSD [m²/Hz]; the variance is unchanged (the seed's eq. 2.35 lacks the 1/V).

    Examples
    --------
    >>> f, Gt = spatial_to_temporal([0.1], [256e-6], 20.0)
    >>> float(f[0]), float(Gt[0])
    (2.0, 1.28e-05)
    """
    V = positive("spatial_to_temporal", "speed_mps", speed_mps, unit="m/s")
    return np.asarray(n, dtype=float) * V, np.asarray(G, dtype=float) / V

"""ISO 2631-1 frequency weightings as state-space filters, weighted RMS, VDV, comfort words.

Each weighting is the product of four analogue filters of ISO 2631-1:1997 Annex A
(p = j 2π f, ωi = 2π fi):

- band limiting, high-pass  Hh = 1 / (1 + √2 ω1/p + (ω1/p)²)
- band limiting, low-pass   Hl = 1 / (1 + √2 p/ω2 + (p/ω2)²)
- acceleration-velocity transition  Ht = (1 + p/ω3) / (1 + p/(Q4 ω4) + (p/ω4)²)
- upward step  Hs = (1 + p/(Q5 ω5) + (p/ω5)²) / (1 + p/(Q6 ω6) + (p/ω6)²) · (ω5/ω6)²

with the standard's frequencies and quality factors (Table A.2 / ISO 8041). Infinite
frequencies drop the corresponding factor.

References
----------
ISO 2631-1:1997 Mechanical vibration and shock - Evaluation of human exposure to
whole-body vibration - Part 1: General requirements. Annex A (weighting definitions),
Table 3 (tabulated weightings), Annex C (comfort reactions), §6.3 (VDV).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .statespace import StateSpace, series_siso

__all__ = [
    "WEIGHTINGS",
    "WeightingSpec",
    "comfort_reaction",
    "vdv",
    "weight_time_history",
    "weighting",
]

INF = math.inf


@dataclass(frozen=True)
class WeightingSpec:
    """Frequencies [Hz] and quality factors of one ISO 2631-1 weighting (Table A.2).

    Attributes
    ----------
    f1, f2 : float
        Band-limiting high-pass and low-pass corner frequencies [Hz].
    f3, f4, q4 : float
        Acceleration-velocity transition [Hz, Hz, -].
    f5, q5, f6, q6 : float
        Upward step [Hz, -, Hz, -] (``inf`` frequencies: no step).
    use : str
        What the weighting is for.
    """

    f1: float
    f2: float
    f3: float
    f4: float
    q4: float
    f5: float
    q5: float
    f6: float
    q6: float
    use: str


#: ISO 2631-1:1997 Table A.2.
WEIGHTINGS: dict[str, WeightingSpec] = {
    "Wk": WeightingSpec(
        0.4,
        100.0,
        12.5,
        12.5,
        0.63,
        2.37,
        0.91,
        3.35,
        0.91,
        "vertical (z) acceleration, seated, standing, recumbent",
    ),
    "Wd": WeightingSpec(
        0.4, 100.0, 2.0, 2.0, 0.63, INF, 1.0, INF, 1.0, "horizontal (x, y) acceleration"
    ),
    "Wc": WeightingSpec(
        0.4, 100.0, 8.0, 8.0, 0.63, INF, 1.0, INF, 1.0, "seat-back (x) acceleration"
    ),
    "We": WeightingSpec(
        0.4, 100.0, 1.0, 1.0, 0.63, INF, 1.0, INF, 1.0, "rotational (roll, pitch, yaw) acceleration"
    ),
    "Wj": WeightingSpec(
        0.4, 100.0, INF, INF, 1.0, 3.75, 0.91, 5.32, 0.91, "vertical head acceleration, recumbent"
    ),
    "Wf": WeightingSpec(
        0.08, 0.63, INF, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80, "motion sickness (vertical)"
    ),
}


def _sections(spec: WeightingSpec) -> list[tuple[list[float], list[float]]]:
    """(numerator, denominator) polynomials in p, highest power first."""
    w = {k: 2 * math.pi * getattr(spec, k) for k in ("f1", "f2", "f3", "f4", "f5", "f6")}
    out = [
        ([1.0, 0.0, 0.0], [1.0, math.sqrt(2) * w["f1"], w["f1"] ** 2]),  # high-pass
        ([1.0], [1.0 / w["f2"] ** 2, math.sqrt(2) / w["f2"], 1.0]),  # low-pass
    ]
    if math.isfinite(w["f4"]):
        num = [1.0 / w["f3"], 1.0] if math.isfinite(w["f3"]) else [1.0]
        out.append((num, [1.0 / w["f4"] ** 2, 1.0 / (spec.q4 * w["f4"]), 1.0]))
    if math.isfinite(w["f5"]):
        g = (w["f5"] / w["f6"]) ** 2
        out.append(
            (
                [g / w["f5"] ** 2, g / (spec.q5 * w["f5"]), g],
                [1.0 / w["f6"] ** 2, 1.0 / (spec.q6 * w["f6"]), 1.0],
            )
        )
    return out


def _tf2ss(num, den):
    """Controller canonical form of a proper SISO num/den (that of ``scipy.signal.tf2ss``).

    Written out so that building a weighting does not import scipy.signal (slow to import).
    """
    den = np.asarray(den, dtype=float)
    num = np.asarray(num, dtype=float) / den[0]
    den = den / den[0]
    k = den.size
    num = np.concatenate([np.zeros(k - num.size), num])
    if k == 1:
        return np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), num.reshape(1, 1)
    A = np.vstack([-den[None, 1:], np.eye(k - 2, k - 1)])
    B = np.eye(k - 1, 1)
    C = (num[1:] - num[0] * den[1:])[None, :]
    return A, B, C, num[:1].reshape(1, 1)


def weighting(name: str) -> StateSpace:
    """An ISO 2631-1 frequency weighting as a state-space filter.

    Parameters
    ----------
    name : {"Wk", "Wd", "Wc", "We", "Wj", "Wf"}
        The weighting (:data:`WEIGHTINGS`).

    Returns
    -------
    StateSpace
        One input ``a`` (acceleration, m/s² or rad/s²), one output ``a_w`` (weighted, same
        unit); states ``w0, w1, ...``. Built once per weighting and shared (a StateSpace
        is immutable).

    Examples
    --------
    >>> Wk = weighting("Wk")
    >>> round(abs(complex(Wk.freqresp([1.0], "a", "a_w")[0])), 3)
    0.482
    """
    if name not in WEIGHTINGS:
        raise ValueError(
            f"weighting: unknown weighting {name!r}; available: {', '.join(WEIGHTINGS)}."
        )
    spec = WEIGHTINGS[name]
    built = _BUILT.get(spec)
    if built is None:
        # a cascade of second-order sections, each realised on its own: well scaled (a single
        # 8th-order polynomial realisation has coefficients near (2π 100)^8)
        A, B, C, D = series_siso(_tf2ss(n, d) for n, d in _sections(spec))
        built = StateSpace(A, B, C, D, tuple(f"w{i}" for i in range(A.shape[0])), ("a",), ("a_w",))
        _BUILT[spec] = built
    return built


#: The filters built so far, by their (frozen) specification: a StateSpace is immutable
#: (read-only arrays), so every call for one weighting returns the same object.
_BUILT: dict[WeightingSpec, StateSpace] = {}


def weight_time_history(a, t, name: str) -> np.ndarray:
    """Apply an ISO 2631-1 weighting to an acceleration history (exact for linear input).

    Parameters
    ----------
    a : array_like
        Acceleration [m/s²], shape (n_t,).
    t : array_like
        Uniform time samples [s], shape (n_t,).
    name : str
        The weighting, e.g. ``"Wk"``.

    Returns
    -------
    ndarray
        Weighted acceleration [m/s²], shape (n_t,), from rest.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0, 20, 1e-3)
    >>> aw = weight_time_history(np.sin(2 * np.pi * 5 * t), t, "Wk")
    >>> round(float(np.sqrt(np.mean(aw[5000:] ** 2)) * np.sqrt(2)), 2)
    1.04
    """
    a = np.asarray(a, dtype=float)
    t = np.asarray(t, dtype=float)
    if a.shape != t.shape or a.ndim != 1:
        raise ValueError(
            f"weight_time_history: a and t must be 1-D of equal length; got {a.shape}, {t.shape}."
        )
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(t))):
        raise ValueError("weight_time_history: a and t must be finite.")
    ss = weighting(name)
    import scipy.signal  # lazy: scipy.signal/ndimage take ~0.5 s to import

    _, y, _ = scipy.signal.lsim(ss.to_scipy(), a, t)
    return np.asarray(y, dtype=float).reshape(-1)


def vdv(a_w, t) -> float:
    """Vibration dose value (∫ a_w⁴ dt)^(1/4) [m/s^1.75] of a weighted acceleration history.

    Parameters
    ----------
    a_w : array_like
        Frequency-weighted acceleration [m/s²], shape (n_t,).
    t : array_like
        Time samples [s], shape (n_t,).

    Returns
    -------
    float

    Examples
    --------
    >>> import numpy as np
    >>> round(vdv(np.ones(1001), np.linspace(0, 16, 1001)), 6)
    2.0
    """
    a_w = np.asarray(a_w, dtype=float)
    t = np.asarray(t, dtype=float)
    if a_w.shape != t.shape or a_w.ndim != 1 or a_w.size < 2:
        raise ValueError("vdv: a_w and t must be 1-D of equal length (>= 2 samples).")
    return float(np.trapezoid(a_w**4, t) ** 0.25)


#: ISO 2631-1 Annex C: approximate comfort reactions to overall weighted RMS acceleration.
COMFORT = (
    (0.0, 0.315, "not uncomfortable"),
    (0.315, 0.63, "a little uncomfortable"),
    (0.5, 1.0, "fairly uncomfortable"),
    (0.8, 1.6, "uncomfortable"),
    (1.25, 2.5, "very uncomfortable"),
    (2.0, INF, "extremely uncomfortable"),
)


def comfort_reaction(a_w_rms: float) -> str:
    """The ISO 2631-1 Annex C comfort words for an overall weighted RMS acceleration.

    The standard's ranges overlap; where two apply, both are returned ("a little
    uncomfortable / fairly uncomfortable").

    Parameters
    ----------
    a_w_rms : float
        Overall weighted RMS acceleration [m/s²], >= 0.

    Returns
    -------
    str

    Examples
    --------
    >>> comfort_reaction(0.2), comfort_reaction(0.55)
    ('not uncomfortable', 'a little uncomfortable / fairly uncomfortable')
    """
    a = float(a_w_rms)
    if not (math.isfinite(a) and a >= 0):
        raise ValueError(
            f"comfort_reaction: a_w_rms must be finite and >= 0 [m/s²]; got {a_w_rms!r}."
        )
    words = [w for lo, hi, w in COMFORT if lo <= a < hi]
    return " / ".join(words)

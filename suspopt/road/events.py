"""Discrete road events: bumps, potholes, steps and ramps (seed §2.7).

An event is an elevation shape over a local distance s >= 0 from its start; place it on a
profile with :meth:`RoadProfile.with_event`, or make a flat profile with one on it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._validation import positive, real_scalar

__all__ = ["Event", "bump", "pothole", "ramp", "step"]


@dataclass(frozen=True, eq=False)
class Event:
    """A discrete road event.

    Attributes
    ----------
    name : str
        What it is, e.g. ``"bump 0.5 m x 0.05 m"``.
    length_m : float
        Its length along the road [m] (0 for a step).
    persistent : bool
        Whether the elevation change remains after the event (step, ramp).
    shape : callable
        Elevation [m] as a function of the local distance s [m] (vectorised), zero for
        s < 0.
    """

    name: str
    length_m: float
    persistent: bool
    shape: Callable[[np.ndarray], np.ndarray]

    def elevation(self, s: np.ndarray) -> np.ndarray:
        """Elevation [m] at local distances ``s`` [m].

        Parameters
        ----------
        s : array_like
            Distance from the start of the event [m]; the elevation is 0 before it
            (s < 0).

        Returns
        -------
        ndarray
            Elevation [m], the shape of ``s``.
        """
        s = np.asarray(s, dtype=float)
        return np.where(s < 0, 0.0, self.shape(s))


def bump(length_m: float, height_m: float) -> Event:
    """Half-sine bump: z = h sin(π s / L) for 0 <= s <= L.

    Parameters
    ----------
    length_m : float
        Length L [m], > 0.
    height_m : float
        Height h [m], > 0.

    Examples
    --------
    >>> b = bump(0.5, 0.05)
    >>> float(b.elevation(0.25))
    0.05
    """
    L = positive("bump", "length_m", length_m, unit="m")
    h = positive("bump", "height_m", height_m, unit="m")
    return Event(
        f"bump {L:g} m x {h:g} m",
        L,
        False,
        lambda s: np.where(s <= L, h * np.sin(np.pi * np.clip(s, 0, L) / L), 0.0),
    )


def pothole(length_m: float, depth_m: float, *, shape: str = "rectangular") -> Event:
    """Pothole: a pit of the given depth with vertical walls, or a half-sine dip.

    Parameters
    ----------
    length_m : float
        Length along the road [m], > 0.
    depth_m : float
        Depth [m], > 0 (the elevation goes down by this much).
    shape : {"rectangular", "half_sine"}
        Vertical walls (a point-contact tyre drops in; pair it with tyre envelopment) or a
        smooth half-sine dip.

    Examples
    --------
    >>> float(pothole(0.4, 0.03).elevation(0.2))
    -0.03
    """
    L = positive("pothole", "length_m", length_m, unit="m")
    d = positive("pothole", "depth_m", depth_m, unit="m")
    if shape == "rectangular":
        return Event(
            f"pothole {L:g} m x {d:g} m", L, False, lambda s: np.where((s >= 0) & (s < L), -d, 0.0)
        )
    if shape == "half_sine":
        return Event(
            f"pothole {L:g} m x {d:g} m (half-sine)",
            L,
            False,
            lambda s: np.where(s <= L, -d * np.sin(np.pi * np.clip(s, 0, L) / L), 0.0),
        )
    raise ValueError(f"pothole: unknown shape {shape!r}; available: rectangular, half_sine.")


def step(height_m: float) -> Event:
    """Heaviside step: the road rises (or drops, for a negative height) by ``height_m``.

    Parameters
    ----------
    height_m : float
        Step height [m], non-zero (negative: a step down).

    Examples
    --------
    >>> float(step(0.02).elevation(3.0))
    0.02
    """
    h = real_scalar("step", "height_m", height_m, unit="m")
    if h == 0.0:
        raise ValueError("step: height_m must be non-zero [m]; got 0.0.")
    return Event(f"step {h:g} m", 0.0, True, lambda s: np.full_like(s, h))


def ramp(length_m: float, height_m: float) -> Event:
    """Linear ramp over ``length_m`` to ``height_m``, which then remains.

    Parameters
    ----------
    length_m : float
        Length of the slope [m], > 0.
    height_m : float
        Height gained [m], non-zero (negative: downwards).

    Examples
    --------
    >>> float(ramp(2.0, 0.1).elevation(1.0))
    0.05
    """
    L = positive("ramp", "length_m", length_m, unit="m")
    h = real_scalar("ramp", "height_m", height_m, unit="m")
    if h == 0.0:
        raise ValueError("ramp: height_m must be non-zero [m]; got 0.0.")
    return Event(f"ramp {L:g} m to {h:g} m", L, True, lambda s: h * np.clip(s / L, 0.0, 1.0))

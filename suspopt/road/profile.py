"""Road profiles in space and the time signals they make at a speed.

A :class:`RoadProfile` is elevation over distance on a uniform grid, one or more tracks
(left and right wheel paths). :meth:`RoadProfile.at_speed` samples it under each wheel
of a vehicle moving at constant speed, rear wheels a wheelbase behind, and returns a
:class:`RoadInput`: named displacement and velocity signals that ``suspopt.simulate``
takes as ``w``. This module knows nothing of vehicles: wheels are offsets and tracks.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = ["RoadInput", "RoadProfile"]


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class RoadProfile:
    """Road elevation over distance on a uniform grid.

    Attributes
    ----------
    x : ndarray
        Distance along the road [m], uniform and increasing, shape (n,).
    z : ndarray
        Elevation [m], shape (n,) for one track or (n_tracks, n) (track 0 the left wheel
        path, track 1 the right).
    label : str
        What the profile is (for plots and metadata), e.g. ``"ISO 8608 class C"``.

    Examples
    --------
    >>> import numpy as np
    >>> p = RoadProfile(np.arange(0, 100, 0.05), np.zeros(2000))
    >>> p.length_m, p.dx_m, p.n_tracks
    (99.95, 0.05, 1)
    """

    x: np.ndarray
    z: np.ndarray
    label: str = ""

    def __post_init__(self) -> None:
        x = np.asarray(self.x, dtype=float)
        z = np.asarray(self.z, dtype=float)
        if x.ndim != 1 or x.size < 2:
            raise ValueError(
                f"RoadProfile: x must be 1-D with at least 2 points [m]; got shape {x.shape}."
            )
        if not np.all(np.isfinite(x)):
            raise ValueError("RoadProfile: x must be finite [m].")
        dx = np.diff(x)
        if np.any(dx <= 0) or np.ptp(dx) > 1e-6 * dx.mean():
            raise ValueError("RoadProfile: x must be uniformly spaced and increasing [m].")
        if z.ndim not in (1, 2) or z.shape[-1] != x.size:
            raise ValueError(
                f"RoadProfile: z must have shape ({x.size},) or (n_tracks, {x.size}) [m]; "
                f"got {z.shape}."
            )
        if not np.all(np.isfinite(z)):
            raise ValueError("RoadProfile: z contains NaN or inf elevations [m].")
        object.__setattr__(self, "x", _readonly(x))
        object.__setattr__(self, "z", _readonly(z))

    @property
    def dx_m(self) -> float:
        """Spacing of the grid [m]."""
        return float(round((self.x[-1] - self.x[0]) / (self.x.size - 1), 12))

    @property
    def length_m(self) -> float:
        """Length covered [m]."""
        return float(round(self.x[-1] - self.x[0], 12))

    @property
    def n_tracks(self) -> int:
        """Number of tracks (1 or 2 usually)."""
        return 1 if self.z.ndim == 1 else self.z.shape[0]

    def track(self, i: int = 0) -> np.ndarray:
        """Elevation of track ``i`` [m], shape (n,).

        Parameters
        ----------
        i : int
            Which track, in [0, n_tracks - 1] (default 0; a one-track profile has only 0).

        Returns
        -------
        ndarray
            Elevation [m] at the profile's distances, shape (n,).

        Raises
        ------
        ValueError
            ``i`` is not an integer in [0, n_tracks - 1].
        """
        if not (isinstance(i, (int, np.integer)) and 0 <= i < self.n_tracks):
            raise ValueError(
                "RoadProfile.track: track must be an integer in "
                f"[0, {self.n_tracks - 1}]; got {i!r}."
            )
        return self.z if self.z.ndim == 1 else self.z[i]

    def with_event(self, at_m: float, event, *, track: int | None = None) -> RoadProfile:
        """A copy with a discrete event (bump, pothole, step...) added from ``at_m`` on.

        Parameters
        ----------
        at_m : float
            Where the event starts [m], within the profile (the whole event must fit,
            except a step or ramp, which lasts to the end).
        event : Event
            From :func:`suspopt.road.bump`, :func:`~suspopt.road.pothole`,
            :func:`~suspopt.road.step` or :func:`~suspopt.road.ramp`.
        track : int, optional
            Only this track (default: every track).

        Returns
        -------
        RoadProfile
        """
        from .events import Event

        if not isinstance(event, Event):
            raise TypeError(
                f"with_event: event must be a suspopt.road event; got {type(event).__name__}."
            )
        at = float(at_m)
        end = at + (0.0 if event.persistent else event.length_m)
        if not (math.isfinite(at) and self.x[0] <= at and end <= self.x[-1] + 1e-9):
            raise ValueError(
                f"with_event: the event from at_m={at_m!r} m to {end:g} m lies outside the "
                f"profile [{self.x[0]:g}, {self.x[-1]:g}] m."
            )
        dz = event.elevation(self.x - at)
        z = np.array(self.z)
        if track is None:
            z = z + dz
        else:
            z = np.atleast_2d(z)
            self.track(track)  # validates
            z[track] = z[track] + dz
            z = z.reshape(self.z.shape)
        label = f"{self.label} + {event.name} at {at:g} m" if self.label else event.name
        return RoadProfile(self.x, z, label)

    def at_speed(
        self,
        speed_mps: float,
        t,
        offsets_m: Sequence[float] = (0.0,),
        *,
        tracks: Sequence[int] | None = None,
        names: Sequence[str] | None = None,
        start_m: float | None = None,
    ) -> RoadInput:
        """Road displacement and velocity under each wheel at constant speed.

        The first wheel (offset 0) is at ``start_m + speed_mps * t``; a wheel with offset
        d is d metres behind it, so it sees the same road d / speed later.

        Parameters
        ----------
        speed_mps : float
            Forward speed [m/s], > 0.
        t : array_like
            Time samples [s], increasing, shape (n_t,).
        offsets_m : sequence of float
            Distance of each wheel behind the first [m], >= 0 (a car: ``(0, 0, L, L)``
            with L the wheelbase; a half truck: its three axles).
        tracks : sequence of int, optional
            The track each wheel runs on (default all on track 0; a full car on a
            two-track profile: ``(0, 1, 0, 1)``).
        names : sequence of str, optional
            Signal names per wheel: ``names=("FL", "FR", "RL", "RR")`` gives ``zr[FL]``,
            ``zr_dot[FL]``... (default ``zr[0]``, ``zr[1]``...; a single wheel without
            names gives plain ``zr`` and ``zr_dot``, as a quarter car expects).
        start_m : float, optional
            Position of the first wheel at t = t[0] [m] (default: the profile's start plus
            the largest offset, so every wheel is on the profile from the first sample).

        Returns
        -------
        RoadInput
            ``zr[<i>]`` [m] and ``zr_dot[<i>]`` [m/s] per wheel, on the grid ``t``.

        Raises
        ------
        ValueError
            A non-positive speed, a wheel off the profile at some sample, mismatched
            offsets, tracks or names.

        Examples
        --------
        >>> import numpy as np
        >>> from suspopt.road import sine
        >>> t = np.arange(0.0, 1.0, 1e-3)
        >>> r = sine(wavelength_m=10.0, amplitude_m=0.01, length_m=100.0, dx_m=0.05).at_speed(
        ...     20.0, t, offsets_m=(0.0, 2.7), names=("front", "rear"))
        >>> list(r)
        ['zr[front]', 'zr_dot[front]', 'zr[rear]', 'zr_dot[rear]']
        """
        where = "at_speed"
        v = float(speed_mps)
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{where}: speed_mps must be finite and > 0 [m/s]; got {speed_mps!r}.")
        tt = np.asarray(t, dtype=float)
        if tt.ndim != 1 or tt.size < 1 or not np.all(np.isfinite(tt)) or np.any(np.diff(tt) <= 0):
            raise ValueError(f"{where}: t must be a finite, increasing 1-D array [s].")
        offs = [float(o) for o in offsets_m]
        if not offs or any(not math.isfinite(o) or o < 0 for o in offs):
            raise ValueError(
                f"{where}: offsets_m must be finite and >= 0 [m]; got {tuple(offsets_m)!r}."
            )
        trk = list(tracks) if tracks is not None else [0] * len(offs)
        if len(trk) != len(offs):
            raise ValueError(
                f"{where}: tracks needs one entry per offset ({len(offs)}); got {len(trk)}."
            )
        for i in trk:
            self.track(i)
        if names is None:
            labels = [None] if len(offs) == 1 else [str(i) for i in range(len(offs))]
        else:
            labels = [str(n) for n in names]
            if len(labels) != len(offs):
                raise ValueError(
                    f"{where}: names needs one entry per offset ({len(offs)}); got {len(labels)}."
                )
        x0 = self.x[0] + max(offs) if start_m is None else float(start_m)
        pos = x0 + v * (tt - tt[0])
        signals: dict[str, np.ndarray] = {}
        for off, tr, lab in zip(offs, trk, labels, strict=True):
            s = pos - off
            lo, hi = float(s.min()), float(s.max())
            if lo < self.x[0] - 1e-9 or hi > self.x[-1] + 1e-9:
                raise ValueError(
                    f"{where}: the wheel at offset {off:g} m runs over [{lo:g}, {hi:g}] m, outside "
                    f"the profile [{self.x[0]:g}, {self.x[-1]:g}] m (shorten t, lower the speed "
                    "or use a longer profile)."
                )
            z = self.track(tr)
            slope = np.gradient(z, self.x)
            suffix = "" if lab is None else f"[{lab}]"
            signals[f"zr{suffix}"] = np.interp(s, self.x, z)
            signals[f"zr_dot{suffix}"] = v * np.interp(s, self.x, slope)
        return RoadInput(tt, signals, v)


@dataclass(frozen=True, eq=False)
class RoadInput(Mapping):
    """Road signals under the wheels on a time grid: a read-only mapping name -> array.

    Pass it as ``w`` to :func:`suspopt.simulate`.

    Attributes
    ----------
    t : ndarray
        Time samples [s], shape (n_t,).
    signals : Mapping[str, ndarray]
        ``zr[<i>]`` [m] and ``zr_dot[<i>]`` [m/s] per wheel, each shape (n_t,).
    speed_mps : float
        The forward speed [m/s].
    """

    t: np.ndarray
    signals: Mapping[str, np.ndarray] = field(default_factory=dict)
    speed_mps: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", _readonly(self.t))
        object.__setattr__(self, "signals", {k: _readonly(v) for k, v in self.signals.items()})

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(
                f"RoadInput: unknown signal {name!r}; available: {', '.join(self.signals)}."
            ) from None

    def __iter__(self) -> Iterator[str]:
        return iter(self.signals)

    def __len__(self) -> int:
        return len(self.signals)

    def renamed(self, mapping: Mapping[str, str]) -> RoadInput:
        """The same signals with wheel labels renamed (``{"0": "FL", ...}``).

        Parameters
        ----------
        mapping : Mapping[str, str]
            Old wheel label -> new label; the label is what stands in brackets
            (``zr[0]`` becomes ``zr[FL]``). Labels not in it, and signals without a
            label, are kept.

        Returns
        -------
        RoadInput
            The same time grid and speed with the renamed signals.
        """
        out = {}
        for k, v in self.signals.items():
            base, _, rest = k.partition("[")
            lab = rest[:-1]
            out[f"{base}[{mapping.get(lab, lab)}]" if rest else k] = v
        return RoadInput(self.t, out, self.speed_mps)

"""The road of ``suspopt simulate`` (and of the demo's responses): flags, then each wheel's input.

``--road`` chooses the kind: a ``step`` in time (``--step-mm`` at ``--step-at-s``), a
half-sine ``bump`` or a ``pothole`` (:mod:`suspopt.road.events`) that the first wheel
meets at ``--bump-at-s`` / ``--pothole-at-s``, an ISO 8608 random road (``iso``:
``--class``, ``--seed``, ``--dx-m``; two tracks with ``--coherence`` where the vehicle
runs on two, ``track_m`` apart as its layout says), or a measured road file
(:func:`suspopt.road.read_profile`: CSV or OpenCRG). The vehicle drives at ``--speed-mps``.

Nothing here knows a vehicle by its name: :meth:`RoadChoice.under` reads the model's
declared :class:`~suspopt.models.WheelLayout` (:func:`suspopt.linear.wheel_layout`) and
returns a :class:`WheelRoad`, whose :meth:`~WheelRoad.signals` are the road inputs of
every wheel on any stretch of the run's time grid: each wheel sees the road a distance
``offset`` behind the first, so ``offset / speed`` later. A profile road is sampled by
:meth:`RoadProfile.at_speed <suspopt.road.RoadProfile.at_speed>` (the library's
multi-wheel road input); a step is a step in time, delayed per wheel the same way.
Every stretch of the grid gives the values the whole grid gives, so a long run can be
simulated and written in pieces.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..linear import wheel_layout
from ..models import Model, WheelLayout
from ..road import (
    RoadProfile,
    bump,
    contact_length,
    flat,
    iso8608,
    moving_average,
    pothole,
    profile_columns,
    radial_spring,
    read_profile,
    two_tracks,
)
from .config.schema import (
    ROAD_CLASS,
    SEED,
    Check,
    Choice,
    CLIError,
    Key,
    Real,
    within_memory,
)
from .flags import given

__all__ = [
    "KIND_FLAGS",
    "ROAD_INPUT_FLAGS",
    "ROAD_KINDS",
    "ROAD_METAVARS",
    "RoadChoice",
    "RoadFlag",
    "WheelRoad",
    "road_choice",
    "wheel_suffix",
]

#: The kinds ``--road`` names; any other value is a road file.
ROAD_KINDS = ("step", "bump", "pothole", "iso")
#: Bytes per profile sample and track while a random road is generated (phases,
#: spectrum, profile, slopes; as ``suspopt road`` counts them).
_PROFILE_BYTES = 8 * 24


def wheel_suffix(label: str | None) -> str:
    """The bracket a wheel's or corner's signals carry: ``"[FL]"``, or ``""`` for None.

    Parameters
    ----------
    label : str or None
        The wheel label of a :class:`~suspopt.models.WheelLayout` (None: a single-wheel
        vehicle, whose signals are plain ``zr``, ``susp_defl``).

    Returns
    -------
    str

    Examples
    --------
    >>> wheel_suffix("FL"), wheel_suffix(None)
    ('[FL]', '')
    """
    return "" if label is None else f"[{label}]"


class RoadFlag(Check):
    """``--road``: one of :data:`ROAD_KINDS`, or the path of an existing road file."""

    rule = 'one of "step", "bump", "pothole", "iso", or an existing road file (.csv, .crg)'

    def __call__(self, value: object) -> str | Path:
        """The kind, or the file as a Path; ``Bad`` otherwise."""
        if isinstance(value, str) and value in ROAD_KINDS:
            return value
        if isinstance(value, str) and value.strip() and Path(value).is_file():
            return Path(value)
        raise self.bad()


def _length(unit_hi: float, doc: str, default: float) -> Key:
    return Key(Real(0.0, unit_hi, lo_open=True, unit="m"), default, doc)


def _height(doc: str, default: float) -> Key:
    return Key(Real(0.0, 1000.0, lo_open=True, unit="mm"), default, doc)


#: The road flags of ``suspopt simulate`` (``--step-mm`` and ``--step-at-s`` as before).
ROAD_INPUT_FLAGS: Mapping[str, Key] = MappingProxyType(
    {
        "--road": Key(RoadFlag(), "step", "the road: a kind, or a measured road file"),
        "--speed-mps": Key(
            Real(0.0, 200.0, lo_open=True, unit="m/s"),
            20.0,
            "forward speed; each wheel meets the road offset / speed after the first",
        ),
        "--step-mm": Key(Real(-1000.0, 1000.0, unit="mm"), 10.0, "road step height"),
        "--step-at-s": Key(
            Real(0.0, unit="s"), 1.0, "time the first wheel meets the step, before the end"
        ),
        "--bump-mm": _height("half-sine bump height", 50.0),
        "--bump-length-m": _length(100.0, "bump length along the road", 0.5),
        "--bump-at-s": Key(
            Real(0.0, unit="s"), 1.0, "time the first wheel meets the bump, before the end"
        ),
        "--pothole-mm": _height("pothole depth", 30.0),
        "--pothole-length-m": _length(100.0, "pothole length along the road", 0.4),
        "--pothole-at-s": Key(
            Real(0.0, unit="s"), 1.0, "time the first wheel meets the pothole, before the end"
        ),
        "--pothole-shape": Key(
            Choice(("rectangular", "half_sine")), "rectangular", "vertical walls or a half-sine dip"
        ),
        "--class": Key(ROAD_CLASS, "C", "ISO 8608 class of --road iso"),
        "--seed": Key(SEED, None, "seed of the random phases of --road iso"),
        "--dx-m": Key(
            Real(0.0, 0.25, lo_open=True, unit="m"), 0.05, "spacing of the --road iso profile"
        ),
        "--coherence": Key(
            Choice(("isotropic", "none")),
            "isotropic",
            "left/right coherence of --road iso on a two-track vehicle (none: independent)",
        ),
        "--units": Key(
            Choice(("m", "mm")), "m", "units of a CSV road file's distance and height columns"
        ),
    }
)

#: The value names of the road flags in --help.
ROAD_METAVARS: Mapping[str, str] = MappingProxyType(
    {
        "--road": "KIND|FILE",
        "--speed-mps": "M/S",
        "--step-mm": "MM",
        "--step-at-s": "S",
        "--bump-mm": "MM",
        "--bump-length-m": "M",
        "--bump-at-s": "S",
        "--pothole-mm": "MM",
        "--pothole-length-m": "M",
        "--pothole-at-s": "S",
        "--pothole-shape": "rectangular|half_sine",
        "--class": "A-H",
        "--seed": "N",
        "--units": "m|mm",
        "--dx-m": "M",
        "--coherence": "isotropic|none",
    }
)

#: The flags that belong to one road kind (``"file"``: a road file).
KIND_FLAGS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "step": ("--step-mm", "--step-at-s"),
        "bump": ("--bump-mm", "--bump-length-m", "--bump-at-s"),
        "pothole": ("--pothole-mm", "--pothole-length-m", "--pothole-at-s", "--pothole-shape"),
        "iso": ("--class", "--seed", "--dx-m", "--coherence"),
        "file": ("--units",),
    }
)


@dataclass(frozen=True)
class RoadChoice:
    """The road the user asked for, checked (nothing generated or read yet).

    Attributes
    ----------
    kind : str
        ``"step"``, ``"bump"``, ``"pothole"``, ``"iso"`` or ``"file"``.
    speed_mps : float
        Forward speed [m/s], > 0.
    height_m : float
        Step height, bump height or pothole depth [m] (0 for ``iso`` and ``file``).
    length_m : float
        Bump or pothole length along the road [m] (0 otherwise).
    at_s : float
        When the first wheel meets the step, bump or pothole [s] (0 otherwise).
    shape : str
        The pothole's shape (``"rectangular"`` or ``"half_sine"``).
    road_class : str
        ISO 8608 class of ``iso``.
    seed : int or None
        Seed of ``iso`` (None: fresh entropy).
    dx_m : float
        Spacing of the ``iso`` profile [m].
    coherence : str
        ``"isotropic"`` or ``"none"`` (``iso`` on two tracks).
    path : Path or None
        The road file of ``file``.
    units : str
        Units of a CSV road file's columns, ``"m"`` or ``"mm"`` (``file`` only).
    """

    kind: str
    speed_mps: float
    height_m: float = 0.0
    length_m: float = 0.0
    at_s: float = 0.0
    shape: str = "rectangular"
    road_class: str = "C"
    seed: int | None = None
    dx_m: float = 0.05
    coherence: str = "isotropic"
    path: Path | None = None
    units: str = "m"

    @property
    def flag(self) -> str:
        """``--road <kind>`` or ``--road <file>``, as messages name it."""
        return f"--road {self.path if self.kind == 'file' else self.kind}"

    def describe(self) -> str:
        """The road in words (figure titles, JSON)."""
        v = f" at {self.speed_mps:g} m/s"
        if self.kind == "step":
            return f"{1e3 * self.height_m:g} mm road step at t = {self.at_s:g} s{v}"
        if self.kind == "bump":
            return (
                f"{1e3 * self.height_m:g} mm x {self.length_m:g} m half-sine bump at "
                f"t = {self.at_s:g} s{v}"
            )
        if self.kind == "pothole":
            return (
                f"{1e3 * self.height_m:g} mm x {self.length_m:g} m {self.shape} pothole at "
                f"t = {self.at_s:g} s{v}"
            )
        if self.kind == "iso":
            return f"ISO 8608 class {self.road_class} road{v}"
        return f"road file {self.path}{v}"

    def under(self, model: Model, duration_s: float, dt_s: float, tyre=None) -> WheelRoad:
        """The road under each wheel of ``model`` over a run of ``duration_s``.

        Parameters
        ----------
        model : Model
            The vehicle; it must declare its wheel layout (:attr:`Model.layout`).
        duration_s : float
            The run's length [s], > 0.
        dt_s : float
            The sample interval [s], > 0 (a bump or pothole must last 2 of them).
        tyre : TyreConfig, optional
            The vehicle file's ``[tyre]`` table: with an envelopment filter each wheel
            runs on the effective road its tyre sees (:meth:`WheelRoad.enveloped`).

        Returns
        -------
        WheelRoad

        Raises
        ------
        CLIError
            The model declares no wheel layout, a bump or pothole shorter than two
            samples, a road above the memory budget, a road file that cannot be read or
            is shorter than the run, or an envelopment filter asked of a step in time;
            each message names the flags.
        """
        road = self._under(model, duration_s, dt_s)
        if tyre is None or tyre.envelopment == "none":
            return road
        return road.enveloped(tyre, model)

    def _under(self, model: Model, duration_s: float, dt_s: float) -> WheelRoad:
        """The road under each wheel of ``model`` (:meth:`under` without the tyre).

        Parameters
        ----------
        model : Model
            The vehicle; it must declare its wheel layout (:attr:`Model.layout`).
        duration_s : float
            The simulated time [s], > 0.
        dt_s : float
            The sample interval [s], > 0 (a bump or pothole must last 2 of them).

        Returns
        -------
        WheelRoad

        Raises
        ------
        CLIError
            The model declares no wheel layout or has no road input of a wheel, a
            bump or pothole shorter than two samples, a road above the memory budget, a
            road file that cannot be read or is shorter than the run; each message names
            the flags.
        """
        if model.layout is None:
            raise CLIError(
                f"{self.flag}: model {model.name!r} declares no wheel layout, so it has no "
                "road input to drive (a force-excited model); give a vehicle with wheels."
            )
        lay = wheel_layout(model)
        missing = [
            f"zr{wheel_suffix(lab)}"
            for lab in lay.labels
            if f"zr{wheel_suffix(lab)}" not in model.disturbance_names
        ]
        if missing:  # pragma: no cover - the builders check their layouts
            raise CLIError(f"{self.flag}: model {model.name!r} has no road input {missing[0]}.")
        v = self.speed_mps
        reach = max(lay.offsets_m)  # the first wheel starts this far into the road
        if self.kind == "step":
            return WheelRoad(lay, v, step=(self.height_m, self.at_s), label=self.describe())
        if self.kind in ("bump", "pothole"):
            flag = f"--{self.kind}-length-m"
            if self.length_m / v < 2 * dt_s:
                raise CLIError(
                    f"{flag} = {self.length_m:g} m: at --speed-mps = {v:g} m/s it lasts "
                    f"{self.length_m / v:.3g} s, shorter than two samples of --dt-s = "
                    f"{dt_s:g} s; give a longer {self.kind} or a shorter --dt-s."
                )
            dx = min(v * dt_s, self.length_m / 20.0)
            at_m = reach + v * self.at_s
            length = max(reach + v * duration_s, at_m + self.length_m) + 2 * dx
            cause = f"{flag} = {self.length_m:g} m over --duration-s = {duration_s:g} s"
            within_memory(None, length / dx * 8 * 8.0, f"{cause} ({length / dx:.4g} samples)")
            event = (
                bump(self.length_m, self.height_m)
                if self.kind == "bump"
                else pothole(self.length_m, self.height_m, shape=self.shape)
            )
            profile = flat(length, dx).with_event(at_m, event)  # one track: across the road
            return WheelRoad(
                lay,
                v,
                profile=profile,
                start_m=reach,
                tracks=(0,) * len(lay.tracks),
                label=self.describe(),
            )
        if self.kind == "iso":
            two = 1 in lay.tracks
            dx = self.dx_m
            length = reach + v * duration_s + 4 * dx
            n = length / dx
            cause = (
                f"--road iso over --duration-s = {duration_s:g} s at --speed-mps = {v:g} m/s "
                f"and --dx-m = {dx:g} m ({n:.4g} samples)"
            )
            if n < 16:
                raise CLIError(
                    f"{cause}: an ISO road needs at least 16 samples; give a longer "
                    "--duration-s or a shorter --dx-m."
                )
            within_memory(None, n * _PROFILE_BYTES * (2 if two else 1), cause)
            try:
                if two:
                    coherence = "isotropic" if self.coherence == "isotropic" else _no_coherence
                    profile = two_tracks(
                        self.road_class,
                        length,
                        dx,
                        lay.track_m,
                        coherence=coherence,
                        seed=self.seed,
                    )
                else:
                    profile = iso8608(self.road_class, length, dx, seed=self.seed)
            except ValueError as exc:  # pragma: no cover - the flags are checked first
                raise CLIError(f"{cause}: {exc}") from None
            return WheelRoad(
                lay, v, profile=profile, start_m=profile.x[0] + reach, label=self.describe()
            )
        try:
            if self.path.suffix.lower() == ".csv":
                x, z = profile_columns(self.path)
                profile = read_profile(self.path, x=x, z=z, x_unit=self.units, z_unit=self.units)
            else:  # OpenCRG: the wheel tracks half the vehicle's track either side
                two = 1 in lay.tracks
                profile = read_profile(self.path, **({"track_m": lay.track_m} if two else {}))
        except (ValueError, OSError) as exc:
            raise CLIError(f"--road = {self.path}: {exc}") from None
        need = reach + v * duration_s
        if need > profile.length_m + 1e-9:
            raise CLIError(
                f"--road = {self.path}: the road is {profile.length_m:g} m long; a run of "
                f"--duration-s = {duration_s:g} s at --speed-mps = {v:g} m/s needs "
                f"{need:g} m (the wheels {reach:g} m apart included); give a shorter "
                "--duration-s or a lower --speed-mps."
            )
        tracks = lay.tracks if profile.n_tracks > 1 else (0,) * len(lay.tracks)
        return WheelRoad(
            lay,
            v,
            profile=profile,
            start_m=profile.x[0] + reach,
            tracks=tracks,
            label=self.describe(),
        )


def _no_coherence(n: np.ndarray) -> np.ndarray:
    """Zero coherence: independent left and right tracks."""
    return np.zeros_like(n)


def road_choice(args: argparse.Namespace, f: Mapping[str, object], duration_s: float) -> RoadChoice:
    """The road of the parsed flags, checked against each other.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments (to tell a flag given from its default).
    f : mapping of str to object
        The checked values of :data:`ROAD_INPUT_FLAGS` (:func:`~suspopt.cli.flags.flag_values`).
    duration_s : float
        The simulated time [s] (``--duration-s``).

    Returns
    -------
    RoadChoice

    Raises
    ------
    CLIError
        A flag of another road kind than ``--road``'s, or an event time not in
        ``[0, --duration-s)``.
    """
    road = f["--road"]
    kind = "file" if isinstance(road, Path) else str(road)
    for other, flags in KIND_FLAGS.items():
        if other == kind:
            continue
        for flag in flags:
            if given(args, flag):
                shown = "a road file" if other == "file" else other
                raise CLIError(
                    f"{flag} = {getattr(args, flag.lstrip('-').replace('-', '_'))}: is a flag "
                    f"of --road {shown}; the road is --road {road}."
                )
    v = float(f["--speed-mps"])  # type: ignore[arg-type]
    if kind in ("step", "bump", "pothole"):
        at_flag = f"--{kind}-at-s"
        at = float(f[at_flag])  # type: ignore[arg-type]
        if not at < duration_s:
            raise CLIError(
                f"{at_flag} = {at:g}: must lie in [0, --duration-s) = [0, {duration_s:g}) [s]."
            )
        if kind == "step":
            return RoadChoice("step", v, height_m=float(f["--step-mm"]) * 1e-3, at_s=at)  # type: ignore[arg-type]
        return RoadChoice(
            kind,
            v,
            height_m=float(f[f"--{kind}-mm"]) * 1e-3,  # type: ignore[arg-type]
            length_m=float(f[f"--{kind}-length-m"]),  # type: ignore[arg-type]
            at_s=at,
            shape=str(f["--pothole-shape"]),
        )
    if kind == "iso":
        return RoadChoice(
            "iso",
            v,
            road_class=str(f["--class"]),
            seed=f["--seed"],  # type: ignore[arg-type]
            dx_m=float(f["--dx-m"]),  # type: ignore[arg-type]
            coherence=str(f["--coherence"]),
        )
    units = str(f["--units"])
    if given(args, "--units") and road.suffix.lower() != ".csv":  # type: ignore[union-attr]
        raise CLIError(
            f"--units = {units}: is a flag of a CSV road file; {road} is an OpenCRG file, "
            "which states its own units."
        )
    return RoadChoice("file", v, path=road, units=units)  # type: ignore[arg-type]


@dataclass(frozen=True, eq=False)
class WheelRoad:
    """The road under each wheel of a vehicle: a step in time, or a profile at a speed.

    Attributes
    ----------
    layout : WheelLayout
        The vehicle's wheels, offsets as numbers [m] (:func:`suspopt.linear.wheel_layout`).
    speed_mps : float
        Forward speed [m/s], > 0.
    profile : RoadProfile or None
        The road in space (None for a step).
    start_m : float
        Where the first wheel is on ``profile`` at t = 0 [m].
    step : (float, float) or None
        A step of height [m] that the first wheel meets at a time [s]: the road is the
        height at the samples after ``time + offset / speed``, 0 up to it (None for a
        profile).
    tracks : tuple of int or None
        The profile track each wheel runs on (None: the layout's).
    label : str
        The road in words.
    wheel_profiles : tuple of RoadProfile or None
        One single-track profile per wheel, on the grid of :attr:`profile`, in place of
        its tracks (the effective road each wheel's tyre sees: :meth:`enveloped`).
    """

    layout: WheelLayout
    speed_mps: float
    profile: RoadProfile | None = None
    start_m: float = 0.0
    step: tuple[float, float] | None = None
    tracks: tuple[int, ...] | None = None
    label: str = ""
    wheel_profiles: tuple[RoadProfile, ...] | None = None

    def enveloped(self, tyre, model: Model) -> WheelRoad:
        """The road through each wheel's tyre envelopment filter (``[tyre]`` table).

        Each wheel gets the effective road of its track under a tyre of the table's free
        radius and of its own static deflection (:meth:`TyreConfig.static_deflections
        <suspopt.cli.config.spec.TyreConfig.static_deflections>`):
        :func:`suspopt.road.radial_spring` (the reference chapter's radial-spring tyre,
        §2.6) or :func:`suspopt.road.moving_average` over the contact length
        (:func:`suspopt.road.contact_length`).

        Parameters
        ----------
        tyre : TyreConfig
            The ``[tyre]`` table (``envelopment`` not ``"none"``, ``radius_m`` given).
        model : Model
            The vehicle (its static tyre deflections).

        Returns
        -------
        WheelRoad
            With :attr:`wheel_profiles` set.

        Raises
        ------
        CLIError
            A step in time (the filters act on a road in space).
        """
        if self.profile is None:
            raise CLIError(
                f"[tyre] envelopment = {tyre.envelopment!r}: the filter acts on a road in "
                "space, and --road step is a step in time; use --road bump, pothole, iso or "
                "a road file (or leave envelopment out)."
            )
        d0 = tyre.static_deflections(model)
        tracks = self.tracks if self.tracks is not None else self.layout.tracks
        made: dict[tuple[int, float], RoadProfile] = {}
        profiles = []
        for lab, track in zip(self.layout.labels, tracks, strict=True):
            key = (track, d0[lab])
            if key not in made:
                one = RoadProfile(self.profile.x, self.profile.track(track), self.profile.label)
                if tyre.envelopment == "radial_spring":
                    made[key] = radial_spring(
                        one,
                        radius_m=tyre.radius_m,
                        static_deflection_m=key[1],
                        n_springs=tyre.n_springs,
                    )
                else:
                    made[key] = moving_average(one, contact_length(tyre.radius_m, key[1]))
            profiles.append(made[key])
        what = tyre.envelopment.replace("_", "-")
        return replace(self, wheel_profiles=tuple(profiles), label=f"{self.label}, {what} tyre")

    @property
    def names(self) -> tuple[str, ...]:
        """The road-displacement inputs of the wheels (``zr[FL]``...; ``zr`` for one wheel)."""
        return tuple(f"zr{wheel_suffix(lab)}" for lab in self.layout.labels)

    @property
    def delays_s(self) -> tuple[float, ...]:
        """When each wheel meets what the first meets at t = 0: offset / speed [s]."""
        return tuple(o / self.speed_mps for o in self.layout.offsets_m)

    def signals(self, i0: int, i1: int, dt_s: float, n: int) -> dict[str, np.ndarray]:
        """``zr`` [m] and ``zr_dot`` [m/s] of every wheel at samples ``i0..i1`` of ``k dt_s``.

        Parameters
        ----------
        i0, i1 : int
            First and last sample (included) of the stretch, ``0 <= i0 <= i1 <= n``.
        dt_s : float
            The sample interval [s], > 0.
        n : int
            The last sample of the whole run (its grid is ``0, dt_s, ..., n dt_s``).

        Returns
        -------
        dict of str to numpy.ndarray
            Per wheel ``zr<wheel>`` and ``zr_dot<wheel>``, each of ``i1 - i0 + 1``
            samples: the values of the whole grid there. A step's velocity is
            :func:`numpy.gradient` of the whole grid (central differences with the
            neighbours beyond the stretch); a profile's is the speed times its slope
            (:meth:`~suspopt.road.RoadProfile.at_speed`).
        """
        out: dict[str, np.ndarray] = {}
        if self.step is not None:
            height, at = self.step
            j0, j1 = max(i0 - 1, 0), min(i1 + 1, n)
            t_ext = np.arange(j0, j1 + 1) * dt_s
            for name, delay in zip(self.names, self.delays_s, strict=True):
                zr_ext = height * (t_ext > at + delay)
                zr_dot = np.gradient(zr_ext, t_ext) if t_ext.size > 1 else np.zeros(1)
                out[name] = zr_ext[i0 - j0 : i0 - j0 + i1 - i0 + 1]
                out[name.replace("zr", "zr_dot", 1)] = zr_dot[i0 - j0 : i0 - j0 + i1 - i0 + 1]
            return out
        t = np.arange(i0, i1 + 1) * dt_s
        labels = self.layout.labels
        if self.wheel_profiles is not None:  # one effective road per wheel
            for i, (lab, wp) in enumerate(zip(labels, self.wheel_profiles, strict=True)):
                sig = self._stretch(t, wp).at_speed(
                    self.speed_mps,
                    t,
                    [self.layout.offsets_m[i]],
                    names=None if lab is None else [str(lab)],
                    start_m=self.start_m + self.speed_mps * t[0],
                )
                out.update({k: np.array(v) for k, v in sig.items()})
            return out
        prof = self._stretch(t, self.profile)
        sig = prof.at_speed(
            self.speed_mps,
            t,
            self.layout.offsets_m,
            tracks=self.tracks if self.tracks is not None else self.layout.tracks,
            names=None if labels == (None,) else [str(lab) for lab in labels],
            start_m=self.start_m + self.speed_mps * t[0],
        )
        return {k: np.array(v) for k, v in sig.items()}

    def _stretch(self, t: np.ndarray, p: RoadProfile) -> RoadProfile:
        """The part of profile ``p`` the wheels cover over ``t``, two samples more each side.

        The slope :meth:`~suspopt.road.RoadProfile.at_speed` takes (central differences)
        is then the whole profile's at every point used.
        """
        lo = self.start_m + self.speed_mps * t[0] - max(self.layout.offsets_m)
        hi = self.start_m + self.speed_mps * t[-1]
        dx = p.dx_m
        k0 = max(int(math.floor((lo - p.x[0]) / dx)) - 2, 0)
        k1 = min(int(math.ceil((hi - p.x[0]) / dx)) + 3, p.x.size)
        if k1 - k0 < 2 or (k0 == 0 and k1 == p.x.size):
            return p
        return RoadProfile(p.x[k0:k1], p.z[..., k0:k1], p.label)

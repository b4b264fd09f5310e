"""Vehicle facts a builder declares on its Model: wheel layout, corners, dampers.

What the analyses need to know about a vehicle beyond its equations lives on the Model,
declared by the builder that knows it (no module looks a vehicle up by its name):

* :class:`WheelLayout`: where the wheels run on the road (offsets behind the first axle,
  tracks, the distance between the tracks), as numbers or as CasADi expressions of the
  model's parameters ``p`` (``a + b``; :func:`suspopt.linear.wheel_layout` evaluates
  them);
* :class:`Corner`: per corner, its suspension spring and tyre parameters, its unsprung
  mass, the key of its static tyre load and its damper;
* :class:`DamperFacts`: per damper, the component, its relative displacement, velocity
  and force as expressions of the model's ``(x, u, w, p)``, the model's dynamics with the
  dampers' forces as free symbols (:class:`FreeForces`), and the model names of its
  parameters, states and input.

:class:`~suspopt.models.builder.ModelBuilder` collects them (``wheels``, ``corner``,
``damper``) and checks them when it builds the Model.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING

import casadi as ca

if TYPE_CHECKING:  # pragma: no cover
    from .component import Component

__all__ = ["Corner", "DamperFacts", "FreeForces", "WheelLayout"]


@dataclass(frozen=True)
class WheelLayout:
    """Where a vehicle's wheels run on the road.

    Attributes
    ----------
    labels : tuple of str or None
        Disturbance label of each wheel (``"FL"`` for ``zr[FL]``; None for plain ``zr``).
    offsets_m : tuple of float
        Distance of each wheel behind the first axle [m]. On a Model
        (:attr:`Model.layout`) they may be CasADi expressions of its parameters.
    tracks : tuple of int
        Track of each wheel (0 left, 1 right).
    track_m : float
        Distance between the two tracks [m] (for their coherence); an expression of the
        parameters on a Model.
    """

    labels: tuple[str | None, ...]
    offsets_m: tuple[float | ca.SX, ...]
    tracks: tuple[int, ...]
    track_m: float | ca.SX = 1.5

    def __post_init__(self) -> None:
        for f in ("labels", "offsets_m", "tracks"):
            object.__setattr__(self, f, tuple(getattr(self, f)))
        n = len(self.labels)
        if not n or len(self.offsets_m) != n or len(self.tracks) != n:
            raise ValueError(
                "WheelLayout: labels, offsets_m and tracks must have one entry per wheel "
                f"(at least one); got {len(self.labels)}, {len(self.offsets_m)} and "
                f"{len(self.tracks)}."
            )
        bad = [t for t in self.tracks if t not in (0, 1)]
        if bad:
            raise ValueError(
                f"WheelLayout: tracks must be 0 (left) or 1 (right); got {list(self.tracks)}."
            )
        if len(set(self.labels)) != n:
            raise ValueError(f"WheelLayout: duplicate wheel labels in {list(self.labels)}.")

    @property
    def is_numeric(self) -> bool:
        """Whether every offset and the track are numbers (not expressions)."""
        return not any(isinstance(v, ca.SX) for v in (*self.offsets_m, self.track_m))


@dataclass(frozen=True, eq=False)
class Corner:
    """The suspension facts of one corner of a vehicle.

    Attributes
    ----------
    spring : str
        Parameter name of the corner's suspension spring stiffness [N/m].
    tyre : str
        Parameter name of its tyre's vertical stiffness [N/m].
    unsprung_mass : casadi.SX
        The unsprung mass this corner's spring carries, an expression of ``p`` [kg]
        (half of a rigid axle's mass, for instance).
    static_load : str
        Key in :attr:`Model.static` of the corner's static tyre load (its ``tyre_force``
        output name).
    damper : DamperFacts or None
        The corner's damper (its entry of :attr:`Model.dampers`; None if none declared).
    """

    spring: str
    tyre: str
    unsprung_mass: ca.SX
    static_load: str
    damper: DamperFacts | None = None


@dataclass(frozen=True, eq=False)
class DamperFacts:
    """A damper of a vehicle as the builder attached it.

    Attributes
    ----------
    component : Component
        The damper component (``dampers.Coulomb(...)``, ``dampers.BoucWen(...)``...).
    defl, vel : casadi.SX
        Its relative displacement [m] and velocity [m/s] (upper point minus lower point),
        expressions of the model's ``(x, u, w, p)``.
    force : casadi.SX
        Its force on the upper body [N], as in ``xdot`` (``force_smooth``: the regularised
        one of ``xdot_smooth``, equal to ``force`` when the law needs none).
    force_smooth : casadi.SX
        See ``force``.
    free : FreeForces
        The model's dynamics with every declared damper's force a free symbol (shared by
        the dampers of a model): put another law in a damper's place by substituting it.
    params : Mapping[str, str]
        The component's parameters: local name -> model name (``"c_bump"`` ->
        ``"c_bump[front]"``).
    states : Mapping[str, str]
        The component's internal states: local name -> model state name
        (``"z_bw"`` -> ``"z_bw[FL]"``).
    input : str or None
        The model input of a semi-active damper's command; None for a passive damper.
    """

    component: Component
    defl: ca.SX
    vel: ca.SX
    force: ca.SX
    force_smooth: ca.SX
    free: FreeForces
    params: Mapping[str, str] = field(default_factory=dict)
    states: Mapping[str, str] = field(default_factory=dict)
    input: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", MappingProxyType(dict(self.params)))
        object.__setattr__(self, "states", MappingProxyType(dict(self.states)))


@dataclass(frozen=True, eq=False)
class FreeForces:
    """A model's dynamics with each declared damper's force a free symbol.

    Substituting each symbol by the damper's ``force`` (``force_smooth``) gives the
    model's ``xdot`` and ``y`` (``xdot_smooth`` and ``y_smooth``); substituting another
    law gives the vehicle with that law in the damper's place, exactly.

    Attributes
    ----------
    symbols : Mapping[str or None, casadi.SX]
        The force symbol of each damper by label [N].
    xdot, y : casadi.SX
        State derivative and outputs, expressions of ``(x, u, w, p)`` and the symbols.
    xdot_smooth, y_smooth : casadi.SX or None
        The same of the regularised dynamics (None when the model has none).
    """

    symbols: Mapping[str | None, ca.SX]
    xdot: ca.SX
    y: ca.SX
    xdot_smooth: ca.SX | None = None
    y_smooth: ca.SX | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "symbols", MappingProxyType(dict(self.symbols)))

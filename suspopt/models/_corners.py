"""Helpers shared by the multi-corner builders: a component per corner, names per corner."""

from __future__ import annotations

from collections.abc import Callable, Mapping

from .component import Component


def per_corner(
    where: str, what: str, value: Component | Mapping[str, Component], corners: tuple[str, ...]
) -> dict[str, Component]:
    """One component for every corner, or a dict naming exactly ``corners``."""
    if isinstance(value, Mapping):
        unknown = [k for k in value if k not in corners]
        missing = [k for k in corners if k not in value]
        if unknown or missing:
            parts = []
            if missing:
                parts.append(f"missing {', '.join(map(repr, missing))}")
            if unknown:
                parts.append(f"unknown {', '.join(map(repr, unknown))}")
            raise ValueError(
                f"{where}: {what} by corner must name exactly {', '.join(corners)}; "
                f"{'; '.join(parts)}."
            )
        return dict(value)
    if not isinstance(value, Component):
        raise TypeError(
            f"{where}: {what} must be a component (suspopt.models.dampers) or a dict of them "
            f"by corner ({', '.join(corners)}); got {type(value).__name__}."
        )
    return dict.fromkeys(corners, value)


def namer(group: str, seed_names: Mapping[str, str] | None = None) -> Callable[[str], str]:
    """Name a component's local parameters for a corner or an axle.

    A local name listed in ``seed_names`` takes the seed's symbol (``c`` -> ``c1``);
    any other becomes ``<local>[<group>]``.
    """
    seed_names = dict(seed_names or {})
    return lambda local: seed_names.get(local, f"{local}[{group}]")


def axle_namer(
    comps: Mapping[str, Component],
    corner: str,
    axle: tuple[str, str],
    axle_name: str,
    seed_names: Mapping[str, str],
) -> Callable[[str], str]:
    """Parameter names for ``corner``, shared by its axle where possible.

    Shared (``c1``, ``c_bump[front]``) when both corners of the axle have equal components,
    per corner (``c[FL]``) otherwise.
    """
    left, right = axle
    if comps[left] == comps[right]:
        return namer(axle_name, seed_names)
    return namer(corner)

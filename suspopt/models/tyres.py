"""Tyre components: the force between the road and a wheel.

A tyre is attached with the wheel as its upper point and the road as its lower point:
``defl`` is wheel minus road displacement, and the force it returns acts on the wheel,
positive upwards. That force is the dynamic tyre load of DESIGN.md, kt (zr - zu) +
ct (zr' - zu'), positive when the tyre is compressed beyond its static deflection.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .._validation import nonnegative, positive
from .core import Attachment, Component, ComponentContext, ParamInfo

__all__ = ["PointContact"]


@dataclass(frozen=True)
class PointContact(Component):
    """Point-contact tyre: a linear spring and an optional parallel damper.

    Parameters
    ----------
    kt : float
        Vertical tyre stiffness [N/m], > 0.
    ct : float
        Tyre damping coefficient [N s/m], >= 0 (default 0; the seed's c_t in eq. 2.7b).

    Examples
    --------
    >>> PointContact(kt=160e3)
    PointContact(kt=160000.0, ct=0.0)
    """

    kt: float
    ct: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "kt", positive("tyres.PointContact", "kt", self.kt, unit="N/m"))
        object.__setattr__(
            self, "ct", nonnegative("tyres.PointContact", "ct", self.ct, unit="N s/m")
        )

    def attach(self, defl: ca.SX, vel: ca.SX, ctx: ComponentContext) -> Attachment:
        """Build ``F = -kt defl - ct vel`` (force on the wheel)."""
        kt = ctx.param("kt", self.kt, ParamInfo("N/m", "tyre vertical stiffness"))
        ct = ctx.param("ct", self.ct, ParamInfo("N s/m", "tyre damping", 0.0, strict=False))
        return Attachment(force=-kt * defl - ct * vel)

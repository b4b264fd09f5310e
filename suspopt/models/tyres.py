"""Tyre components: the force between the road and a wheel.

A tyre is attached with the wheel as its upper point and the road as its lower point:
``defl`` is wheel minus road displacement, and the force it returns acts on the wheel,
positive upwards. That force is the dynamic tyre load of docs/design.md, kt (zr - zu) +
ct (zr' - zu'), positive when the tyre is compressed beyond its static deflection.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .._validation import nonnegative, positive
from .component import Attachment, Component, ComponentContext
from .core import ParamInfo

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
    lift_off : bool
        When True the tyre cannot pull the wheel down: the total force, static load plus
        dynamic force, stays >= 0 (the dynamic force is clipped at minus the static
        load), and an output ``airborne`` is 1 while the wheel is off the road, 0
        otherwise (its mean over a run is the fraction of time airborne). The model is
        then nonlinear. When False (default) the tyre is linear and may pull.

    Examples
    --------
    >>> PointContact(kt=160e3)
    PointContact(kt=160000.0, ct=0.0, lift_off=False)
    """

    kt: float
    ct: float = 0.0
    lift_off: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "kt", positive("tyres.PointContact", "kt", self.kt, unit="N/m"))
        object.__setattr__(
            self, "ct", nonnegative("tyres.PointContact", "ct", self.ct, unit="N s/m")
        )

    def attach(self, defl: ca.SX, vel: ca.SX, ctx: ComponentContext) -> Attachment:
        """Build ``F = -kt defl - ct vel`` (force on the wheel), clipped when lifting off.

        Parameters
        ----------
        defl : casadi.SX
            Wheel minus road displacement [m] (the tyre is attached with the wheel as its
            upper point).
        vel : casadi.SX
            Its rate, wheel minus road velocity [m/s].
        ctx : ComponentContext
            Declares the parameters, states and inputs under their model names.

        Returns
        -------
        Attachment
            The force on the wheel, positive upwards [N], and with ``lift_off`` the
            ``airborne`` output.
        """
        if not isinstance(self.lift_off, bool):
            raise TypeError(
                f"tyres.PointContact: lift_off must be True or False; got {self.lift_off!r}."
            )
        kt = ctx.param("kt", self.kt, ParamInfo("N/m", "tyre vertical stiffness"))
        ct = ctx.param("ct", self.ct, ParamInfo("N s/m", "tyre damping", 0.0, strict=False))
        force = -kt * defl - ct * vel
        if not self.lift_off:
            return Attachment(force=force)
        floor = -ctx.preload
        return Attachment(
            force=ca.fmax(force, floor), outputs={"airborne": ca.if_else(force < floor, 1, 0)}
        )

"""The component interface: a force element between two points of a vehicle.

A component (a damper law, a tyre) receives the relative displacement and velocity across
it, may own states, parameters and inputs, declared through its
:class:`ComponentContext`, and returns its force expression in an :class:`Attachment`
(:meth:`Component.attach`). :meth:`ModelBuilder.attach
<suspopt.models.builder.ModelBuilder.attach>` creates the context and collects the
attachment into the model.
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import casadi as ca

from .core import Constraint, ParamInfo

if TYPE_CHECKING:  # pragma: no cover
    from .builder import ModelBuilder
    from .channels import ActuatorChannel

__all__ = ["Attachment", "Component", "ComponentContext"]


@dataclass(frozen=True, eq=False)
class Attachment:
    """What a component contributes to a model once attached.

    Attributes
    ----------
    force : casadi.SX
        Force the component exerts on its upper body, positive upwards [N]. A damper
        between body and wheel returns the force on the body (DESIGN: ``damper_force``).
    force_smooth : casadi.SX or None
        A regularised force for variable-step integrators when ``force`` is non-smooth.
    state_rhs : tuple of casadi.SX
        Time derivatives of the states the component declared, in declaration order.
    constraints : tuple of Constraint
        Admissible set of the component's inputs.
    smoothing : str
        What ``force_smooth`` changes, in words (shown as ``Model.smoothing``).
    outputs : Mapping[str, casadi.SX]
        Extra outputs by local name (``"airborne"``); the builder appends the corner
        (``"airborne[FL]"``).
    channel : ActuatorChannel or None
        A semi-active component's declared channel (:mod:`suspopt.models.channels`;
        :meth:`ActuatorChannel.attachment` builds the whole attachment from it), which
        the builder collects into :attr:`Model.channels`.
    """

    force: ca.SX
    force_smooth: ca.SX | None = None
    state_rhs: tuple[ca.SX, ...] = ()
    constraints: tuple[Constraint, ...] = ()
    smoothing: str = ""
    outputs: Mapping[str, ca.SX] = field(default_factory=dict)
    channel: ActuatorChannel | None = None


class ComponentContext:
    """Hands a component its symbols: parameters, states and inputs, named for the model.

    A builder creates one context per component position (:meth:`ModelBuilder.attach`).

    Parameters
    ----------
    builder : ModelBuilder
        The builder that receives the declared parameters and inputs.
    rename : callable
        Maps the component's local parameter names (``"c"``) to model names (``"cs"``,
        ``"c[FL]"``).
    preload : casadi.SX or float
        The force the element carries at static equilibrium [N], positive when it pushes
        its upper body up (a tyre's static load); an expression of the parameters.
        Default 0.
    state_rename : callable, optional
        Maps local state and input names to model names; default ``rename``. States and
        inputs are never shared by the corners of an axle, parameters may be.
    vel : casadi.SX, optional
        The relative velocity across the component, needed only by a law that asks for
        its rate (:meth:`relative_acceleration`).

    Attributes
    ----------
    preload : casadi.SX or float
        As given.
    states : list of casadi.SX
        The states the component declared, in order.
    """

    def __init__(
        self,
        builder: ModelBuilder,
        rename: Callable[[str], str],
        preload: ca.SX | float = 0.0,
        state_rename: Callable[[str], str] | None = None,
        vel: ca.SX | None = None,
    ) -> None:
        self._builder = builder
        self._rename = rename
        self._state_rename = state_rename or rename
        self._vel = vel
        self.preload = preload
        self.states: list[ca.SX] = []

    def name(self, local: str) -> str:
        """The model-level name of a local name.

        Parameters
        ----------
        local : str
            The component's own name for a parameter (``"c"``).

        Returns
        -------
        str
            The name in the model (``"cs"``, ``"c[FL]"``).
        """
        return self._rename(local)

    def param(self, local: str, value: float, info: ParamInfo) -> ca.SX:
        """Declare a parameter and return its symbol.

        Parameters
        ----------
        local : str
            The component's name for it (``"c"``); the model name is ``rename(local)``.
        value : float
            Its default value, in ``info.unit``; checked against ``info``.
        info : ParamInfo
            Unit, meaning and admissible range.

        Returns
        -------
        casadi.SX
            The parameter's symbol (shared with a corner that declared the same name,
            value and meaning).
        """
        return self._builder.param(self._rename(local), value, info)

    def state(self, local: str) -> ca.SX:
        """Declare an internal state; its derivative goes in ``Attachment.state_rhs``.

        Parameters
        ----------
        local : str
            The component's name for it (``"z_bw"``); the model name is
            ``state_rename(local)`` (``"z_bw[FL]"``).

        Returns
        -------
        casadi.SX
            The state's symbol.
        """
        s = ca.SX.sym(self._state_rename(local))
        self.states.append(s)
        return s

    def input(self, local: str) -> ca.SX:
        """Declare a control input (e.g. a semi-active damper command).

        Named like a state, per corner (``u[FL]``): a command is never shared by the two
        corners of an axle, even where their parameters are.

        Parameters
        ----------
        local : str
            The component's name for it (``"u"``).

        Returns
        -------
        casadi.SX
            The input's symbol.
        """
        return self._builder.input(self._state_rename(local))

    def relative_acceleration(self) -> ca.SX:
        """A symbol for the rate of the component's ``vel`` [m/s²] (eq. 2.3 laws).

        The accelerations of the model depend on the component's force, so a force law
        that uses this symbol is implicit. :meth:`ModelBuilder.build` resolves it: the
        symbol is replaced everywhere by the root of ``a - d(vel)/dt = 0``, where
        d(vel)/dt = (d vel / d x) xdot is built from the model's own equations, found by
        Newton's method on the symbolic expressions (exact in one step when the
        equations are affine in ``a``). ``vel`` must depend on the model's states only.
        """
        if self._vel is None:
            raise ValueError(
                f"{self._builder.name}: this component needs its relative acceleration, "
                "which the builder did not provide (attach it with ModelBuilder.attach)."
            )
        return self._builder.relative_acceleration(self._vel, self._state_rename("acc"))


class Component(abc.ABC):
    """A force element between two points: a damper law, a tyre.

    Subclasses are frozen dataclasses validated at construction. ``attach`` receives the
    relative displacement ``defl`` (upper point minus lower point, positive in extension,
    the seed's x = x1 - x2) and its rate ``vel``, declares what it needs through ``ctx``
    and returns an :class:`Attachment`.
    """

    @abc.abstractmethod
    def attach(self, defl: ca.SX, vel: ca.SX, ctx: ComponentContext) -> Attachment:
        """Build the force expression.

        Parameters
        ----------
        defl : casadi.SX
            Relative displacement across the component, upper point minus lower point,
            positive in extension [m].
        vel : casadi.SX
            Its rate, ``d(defl)/dt`` [m/s].
        ctx : ComponentContext
            Declares the component's parameters, states and inputs under their model
            names.

        Returns
        -------
        Attachment
            The force on the upper body and what else the component contributes.
        """

"""The declared actuator channel of a semi-active component: one description, every consumer.

A semi-active damper (a valve, an MR or ER damper, an on-off damper) is one component
class. Its :meth:`~suspopt.models.component.Component.attach` returns, beside its force, an
:class:`ActuatorChannel` in :attr:`Attachment.channel <suspopt.models.component.Attachment>`
that says everything a controller, an observer or an MPC needs, and nothing they must
guess from names:

- the command input and what it means (``command``, a word of the component's choice:
  ``"coefficient"``, ``"force"``, ``"level"``, ``"voltage"``, ``"field"``...) and its
  range (``lower``, ``upper``; none for a force request, whose range is the band);
- the laws, as CasADi expressions of the damper's relative velocity, written with the
  signal symbol :data:`VELOCITY` (and the input, the lag state, the parameters and, for
  a damper with internal states such as an MR damper, those states): the realised force
  on the body, the two ends of the admissible band at the present state (``soft_law``
  at the soft end of the command, ``hard_law`` at the hard end) and the force asked for;
- the first-order lag of the command, if any (:class:`Lag`: state, target, time
  constant);
- the parameters by role (``{"c_min": c_min, "c_max": c_max, "tau": tau}`` for a
  coefficient band; a damper whose band is -c v for c in [c_min, c_max] declares the
  roles ``c_min`` and ``c_max``);
- and its own inverse: for each command kind it takes directly (``"force"`` always, and
  e.g. ``"level"``), the input that realises a request, an expression of the signal
  symbols :data:`REQUEST` (the request, in the unit of that kind), :data:`VELOCITY`,
  :data:`SOFT` and :data:`HARD` (the band's ends as measured) and :data:`V_GUARD` (the
  velocity below which a division by the velocity is guarded; its value belongs to
  :mod:`suspopt.control.commands`). The native kind's inverse is the identity.

:meth:`ActuatorChannel.attachment` builds the component's :class:`Attachment` from the
channel: the force and the outputs ``damper_force_req``, ``damper_force_soft``,
``damper_force_hard`` (the laws at the attached velocity) and the constraints
``semi_active[<input>].<command>.lower|upper`` (the range, or the band for a force
request). :meth:`ModelBuilder.build <suspopt.models.builder.ModelBuilder.build>` collects
the channels into :attr:`Model.channels`, in input order, with the corner and the model's
output names of the damper's signals filled in (:meth:`ActuatorChannel.resolved`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import casadi as ca

from .component import Attachment
from .core import Constraint

__all__ = [
    "HARD",
    "REQUEST",
    "SOFT",
    "VELOCITY",
    "V_GUARD",
    "ActuatorChannel",
    "Lag",
]

#: The damper's relative velocity [m/s] (``damper_vel``, positive in extension), the
#: symbol a channel's laws and inverses are written in.
VELOCITY = ca.SX.sym("v")
#: A request, in the unit of the command kind an inverse is for.
REQUEST = ca.SX.sym("request")
#: The force at the soft end of the band at the present state [N] (``damper_force_soft``).
SOFT = ca.SX.sym("f_soft")
#: The force at the hard end of the band at the present state [N] (``damper_force_hard``).
HARD = ca.SX.sym("f_hard")
#: The velocity [m/s] below which an inverse guards a division by the velocity (its
#: value is :data:`suspopt.control.commands.V_EPS`).
V_GUARD = ca.SX.sym("v_guard")


@dataclass(frozen=True, eq=False)
class Lag:
    """A first-order lag of a damper's command: ``tau state' = target - state``.

    Attributes
    ----------
    state : casadi.SX
        The lag state's symbol (from :meth:`ComponentContext.state`).
    target : casadi.SX
        What it relaxes to, an expression of the input, :data:`VELOCITY` and the
        parameters.
    tau : casadi.SX
        The time constant [s], an expression of the parameters.
    """

    state: ca.SX
    target: ca.SX
    tau: ca.SX

    @property
    def name(self) -> str:
        """The lag state's name in the model (``c_sa[FL]``...)."""
        return self.state.name()

    def rhs(self, vel: ca.SX) -> ca.SX:
        """The state's derivative at the relative velocity ``vel`` (an expression).

        Parameters
        ----------
        vel : casadi.SX
            The damper's relative velocity [m/s], substituted for :data:`VELOCITY` in the
            target.

        Returns
        -------
        casadi.SX
            (target - state) / tau, in the state's unit per second.
        """
        return ca.substitute((self.target - self.state) / self.tau, VELOCITY, vel)


@dataclass(frozen=True, eq=False)
class ActuatorChannel:
    """One semi-active damper as every consumer sees it (see the module docstring).

    Attributes
    ----------
    symbol : casadi.SX
        The command input's symbol (from :meth:`ComponentContext.input`).
    command : str
        What the input means (the native command kind), e.g. ``"coefficient"``.
    unit : str
        The input's unit, e.g. ``"N s/m"``.
    vel : casadi.SX
        The relative velocity across the damper in the model (the ``vel`` of ``attach``).
    force_law, soft_law, hard_law, requested_law : casadi.SX
        Realised force, the band's soft and hard ends and the requested force, on the
        body [N], expressions of :data:`VELOCITY` (and the input, the lag state, the
        parameters, internal states).
    inverse : Mapping[str, casadi.SX]
        Command kind -> the input realising a request of that kind, an expression of
        :data:`REQUEST`, :data:`VELOCITY`, :data:`SOFT`, :data:`HARD`, :data:`V_GUARD`
        and the parameters; must name ``"force"`` (the native kind is added as the
        identity unless given).
    lower, upper : casadi.SX or float or None
        Range of the input, expressions of the parameters; None for a force request
        (its range is the band).
    lag : Lag or None
        The command's first-order lag.
    roles : Mapping[str, casadi.SX]
        Parameters by role (``c_min``, ``c_max``, ``tau``...).
    corner : str or None
        Set by the builder: the corner (None in a single-corner model).
    force, velocity, requested, soft, hard : str
        Set by the builder: the model's output names of the realised force, the relative
        velocity, the requested force and the band's ends (``damper_force[FL]``,
        ``damper_vel[FL]``, ``damper_force_req[FL]``, ``damper_force_soft[FL]``,
        ``damper_force_hard[FL]``); ``""`` where the builder has no such output.
    """

    symbol: ca.SX
    command: str
    unit: str
    vel: ca.SX
    force_law: ca.SX
    soft_law: ca.SX
    hard_law: ca.SX
    requested_law: ca.SX
    inverse: Mapping[str, ca.SX]
    lower: ca.SX | float | None = None
    upper: ca.SX | float | None = None
    lag: Lag | None = None
    roles: Mapping[str, ca.SX] = field(default_factory=dict)
    corner: str | None = None
    force: str = ""
    velocity: str = ""
    requested: str = ""
    soft: str = ""
    hard: str = ""

    def __post_init__(self) -> None:
        where = "ActuatorChannel"
        if not isinstance(self.command, str) or not self.command.isidentifier():
            raise ValueError(
                f"{where}: command must be a word naming what the input means "
                f"(e.g. 'coefficient', 'voltage'); got {self.command!r}."
            )
        if (self.lower is None) != (self.upper is None):
            raise ValueError(f"{where}: give both lower and upper, or neither (a force request).")
        if self.lower is None and self.command != "force":
            raise ValueError(
                f"{where}: a {self.command!r} command needs its range (lower, upper); only "
                "a force request takes the band as its range."
            )
        inv = dict(self.inverse)
        inv.setdefault(self.command, REQUEST)
        if "force" not in inv:
            raise ValueError(
                f"{where}: inverse must say which input realises a force request "
                f"(inverse['force']); got kinds {sorted(inv)}."
            )
        for kind, expr in inv.items():
            if ca.depends_on(ca.SX(expr), self.symbol):
                raise ValueError(
                    f"{where}: inverse[{kind!r}] depends on the input itself; write it in "
                    "REQUEST, VELOCITY, SOFT, HARD, V_GUARD and the parameters."
                )
        object.__setattr__(self, "inverse", MappingProxyType(inv))
        object.__setattr__(self, "roles", MappingProxyType(dict(self.roles)))

    # ----------------------------------------------------------------- names
    @property
    def input(self) -> str:
        """The command input's name in the model (``u``, ``u[FL]``)."""
        return self.symbol.name()

    @property
    def lag_state(self) -> str | None:
        """The lag state's name, or None without a lag."""
        return None if self.lag is None else self.lag.name

    @property
    def params(self) -> Mapping[str, str]:
        """Parameter names by role (``{"c_min": "c_min[front]", ...}``)."""
        return MappingProxyType({k: v.name() for k, v in self.roles.items()})

    @property
    def c_min(self) -> str | None:
        """Name of the soft coefficient of a coefficient band [N s/m], else None."""
        return self.params.get("c_min")

    @property
    def c_max(self) -> str | None:
        """Name of the hard coefficient of a coefficient band [N s/m], else None."""
        return self.params.get("c_max")

    @property
    def tau(self) -> str | None:
        """Name of the lag's time-constant parameter [s], when the lag has one."""
        return self.params.get("tau")

    @property
    def constraint_names(self) -> tuple[str, str]:
        """The names of the two constraints :meth:`attachment` declares on the input."""
        name = f"semi_active[{self.input}].{self.command}"
        return f"{name}.lower", f"{name}.upper"

    def admissible(self, u, soft, hard) -> ca.SX:
        """The input ``u`` projected onto its admissible set, as a CasADi expression.

        A ranged input is clipped to [``lower``, ``upper``]; a force request to the band
        between the soft and the hard force at the present state.

        Parameters
        ----------
        u : casadi.SX or float
            The input (a channel's command, in its ``unit``).
        soft, hard : casadi.SX or float
            The band's ends at the present state [N] (``damper_force_soft``,
            ``damper_force_hard``); read for a force request only.

        Returns
        -------
        casadi.SX
            The nearest admissible input, an expression of ``u``, the band and the
            parameters.
        """
        u = ca.SX(u)
        if self.lower is None:
            lo, hi = ca.fmin(soft, hard), ca.fmax(soft, hard)
        else:
            lo, hi = ca.SX(self.lower), ca.SX(self.upper)
        return ca.fmin(ca.fmax(u, lo), hi)

    @property
    def coefficient_band(self) -> bool:
        """Whether the band is -c v for c in [c_min, c_max] (roles ``c_min``, ``c_max``)."""
        return "c_min" in self.roles and "c_max" in self.roles

    def bounds(self, params) -> tuple[float, float]:
        """``(c_min, c_max)`` [N s/m] from a mapping of parameter values (coefficient band).

        Parameters
        ----------
        params : Mapping[str, float]
            Parameter values by model name (``Model.params``, ``Plant.values``); must hold
            the channel's ``c_min`` and ``c_max`` parameters.

        Returns
        -------
        tuple of float
            The soft and hard coefficient [N s/m].

        Raises
        ------
        ValueError
            The channel has no coefficient band (measured curves, MR damper).
        """
        if not self.coefficient_band:
            raise ValueError(
                f"ActuatorChannel.bounds: the {self.command!r}-commanded damper {self.input!r} "
                f"has no coefficient band; read its band from the outputs {self.soft!r} and "
                f"{self.hard!r}."
            )
        return float(params[self.c_min]), float(params[self.c_max])

    # ------------------------------------------------------------ expressions
    def at(self, expr: ca.SX, vel: ca.SX | None = None) -> ca.SX:
        """``expr`` with :data:`VELOCITY` replaced by ``vel`` (default the model's).

        Parameters
        ----------
        expr : casadi.SX
            One of the channel's laws (``force_law``, ``soft_law``, ...), in :data:`VELOCITY`.
        vel : casadi.SX, optional
            The velocity to put in [m/s]; default :attr:`vel`, the damper's relative velocity
            in the model's states.

        Returns
        -------
        casadi.SX
        """
        return ca.substitute(ca.SX(expr), VELOCITY, self.vel if vel is None else vel)

    def band_depends_on_velocity_only(self, p: ca.SX) -> bool:
        """Whether the band's ends depend on :data:`VELOCITY` and the parameters ``p`` only.

        Parameters
        ----------
        p : casadi.SX
            The model's parameter vector (``Model.p``).

        Returns
        -------
        bool
            True when no state (e.g. a hysteresis state) enters the soft or hard law, so the
            band is known from the measured velocity alone.
        """
        both = ca.vertcat(self.soft_law, self.hard_law)
        known = [VELOCITY, *ca.symvar(p)]
        return all(any(ca.is_equal(s, k) for k in known) for s in ca.symvar(both))

    def attachment(
        self,
        *,
        state_rhs: tuple[ca.SX, ...] = (),
        outputs: Mapping[str, ca.SX] | None = None,
    ) -> Attachment:
        """The component's :class:`Attachment`: force, outputs, constraints and this channel.

        Parameters
        ----------
        state_rhs : tuple of casadi.SX
            The derivatives of the component's states in declaration order (with the lag
            state's, :meth:`Lag.rhs`, at its place).
        outputs : Mapping[str, casadi.SX], optional
            Extra outputs of the component, by base name.

        Notes
        -----
        The constraints are ``semi_active[<input>].<command>.lower`` and ``.upper``
        (expressions >= 0): input - lower and upper - input, or for a force request the
        request minus the band's lower end and its upper end minus the request [N].
        """
        u = self.symbol
        if self.lower is None:
            soft, hard = self.at(self.soft_law), self.at(self.hard_law)
            lo, hi = u - ca.fmin(soft, hard), ca.fmax(soft, hard) - u
        else:
            lo, hi = u - self.lower, self.upper - u
        lower, upper = self.constraint_names
        return Attachment(
            force=self.at(self.force_law),
            state_rhs=tuple(state_rhs),
            constraints=(
                Constraint(lower, lo, 0.0, math.inf),
                Constraint(upper, hi, 0.0, math.inf),
            ),
            outputs={
                "damper_force_req": self.at(self.requested_law),
                "damper_force_soft": self.at(self.soft_law),
                "damper_force_hard": self.at(self.hard_law),
                **dict(outputs or {}),
            },
            channel=self,
        )

    def resolved(self, corner: str | None, output_names, substitute=None) -> ActuatorChannel:
        """The channel with its corner and the model's output names (used by the builder).

        Parameters
        ----------
        corner : str or None
            The corner label the damper sits at (``"FL"``), None in a single-corner model.
        output_names : sequence of str
            The built model's output names; the channel's signal names are looked up there.
        substitute : callable, optional
            Maps an expression to its model form (the builder's resolution of relative
            accelerations), applied to every expression.

        Returns
        -------
        ActuatorChannel
        """
        sfx = "" if corner is None else f"[{corner}]"
        names = set(output_names)

        def out(base: str) -> str:
            n = f"{base}{sfx}"
            return n if n in names else ""

        sub = substitute or (lambda e: e)
        lag = self.lag
        if lag is not None and substitute is not None:
            lag = Lag(lag.state, sub(lag.target), lag.tau)
        return replace(
            self,
            vel=sub(self.vel),
            force_law=sub(self.force_law),
            soft_law=sub(self.soft_law),
            hard_law=sub(self.hard_law),
            requested_law=sub(self.requested_law),
            inverse={k: sub(v) for k, v in self.inverse.items()},
            lag=lag,
            corner=corner,
            force=out("damper_force"),
            velocity=out("damper_vel"),
            requested=out("damper_force_req"),
            soft=out("damper_force_soft"),
            hard=out("damper_force_hard"),
        )

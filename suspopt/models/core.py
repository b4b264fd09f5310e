"""The symbolic :class:`Model` every analysis consumes, and the component interface.

A :class:`Model` holds CasADi symbols ``x, u, w, p`` and the expressions ``xdot`` and
``y`` built from them, with a name for every entry. Vehicle builders (``quarter_car``,
``single_dof``, ...) wire kinematics and *components* (dampers, tyres); a component
receives the relative displacement and velocity across it, may own states, parameters
and inputs, and returns its force expression (:class:`Component`, :class:`Attachment`).

Every physical constant is an entry of ``p``, so derivatives with respect to ``ks``,
``cs``, ... are exact. States are deviations from static equilibrium: gravity balances
the static spring and tyre preloads and drops out of the equations of motion.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from .._validation import known_keys, real_scalar
from .facts import Corner, DamperFacts, FreeForces, WheelLayout

if TYPE_CHECKING:  # pragma: no cover
    from ..linear.statespace import StateSpace
    from .channels import ActuatorChannel

__all__ = [
    "Attachment",
    "Component",
    "ComponentContext",
    "Constraint",
    "Model",
    "ModelBuilder",
    "ParamInfo",
]


@dataclass(frozen=True)
class ParamInfo:
    """Unit, meaning and admissible range of one model parameter.

    Parameters
    ----------
    unit : str
        SI unit, e.g. ``"N/m"``.
    doc : str
        One-line meaning.
    lower : float
        Lower bound of the admissible range.
    strict : bool
        ``True`` when the bound itself is excluded (masses, stiffnesses: ``> 0``).
    """

    unit: str
    doc: str
    lower: float = 0.0
    strict: bool = True

    def rule(self) -> str:
        """The admissible range as text, e.g. ``'finite and > 0 [kg]'``."""
        op = ">" if self.strict else ">="
        bound = "" if self.lower == -math.inf else f" and {op} {self.lower:g}"
        return f"finite{bound} [{self.unit}]"

    def admits(self, value: float) -> bool:
        """Whether ``value`` lies in the admissible range.

        Parameters
        ----------
        value : float
            A candidate value of the parameter, in its unit (``unit``). NaN and
            infinities are never admissible.

        Returns
        -------
        bool
            ``True`` when ``value`` is finite and above ``lower`` (or equal to it when
            ``strict`` is False).
        """
        if not math.isfinite(value):
            return False
        return value > self.lower if self.strict else value >= self.lower


@dataclass(frozen=True)
class Constraint:
    """An admissible set ``lower <= expr <= upper`` on the model's inputs.

    Semi-active dampers use it to state that the force can only dissipate; passive
    models have none.

    Parameters
    ----------
    name : str
        Name of the constraint, e.g. ``"semi_active[u].c.lower"``.
    expr : casadi.SX
        The constrained quantity, an expression of the model's ``x, u, w, p``.
    lower, upper : float
        Bounds on ``expr``, in its unit; ``-inf`` / ``inf`` (the defaults) leave that
        side free.
    """

    name: str
    expr: ca.SX
    lower: float = -math.inf
    upper: float = math.inf


@dataclass(frozen=True, eq=False)
class Model:
    """A vehicle or damper model: CasADi symbols, expressions and names.

    Build one with a builder such as :func:`suspopt.models.quarter_car`; all fields are
    read-only. ``ode`` and ``out`` are derived CasADi Functions of ``(x, u, w, p)``.

    Attributes
    ----------
    name : str
        Which builder made it, e.g. ``"quarter_car"``.
    x, u, w, p : casadi.SX
        Column vectors of states, control inputs, road inputs (disturbances) and
        parameters.
    xdot, y : casadi.SX
        State derivative and outputs as expressions of ``(x, u, w, p)``.
    state_names, input_names, disturbance_names, output_names, param_names : tuple of str
        Names of the entries of ``x, u, w, y, p``, in order.
    params : Mapping[str, float]
        Default value of each parameter (SI units).
    param_info : Mapping[str, ParamInfo]
        Unit, meaning and admissible range of each parameter.
    constraints : tuple of Constraint
        The admissible set of the control inputs (empty for passive models).
    channels : tuple of ActuatorChannel
        The semi-active dampers, as their components declared them, in input order, with
        their corner and output names (:mod:`suspopt.models.channels`; empty for passive
        models).
    xdot_smooth, y_smooth : casadi.SX or None
        The regularised dynamics handed to variable-step integrators when a component
        law is non-smooth (``None`` when ``xdot`` is smooth already).
    smoothing : str
        What the regularisation does, in words (empty when there is none).
    corners : tuple of str
        Corner labels of the model (empty for a single-corner model).
    static : Mapping[str, casadi.SX]
        Static quantities as expressions of ``p``: each tyre's static load [N], keyed by
        its ``tyre_force`` output name (see :meth:`static_loads`).
    layout : WheelLayout or None
        Where the wheels run on the road, offsets and track as expressions of ``p``
        (:func:`suspopt.linear.wheel_layout` evaluates it); None when not declared.
    corner_table : Mapping[str or None, Corner]
        Each corner's spring, tyre, unsprung mass, static-load key and damper (key None
        in a single-corner model); empty when not declared.
    dampers : Mapping[str or None, DamperFacts]
        Each damper the builder declared, by label (its corner, or ``"fifth_wheel"``).
    """

    name: str
    x: ca.SX
    u: ca.SX
    w: ca.SX
    p: ca.SX
    xdot: ca.SX
    y: ca.SX
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    disturbance_names: tuple[str, ...]
    output_names: tuple[str, ...]
    param_names: tuple[str, ...]
    params: Mapping[str, float]
    param_info: Mapping[str, ParamInfo]
    constraints: tuple[Constraint, ...] = ()
    channels: tuple[ActuatorChannel, ...] = ()
    xdot_smooth: ca.SX | None = None
    y_smooth: ca.SX | None = None
    smoothing: str = ""
    corners: tuple[str, ...] = field(default=())
    static: Mapping[str, ca.SX] = field(default_factory=dict)
    layout: WheelLayout | None = None
    corner_table: Mapping[str | None, Corner] = field(default_factory=dict)
    dampers: Mapping[str | None, DamperFacts] = field(default_factory=dict)

    def __post_init__(self) -> None:
        sizes = {
            "x/state_names": (self.x.numel(), len(self.state_names)),
            "u/input_names": (self.u.numel(), len(self.input_names)),
            "w/disturbance_names": (self.w.numel(), len(self.disturbance_names)),
            "p/param_names": (self.p.numel(), len(self.param_names)),
            "y/output_names": (self.y.numel(), len(self.output_names)),
            "xdot/x": (self.xdot.numel(), self.x.numel()),
        }
        for what, (a, b) in sizes.items():
            if a != b:
                raise ValueError(f"Model: sizes of {what} differ ({a} != {b}).")
        names = self.state_names + self.input_names + self.disturbance_names
        for group in (names, self.output_names, self.param_names):
            dup = {n for n in group if group.count(n) > 1}
            if dup:
                raise ValueError(f"Model: duplicate names {sorted(dup)}.")
        if set(self.params) != set(self.param_names) or set(self.param_info) != set(
            self.param_names
        ):
            raise ValueError("Model: params and param_info must list exactly param_names.")
        object.__setattr__(self, "params", MappingProxyType(dict(self.params)))
        object.__setattr__(self, "param_info", MappingProxyType(dict(self.param_info)))
        for f in ("static", "corner_table", "dampers"):
            object.__setattr__(self, f, MappingProxyType(dict(getattr(self, f))))

    # ------------------------------------------------------------------ sizes
    @property
    def nx(self) -> int:
        """Number of states."""
        return self.x.numel()

    @property
    def nu(self) -> int:
        """Number of control inputs."""
        return self.u.numel()

    @property
    def nw(self) -> int:
        """Number of disturbances (road inputs)."""
        return self.w.numel()

    @property
    def ny(self) -> int:
        """Number of outputs."""
        return self.y.numel()

    # ---------------------------------------------------------- derived Functions
    @cached_property
    def ode(self) -> ca.Function:
        """``xdot = ode(x, u, w, p)`` as a casadi.Function."""
        return ca.Function(
            "ode", [self.x, self.u, self.w, self.p], [self.xdot], ["x", "u", "w", "p"], ["xdot"]
        )

    @cached_property
    def out(self) -> ca.Function:
        """``y = out(x, u, w, p)`` as a casadi.Function."""
        return ca.Function(
            "out", [self.x, self.u, self.w, self.p], [self.y], ["x", "u", "w", "p"], ["y"]
        )

    @cached_property
    def jacobians(self) -> ca.Function:
        """Exact Jacobians ``(A, Bu, Bw, C, Du, Dw) = jacobians(x, u, w, p)``."""
        v = (self.x, self.u, self.w)
        exprs = [ca.jacobian(self.xdot, s) for s in v] + [ca.jacobian(self.y, s) for s in v]
        return ca.Function(
            "jacobians",
            [self.x, self.u, self.w, self.p],
            exprs,
            ["x", "u", "w", "p"],
            ["A", "Bu", "Bw", "C", "Du", "Dw"],
        )

    @cached_property
    def is_linear(self) -> bool:
        """Whether ``xdot`` and ``y`` are affine in ``(x, u, w)`` (then ``linearize`` is exact).

        A constant Jacobian is not enough: piecewise-constant laws (an ideal ``sign``) have a
        zero derivative almost everywhere. The expressions must also equal their first-order
        expansion at a few points of realistic size (default parameters).
        """
        xuw = ca.vertcat(self.x, self.u, self.w)
        expr = ca.vertcat(self.xdot, self.y)
        jac = ca.jacobian(expr, xuw)
        if ca.depends_on(jac, xuw):
            return False
        f = ca.Function("affine", [xuw, self.p], [expr, jac])
        p = self.param_values()
        f0, J = (np.array(m, dtype=float) for m in f(np.zeros(xuw.numel()), p))
        rng = np.random.default_rng(0)
        for scale in (1e-3, 0.1):
            z = scale * rng.standard_normal(xuw.numel())
            fz = np.array(f(z, p)[0], dtype=float)
            lin = f0 + J @ z[:, None]
            if not np.allclose(fz, lin, rtol=1e-9, atol=1e-9 * (1.0 + np.abs(lin).max())):
                return False
        return True

    @property
    def is_smooth(self) -> bool:
        """Whether the dynamics need no regularisation for variable-step integrators."""
        return self.xdot_smooth is None

    # ------------------------------------------------------------- parameters
    def param_values(
        self, params: Mapping[str, float] | None = None, *, where: str = ""
    ) -> np.ndarray:
        """The numeric parameter vector: defaults overridden by ``params``.

        Parameters
        ----------
        params : dict, optional
            Values by parameter name [SI units].
        where : str
            Who is asking, for error messages (default: the model's name).

        Returns
        -------
        ndarray
            Shape (n_params,), in the order of ``param_names``.

        Raises
        ------
        ValueError
            An unknown name or a value outside its admissible range.
        """
        where = where or self.name
        values = dict(self.params)
        if params:
            known_keys(where, "parameter", params, self.param_names)
            for k, v in params.items():
                values[k] = _checked_param(where, k, v, self.param_info[k])
        return np.array([values[n] for n in self.param_names], dtype=float)

    def with_params(self, **values: float) -> Model:
        """A copy with new default parameter values (validated; unknown names raise).

        Examples
        --------
        >>> from suspopt.models import quarter_car, dampers
        >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
        >>> car.with_params(ks=20e3).params["ks"]
        20000.0
        """
        unknown = [k for k in values if k not in self.param_info]
        if unknown:
            raise TypeError(
                f"{self.name}.with_params: unknown parameter {', '.join(map(repr, unknown))}; "
                f"available: {', '.join(self.param_names)}."
            )
        new = dict(self.params)
        for k, v in values.items():
            new[k] = _checked_param(f"{self.name}.with_params", k, v, self.param_info[k])
        return _replace(self, params=new)

    def smoothed(self) -> Model:
        """The model whose dynamics are its regularised ones (itself when it has none).

        ``xdot_smooth`` / ``y_smooth`` become ``xdot`` / ``y``, for a consumer that wants
        the smooth law throughout (a gradient-based optimiser over a simulated record);
        the result has no further smooth form and keeps everything else.

        Returns
        -------
        Model

        Examples
        --------
        >>> from suspopt.models import quarter_car, dampers
        >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
        ...                   damper=dampers.Coulomb(F0=200.0, v_eps=0.0))
        >>> car.xdot_smooth is not None, car.smoothed().xdot_smooth is None
        (True, True)
        """
        if self.xdot_smooth is None:
            return self
        return _replace(
            self,
            xdot=self.xdot_smooth,
            y=self.y if self.y_smooth is None else self.y_smooth,
            xdot_smooth=None,
            y_smooth=None,
            smoothing="",
        )

    def static_loads(self, params: Mapping[str, float] | None = None) -> dict[str, float]:
        """Static load of each tyre [N], by its ``tyre_force`` output name.

        Parameters
        ----------
        params : dict, optional
            Parameter values overriding the defaults.

        Returns
        -------
        dict
            ``{"tyre_force[FL]": load, ...}``; the loads add up to the vehicle's weight.
        """
        pp = self.param_values(params, where=f"{self.name}.static_loads")
        if not self.static:
            return {}
        fn = ca.Function("static", [self.p], list(self.static.values()))
        return {
            k: float(v)
            for k, v in zip(self.static, fn(pp) if len(self.static) > 1 else [fn(pp)], strict=True)
        }

    # --------------------------------------------------------- operating point
    def vector(self, kind: str, values, *, where: str = "") -> np.ndarray:
        """A numeric state/input/disturbance vector from ``None``, an array or a dict by name.

        Parameters
        ----------
        kind : {"x", "u", "w"}
            Which vector: states, control inputs or disturbances (road inputs).
        values : None, array_like or dict
            ``None`` for zeros; an array of all entries in the order of
            ``state_names`` / ``input_names`` / ``disturbance_names``; or a dict by
            name, whose missing entries are zero [SI units].
        where : str
            Who is asking, for error messages (default: the model's name).

        Returns
        -------
        ndarray
            Shape (n,), with n the number of states, inputs or disturbances.

        Raises
        ------
        ValueError
            An unknown name, a wrong length or a value that is not finite.
        """
        names = {"x": self.state_names, "u": self.input_names, "w": self.disturbance_names}[kind]
        where = where or self.name
        if values is None:
            return np.zeros(len(names))
        if isinstance(values, Mapping):
            known_keys(where, {"x": "state", "u": "input", "w": "disturbance"}[kind], values, names)
            out = np.zeros(len(names))
            for k, v in values.items():
                out[names.index(k)] = real_scalar(where, f"{kind}[{k!r}]", v)
            return out
        arr = np.asarray(values, dtype=float).reshape(-1)
        if arr.size != len(names):
            raise ValueError(
                f"{where}: {kind} must have {len(names)} entries ({', '.join(names)}); "
                f"got {arr.size}."
            )
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{where}: {kind} must be finite; got {arr!r}.")
        return arr

    def equilibrium(self, u=None, w=None, params: Mapping[str, float] | None = None) -> np.ndarray:
        """The state at rest for constant inputs ``u`` and ``w`` [SI units].

        States are deviations from static equilibrium, so with zero inputs this is the
        origin; otherwise the nonlinear equations ``xdot = 0`` are solved by Gauss-Newton
        from the origin with least-norm steps, so that where the rest states form a set (a
        hysteretic damper's internal states have a line of them) the one nearest the
        origin is returned.

        Parameters
        ----------
        u, w : array_like or dict, optional
            Constant control inputs and disturbances (default zero).
        params : dict, optional
            Parameter values overriding the defaults.

        Returns
        -------
        ndarray
            The rest state, shape (n_states,).

        Raises
        ------
        SolverError
            Gauss-Newton found no rest state.
        """
        uu = self.vector("u", u, where=f"{self.name}.equilibrium")
        ww = self.vector("w", w, where=f"{self.name}.equilibrium")
        pp = self.param_values(params, where=f"{self.name}.equilibrium")
        x0 = np.zeros(self.nx)
        res = np.asarray(self.ode(x0, uu, ww, pp)).ravel()
        if np.max(np.abs(res), initial=0.0) <= 1e-12:
            return x0
        from ..errors import SolverError

        # Gauss-Newton from the origin with least-norm steps: where the rest states form
        # a set (a hysteretic damper's internal states) the one nearest the origin
        jac = ca.Function(
            "eq_jac", [self.x, self.u, self.w, self.p], [self.xdot, ca.jacobian(self.xdot, self.x)]
        )
        x = x0
        scale = 1.0 + float(np.max(np.abs(res)))
        for _ in range(50):
            f, A = (np.asarray(v, dtype=float) for v in jac(x, uu, ww, pp))
            f = f.ravel()
            if not np.all(np.isfinite(f)) or not np.all(np.isfinite(A)):
                break
            if np.max(np.abs(f), initial=0.0) <= 1e-12 * scale:
                return x
            x = x - np.linalg.lstsq(A.reshape(self.nx, self.nx), f, rcond=None)[0]
        raise SolverError(
            f"{self.name}.equilibrium: Gauss-Newton found no rest state for these inputs "
            "(a nonsmooth law can stall it; pass x= explicitly)."
        )

    def linearize(
        self,
        x=None,
        u=None,
        w=None,
        params: Mapping[str, float] | None = None,
        *,
        allow_kinks: bool = False,
    ) -> StateSpace:
        """Exact (AD) linearisation about an operating point; default: static equilibrium.

        Parameters
        ----------
        x, u, w : array_like or dict, optional
            Operating point (by position or by name; missing entries are zero).
        params : dict, optional
            Parameter values overriding the defaults.
        allow_kinks : bool
            Accept a law with no derivative at the operating point (see
            :func:`suspopt.linear.linearize`); default False: raise ``ValueError``.

        Returns
        -------
        suspopt.linear.StateSpace
            Inputs are the control inputs followed by the disturbances.

        Examples
        --------
        >>> from suspopt.models import quarter_car, dampers
        >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
        >>> car.linearize().A.shape
        (4, 4)
        """
        from ..linear.statespace import linearize

        return linearize(self, x=x, u=u, w=w, params=params, allow_kinks=allow_kinks)

    def __repr__(self) -> str:
        return (
            f"Model({self.name!r}, states={list(self.state_names)}, "
            f"inputs={list(self.input_names)}, disturbances={list(self.disturbance_names)}, "
            f"outputs={list(self.output_names)})"
        )


def _replace(model: Model, **changes) -> Model:
    kw = {f: getattr(model, f) for f in model.__dataclass_fields__}
    kw.update(changes)
    return Model(**kw)


def _checked_param(where: str, name: str, value: object, info: ParamInfo) -> float:
    v = real_scalar(where, name, value, unit=info.unit, rule=info.rule())
    if not info.admits(v):
        raise ValueError(f"{where}: {name} must be {info.rule()}; got {v!r}.")
    return v


# ---------------------------------------------------------------------------------------
# Components
# ---------------------------------------------------------------------------------------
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
        name = self._state_rename("acc")
        a = ca.SX.sym(name)
        self._builder._accels.append((a, self._vel, name))
        return a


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


class ModelBuilder:
    """Collects the pieces of a :class:`Model` (used by the vehicle builders).

    Parameters
    ----------
    name : str
        The model's name (``Model.name``), also used in error messages.
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self._params: dict[str, tuple[ca.SX, float, ParamInfo]] = {}
        self._states: list[tuple[str, ca.SX]] = []
        self._inputs: list[tuple[str, ca.SX]] = []
        self._dist: list[tuple[str, ca.SX]] = []
        self._comp_states: list[tuple[ca.SX, ca.SX]] = []
        self._constraints: list[Constraint] = []
        self._smoothing: list[str] = []
        self._comp_outputs: dict[str, ca.SX] = {}
        self._static: dict[str, ca.SX] = {}
        self._accels: list[tuple[ca.SX, ca.SX, str]] = []
        self._channels: list[tuple[ActuatorChannel, str | None]] = []
        self._layout: WheelLayout | None = None
        self._corner_table: dict[str | None, Corner] = {}
        self._dampers: dict[str | None, dict] = {}  # label -> what DamperFacts needs

    def param(self, name: str, value: float, info: ParamInfo) -> ca.SX:
        """Declare a parameter (validated against ``info``) and return its symbol.

        Declaring a name again with the same value and meaning returns the same symbol:
        that is how the two corners of an axle share ``c1``.

        Parameters
        ----------
        name : str
            The parameter's model name (``"ks"``, ``"c[FL]"``).
        value : float
            Its default value, in ``info.unit``.
        info : ParamInfo
            Unit, meaning and admissible range; ``value`` must lie in it.

        Returns
        -------
        casadi.SX
            The parameter's symbol.

        Raises
        ------
        ValueError
            ``value`` is outside the admissible range, or ``name`` was declared before
            with another value or meaning.
        """
        if name in self._params:
            sym, v0, info0 = self._params[name]
            if v0 == float(value) and info0 == info:
                return sym
            raise ValueError(
                f"{self.name}: parameter {name!r} given twice with different values "
                f"({v0!r} and {value!r}); give both corners of an axle the same component or "
                "a component per corner."
            )
        v = _checked_param(self.name, name, value, info)
        s = ca.SX.sym(name)
        self._params[name] = (s, v, info)
        return s

    def state(self, name: str) -> ca.SX:
        """Declare a mechanical state.

        Parameters
        ----------
        name : str
            The state's name (``"zs"``, ``"zs_dot"``); the builder's ``dynamics`` returns
            its derivative in declaration order.

        Returns
        -------
        casadi.SX
            The state's symbol.
        """
        s = ca.SX.sym(name)
        self._states.append((name, s))
        return s

    def input(self, name: str) -> ca.SX:
        """Declare a control input.

        Parameters
        ----------
        name : str
            The input's name (``"u"``, ``"u[FL]"``).

        Returns
        -------
        casadi.SX
            The input's symbol.
        """
        s = ca.SX.sym(name)
        self._inputs.append((name, s))
        return s

    def disturbance(self, name: str) -> ca.SX:
        """Declare a disturbance (road input).

        Parameters
        ----------
        name : str
            The disturbance's name (``"zr"``, ``"zr_dot[FL]"``).

        Returns
        -------
        casadi.SX
            The disturbance's symbol.
        """
        s = ca.SX.sym(name)
        self._dist.append((name, s))
        return s

    def static(self, name: str, expr: ca.SX) -> None:
        """Declare a static quantity, an expression of the parameters (a tyre's load).

        Parameters
        ----------
        name : str
            Its key in ``Model.static``; a tyre's load is keyed by its ``tyre_force``
            output name.
        expr : casadi.SX
            The quantity as an expression of the parameters only [SI units].
        """
        self._static[name] = expr

    def wheels(
        self,
        labels: tuple[str | None, ...],
        offsets_m: tuple[ca.SX | float, ...],
        tracks: tuple[int, ...] | None = None,
        track_m: ca.SX | float = 1.5,
    ) -> None:
        """Declare where the wheels run (:attr:`Model.layout`).

        Parameters
        ----------
        labels : tuple of str or None
            Each wheel's road-input label (``"FL"`` for ``zr[FL]``, None for plain ``zr``).
        offsets_m : tuple of float or casadi.SX
            Each wheel's distance behind the first axle [m], a number or an expression of
            the parameters.
        tracks : tuple of int, optional
            Each wheel's track, 0 left or 1 right (default all 0).
        track_m : float or casadi.SX
            The distance between the two tracks [m] (default 1.5), a number or an
            expression of the parameters.
        """
        tracks = (0,) * len(labels) if tracks is None else tracks
        self._layout = WheelLayout(tuple(labels), tuple(offsets_m), tuple(tracks), track_m)

    def corner(
        self,
        label: str | None,
        *,
        spring: str,
        tyre: str,
        unsprung_mass: ca.SX | float,
        static_load: str,
    ) -> None:
        """Declare a corner's suspension facts (:attr:`Model.corner_table`).

        The damper declared with :meth:`damper` under the same label is the corner's damper.

        Parameters
        ----------
        label : str or None
            The corner (None in a single-corner model).
        spring : str
            Name of the corner's suspension-spring stiffness parameter [N/m].
        tyre : str
            Name of its tyre-stiffness parameter [N/m].
        unsprung_mass : float or casadi.SX
            The corner's unsprung mass [kg], a number or an expression of the parameters.
        static_load : str
            The key of its tyre's static load, declared with :meth:`static`.
        """
        self._corner_table[label] = Corner(spring, tyre, ca.SX(unsprung_mass), static_load)

    def damper(
        self,
        component: Component,
        defl: ca.SX,
        vel: ca.SX,
        rename: Callable[[str], str],
        *,
        corner: str | None = None,
        state_rename: Callable[[str], str] | None = None,
    ) -> Attachment:
        """Attach a damper as :meth:`attach` does and declare it (:attr:`Model.dampers`).

        The returned attachment's force is a symbol that :meth:`build` replaces by the
        damper's force, keeping the dynamics with the symbol too (``DamperFacts.free``), so
        that an analysis can put another law in the damper's place.

        Parameters
        ----------
        component : Component
            The damper law.
        defl, vel : casadi.SX
            Relative displacement [m] and velocity [m/s] across it, positive in extension.
        rename : callable
            Maps the component's local parameter and input names to model names.
        corner : str or None
            The damper's label (None in a single-corner model); declared once per label.
        state_rename : callable, optional
            Maps its local state names to model names (default ``rename``).

        Returns
        -------
        Attachment
            The component's attachment, its force replaced by the damper's force symbol.

        Raises
        ------
        ValueError
            A damper with this label was declared already.
        """
        if corner in self._dampers:
            raise ValueError(f"{self.name}: a damper labelled {corner!r} is declared twice.")
        used: dict[str, str] = {}

        def recorded(fn: Callable[[str], str]) -> Callable[[str], str]:
            def name(local: str) -> str:
                used[local] = fn(local)
                return used[local]

            return name

        n_x, n_u = len(self._comp_states), len(self._inputs)
        att = self.attach(
            component,
            defl,
            vel,
            recorded(rename),
            corner=corner,
            state_rename=recorded(state_rename or rename),
        )
        states = {s.name() for s, _ in self._comp_states[n_x:]}
        inputs = [n for n, _ in self._inputs[n_u:]]
        symbol = ca.SX.sym(f"damper_force{'' if corner is None else f'[{corner}]'}")
        smooth = att.force if att.force_smooth is None else att.force_smooth
        self._dampers[corner] = {
            "component": component,
            "defl": defl,
            "vel": vel,
            "force": att.force,
            "force_smooth": smooth,
            "symbol": symbol,
            "params": {k: v for k, v in used.items() if v in self._params},
            "states": {k: v for k, v in used.items() if v in states},
            "input": inputs[0] if inputs else None,
        }
        return dataclasses.replace(
            att, force=symbol, force_smooth=None if att.force_smooth is None else symbol
        )

    def attach(
        self,
        component: Component,
        defl: ca.SX,
        vel: ca.SX,
        rename: Callable[[str], str],
        *,
        corner: str | None = None,
        preload: ca.SX | float = 0.0,
        state_rename: Callable[[str], str] | None = None,
    ) -> Attachment:
        """Attach a component between two points and record its states and constraints.

        Parameters
        ----------
        component : Component
            The damper, tyre or other force element.
        defl : casadi.SX
            Relative displacement across it, upper point minus lower point, positive in
            extension [m].
        vel : casadi.SX
            Its rate [m/s].
        rename : callable
            Maps the component's local parameter names to model names (``"c"`` to
            ``"cs"`` or ``"c[FL]"``), and its states and inputs too unless
            ``state_rename`` is given: parameters may be shared by the corners of an
            axle, states never are.
        corner : str, optional
            The corner label; the component's extra outputs are named
            ``<local>[<corner>]`` (plain ``<local>`` without a corner).
        preload : casadi.SX or float
            Force the component carries at static equilibrium [N], positive when it
            pushes its upper body up (a tyre's static load). Default 0.
        state_rename : callable, optional
            Maps local state and input names to model names; default ``rename``.

        Returns
        -------
        Attachment
            What the component returned (its force is used by the builder's dynamics).

        Raises
        ------
        TypeError
            ``component`` is not a :class:`Component`.
        ValueError
            The component returned a different number of state derivatives than it
            declared states.
        """
        if not isinstance(component, Component):
            raise TypeError(
                f"{self.name}: expected a damper or tyre component (suspopt.models.dampers, "
                f"suspopt.models.tyres); got {type(component).__name__}."
            )
        ctx = ComponentContext(self, rename, preload, state_rename, vel=vel)
        n_acc = len(self._accels)
        att = component.attach(defl, vel, ctx)
        label = type(component).__name__ + ("" if corner is None else f" at {corner}")
        self._accels[n_acc:] = [(a, v, label) for a, v, _ in self._accels[n_acc:]]
        for local, expr in att.outputs.items():
            self._comp_outputs[local if corner is None else f"{local}[{corner}]"] = expr
        if len(att.state_rhs) != len(ctx.states):
            raise ValueError(
                f"{self.name}: component {type(component).__name__} declared "
                f"{len(ctx.states)} states but returned {len(att.state_rhs)} derivatives."
            )
        self._comp_states.extend(zip(ctx.states, att.state_rhs, strict=True))
        self._constraints.extend(att.constraints)
        if att.channel is not None:
            self._channels.append((att.channel, corner))
        if att.force_smooth is not None and att.smoothing:
            self._smoothing.append(att.smoothing)
        return att

    def build(
        self,
        dynamics: Callable[[bool], tuple[list[ca.SX], dict[str, ca.SX]]],
        *,
        corners: tuple[str, ...] = (),
    ) -> Model:
        """Assemble the model.

        Parameters
        ----------
        dynamics : callable
            ``dynamics(smooth) -> (rhs, outputs)``: the derivatives of the mechanical
            states (a list in declaration order) and the outputs (a dict by name), using
            the exact component forces when ``smooth`` is False and the regularised ones
            when True. Called with True only when a component is non-smooth.
        corners : tuple of str
            The model's corner labels (``Model.corners``); empty for a single corner.

        Returns
        -------
        Model
            The assembled model; relative accelerations a component asked for are
            resolved from the model's own equations.
        """
        rhs, outs = dynamics(False)
        outs = {**outs, **self._comp_outputs}
        comp_x = [s for s, _ in self._comp_states]
        comp_rhs = [r for _, r in self._comp_states]
        xdot = ca.vertcat(*rhs, *comp_rhs)
        y = ca.vertcat(*outs.values())
        xdot_s = y_s = None
        if self._smoothing:
            rhs_s, outs_s = dynamics(True)
            outs_s = {**outs_s, **self._comp_outputs}
            xdot_s = ca.vertcat(*rhs_s, *comp_rhs)
            y_s = ca.vertcat(*outs_s.values())
        names = list(self._params)
        x = ca.vertcat(*[s for _, s in self._states], *comp_x)
        u = ca.vertcat(*[s for _, s in self._inputs]) if self._inputs else ca.SX(0, 1)
        w = ca.vertcat(*[s for _, s in self._dist]) if self._dist else ca.SX(0, 1)
        constraints = tuple(self._constraints)
        recs = list(self._dampers.values())
        free = None
        if recs:  # the damper forces are symbols so far: keep that form, then put them in
            syms = ca.vertcat(*[r["symbol"] for r in recs])
            exact = ca.vertcat(*[r["force"] for r in recs])
            free = [xdot, y, xdot_s, y_s]
            xdot, y = ca.substitute([xdot, y], [syms], [exact])
            if xdot_s is not None:
                smooth = ca.vertcat(*[r["force_smooth"] for r in recs])
                xdot_s, y_s = ca.substitute([xdot_s, y_s], [syms], [smooth])
        forces = [r[k] for r in recs for k in ("force", "force_smooth")]
        resolve = None
        if self._accels:
            a = ca.vertcat(*[s for s, _, _ in self._accels])
            a_star = self._resolve_accelerations(x, u, w, xdot)

            def resolve(e, a=a, a_star=a_star):
                return ca.substitute(ca.SX(e), a, a_star)

            exprs = [xdot, y] + [c.expr for c in constraints] + forces
            if free is not None:
                exprs += free[:2]
            exprs = ca.substitute(exprs, [a], [a_star])
            if free is not None:
                free[:2], exprs = exprs[-2:], exprs[:-2]
            xdot, y = exprs[0], exprs[1]
            constraints = tuple(
                Constraint(c.name, e, c.lower, c.upper)
                for c, e in zip(constraints, exprs[2 : 2 + len(constraints)], strict=True)
            )
            forces = exprs[2 + len(constraints) :]
            if xdot_s is not None:
                a_s = self._resolve_accelerations(x, u, w, xdot_s)
                xdot_s, y_s = ca.substitute([xdot_s, y_s], [a], [a_s])
                if free is not None:
                    free[2:] = ca.substitute(free[2:], [a], [a_s])
                    smooth = [r["force_smooth"] for r in recs]
                    forces[1::2] = ca.substitute(smooth, [a], [a_s])
        dampers = {}
        if free is not None:
            slots = FreeForces({k: r["symbol"] for k, r in self._dampers.items()}, *free)
            for i, (label, r) in enumerate(self._dampers.items()):
                dampers[label] = DamperFacts(
                    r["component"],
                    r["defl"],
                    r["vel"],
                    forces[2 * i],
                    forces[2 * i + 1],
                    slots,
                    r["params"],
                    r["states"],
                    r["input"],
                )
        inputs = [n for n, _ in self._inputs]
        channels = tuple(
            sorted(
                (ch.resolved(corner, outs, resolve) for ch, corner in self._channels),
                key=lambda ch: inputs.index(ch.input),
            )
        )
        self._check_facts()
        return Model(
            name=self.name,
            x=x,
            u=u,
            w=w,
            p=ca.vertcat(*[self._params[n][0] for n in names]),
            xdot=xdot,
            y=y,
            state_names=tuple(n for n, _ in self._states) + tuple(s.name() for s in comp_x),
            input_names=tuple(n for n, _ in self._inputs),
            disturbance_names=tuple(n for n, _ in self._dist),
            output_names=tuple(outs),
            param_names=tuple(names),
            params={n: self._params[n][1] for n in names},
            param_info={n: self._params[n][2] for n in names},
            constraints=constraints,
            channels=channels,
            xdot_smooth=xdot_s,
            y_smooth=y_s,
            smoothing="; ".join(self._smoothing),
            corners=corners,
            static=dict(self._static),
            layout=self._layout,
            corner_table={
                k: dataclasses.replace(c, damper=dampers.get(k))
                for k, c in self._corner_table.items()
            },
            dampers=dampers,
        )

    def _check_facts(self) -> None:
        """The declared layout and corners name what the model has (clear errors if not)."""
        where = self.name

        def of_params(what: str, expr) -> None:
            syms = [v[0] for v in self._params.values()]
            others = [
                s.name() for s in ca.symvar(ca.SX(expr)) if not any(ca.is_equal(s, q) for q in syms)
            ]
            if others:
                raise ValueError(
                    f"{where}: {what} must be an expression of the parameters only; it "
                    f"depends on {', '.join(others)}."
                )

        lay = self._layout
        if lay is not None:
            dist = [n for n, _ in self._dist]
            for lab in lay.labels:
                sfx = "" if lab is None else f"[{lab}]"
                missing = [n for n in (f"zr{sfx}", f"zr_dot{sfx}") if n not in dist]
                if missing:
                    raise ValueError(
                        f"{where}: the wheel layout names wheel {lab!r}, but the model has no "
                        f"road input {', '.join(missing)} (declare it with disturbance)."
                    )
            for i, off in enumerate(lay.offsets_m):
                of_params(f"wheel {lay.labels[i]!r}'s offset", off)
            of_params("the track distance", lay.track_m)
        for label, c in self._corner_table.items():
            for role, name in (("spring", c.spring), ("tyre", c.tyre)):
                if name not in self._params:
                    raise ValueError(
                        f"{where}: corner {label!r}: {role} {name!r} is not a parameter; "
                        f"declared: {', '.join(self._params)}."
                    )
            if c.static_load not in self._static:
                raise ValueError(
                    f"{where}: corner {label!r}: static_load {c.static_load!r} is not a "
                    f"static quantity (declare it with static); declared: "
                    f"{', '.join(self._static) or 'none'}."
                )
            of_params(f"corner {label!r}'s unsprung_mass", c.unsprung_mass)

    #: Newton steps for relative accelerations that enter the equations nonlinearly.
    NEWTON_STEPS = 8

    def _resolve_accelerations(self, x: ca.SX, u: ca.SX, w: ca.SX, xdot: ca.SX) -> ca.SX:
        """Relative accelerations a solving ``a = (d vel / d x) xdot(a)``, as expressions.

        Newton's method from a = 0 on the symbolic equations: one step is exact when the
        residual is affine in ``a`` (an inerter, any law linear in a); otherwise
        ``NEWTON_STEPS`` steps, quadratically convergent for smooth laws whose force
        does not grow with the acceleration faster than the masses allow.
        """
        a = ca.vertcat(*[s for s, _, _ in self._accels])
        vel = ca.vertcat(*[v for _, v, _ in self._accels])
        for inputs, kind in ((w, "road inputs (disturbances)"), (u, "control inputs")):
            if inputs.numel() and ca.depends_on(vel, inputs):
                where = ", ".join(n for _, _, n in self._accels)
                raise ValueError(
                    f"{self.name}: an acceleration-dependent damper ({where}) needs the "
                    f"rate of its relative velocity, which here depends on {kind} whose "
                    "derivative the model does not know; attach it between two bodies of "
                    "the model (e.g. in a quarter car, or single_dof(excitation='force'))."
                )
        residual = a - ca.jacobian(vel, x) @ xdot
        jac = ca.jacobian(residual, a)
        steps = self.NEWTON_STEPS if ca.depends_on(jac, a) else 1
        a_k = ca.SX.zeros(a.numel())
        for _ in range(steps):
            r_k, j_k = ca.substitute([residual, jac], [a], [a_k])
            a_k = a_k - ca.solve(j_k, r_k)
        return a_k

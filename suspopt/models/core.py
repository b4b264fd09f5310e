"""The symbolic :class:`Model` every analysis consumes, its parameters and constraints.

A :class:`Model` holds CasADi symbols ``x, u, w, p`` and the expressions ``xdot`` and
``y`` built from them, with a name for every entry; :class:`ParamInfo` gives each
parameter its unit, meaning and admissible range, :class:`Constraint` bounds an
expression of the inputs. Vehicle builders assemble models with
:class:`~suspopt.models.builder.ModelBuilder` from kinematics and components
(:mod:`suspopt.models.component`).

Every physical constant is an entry of ``p``, so derivatives with respect to ``ks``,
``cs``, ... are exact. States are deviations from static equilibrium: gravity balances
the static spring and tyre preloads and drops out of the equations of motion.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from .._validation import known_keys, real_scalar
from .facts import Corner, DamperFacts, WheelLayout

if TYPE_CHECKING:  # pragma: no cover
    from ..linear.statespace import StateSpace
    from .channels import ActuatorChannel

__all__ = ["ROAD_SIGNALS", "Constraint", "Model", "ParamInfo", "checked_param", "road_signal"]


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
                values[k] = checked_param(where, k, v, self.param_info[k])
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
            new[k] = checked_param(f"{self.name}.with_params", k, v, self.param_info[k])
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
        from .._html import short_list

        return (
            f"Model({self.name!r}, states={short_list(self.state_names)}, "
            f"inputs={short_list(self.input_names)}, "
            f"disturbances={short_list(self.disturbance_names)}, "
            f"outputs={short_list(self.output_names)}, parameters={len(self.param_names)})"
        )

    def _repr_html_(self) -> str:
        """The notebook view: names, parameters with units, channels, dampers, static loads."""
        from .. import _html as h

        info = self.param_info
        params = h.table(
            ["parameter", "value", "unit", "meaning"],
            [[n, self.params[n], info[n].unit, info[n].doc] for n in self.param_names],
        )
        parts = [
            h.line(
                f"states: {self.nx}, control inputs: {self.nu}, road inputs: {self.nw}, "
                f"outputs: {self.ny}, parameters: {len(self.param_names)}"
            ),
            h.names("states", self.state_names),
            h.names("control inputs", self.input_names),
            h.names("road inputs", self.disturbance_names),
            h.details(
                f"outputs ({self.ny})", h.names("outputs", self.output_names), open=self.ny <= 12
            ),
            h.details(
                f"parameters ({len(self.param_names)})",
                params,
                open=len(self.param_names) <= 20,
            ),
        ]
        if self.channels:
            parts.append(
                h.details(
                    f"semi-active channels ({len(self.channels)})",
                    h.table(
                        ["input", "corner", "command", "range", "lag", "force output"],
                        [_channel_row(ch) for ch in self.channels],
                    ),
                    open=True,
                )
            )
        if self.dampers:
            parts.append(
                h.details(
                    f"dampers ({len(self.dampers)})",
                    h.table(
                        ["damper", "law", "parameters", "states", "input"],
                        [
                            [
                                "" if label is None else label,
                                type(d.component).__name__,
                                ", ".join(d.params.values()),
                                ", ".join(d.states.values()),
                                d.input or "",
                            ]
                            for label, d in self.dampers.items()
                        ],
                    ),
                    open=True,
                )
            )
        if self.static:
            loads = self.static_loads()
            parts.append(
                h.details(
                    "static tyre loads",
                    h.table(["tyre", "load [N]"], [[k, v] for k, v in loads.items()]),
                )
            )
        if self.smoothing:
            parts.append(h.line("variable-step integrators use a smoothed law:", self.smoothing))
        return h.document(f"Model {self.name}", *parts)

    def plot(self, ax=None, *, input=None, output=None, f_hz=None, **line_kwargs):
        """Magnitude of one transfer function of the linearisation at rest.

        ``self.linearize().plot(...)``: see :meth:`suspopt.linear.StateSpace.plot`.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw; a new figure is made when None.
        input, output : str, optional
            The channel (default: the first road input and ``body_acc``, or the first
            output when there is no ``body_acc``).
        f_hz : array_like, optional
            Frequencies [Hz], > 0 (default 400 points from 0.1 to 100 Hz, log-spaced).
        **line_kwargs
            Passed to :func:`suspopt.plotting.plot_bode` (``label``, ``color``...).

        Returns
        -------
        matplotlib.axes.Axes

        Raises
        ------
        ValueError
            An unknown channel, or a law with no derivative at rest (see
            :meth:`linearize`).
        """
        return self.linearize().plot(ax, input=input, output=output, f_hz=f_hz, **line_kwargs)


#: The road inputs the vehicle builders declare, by name without the wheel: (unit, meaning).
ROAD_SIGNALS = {"zr": ("m", "road elevation"), "zr_dot": ("m/s", "road elevation rate")}


def road_signal(name: str) -> tuple[str, str]:
    """(unit, meaning) of a road input (``zr``, ``zr_dot[FL]``, ...).

    ``("", "road input")`` for a name the builders do not declare.

    Parameters
    ----------
    name : str
        A disturbance name of a model (``Model.disturbance_names``).

    Returns
    -------
    tuple of str

    Examples
    --------
    >>> road_signal("zr_dot[RL]")
    ('m/s', 'road elevation rate')
    """
    return ROAD_SIGNALS.get(name.partition("[")[0], ("", "road input"))


def _channel_row(ch: ActuatorChannel) -> list:
    """One row of the channel table: input, corner, command [unit], range, lag, output."""

    def text(v) -> str:
        if v is None:
            return ""
        if isinstance(v, ca.SX) and v.is_constant():
            v = float(v)
        return f"{v:g}" if isinstance(v, float | int) else str(v)

    rng = "" if ch.lower is None else f"{text(ch.lower)} … {text(ch.upper)}"
    lag = "" if ch.lag is None else f"{ch.lag.name}, τ = {text(ch.lag.tau)} s"
    return [
        ch.symbol.name(),
        ch.corner or "",
        f"{ch.command} [{ch.unit}]",
        rng,
        lag,
        ch.force,
    ]


def _replace(model: Model, **changes) -> Model:
    kw = {f: getattr(model, f) for f in model.__dataclass_fields__}
    kw.update(changes)
    return Model(**kw)


def checked_param(where: str, name: str, value: object, info: ParamInfo) -> float:
    """A parameter value checked against its :class:`ParamInfo`.

    Parameters
    ----------
    where : str
        The caller, named in error messages (a model's name, ``"quarter_car.with_params"``).
    name : str
        The parameter's model name (``"ks"``).
    value : object
        The value given, in ``info.unit``.
    info : ParamInfo
        Unit, meaning and admissible range.

    Returns
    -------
    float
        The value as a real scalar.

    Raises
    ------
    ValueError
        When ``value`` is not a finite real scalar or lies outside ``info``'s range.

    Examples
    --------
    >>> from suspopt.models.core import ParamInfo, checked_param
    >>> checked_param("demo", "ks", 20000, ParamInfo("N/m", "spring stiffness"))
    20000.0
    """
    v = real_scalar(where, name, value, unit=info.unit, rule=info.rule())
    if not info.admits(v):
        raise ValueError(f"{where}: {name} must be {info.rule()}; got {v!r}.")
    return v

"""The :class:`ModelBuilder`: parameters, states, components and vehicle facts into a Model.

Vehicle builders (``quarter_car``, ``single_dof``, ...) declare parameters, states,
inputs and disturbances, attach components (:mod:`suspopt.models.component`) between
the points of the vehicle, declare its wheels, corners and dampers
(:mod:`suspopt.models.facts`), and :meth:`ModelBuilder.build` returns the frozen
:class:`~suspopt.models.core.Model`, with the relative accelerations that implicit force
laws asked for resolved.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING

import casadi as ca

from .component import Attachment, Component, ComponentContext
from .core import Constraint, Model, ParamInfo, checked_param
from .facts import Corner, DamperFacts, FreeForces, WheelLayout

if TYPE_CHECKING:  # pragma: no cover
    from .channels import ActuatorChannel

__all__ = ["ModelBuilder"]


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
        v = checked_param(self.name, name, value, info)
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

    def relative_acceleration(self, vel: ca.SX, name: str) -> ca.SX:
        """Declare a symbol for the rate of ``vel``, resolved when the model is built.

        Parameters
        ----------
        vel : casadi.SX
            A relative velocity [m/s], an expression of the model's states only.
        name : str
            The symbol's model name (``"acc"``, ``"acc[FL]"``).

        Returns
        -------
        casadi.SX
            The acceleration symbol [m/s²]; :meth:`build` replaces it everywhere by
            d(vel)/dt from the model's own equations (see
            :meth:`ComponentContext.relative_acceleration`).
        """
        a = ca.SX.sym(name)
        self._accels.append((a, vel, name))
        return a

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

"""A vehicle model seen by a semi-active controller: channels, sensors, force-input model.

:class:`Plant` binds a :class:`~suspopt.models.Model` with :class:`SemiActive` dampers to
numeric parameter values and provides what controllers need and nothing re-derived:

- the semi-active channels (command input, soft/hard coefficients, signal names);
- the *measurement vector*: the model's outputs plus ideal sensors derived from them by
  exact differentiation along the model's own dynamics, per channel
  ``sprung_vel[<c>]`` (absolute velocity of the body point above the damper, m/s),
  ``unsprung_vel[<c>]`` (of the wheel point, m/s) and ``sprung_acc[<c>]`` (m/s²), as an
  integrating accelerometer pair would report them (noise-free);
- :meth:`Plant.force_model`: the linear(ised) dynamics with the damper *forces* as inputs
  (the active-suspension model behind clipped-optimal control and the MPC), obtained from
  the model's exact Jacobians by the chain rule, with the valve lag states removed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from ..linear.statespace import StateSpace
from ..models.channels import ActuatorChannel
from ..models.core import Model
from ..models.semiactive import semi_active_channels
from .commands import CommandMap

__all__ = ["Plant", "command_bounds"]


def _suffix(ch: ActuatorChannel) -> str:
    return "" if ch.corner is None else f"[{ch.corner}]"


def _rate(model: Model, expr: ca.SX) -> ca.SX | None:
    """D expr / dt along the model, when expr depends on the states only."""
    if model.nu and ca.depends_on(expr, model.u):
        return None
    if model.nw and ca.depends_on(expr, model.w):
        return None
    return ca.jtimes(expr, model.x, model.xdot)


def command_bounds(
    model: Model, p: np.ndarray, *, used: list | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Box bounds of the inputs from the constraints that involve one input only.

    A constraint lower <= a u_j + b <= upper whose expression depends on one input and
    the parameters (a coefficient, level or voltage range) becomes a bound on u_j; the
    others (a force band, which depends on the state) leave the input unbounded.

    Parameters
    ----------
    model : Model
        The model.
    p : ndarray
        Numeric parameter vector.
    used : list, optional
        When given, the positions in ``model.constraints`` of the constraints turned
        into bounds are appended to it.

    Returns
    -------
    lower, upper : ndarray
        Shape (n_inputs,); ±inf where unbounded.

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> command_bounds(car, car.param_values())
    (array([300.]), array([4000.]))
    """
    lb = np.full(model.nu, -np.inf)
    ub = np.full(model.nu, np.inf)
    for i, con in enumerate(model.constraints):
        e = con.expr
        if (model.nx and ca.depends_on(e, model.x)) or (model.nw and ca.depends_on(e, model.w)):
            continue
        deps = [j for j in range(model.nu) if ca.depends_on(e, model.u[j])]
        if len(deps) != 1 or not ca.is_linear(e, model.u):
            continue
        if used is not None:
            used.append(i)
        j = deps[0]
        f = ca.Function("c", [model.u, model.p], [e, ca.jacobian(e, model.u[j])])
        b, a = (float(v) for v in f(np.zeros(model.nu), p))
        for bound, is_lower in ((con.lower, True), (con.upper, False)):
            if not np.isfinite(bound) or a == 0.0:
                continue
            value = (bound - b) / a
            if (a > 0) == is_lower:
                lb[j] = max(lb[j], value)
            else:
                ub[j] = min(ub[j], value)
    return lb, ub


def _reaching(A: np.ndarray, C: np.ndarray, states: list[int], outputs: list[int]) -> list[int]:
    """The states among ``states`` that reach the ``outputs``, directly or through others.

    Structural: a state is kept when an output row of C depends on it, or when a kept
    state's derivative does (entries above 1e-10 of the matrix's largest).
    """
    tol_a = 1e-10 * max(float(np.max(np.abs(A))), 1e-300)
    tol_c = 1e-10 * max(float(np.max(np.abs(C[outputs]))), 1e-300)
    kept = {j for j in states if np.any(np.abs(C[outputs, j]) > tol_c)}
    grown = True
    while grown:
        grown = False
        rows = sorted(kept)
        for j in states:
            if j not in kept and np.any(np.abs(A[rows, j]) > tol_a):
                kept.add(j)
                grown = True
    return sorted(kept)


@dataclass(frozen=True, eq=False)
class Plant:
    """A model with semi-active dampers, bound to parameter values, for controllers.

    Parameters
    ----------
    model : Model
        A vehicle with at least one :class:`~suspopt.models.semiactive.SemiActive` damper.
    params : dict, optional
        Parameter values overriding the model's defaults.

    Attributes
    ----------
    channels : tuple of ActuatorChannel
        The semi-active dampers, in input order (``model.channels``, as the components
        declared them).
    c_min, c_max : ndarray
        Soft and hard coefficient of each channel [N s/m], shape (n_channels,); NaN
        for a damper without a coefficient band (measured curves, MR damper), whose
        band is its ``damper_force_soft`` / ``damper_force_hard`` outputs.
    command_min, command_max : ndarray
        Range of each channel's command input from the model's constraints (a
        coefficient in [c_min, c_max] N s/m, a level in [0, 1], a voltage in [0, v_max]
        V; ±inf for a force request, whose band depends on the motion).
    p : ndarray
        Numeric parameter vector, shape (n_params,).
    measurement_names : tuple of str
        Names of the entries of the measurement vector: the model's outputs, then the
        derived sensors ``sprung_vel[<c>]``, ``unsprung_vel[<c>]``, ``sprung_acc[<c>]``.

    Examples
    --------
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> plant = Plant(car)
    >>> plant.c_max, plant.measurement_names[-3:]
    (array([4000.]), ('sprung_vel', 'unsprung_vel', 'sprung_acc'))
    """

    model: Model
    params: Mapping[str, float] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.model, Model):
            raise TypeError(
                f"Plant: model must be a suspopt Model; got {type(self.model).__name__}."
            )
        p = self.model.param_values(self.params, where="Plant")
        channels = semi_active_channels(self.model)
        if not channels:
            raise ValueError(
                f"Plant: {self.model.name} has no semi-active damper; build it with "
                "dampers.SemiActive(c_min, c_max) at the corners to control."
            )
        values = dict(zip(self.model.param_names, p, strict=True))
        band = [c.coefficient_band for c in channels]
        c_min = np.array(
            [values[c.c_min] if b else np.nan for c, b in zip(channels, band, strict=True)]
        )
        c_max = np.array(
            [values[c.c_max] if b else np.nan for c, b in zip(channels, band, strict=True)]
        )
        bad = np.flatnonzero(np.array(band) & ~(c_max > c_min))
        if bad.size:
            c = channels[bad[0]]
            raise ValueError(
                f"Plant: {c.c_max} must be > {c.c_min} [N s/m]; got {c_max[bad[0]]!r} <= "
                f"{c_min[bad[0]]!r}."
            )
        object.__setattr__(self, "p", p)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "channels", channels)
        object.__setattr__(self, "c_min", c_min)
        object.__setattr__(self, "c_max", c_max)
        lo, hi = command_bounds(self.model, p)
        idx = [self.model.input_names.index(c.input) for c in channels]
        object.__setattr__(self, "command_min", lo[idx])
        object.__setattr__(self, "command_max", hi[idx])
        sensors = self._sensors()
        object.__setattr__(self, "_sensor_exprs", sensors)
        object.__setattr__(self, "measurement_names", self.model.output_names + tuple(sensors))

    # ---------------------------------------------------------------- sensors
    def _sensors(self) -> dict[str, ca.SX]:
        m = self.model
        y = {n: m.y[i] for i, n in enumerate(m.output_names)}
        out: dict[str, ca.SX] = {}
        for ch in self.channels:
            sfx = _suffix(ch)
            vel = y[ch.velocity]
            wheel = y.get(f"wheel_pos{sfx}")
            unsprung = _rate(m, wheel) if wheel is not None else None
            if unsprung is not None:
                sprung = unsprung + vel
            elif "body_vel" in y and not sfx:
                sprung = y["body_vel"]
                unsprung = sprung - vel
            else:
                continue
            out[f"sprung_vel{sfx}"] = sprung
            out[f"unsprung_vel{sfx}"] = unsprung
            acc = _rate(m, sprung)
            if acc is not None:
                out[f"sprung_acc{sfx}"] = acc
        return out

    @cached_property
    def measure(self) -> ca.Function:
        """``meas = measure(x, u, w, p)``: the measurement vector, shape (n_meas,)."""
        m = self.model
        expr = ca.vertcat(m.y, *self._sensor_exprs.values())
        return ca.Function("measure", [m.x, m.u, m.w, m.p], [ca.densify(expr)])

    def index(self, names, *, where: str = "Plant") -> np.ndarray:
        """Positions of ``names`` in the measurement vector.

        Parameters
        ----------
        names : str or sequence of str
            Entries of :attr:`measurement_names`.
        where : str
            Who is asking, for error messages (default ``"Plant"``).

        Returns
        -------
        ndarray of int
            One position per name (shape (1,) for a single name).

        Raises
        ------
        ValueError
            A name is not measured; the message lists those that are.
        """
        single = isinstance(names, str)
        items = [names] if single else list(names)
        idx = []
        for n in items:
            if n not in self.measurement_names:
                raise ValueError(
                    f"{where}: the plant has no measured signal {n!r}; available: "
                    f"{', '.join(self.measurement_names)}."
                )
            idx.append(self.measurement_names.index(n))
        return np.array(idx, dtype=int)

    def signal(self, base: str, *, where: str = "Plant") -> np.ndarray:
        """Positions of ``<base>[<corner>]`` for every channel (``<base>`` without corner).

        Parameters
        ----------
        base : str
            A signal's name without the corner (``"sprung_vel"``, ``"susp_defl"``).
        where : str
            Who is asking, for error messages (default ``"Plant"``).

        Returns
        -------
        ndarray of int
            Shape (n_channels,), in channel order.

        Raises
        ------
        ValueError
            The signal is not measured at some channel.
        """
        return self.index([f"{base}{_suffix(c)}" for c in self.channels], where=where)

    def describe(self, name: str) -> tuple[str, str]:
        """(unit, meaning) of the measured signal ``name``.

        ``("", "model output")`` where the plant knows neither. It knows its dampers'
        signals (the relative velocity in m/s, the realised, requested, soft and hard
        forces in N) and its derived sensors (``sprung_vel``, ``unsprung_vel`` in m/s,
        ``sprung_acc`` in m/s^2).

        Parameters
        ----------
        name : str
            An entry of :attr:`measurement_names`.

        Returns
        -------
        tuple of str

        Examples
        --------
        >>> from suspopt.models import quarter_car
        >>> from suspopt.models.semiactive import SemiActive
        >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
        ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
        >>> Plant(car).describe("sprung_acc")
        ('m/s^2', 'absolute acceleration of the body above the damper')
        """
        for ch in self.channels:
            at = f" at {ch.corner}" if ch.corner else ""
            own = {
                ch.velocity: ("m/s", f"relative velocity of the damper{at}, > 0 in extension"),
                ch.force: ("N", f"force of the damper{at} on the body"),
                ch.requested: ("N", f"force requested of the damper{at}"),
                ch.soft: ("N", f"force of the damper{at} at the soft end of its band"),
                ch.hard: ("N", f"force of the damper{at} at the hard end of its band"),
                f"sprung_vel{_suffix(ch)}": (
                    "m/s",
                    f"absolute velocity of the body above the damper{at}",
                ),
                f"unsprung_vel{_suffix(ch)}": (
                    "m/s",
                    f"absolute velocity of the wheel below the damper{at}",
                ),
                f"sprung_acc{_suffix(ch)}": (
                    "m/s^2",
                    f"absolute acceleration of the body above the damper{at}",
                ),
            }
            if name in own and (name in self.measurement_names):
                return own[name]
        return "", "model output"

    @property
    def velocity_index(self) -> np.ndarray:
        """Positions of the channels' relative velocities in the measurement vector."""
        return self.index([c.velocity for c in self.channels])

    @property
    def n_channels(self) -> int:
        """Number of semi-active dampers."""
        return len(self.channels)

    def check_coefficient(self, where: str, name: str, c: float) -> None:
        """Raise ``ValueError`` if ``c`` [N s/m] lies outside a coefficient damper's band.

        The band is [c_min, c_max]: a setting outside it is one the damper cannot take.
        Dampers without a coefficient band (measured curves, MR) accept any ``c``.

        Parameters
        ----------
        where : str
            Who is asking (``"Passive"``), named in the message.
        name : str
            The setting's name (``"c"``), named in the message.
        c : float
            The coefficient [N s/m].

        Raises
        ------
        ValueError
            ``c`` lies outside [c_min, c_max] of some channel; the message names the
            first such damper and its band.
        """
        outside = np.flatnonzero((c < self.c_min) | (c > self.c_max))
        if outside.size:
            k = int(outside[0])
            raise ValueError(
                f"{where}: {name} = {c:g} N s/m lies outside the band of the semi-active "
                f"damper {self.channels[k].input!r}, [{self.c_min[k]:g}, {self.c_max[k]:g}] "
                f"N s/m; choose {name} within it."
            )

    # ---------------------------------------------------------- force model
    @cached_property
    def mechanical_states(self) -> tuple[str, ...]:
        """States of the force-input model (:meth:`force_model`).

        Every state but the valve (coil) lag states and the damper-internal states that,
        once the damper force is the input, no longer reach the vehicle's motion (the
        hysteretic states of an MR damper).
        """
        return self.force_model().state_names

    @cached_property
    def measurement_state_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """The measurement Jacobian on the mechanical states at rest; the state-only rows.

        ``(J, state_only)``: J = d measure / d x at x = 0, u = 0, w = 0 restricted to
        :attr:`mechanical_states`, shape (n_meas, n_mech) [signal unit per state unit];
        ``state_only`` is True for the entries that depend structurally on those states
        alone (no command, road or valve lag state), shape (n_meas,). Both read-only. The
        observer's rows for state-only derived sensors (``sprung_vel``, ``unsprung_vel``).
        """
        m = self.model
        expr = self.measure(m.x, m.u, m.w, m.p)
        lag = [m.x[m.state_names.index(c.lag_state)] for c in self.channels if c.lag_state]
        others = ca.vertcat(m.u, m.w, *lag)
        only = np.array(
            [not ca.depends_on(expr[i], others) for i in range(expr.numel())], dtype=bool
        )
        fn = ca.Function("meas_jac", [m.x, m.u, m.w, m.p], [ca.densify(ca.jacobian(expr, m.x))])
        n = len(self.measurement_names)
        Jx = np.array(
            fn(np.zeros(m.nx), np.zeros(m.nu), np.zeros(m.nw), self.p), dtype=float
        ).reshape(n, m.nx)
        keep = [m.state_names.index(s) for s in self.mechanical_states]
        J = Jx[:, keep]
        J.flags.writeable = only.flags.writeable = False
        return J, only

    def _candidate_states(self) -> list[int]:
        lag = {c.lag_state for c in self.channels if c.lag_state}
        return [i for i, n in enumerate(self.model.state_names) if n not in lag]

    @cached_property
    def commands(self) -> CommandMap:
        """The numeric conversion of commands into the dampers' inputs (parameters bound)."""
        return CommandMap(self.channels, self.model.p, self.p)

    @cached_property
    def tau(self) -> np.ndarray:
        """Valve time constant of each channel [s] (0 without a lag), shape (n_channels,)."""
        return np.array([self.values[c.tau] if c.tau else 0.0 for c in self.channels])

    def force_model(self) -> StateSpace:
        """Linear dynamics with the damper forces as control inputs, about static equilibrium.

        States: :attr:`mechanical_states`; inputs: the realised force of each channel
        (named by its ``damper_force`` output) then the disturbances; outputs: the model's
        outputs (``damper_force_req`` rows are meaningless here). Other nonlinear parts
        are linearised at rest, as ``Model.linearize`` does. The force input matrix comes
        from the Jacobians at a point where every damper moves (so that the force depends
        on its command), the rest from the Jacobians at rest with the force held fixed:
        x' = (A - B_F F_x) x + B_F F + (B_w - B_F F_w) w, by the chain rule.

        Returns
        -------
        StateSpace
            ``n_control`` = number of channels.
        """
        return self._force_model

    @cached_property
    def _force_model(self) -> StateSpace:
        """The model of :meth:`force_model`, built once per plant."""
        m = self.model
        n = m.nx
        keep = self._candidate_states()
        f_idx = [m.output_names.index(c.force) for c in self.channels]
        v_idx = [m.output_names.index(c.velocity) for c in self.channels]
        jac = m.jacobians
        zx, zu, zw = np.zeros(n), np.zeros(m.nu), np.zeros(m.nw)
        A0, Bu0, Bw0, C0, Du0, Dw0 = (np.array(a, dtype=float) for a in jac(zx, zu, zw, self.p))
        A0, Bw0 = A0.reshape(n, n), Bw0.reshape(n, m.nw)
        C0, Dw0 = C0.reshape(m.ny, n), Dw0.reshape(m.ny, m.nw)
        # a moving point: every damper at 0.1 m/s, every command and valve mid-range
        v_star = 0.1
        Cv = C0[np.ix_(v_idx, keep)]
        x1 = np.zeros(n)
        x1[keep] = np.linalg.lstsq(Cv, np.full(len(v_idx), v_star), rcond=None)[0]
        u1 = np.zeros(m.nu)
        y1 = np.array(m.out(x1, u1, zw, self.p), dtype=float).ravel()
        for k, ch in enumerate(self.channels):
            j = m.input_names.index(ch.input)
            lo, hi = self.command_min[k], self.command_max[k]
            if ch.lower is None:  # a force request in the middle of the band
                soft, hard = (y1[m.output_names.index(n)] for n in (ch.soft, ch.hard))
                u1[j] = 0.5 * (soft + hard)
            else:
                u1[j] = 0.5 * (lo + hi)
        for ch in self.channels:
            if ch.lag is not None:  # the valve (coil) where the mid command drives it
                target = ca.Function("lag_target", [m.x, m.u, m.p], [ch.at(ch.lag.target)])
                x1[m.state_names.index(ch.lag_state)] = float(target(x1, u1, self.p))
        A1, Bu1, _, C1, Du1, _ = (np.array(a, dtype=float) for a in jac(x1, u1, zw, self.p))
        A1, Bu1 = A1.reshape(n, n), Bu1.reshape(n, m.nu)
        C1, Du1 = C1.reshape(m.ny, n), Du1.reshape(m.ny, m.nu)
        BF = np.zeros((n, len(self.channels)))
        DF = np.zeros((m.ny, len(self.channels)))
        for k, ch in enumerate(self.channels):
            if ch.lag_state:  # the force depends on the valve state, not the command
                h = m.state_names.index(ch.lag_state)
                col_f, col_y, g = A1[:, h], C1[:, h], C1[f_idx[k], h]
            else:
                h = m.input_names.index(ch.input)
                col_f, col_y, g = Bu1[:, h], Du1[:, h], Du1[f_idx[k], h]
            if abs(g) < 1e-12:
                raise ValueError(
                    f"Plant.force_model: the force of {ch.input} does not depend on its "
                    "command at a moving point; cannot form the force-input model."
                )
            BF[:, k] = col_f / g
            DF[:, k] = col_y / g
        Fx, Fw = C0[f_idx, :], Dw0[f_idx, :]
        A_all, C_all = A0 - BF @ Fx, C0 - DF @ Fx
        keep = _reaching(A_all, C_all, keep, self._vehicle_outputs())
        A = A_all[np.ix_(keep, keep)]
        Bw = (Bw0 - BF @ Fw)[keep]
        C = C_all[:, keep]
        Dw = Dw0 - DF @ Fw
        ss = StateSpace(
            A,
            np.hstack([BF[keep], Bw]),
            C,
            np.hstack([DF, Dw]),
            tuple(m.state_names[i] for i in keep),
            tuple(c.force for c in self.channels) + m.disturbance_names,
            m.output_names,
            len(self.channels),
        )
        return ss

    def lagged_force_model(self) -> StateSpace:
        """The force-input model with each valve lag as a first-order lag of the force.

        A damper with a lag tau realises its coefficient through tau c' = c_cmd - c;
        with F = -c v and the velocity changing slowly against tau, the realised force
        follows the requested one as tau F' = F_req - F. This model adds that state per
        lagged damper (``F_lag`` or ``F_lag[<corner>]``, the realised force [N]) after
        the mechanical states, and takes the *requested* forces as inputs (named by
        each channel's ``damper_force_req`` output); without lags it is
        :meth:`force_model`. The approximation drops the -c v' part of F', exact for
        steady motion.

        Returns
        -------
        StateSpace
            ``n_control`` = number of channels.
        """
        ss = self.force_model()
        lag = np.flatnonzero(self.tau > 0)
        if lag.size == 0:
            return ss
        nd, n, nl = ss.n_control, ss.A.shape[0], lag.size
        nw = ss.B.shape[1] - nd
        A = np.zeros((n + nl, n + nl))
        A[:n, :n] = ss.A
        A[:n, n:] = ss.B[:, lag]
        BF = np.zeros((n + nl, nd))
        free = np.setdiff1d(np.arange(nd), lag)
        BF[:n, free] = ss.B[:, free]
        for i, k in enumerate(lag):
            A[n + i, n + i] = -1.0 / self.tau[k]
            BF[n + i, k] = 1.0 / self.tau[k]
        Bw = np.vstack([ss.B[:, nd:], np.zeros((nl, nw))])
        C = np.hstack([ss.C, ss.D[:, lag]])
        DF = ss.D[:, :nd].copy()
        DF[:, lag] = 0.0
        names = tuple(f"F_lag{_suffix(self.channels[k])}" for k in lag)
        return StateSpace(
            A,
            np.hstack([BF, Bw]),
            C,
            np.hstack([DF, ss.D[:, nd:]]),
            ss.state_names + names,
            tuple(c.requested for c in self.channels) + ss.input_names[nd:],
            ss.output_names,
            nd,
        )

    def _vehicle_outputs(self) -> list[int]:
        """Outputs but the dampers' own (requested, soft and hard forces)."""
        own = {n for c in self.channels for n in (c.requested, c.soft, c.hard)}
        return [i for i, n in enumerate(self.model.output_names) if n not in own]

    def road_pairs(self) -> list[tuple[int, int | None]]:
        """(index of ``zr[<w>]``, index of ``zr_dot[<w>]`` or None) per wheel, in ``w``."""
        names = self.model.disturbance_names
        pairs = []
        for i, nm in enumerate(names):
            base, bracket, rest = nm.partition("[")
            if base.endswith("_dot"):
                continue
            rate = f"{base}_dot{bracket}{rest}"
            pairs.append((i, names.index(rate) if rate in names else None))
        return pairs

    def road_static_gain(self, model: StateSpace | None = None) -> np.ndarray:
        """S with x_rest = S zr: the rest state of the force model for constant road levels.

        States measured from this rest state, x - S zr, no longer depend on the absolute
        road level.

        Parameters
        ----------
        model : StateSpace, optional
            The force model to use: default :meth:`force_model`; also
            :meth:`lagged_force_model`.

        Returns
        -------
        ndarray
            Shape (n_states, n_wheels) [-]; the columns follow :meth:`road_pairs`.
        """
        ss = self.force_model() if model is None else model
        nd = ss.n_control
        Bzr = ss.B[:, [nd + i for i, _ in self.road_pairs()]]
        return -np.linalg.solve(ss.A, Bzr)

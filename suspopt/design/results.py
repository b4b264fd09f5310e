"""The outcomes of a design: the optimum with its constraints and starts, or infeasibility.

:class:`DesignResult` (with :class:`ConstraintValue` and :class:`StartRecord`) is what
:func:`suspopt.design.optimize` and :func:`suspopt.design.pareto` return;
:class:`ConstraintValue` is also a constraint of
:class:`~suspopt.design.TimeDomainResult`. :class:`InfeasibleDesign` is raised instead
when no design in the box meets the constraints.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from ..errors import SolverError
from ..models.core import Model
from ._analysis import Road

# frozen_map and OptimalParams serve the result classes of design/, not users.
__all__ = ["ConstraintValue", "DesignResult", "InfeasibleDesign", "StartRecord"]


def frozen_map(d) -> Mapping:
    """A read-only dict of ``d``: the dict fields of the results.

    Parameters
    ----------
    d : mapping or iterable of pairs
        The entries.

    Returns
    -------
    Mapping
    """
    return MappingProxyType(dict(d))


class OptimalParams:
    """What every design result shares: optimal ``params`` and :meth:`apply` to put them in.

    The base of :class:`DesignResult` and :class:`~suspopt.design.TimeDomainResult` (each
    a frozen dataclass with a ``params`` field: decision parameter name -> value [SI
    units]).
    """

    __slots__ = ()
    params: Mapping[str, float]

    def apply(self, model: Model) -> Model:
        """The model with the optimal parameters (``model.with_params(**params)``).

        Parameters
        ----------
        model : Model
            The model that was designed (or any model with the same parameter names).

        Returns
        -------
        Model
            A copy whose defaults are the optimal :attr:`params`.
        """
        return model.with_params(**self.params)


class InfeasibleDesign(SolverError):
    """No design in the box meets the constraints.

    Parameters
    ----------
    message : str
        Which constraints cannot be met and why.
    status : str
        The solver's status string (see :class:`~suspopt.errors.SolverError`).
    best_achievable : Mapping[str, float]
        Constraint name -> the best value of its quantity over the box on its own (SI
        units).

    Attributes
    ----------
    best_achievable : dict
        Constraint name -> the best value of its quantity over the box on its own (SI
        units); a constraint whose limit is beyond it cannot be met by any design.
    """

    def __init__(self, message: str, status: str, best_achievable: Mapping[str, float]):
        super().__init__(message, status)
        self.best_achievable = dict(best_achievable)


@dataclass(frozen=True)
class ConstraintValue:
    """One constraint at the optimum.

    Attributes
    ----------
    name : str
        The constrained quantity (``"susp_defl"``, ``"tyre_force[FL]/static"``).
    op : {"<=", ">="}
        Upper or lower limit.
    limit : float
        The limit [the quantity's unit].
    value : float
        The quantity at the optimum [same unit].
    multiplier : float
        Lagrange multiplier λ in objective units per quantity unit:
        ∂(optimal objective)/∂(limit) = -λ; λ > 0 for an active upper limit, < 0 for an
        active lower limit, 0 when inactive.
    active : bool
        Whether the constraint binds (|value - limit| <= 1e-6 |limit| and λ != 0).
    unit : str
        SI unit of the quantity.
    """

    name: str
    op: str
    limit: float
    value: float
    multiplier: float
    active: bool
    unit: str

    @property
    def satisfied(self) -> bool:
        """Whether the value meets the limit (to 1e-6 relative)."""
        tol = 1e-6 * max(abs(self.limit), 1e-300)
        return self.value <= self.limit + tol if self.op == "<=" else self.value >= self.limit - tol


@dataclass(frozen=True)
class StartRecord:
    """One start of the multi-start solve.

    Attributes
    ----------
    x0 : dict
        Starting values of the decision parameters [SI units].
    x : dict
        Where the solver stopped [SI units].
    objective : float
        Objective there.
    status : str
        The solver's return status (IPOPT's names; see ``DesignConfig.solver``).
    success : bool
        Whether the solver reported success.
    iterations : int
        Solver iterations.
    time_s : float
        Wall time of this solve [s].
    """

    x0: Mapping[str, float]
    x: Mapping[str, float]
    objective: float
    status: str
    success: bool
    iterations: int
    time_s: float


@dataclass(frozen=True)
class DesignResult(OptimalParams):
    """An optimal passive design.

    Attributes
    ----------
    params : dict
        Optimal decision parameters by name [SI units].
    objective : float
        Objective at the optimum [its unit].
    objective_name : str
        What was minimised (``"body_acc_w"``, or a weighted sum written out).
    quantities : dict
        Every quantity of the problem at the optimum [SI units].
    constraints : tuple of ConstraintValue
        Each constraint's limit, value and multiplier.
    gradient : dict
        ∂objective/∂parameter at the optimum [objective unit per parameter unit].
    bound_multipliers : dict
        Multiplier of each decision parameter's bound (> 0 at an upper bound, < 0 at a
        lower bound, 0 inside) [objective unit per parameter unit].
    converged : bool
        True: the solver converged from at least one start (otherwise a SolverError is
        raised).
    status : str
        The solver's status of the best start.
    iterations : int
        Solver iterations of the best start.
    starts : tuple of StartRecord
        Every start.
    solve_time_s : float
        Wall time of all starts, without building the NLP [s].
    build_time_s : float
        Wall time of building the NLP and the solver [s].
    method : str
        ``"covariance"`` or ``"psd"``.
    road : Road
        The road.
    units : dict
        SI unit of each decision parameter and each quantity, by name (``""`` where a
        name has none, as a weighted-sum objective).
    """

    params: Mapping[str, float]
    objective: float
    objective_name: str
    quantities: Mapping[str, float]
    constraints: tuple[ConstraintValue, ...]
    gradient: Mapping[str, float]
    bound_multipliers: Mapping[str, float]
    converged: bool
    status: str
    iterations: int
    starts: tuple[StartRecord, ...]
    solve_time_s: float
    build_time_s: float
    method: str
    road: Road
    units: Mapping[str, str] = field(default_factory=lambda: frozen_map({}))

    def __repr__(self) -> str:
        params = ", ".join(
            f"{k}={v:.6g}" + (f" {self.units[k]}" if self.units.get(k) else "")
            for k, v in self.params.items()
        )
        active = [c.name for c in self.constraints if c.active]
        unit = self.units.get(self.objective_name, "")
        return (
            f"DesignResult({params}; {self.objective_name}={self.objective:.6g}"
            f"{' ' + unit if unit else ''}; active={active!r}; status={self.status!r})"
        )

    def _repr_html_(self) -> str:
        """The notebook view: the optimum with units, objective, constraints, solver status."""
        from .. import _html as h

        unit = self.units.get
        obj_unit = unit(self.objective_name, "")
        parts = [
            h.line(
                f"objective {self.objective_name} = {h.cell(self.objective)}"
                + (f" [{obj_unit}]" if obj_unit else "")
            ),
            h.table(
                ["parameter", "value", "unit", "∂objective/∂parameter", "at a bound"],
                [
                    [
                        k,
                        v,
                        unit(k, ""),
                        self.gradient.get(k),
                        self.bound_multipliers.get(k, 0.0) != 0.0,
                    ]
                    for k, v in self.params.items()
                ],
                caption="optimum",
            ),
        ]
        if self.constraints:
            parts.append(
                h.table(
                    ["quantity", "limit", "value", "unit", "active", "multiplier"],
                    [
                        [
                            c.name,
                            f"{c.op} {h.cell(c.limit)}",
                            c.value,
                            c.unit,
                            c.active,
                            c.multiplier,
                        ]
                        for c in self.constraints
                    ],
                    caption="constraints",
                )
            )
        others = [k for k in self.quantities if k != self.objective_name]
        if others:
            parts.append(
                h.details(
                    f"quantities at the optimum ({len(self.quantities)})",
                    h.table(
                        ["quantity", "value", "unit"],
                        [[k, v, unit(k, "")] for k, v in self.quantities.items()],
                    ),
                )
            )
        ok = sum(1 for s in self.starts if s.success)
        parts.append(
            h.line(
                f"solver: {self.status}, {self.iterations} iterations; {ok} of "
                f"{len(self.starts)} starts converged; method {self.method}; "
                f"solve {h.cell(self.solve_time_s, 3)} s, build {h.cell(self.build_time_s, 3)} s"
            )
        )
        return h.document("DesignResult", *parts)

    def plot(self, ax=None, **bar_kwargs):
        """Each constraint's value over its limit (:func:`~suspopt.plotting.plot_constraints`).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw; a new figure is made when None.
        **bar_kwargs
            Passed to ``Axes.barh``.

        Returns
        -------
        matplotlib.axes.Axes
        """
        from ..plotting import plot_constraints

        return plot_constraints(self, ax=ax, **bar_kwargs)

    def as_dict(self) -> dict:
        """Plain values (for JSON)."""
        return {
            "params": dict(self.params),
            "objective": self.objective,
            "objective_name": self.objective_name,
            "quantities": dict(self.quantities),
            "constraints": [
                {
                    "name": c.name,
                    "op": c.op,
                    "limit": c.limit,
                    "value": c.value,
                    "multiplier": c.multiplier,
                    "active": c.active,
                    "unit": c.unit,
                }
                for c in self.constraints
            ],
            "gradient": dict(self.gradient),
            "bound_multipliers": dict(self.bound_multipliers),
            "converged": self.converged,
            "status": self.status,
            "iterations": self.iterations,
            "starts": [
                {
                    "x0": dict(s.x0),
                    "x": dict(s.x),
                    "objective": s.objective,
                    "status": s.status,
                    "iterations": s.iterations,
                    "time_s": s.time_s,
                }
                for s in self.starts
            ],
            "solve_time_s": self.solve_time_s,
            "build_time_s": self.build_time_s,
            "method": self.method,
            "road": self.road.as_dict(),
        }

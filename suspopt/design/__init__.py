"""Passive-suspension design: optimal parameters, Pareto fronts and sweeps.

Every objective is a random-road RMS quantity of a linear :class:`~suspopt.models.Model`
(or a static closed form) with exact derivatives: the covariance (Lyapunov) equation for
single-wheel vehicles, the PSD integral with wheelbase delays and two-track coherence for
whole vehicles. By default they are evaluated numerically with exact gradients by modal
sensitivities (:mod:`suspopt.design.modal`) and solved by SLSQP; the symbolic CasADi
transcription with IPOPT's exact Hessian is ``DesignConfig(derivatives="symbolic")``.

Examples
--------
>>> from suspopt import design
>>> from suspopt.models import quarter_car, dampers
>>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
>>> res = design.optimize(car, {"ks": (10e3, 40e3), "cs": (300.0, 6000.0)},
...                       "body_acc_w", {"susp_defl": 0.012}, road=("C", 20.0))
>>> res.constraints[0].active
True
"""

from ._analysis import DEFAULT_WEIGHTING, Road
from .config import DesignConfig
from .pareto import ParetoFront, pareto
from .problem import DesignProblem, optimize
from .quantities import quantity_unit
from .results import ConstraintValue, DesignResult, InfeasibleDesign, StartRecord
from .sweep import Evaluation, SweepResult, grid_designs, scatter, sweep
from .timedomain import TimeDomainResult, optimize_time_domain

__all__ = [
    "ConstraintValue",
    "DEFAULT_WEIGHTING",
    "DesignConfig",
    "DesignProblem",
    "DesignResult",
    "Evaluation",
    "InfeasibleDesign",
    "ParetoFront",
    "Road",
    "StartRecord",
    "SweepResult",
    "TimeDomainResult",
    "grid_designs",
    "optimize",
    "optimize_time_domain",
    "pareto",
    "quantity_unit",
    "scatter",
    "sweep",
]

"""suspopt: vehicle-suspension modelling, analysis, design and semi-active control.

Every vehicle and damper is one symbolic CasADi :class:`~suspopt.models.Model`;
simulation, linearisation and frequency analysis consume it.

Examples
--------
>>> import numpy as np, suspopt as so
>>> from suspopt.models import quarter_car, dampers
>>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
>>> lin = car.linearize()
>>> H = lin.freqresp(np.logspace(-1, 2, 5), input="zr", output="body_acc")
>>> H.shape
(5,)
"""

from importlib import import_module
from typing import TYPE_CHECKING

from . import models
from ._resources import memory_limit, set_memory_limit
from ._version import __version__
from .errors import SolverError, SuspoptError, SuspoptWarning
from .models import (
    Model,
    dampers,
    full_car,
    half_car,
    half_truck,
    quarter_car,
    single_dof,
    tyres,
)

# eager: the function, not its module, must be ``suspopt.simulate`` whatever imports the
# module ``suspopt.simulate`` later (importing a submodule sets the package attribute)
from .simulate import Trajectory, simulate

if TYPE_CHECKING:
    from . import control, design, export, hysteresis, linear, mpc, road
    from .linear import StateSpace, invariant_points, linearize

#: Sub-packages and names imported on first use (``so.linear``, ``so.StateSpace``), so
#: that ``import suspopt`` loads CasADi, the models and the simulation only, not scipy and
#: every layer.
_LAZY = {
    "control": (".control", None),
    "design": (".design", None),
    "export": (".export", None),
    "hysteresis": (".hysteresis", None),
    "linear": (".linear", None),
    "mpc": (".mpc", None),
    "road": (".road", None),
    "StateSpace": (".linear", "StateSpace"),
    "invariant_points": (".linear", "invariant_points"),
    "linearize": (".linear", "linearize"),
}


def __getattr__(name: str):
    """The sub-package or name of :data:`_LAZY`, imported on first use."""
    try:
        module, attr = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'suspopt' has no attribute {name!r}") from None
    value = import_module(module, __name__)
    if attr is not None:
        value = getattr(value, attr)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


__all__ = [
    "Model",
    "SolverError",
    "StateSpace",
    "SuspoptError",
    "SuspoptWarning",
    "Trajectory",
    "__version__",
    "control",
    "dampers",
    "design",
    "export",
    "hysteresis",
    "full_car",
    "half_car",
    "half_truck",
    "invariant_points",
    "linear",
    "linearize",
    "memory_limit",
    "models",
    "mpc",
    "road",
    "quarter_car",
    "set_memory_limit",
    "simulate",
    "single_dof",
    "tyres",
]

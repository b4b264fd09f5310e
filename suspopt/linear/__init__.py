"""Linear analysis of any model: state-space form, frequency response, invariant points."""

from .invariant import InvariantPoint, invariant_points
from .statespace import Mode, StateSpace, discretize, linearize

__all__ = ["InvariantPoint", "Mode", "StateSpace", "discretize", "invariant_points", "linearize"]

"""Linear analysis of any model: state-space form, frequency response, invariant points."""

from .invariant import InvariantPoint, invariant_points
from .statespace import StateSpace, discretize, linearize

__all__ = ["InvariantPoint", "StateSpace", "discretize", "invariant_points", "linearize"]

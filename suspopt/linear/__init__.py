"""Linear analysis of any model: state-space form, frequency response, invariant points."""

from .equivalent import (
    BoucWenEquivalent,
    EquivalentLinearisation,
    bouc_wen_coefficients,
    equivalent_damping,
    equivalent_linearisation,
)
from .invariant import InvariantPoint, find_invariant_points, invariant_points
from .spectra import (
    WheelLayout,
    layout_parameters,
    output_psd,
    rms,
    road_damage,
    state_covariance,
    wheel_layout,
)
from .statespace import Mode, StateSpace, discretize, linearize
from .weighting import WEIGHTINGS, comfort_reaction, vdv, weight_time_history, weighting

__all__ = [
    "BoucWenEquivalent",
    "EquivalentLinearisation",
    "bouc_wen_coefficients",
    "equivalent_damping",
    "equivalent_linearisation",
    "WEIGHTINGS",
    "WheelLayout",
    "comfort_reaction",
    "find_invariant_points",
    "layout_parameters",
    "output_psd",
    "rms",
    "road_damage",
    "state_covariance",
    "vdv",
    "weight_time_history",
    "weighting",
    "wheel_layout",
    "InvariantPoint",
    "Mode",
    "StateSpace",
    "discretize",
    "invariant_points",
    "linearize",
]

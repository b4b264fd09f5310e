"""Symbolic vehicle and damper models (CasADi); they know nothing of solvers or plots."""

from . import dampers, presets, tyres
from .core import Attachment, Component, ComponentContext, Constraint, Model, ParamInfo
from .full_car import full_car
from .half_car import half_car
from .half_truck import half_truck
from .quarter_car import quarter_car, single_dof

__all__ = [
    "Attachment",
    "Component",
    "ComponentContext",
    "Constraint",
    "Model",
    "ParamInfo",
    "dampers",
    "full_car",
    "half_car",
    "half_truck",
    "presets",
    "quarter_car",
    "single_dof",
    "tyres",
]

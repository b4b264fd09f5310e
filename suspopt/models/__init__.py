"""Symbolic vehicle and damper models (CasADi); they know nothing of solvers or plots."""

from . import dampers, presets, tyres
from .builder import ModelBuilder
from .channels import ActuatorChannel, Lag
from .component import Attachment, Component, ComponentContext
from .core import Constraint, Model, ParamInfo
from .facts import Corner, DamperFacts, WheelLayout
from .full_car import full_car
from .half_car import half_car
from .half_truck import half_truck
from .quarter_car import quarter_car, single_dof

__all__ = [
    "ActuatorChannel",
    "Attachment",
    "Component",
    "ComponentContext",
    "Constraint",
    "Corner",
    "DamperFacts",
    "Lag",
    "Model",
    "ModelBuilder",
    "ParamInfo",
    "dampers",
    "full_car",
    "half_car",
    "half_truck",
    "presets",
    "quarter_car",
    "single_dof",
    "tyres",
    "WheelLayout",
]

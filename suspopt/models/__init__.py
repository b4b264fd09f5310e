"""Symbolic vehicle and damper models (CasADi); they know nothing of solvers or plots."""

from . import dampers, tyres
from .core import Attachment, Component, ComponentContext, Constraint, Model, ParamInfo
from .quarter_car import quarter_car, single_dof

__all__ = [
    "Attachment",
    "Component",
    "ComponentContext",
    "Constraint",
    "Model",
    "ParamInfo",
    "dampers",
    "quarter_car",
    "single_dof",
    "tyres",
]

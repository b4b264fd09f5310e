"""Out of suspopt: a model as an FMU (:func:`fmu`), a controller as C (:func:`.controller`).

:class:`ClosedLoop` is a vehicle with an exported controller in the loop, for :func:`fmu`.

Examples
--------
>>> from suspopt import export
>>> export.fmu.__module__, export.controller.__module__
('suspopt.export.fmi2', 'suspopt.export.package')
"""

from . import mpc  # noqa: F401 - registers the QP MPC's C writer in package.CODE_WRITERS
from .fmi2 import fmu
from .loop import ClosedLoop
from .package import controller

__all__ = ["ClosedLoop", "controller", "fmu"]

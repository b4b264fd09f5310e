"""Out of suspopt: a model as an FMU (:func:`fmu`), a controller as C (:func:`.controller`).

:class:`ClosedLoop` is a vehicle with an exported controller in the loop, for :func:`fmu`.

Examples
--------
>>> from suspopt import export
>>> export.fmu.__module__, export.controller.__module__
('suspopt.export.fmi2', 'suspopt.export.package')
"""

from . import mpc as _mpc
from .fmi2 import fmu
from .loop import ClosedLoop
from .package import CODE_WRITERS, controller

CODE_WRITERS[_mpc.SemiActiveMPC] = _mpc.mpc_code  # the QP MPC's C (export.mpc)

__all__ = ["ClosedLoop", "controller", "fmu"]

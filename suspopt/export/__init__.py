"""Out of suspopt: a model as an FMI 2.0 FMU (:func:`fmu`), a controller as C (:func:`controller`).

Examples
--------
>>> from suspopt import export
>>> export.fmu.__module__, export.controller.__module__
('suspopt.export.fmi2', 'suspopt.export.controller')
"""

from .controller import controller
from .fmi2 import fmu

__all__ = ["controller", "fmu"]

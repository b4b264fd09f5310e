"""Out of suspopt: a model as an FMU (:func:`fmu`), a controller as C (:func:`.controller`).

Examples
--------
>>> from suspopt import export
>>> export.fmu.__module__, export.controller.__module__
('suspopt.export.fmi2', 'suspopt.export.package')
"""

from .fmi2 import fmu
from .package import controller

__all__ = ["controller", "fmu"]

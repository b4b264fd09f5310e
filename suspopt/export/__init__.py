"""Vehicle models out of suspopt: an FMI 2.0 FMU of any model (:func:`fmu`).

Examples
--------
>>> from suspopt import export
>>> export.fmu.__module__
'suspopt.export.fmi2'
"""

from .fmi2 import fmu

__all__ = ["fmu"]

"""Damper hysteresis: loops under imposed motion, dissipated energy, Bouc-Wen identification.

``loop``, ``energy_per_cycle`` and ``loss_function`` characterise any damper component;
``identify_bouc_wen`` fits the Bouc-Wen law to a measured force-displacement record and
``identify_model`` fits the parameters of any model to input-output records (both a
global differential-evolution stage and an exact-gradient Gauss-Newton refinement).

References
----------
Reference chapter, §2.2-2.4: eq. 2.4 (energy per cycle), eq. 2.5 (loss function),
eq. 2.6 and Fig. 2.8-2.14 (Bouc-Wen loops), §2.4 (genetic-algorithm identification).
"""

from .grey_box import ModelFit, identify_model
from .identify import DEFAULT_BOUNDS, BoucWenFit, identify_bouc_wen
from .loops import HysteresisLoop, energy_per_cycle, loop, loss_function, nrmse

__all__ = [
    "DEFAULT_BOUNDS",
    "BoucWenFit",
    "HysteresisLoop",
    "ModelFit",
    "energy_per_cycle",
    "identify_bouc_wen",
    "identify_model",
    "loop",
    "loss_function",
    "nrmse",
]

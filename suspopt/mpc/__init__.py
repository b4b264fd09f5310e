"""Semi-active model predictive control, QP and nonlinear.

:class:`SemiActiveMPC` predicts with the exact discretisation of the model's
force-input linearisation, keeps the forces inside the semi-active band linearised
along the predicted relative velocity, softly limits suspension travel, uses the road
ahead when it is known, and solves one QP per step: exactly with daqp by default (one
compiled call a step: vectors, solve, projection), or with OSQP (matrices built once,
vectors updated, warm-started) or through cvxpy (DPP); :data:`QP_BACKENDS` lists them
(:mod:`suspopt.mpc.backends`). It is a controller of
:mod:`suspopt.control`: ``suspopt.control.evaluate`` runs it in closed loop.
"""

from .backends import QP_BACKENDS
from .controller import BACKENDS, OSQP_DEFAULTS, MPCConfig, MPCPlan, SemiActiveMPC
from .nonlinear import METHODS, QP_SOLVERS, NMPCConfig, NMPCPlan, NonlinearMPC
from .qp import CondensedQP

__all__ = [
    "BACKENDS",
    "METHODS",
    "OSQP_DEFAULTS",
    "QP_BACKENDS",
    "QP_SOLVERS",
    "CondensedQP",
    "MPCConfig",
    "MPCPlan",
    "NMPCConfig",
    "NMPCPlan",
    "NonlinearMPC",
    "SemiActiveMPC",
]

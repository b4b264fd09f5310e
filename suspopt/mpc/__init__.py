"""Semi-active model predictive control, QP and nonlinear.

:class:`SemiActiveMPC` predicts with the exact discretisation of the model's
force-input linearisation, keeps the forces inside the semi-active band linearised
along the predicted relative velocity, softly limits suspension travel, uses the road
ahead when it is known, and solves one QP per step: exactly with daqp by default (one
compiled call a step: vectors, solve, projection), or with OSQP (matrices built once,
vectors updated, warm-started), through cvxpy (DPP) or, on the sparse stage-wise form,
exactly with HPIPM (:mod:`suspopt.mpc.structured`, linear in the horizon, taken by
default on long horizons); :data:`QP_BACKENDS` lists them (:mod:`suspopt.mpc.backends`).
:class:`NonlinearMPC` plans the dampers' own commands on the nonlinear model (multiple
shooting; real-time iteration on the condensed QP with daqp by default, or IPOPT). Both
are controllers of :mod:`suspopt.control`: ``suspopt.control.evaluate`` runs them in
closed loop.
"""

from .backends import QP_BACKENDS
from .controller import BACKENDS, OSQP_DEFAULTS, MPCConfig, MPCPlan, SemiActiveMPC
from .nonlinear import METHODS, QP_SOLVERS, NMPCConfig, NMPCPlan, NonlinearMPC
from .qp import CondensedQP
from .rti import DAQP_DEFAULTS

__all__ = [
    "BACKENDS",
    "METHODS",
    "OSQP_DEFAULTS",
    "QP_BACKENDS",
    "QP_SOLVERS",
    "CondensedQP",
    "DAQP_DEFAULTS",
    "MPCConfig",
    "MPCPlan",
    "NMPCConfig",
    "NMPCPlan",
    "NonlinearMPC",
    "SemiActiveMPC",
]

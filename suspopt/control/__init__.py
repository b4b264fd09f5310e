"""Semi-active control: classic laws as controller objects and closed-loop evaluation.

Controllers (:mod:`.laws`) are frozen settings with a sample time; bound to a
:class:`Plant` they return one command per semi-active damper from measured signals. A
classic law states itself once as a symbolic :class:`Law`, which the closed loop evaluates
and :func:`suspopt.export.controller` turns into C.
:func:`evaluate` runs them on the nonlinear model over the same roads and tabulates
ride, travel, tyre-load, energy and timing figures; every realised force is admissible
because the damper component projects every command. :class:`Observed` (:mod:`.observed`)
puts a Kalman filter (:class:`KalmanObserver`, :mod:`.observer`; its algebra in
:mod:`.kalman`) in front of any controller, for runs with sensor noise.
"""

from .cost import Weights
from .evaluate import ClosedLoopRun, Evaluation, evaluate, format_table, interval_function
from .kalman import KalmanFilter, ObserverDesign
from .laws import (
    ADD,
    ClippedLQR,
    Controller,
    Groundhook,
    Hybrid,
    Law,
    Passive,
    Policy,
    PowerDriven,
    Skyhook,
    lqr_design,
)
from .observed import Observed
from .observer import KalmanObserver, admissible_sensors, iso8608_velocity_psd
from .plant import Plant

__all__ = [
    "ADD",
    "ClippedLQR",
    "ClosedLoopRun",
    "Controller",
    "Evaluation",
    "Groundhook",
    "Hybrid",
    "KalmanFilter",
    "KalmanObserver",
    "Law",
    "Observed",
    "ObserverDesign",
    "Passive",
    "Plant",
    "Policy",
    "PowerDriven",
    "Skyhook",
    "Weights",
    "admissible_sensors",
    "evaluate",
    "format_table",
    "interval_function",
    "iso8608_velocity_psd",
    "lqr_design",
]

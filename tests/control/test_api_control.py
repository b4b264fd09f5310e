"""API hygiene of the semi-active modules: documented parameters and fields, examples,
unknown keywords refused, no matplotlib on import."""

import inspect
import subprocess
import sys

import pytest

from suspopt import control, mpc
from suspopt.models import channels, semiactive

FUNCTIONS = [
    control.evaluate,
    control.format_table,
    control.lqr_design,
    semiactive.semi_active_channels,
    semiactive.admissibility_violation,
    semiactive.band,
    semiactive.band_distance,
    mpc.SemiActiveMPC.plan,
    mpc.NonlinearMPC.plan,
]
CLASSES = [
    semiactive.SemiActive,
    channels.ActuatorChannel,
    channels.Lag,
    control.Plant,
    control.Weights,
    control.Passive,
    control.Skyhook,
    control.Groundhook,
    control.Hybrid,
    control.ADD,
    control.PowerDriven,
    control.ClippedLQR,
    control.ClosedLoopRun,
    control.Evaluation,
    mpc.MPCConfig,
    mpc.MPCPlan,
    mpc.SemiActiveMPC,
    mpc.NMPCConfig,
    mpc.NMPCPlan,
    mpc.NonlinearMPC,
]


@pytest.mark.parametrize("fn", FUNCTIONS, ids=lambda f: f.__qualname__)
def test_functions_document_every_parameter(fn):
    doc = inspect.getdoc(fn) or ""
    for name in inspect.signature(fn).parameters:
        if name not in ("self", "cls"):
            assert name in doc, f"{fn.__qualname__}: {name!r} undocumented"
    assert "Examples" in doc or fn.__qualname__.startswith("SemiActiveMPC.")


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_classes_document_every_field(cls):
    doc = inspect.getdoc(cls) or ""
    for name in cls.__dataclass_fields__:
        assert name in doc, f"{cls.__name__}: field {name!r} undocumented"


def test_unknown_keywords_raise_type_error():
    with pytest.raises(TypeError):
        semiactive.SemiActive(c_min=1.0, c_max=2.0, lag=0.01)
    with pytest.raises(TypeError):
        mpc.MPCConfig(horizn=10)
    with pytest.raises(TypeError):
        control.Passive(c=1.0, gain=2.0)
    with pytest.raises(TypeError):
        control.evaluate(None, [], road=None, speed_mps=1.0, duration_s=1.0, rode=None)


def test_settings_are_immutable():
    cfg = mpc.MPCConfig()
    with pytest.raises(AttributeError):
        cfg.horizon = 3
    with pytest.raises(TypeError):
        cfg.solver_options["eps_abs"] = 1.0
    with pytest.raises(AttributeError):
        control.Skyhook().c_sky = 1.0


def test_control_and_mpc_import_without_matplotlib():
    code = "import sys, suspopt.control, suspopt.mpc; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"

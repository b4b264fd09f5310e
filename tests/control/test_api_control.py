"""API hygiene of the semi-active modules: unknown keywords refused, immutable settings,
no matplotlib on import (docstrings: tests/test_docstrings.py)."""

import subprocess
import sys

import pytest

from suspopt import control, mpc
from suspopt.models import semiactive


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

"""Public API hygiene: unknown keywords refused, immutable models, a light import.

Documented parameters, fields and examples: tests/test_docstrings.py.
"""

import subprocess
import sys

import numpy as np
import pytest

import suspopt as so
from suspopt import linear, models
from suspopt.models import dampers


def test_unknown_keywords_raise_type_error():
    car = models.quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1e3))
    t = np.linspace(0.0, 0.1, 11)
    with pytest.raises(TypeError):
        models.quarter_car(
            ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1e3), cs=100.0
        )
    with pytest.raises(TypeError):
        so.simulate(car, t, road={"zr": t})
    with pytest.raises(TypeError):
        car.linearize(xx=None)
    with pytest.raises(TypeError):
        dampers.Linear(c=1.0, k=2.0)
    with pytest.raises(TypeError):
        linear.invariant_points(car, spred=2.0)


def test_models_are_immutable():
    car = models.quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1e3))
    with pytest.raises(AttributeError):
        car.xdot = None
    with pytest.raises(AttributeError):
        dampers.Linear(c=1.0).c = 2.0


def test_import_is_light():
    code = "import sys, suspopt; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_version_and_all():
    assert so.__version__.count(".") == 2
    for name in so.__all__:
        assert hasattr(so, name), name

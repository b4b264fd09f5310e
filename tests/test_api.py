"""Public API hygiene: documented parameters, unknown keywords refused, a light import."""

import inspect
import subprocess
import sys

import numpy as np
import pytest

import suspopt as so
from suspopt import linear, models
from suspopt.models import dampers, tyres

PUBLIC_FUNCTIONS = [
    so.simulate,
    models.quarter_car,
    models.single_dof,
    models.half_car,
    models.full_car,
    models.half_truck,
    linear.StateSpace.modes,
    linear.linearize,
    linear.invariant_points,
    linear.StateSpace.freqresp,
    linear.StateSpace.dcgain,
    linear.StateSpace.subsystem,
    models.Model.linearize,
    models.Model.equilibrium,
    models.Model.param_values,
]
PUBLIC_CLASSES = [
    dampers.Linear,
    dampers.Coulomb,
    dampers.Asymmetric,
    dampers.Maxwell,
    tyres.PointContact,
    linear.InvariantPoint,
    so.Trajectory,
    linear.StateSpace,
]


PUBLIC_FUNCTIONS += [
    getattr(pkg, name)
    for pkg in (so.road, linear)
    for name in pkg.__all__
    if inspect.isfunction(getattr(pkg, name)) and getattr(pkg, name) not in PUBLIC_FUNCTIONS
]


@pytest.mark.parametrize("fn", PUBLIC_FUNCTIONS, ids=lambda f: f.__qualname__)
def test_docstring_lists_every_parameter(fn):
    doc = inspect.getdoc(fn) or ""
    for name in inspect.signature(fn).parameters:
        if name in ("self", "cls"):
            continue
        assert name in doc, f"{fn.__qualname__}: parameter {name!r} undocumented"
    assert "Examples" in doc or fn.__qualname__.startswith(("Model.", "StateSpace.")), fn


@pytest.mark.parametrize("cls", PUBLIC_CLASSES, ids=lambda c: c.__name__)
def test_docstring_lists_every_field(cls):
    doc = inspect.getdoc(cls) or ""
    for name in cls.__dataclass_fields__:
        assert name in doc, f"{cls.__name__}: field {name!r} undocumented"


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

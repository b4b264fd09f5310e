"""API hygiene of the hysteresis package and the new damper components (as test_api.py)."""

import inspect

import numpy as np
import pytest

from suspopt import hysteresis, plotting
from suspopt.models import dampers

FUNCTIONS = [
    hysteresis.loop,
    hysteresis.energy_per_cycle,
    hysteresis.loss_function,
    hysteresis.nrmse,
    hysteresis.identify_bouc_wen,
    hysteresis.identify_model,
    plotting.plot_loop,
]
CLASSES = [
    dampers.BoucWen,
    dampers.Custom,
    hysteresis.HysteresisLoop,
    hysteresis.BoucWenFit,
    hysteresis.ModelFit,
]


@pytest.mark.parametrize("fn", FUNCTIONS, ids=lambda f: f.__name__)
def test_docstring_lists_every_parameter_and_has_examples(fn):
    doc = inspect.getdoc(fn) or ""
    for name in inspect.signature(fn).parameters:
        if name != "line_kwargs":
            assert name in doc, f"{fn.__name__}: parameter {name!r} undocumented"
    assert "Examples" in doc and ">>>" in doc


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_docstring_lists_every_field(cls):
    doc = inspect.getdoc(cls) or ""
    for name in cls.__dataclass_fields__:
        assert name in doc, f"{cls.__name__}: field {name!r} undocumented"


def test_unknown_keywords_raise_type_error():
    d = dampers.Linear(c=1.0)
    q = np.sin(np.linspace(0, 2 * np.pi, 50))
    with pytest.raises(TypeError):
        hysteresis.loop(d, 0.01, 1.0, cycle=3)
    with pytest.raises(TypeError):
        hysteresis.identify_bouc_wen(q, q, bound={})
    with pytest.raises(TypeError):
        dampers.Custom(lambda x, v: -v, parameters={})


def test_all_is_complete():
    for name in hysteresis.__all__:
        assert hasattr(hysteresis, name)


def test_import_is_light():
    import subprocess
    import sys

    code = "import sys, suspopt.hysteresis; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"

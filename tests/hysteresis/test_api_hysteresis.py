"""API hygiene of the hysteresis package and the new damper components (as test_api.py).

Documented parameters, fields and examples: tests/test_docstrings.py.
"""

import numpy as np
import pytest

from suspopt import hysteresis
from suspopt.models import dampers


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

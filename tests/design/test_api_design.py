"""API hygiene of suspopt.design: unknown keywords refused (docstrings: test_docstrings.py)."""

import pytest

from suspopt import design
from suspopt.models import dampers, quarter_car


def test_unknown_keywords_raise_type_error():
    car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    with pytest.raises(TypeError):
        design.optimize(car, {"cs": (300.0, 6000.0)}, n_start=2)
    with pytest.raises(TypeError):
        design.pareto(car, {"cs": (300.0, 6000.0)}, npoints=3)
    with pytest.raises(TypeError):
        design.DesignConfig(max_iter=3)
    with pytest.raises(TypeError, match="not pickled"):
        import pickle

        pickle.dumps(design.DesignProblem(car, {"cs": (300.0, 6000.0)}))


@pytest.mark.parametrize(
    ("minimize", "subject_to", "match"),
    [
        ({"body_acc": 1.0, "susp_defl": -100.0}, None, r"weights must be >= 0 .*'susp_defl'"),
        ("body_acc", {"susp_defl": -0.01}, r"subject_to\['susp_defl'\] = -0.01: an upper limit"),
    ],
)
def test_a_goal_no_design_can_mean_is_refused_before_solving(minimize, subject_to, match):
    """RMS values are >= 0: a negative weight would maximise one, a negative upper limit
    cannot be met by any design."""
    from suspopt import design
    from suspopt.models import dampers, quarter_car

    car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    with pytest.raises(ValueError, match=match):
        design.optimize(car, {"cs": (300.0, 6000.0)}, minimize, subject_to, ("C", 20.0))

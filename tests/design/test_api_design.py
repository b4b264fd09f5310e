"""API hygiene of suspopt.design: documented parameters and fields, unknown keywords refused."""

import inspect

import pytest

from suspopt import design
from suspopt.models import dampers, quarter_car
from suspopt.plotting import plot_pareto

FUNCTIONS = [
    design.optimize,
    design.pareto,
    design.sweep,
    design.grid_designs,
    design.scatter,
    design.quantity_unit,
    design.DesignProblem,
    design.Evaluation,
    plot_pareto,
    design.DesignProblem.evaluate,
    design.DesignProblem.gradient,
    design.DesignProblem.reference_quantities,
    design.DesignProblem.best_achievable,
    design.Evaluation.batch,
]
CLASSES = [
    design.DesignConfig,
    design.DesignResult,
    design.ConstraintValue,
    design.StartRecord,
    design.ParetoFront,
    design.SweepResult,
    design.Road,
]


@pytest.mark.parametrize("fn", FUNCTIONS, ids=lambda f: f.__qualname__)
def test_docstrings_list_every_parameter(fn):
    doc = inspect.getdoc(fn) or ""
    for name in inspect.signature(fn).parameters:
        if name in ("self", "cls") or name.startswith("_"):
            continue
        assert name in doc, f"{fn.__qualname__}: {name!r} undocumented"


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_docstrings_list_every_field(cls):
    doc = inspect.getdoc(cls) or ""
    for name in cls.__dataclass_fields__:
        assert name in doc, f"{cls.__name__}: {name!r} undocumented"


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

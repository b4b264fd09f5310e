"""One parser for both design front doors: optimize and optimize_time_domain read ``over``,
``minimize`` and ``subject_to`` by the same rules, with the same messages.

Oracles: for malformed specifications, the other front door (same exception type, same
message after the name of the entry point); for the time-domain forms the random-road
front door always took (a lower limit, a zero weight), plain suspopt.simulate of the
design (the same RK4 discretisation, a separate compiled loop) and the closed form
d(objective*)/d(limit) = 1 when the objective and the limit are the same RMS.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspopt import design, simulate
from suspopt.design.quantities import OutputStatistics, RmsQuantities, parse_spec
from suspopt.models import dampers, full_car, quarter_car
from suspopt.road import iso8608

from .test_vehicles import AXLE_DAMPERS
from .test_vehicles import CAR as FULL_CAR

CAR = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
BASE = {"over": {"cs": (300.0, 6000.0)}, "minimize": "body_acc", "subject_to": {"susp_defl": 0.02}}
T_SHORT = np.arange(0.0, 0.2, 1e-3)
ROAD_SHORT = {"zr": 0.01 * np.sin(2 * np.pi * 1.5 * T_SHORT)}

NOT_A_NUMBER = st.one_of(st.text(max_size=4), st.none(), st.lists(st.floats(), max_size=2))
NON_FINITE = st.sampled_from([math.inf, -math.inf, math.nan])
UNKNOWN_PARAM = st.text(min_size=1, max_size=6).filter(lambda s: s not in CAR.param_names)
BAD_OP = st.text(max_size=3).filter(lambda s: s not in ("<=", ">="))
POSITIVE = st.floats(1.0, 1e4)


@st.composite
def bad_over(draw):
    kind = draw(st.sampled_from(["type", "empty", "name", "pair", "number", "finite", "order"]))
    if kind == "type":
        return draw(st.one_of(st.none(), st.text(max_size=4), st.lists(POSITIVE, max_size=2)))
    if kind == "empty":
        return {}
    if kind == "name":
        return {draw(UNKNOWN_PARAM): (1.0, 2.0)}
    if kind == "pair":
        return {"cs": draw(st.one_of(POSITIVE, st.text(max_size=3), st.tuples(*[POSITIVE] * 3)))}
    if kind == "number":
        return {"cs": (draw(NOT_A_NUMBER), 6000.0)}
    if kind == "finite":
        return {"cs": (300.0, draw(NON_FINITE))}
    a = draw(st.floats(-1e4, 1e4))  # reversed, empty or inadmissible (cs >= 0)
    b = draw(st.floats(-1e4, 1e4))
    if 0 <= a < b:
        a, b = -b - 1.0, a
    return {"cs": (a, b)}


@st.composite
def bad_minimize(draw):
    kind = draw(st.sampled_from(["type", "empty", "number", "finite", "negative", "zero"]))
    if kind == "type":
        return draw(st.one_of(st.none(), POSITIVE, st.lists(st.just("body_acc"), max_size=2)))
    if kind == "empty":
        return {}
    if kind == "number":
        return {"body_acc": draw(NOT_A_NUMBER)}
    if kind == "finite":
        return {"body_acc": draw(NON_FINITE)}
    if kind == "negative":
        return {"body_acc": 1.0, "susp_defl": draw(st.floats(-1e6, -1e-9))}
    return {"body_acc": 0.0, "susp_defl": 0.0}


@st.composite
def bad_subject_to(draw):
    kind = draw(st.sampled_from(["type", "key", "op", "number", "finite", "upper"]))
    if kind == "type":
        return draw(st.one_of(POSITIVE, st.text(max_size=3), st.just([("susp_defl", 0.02)])))
    if kind == "key":
        return {draw(st.one_of(st.integers(), st.none())): 0.02}
    if kind == "op":
        return {"susp_defl": (draw(BAD_OP), 0.02)}
    if kind == "number":
        return {"susp_defl": (draw(st.sampled_from(["<=", ">="])), draw(NOT_A_NUMBER))}
    if kind == "finite":
        return {"susp_defl": draw(NON_FINITE)}
    upper = draw(st.floats(-1e3, 0.0))  # an upper limit no design meets
    return {"susp_defl": draw(st.sampled_from([upper, ("<=", upper)]))}


def _error(call):
    with pytest.raises((TypeError, ValueError)) as info:
        call()
    return info.value


@settings(max_examples=150, deadline=None)
@given(
    part=st.sampled_from(["over", "minimize", "subject_to"]),
    data=st.data(),
)
def test_a_malformed_spec_gets_the_same_error_from_both_front_doors(part, data):
    bad = data.draw(
        {"over": bad_over, "minimize": bad_minimize, "subject_to": bad_subject_to}[part]()
    )
    spec = {**BASE, part: bad}
    a = _error(lambda: design.optimize(CAR, **spec))
    b = _error(lambda: design.optimize_time_domain(CAR, **spec, road=ROAD_SHORT, t=T_SHORT))
    assert type(a) is type(b)
    where_a, _, rest_a = str(a).partition(": ")
    where_b, _, rest_b = str(b).partition(": ")
    assert (where_a, where_b) == ("design", "optimize_time_domain")
    assert rest_a == rest_b
    assert rest_a.startswith(part) or f" {part}" in rest_a  # the argument is named


@pytest.mark.parametrize(
    ("spec", "error", "match"),
    [
        (
            {"over": {"cs": ("300", 6000.0)}},
            TypeError,
            r"over\['cs'\]\[0\] must be a real number \[N s/m\]; got '300'",
        ),
        (
            {"over": {"cs": 300.0}},
            ValueError,
            r"over\['cs'\] must be \(lower, upper\) \[N s/m\]; got 300.0",
        ),
        ({"minimize": 3}, TypeError, "minimize must be a"),
        ({"minimize": {"body_acc": 0.0}}, ValueError, r"must not all be zero \[-\]"),
        ({"subject_to": [("susp_defl", 0.02)]}, TypeError, "subject_to must be None or a dict"),
        ({"subject_to": {"susp_defl": 0.0}}, ValueError, r"upper limit must be > 0 \[m\]"),
        (
            {"subject_to": {"susp_defl": ("<", 0.02)}},
            ValueError,
            "operator must be '<=' or '>='; got '<'",
        ),
    ],
)
def test_refusals_name_the_argument_the_value_and_the_rule(spec, error, match):
    for call in (
        lambda: design.optimize(CAR, **{**BASE, **spec}),
        lambda: design.optimize_time_domain(CAR, **{**BASE, **spec}, road=ROAD_SHORT, t=T_SHORT),
    ):
        with pytest.raises(error, match=match):
            call()


def test_unknown_names_come_from_each_vocabulary():
    """Random-road quantities vs outputs: each front door names what it takes."""
    with pytest.raises(ValueError, match=r"design: minimize: unknown quantity 'body_acc_x'; use"):
        design.optimize(CAR, **{**BASE, "minimize": "body_acc_x"})
    with pytest.raises(
        ValueError, match=r"optimize_time_domain: subject_to: unknown output 'body_acc_w' of "
    ):
        design.optimize_time_domain(
            CAR, **{**BASE, "subject_to": {"body_acc_w": 1.0}}, road=ROAD_SHORT, t=T_SHORT
        )


def test_a_name_without_its_corner_applies_to_every_corner_in_both():
    """susp_defl on a full car -> one limit per corner, in the model's corner order."""
    car = full_car(**FULL_CAR, dampers=AXLE_DAMPERS)
    want = [("susp_defl[FL]", "<=", 0.02), ("susp_defl[FR]", "<=", 0.02)]
    want += [("susp_defl[RL]", "<=", 0.02), ("susp_defl[RR]", "<=", 0.02)]
    over = {"c1": (500.0, 8000.0)}
    for vocabulary in (RmsQuantities.of("design", car, None), OutputStatistics(car)):
        spec = parse_spec("x", vocabulary, over, "body_acc", {"susp_defl": 0.02})
        assert list(spec.constraints) == want
        assert spec.names == ("c1",) and spec.lower.tolist() == [500.0]
    # the random-road grammar expands its own forms too
    spec = parse_spec(
        "x", RmsQuantities.of("design", car, None), over, "body_acc", {"tyre_force/static": 0.3}
    )
    assert [c[0] for c in spec.constraints] == [f"tyre_force[{c}]/static" for c in car.corners]


def test_time_domain_takes_a_lower_limit_and_a_zero_weight():
    """minimize RMS travel subject to RMS travel >= L, L being its RMS at cs = 2500 N s/m:
    travel falls as cs rises (checked by simulation), so cs* = 2500 and, the objective
    being the constrained RMS itself, d objective* / d L = 1: multiplier -1. A lower limit
    <= 0 holds everywhere (inactive); a zero weight still reports its output."""
    t = np.arange(0.0, 4.0, 2e-3)
    z = iso8608("C", length_m=20.0 * 4.0, dx_m=20.0 * 2e-3, seed=3).track(0)
    road = {"zr": z[: t.size], "zr_dot": np.gradient(z[: t.size], t)}
    settle = t >= 1.0 - 1e-9

    def rms(cs, name):
        traj = simulate(CAR, t, w=road, method="rk4", params={"cs": cs})
        return math.sqrt(np.mean(traj[name][settle] ** 2))

    travel = [rms(cs, "susp_defl") for cs in (300.0, 1000.0, 2500.0, 4000.0, 6000.0)]
    assert all(np.diff(travel) < 0)
    limit = travel[2]
    res = design.optimize_time_domain(
        CAR,
        {"cs": (300.0, 6000.0)},
        {"susp_defl": 1.0, "body_acc": 0.0},
        {"susp_defl": (">=", limit), "body_acc": (">=", -1.0)},
        road=road,
        t=t,
        settle_s=1.0,
    )
    assert res.params["cs"] == pytest.approx(2500.0, rel=1e-4)
    lower, vacuous = res.constraints
    assert (lower.name, lower.op, lower.active) == ("susp_defl", ">=", True)
    assert lower.value == pytest.approx(limit, rel=1e-6) and lower.satisfied
    assert lower.multiplier == pytest.approx(-1.0, rel=1e-4)
    assert (vacuous.op, vacuous.active, vacuous.satisfied) == (">=", False, True)
    assert abs(vacuous.multiplier) < 1e-8
    assert res.objective == pytest.approx(limit, rel=1e-6)
    assert res.quantities["body_acc"] == pytest.approx(rms(res.params["cs"], "body_acc"), rel=1e-6)


OUTPUT = st.sampled_from(["body_acc", "susp_defl", "tyre_force", "damper_force"])


@settings(max_examples=100, deadline=None)
@given(
    lo=st.floats(0.0, 1e4),
    width=st.floats(1e-3, 1e4),
    weights=st.dictionaries(OUTPUT, st.floats(0.0, 1e3), min_size=1).filter(
        lambda w: any(w.values())
    ),
    limits=st.dictionaries(
        OUTPUT, st.tuples(st.sampled_from(["<=", ">="]), st.floats(1e-6, 1e4)), max_size=3
    ),
    bare=st.booleans(),
)
def test_a_valid_spec_on_outputs_reads_the_same_in_both_vocabularies(
    lo, width, weights, limits, bare
):
    """Outputs are names of both vocabularies: the two parses agree with the spec as given."""
    over = {"cs": [lo, lo + width]}
    subject_to = {k: (v[1] if bare and v[0] == "<=" else v) for k, v in limits.items()}
    want = [(k, op, v) for k, (op, v) in limits.items()]
    for vocabulary in (RmsQuantities.of("design", CAR, None), OutputStatistics(CAR)):
        spec = parse_spec("x", vocabulary, over, weights, subject_to)
        assert dict(spec.box) == {"cs": (lo, lo + width)}
        assert dict(spec.weights) == weights and spec.objective is None
        assert list(spec.constraints) == want

"""Vehicle files for every model: the examples, ``suspopt check``, ``linearize``, the schema.

The reference numbers come from outside the command line: the same vehicles built in
Python from :mod:`suspopt.models` and :mod:`suspopt.models.presets` (their curves read
with numpy), the lever rule for static loads, and the modal kinetic-energy shares of an
undamped mechanical system for the dominant co-ordinate (numpy's generalised
eigenproblem of M and K).
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from suspopt.cli import main
from suspopt.cli.config.schema import CLIError
from suspopt.cli.config.vehicle import check_vehicle, vehicle_spec
from suspopt.cli.config.vehicle_schema import json_schema, json_schema_text
from suspopt.cli.report import mode_table
from suspopt.linear.statespace import coordinates, participation
from suspopt.models import dampers, full_car, half_car, presets, quarter_car, single_dof
from suspopt.models.half_truck import half_truck
from suspopt.models.semiactive import SemiActive, SemiActiveCurves

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
SCHEMA_FILE = ROOT / "suspopt" / "cli" / "vehicle.schema.json"
G = 9.80665


def _curves():
    data = np.genfromtxt(EXAMPLES / "full_car_damper_curves.csv", delimiter=",", names=True)
    return (data["v"], data["soft"]), (data["v"], data["hard"])


def _python_vehicles():
    """Each example vehicle built directly with the library (the file's values by hand)."""
    L = dampers.Linear
    soft, hard = _curves()
    sa = SemiActive(c_min=300.0, c_max=4000.0, tau=0.01)
    curves = SemiActiveCurves(soft=soft, hard=hard, command="level")
    car = dict(presets.MIDSIZE_CAR)
    return {
        "quarter_car": lambda: quarter_car(**presets.QUARTER_CAR, ct=0.0, damper=L(c=1500.0)),
        "single_dof": lambda: single_dof(m=250.0, k=16e3, damper=L(c=1500.0)),
        "half_car_pitch": lambda: half_car(
            **presets.HALF_CAR_PITCH, damper_front=L(c=1500.0), damper_rear=L(c=1300.0)
        ),
        "half_car_roll": lambda: half_car(
            **presets.HALF_CAR_ROLL,
            mode="roll",
            damper_front=dampers.Maxwell(c=1500.0, k=2e5),
            damper_rear=dampers.Maxwell(c=1500.0, k=2e5),
        ),
        "full_car": lambda: full_car(
            **car,
            k_arb1=15e3,
            dampers={
                "FL": L(c=1700.0),
                "FR": L(c=1700.0),
                "RL": dampers.Maxwell(c=1500.0, k=3e5),
                "RR": L(c=1500.0),
            },
        ),
        "half_truck": lambda: half_truck(
            **presets.TRACTOR_SEMITRAILER,
            dampers={"front": L(c=1e4), "rear": L(c=2e4), "trailer": L(c=2e4)},
            fifth_wheel_damper=L(c=5e4),
        ),
        "quarter_car_semi_active": lambda: quarter_car(**presets.QUARTER_CAR, damper=sa),
        "full_car_semi_active": lambda: full_car(
            **car, k_arb1=15e3, dampers={"FL": sa, "FR": sa, "RL": curves, "RR": curves}
        ),
    }


VEHICLE_EXAMPLES = sorted(_python_vehicles())


def test_every_vehicle_example_is_tested():
    """Every vehicle file in examples/ (all but the design and mpc files) is listed here."""
    files = {p.stem for p in EXAMPLES.glob("*.toml") if not p.stem.startswith(("design", "mpc"))}
    assert files == set(VEHICLE_EXAMPLES)


@pytest.mark.parametrize("name", VEHICLE_EXAMPLES)
def test_example_linearize_matches_the_python_api(name, tmp_path, capsys):
    """``linearize --json`` of each example: the model, parameters, modes and static loads
    of the same vehicle built in Python."""
    out = tmp_path / "modes.json"
    path = EXAMPLES / f"{name}.toml"
    assert main(["linearize", "--vehicle", str(path), "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    s = json.loads(out.read_text())
    model = _python_vehicles()[name]()
    ss = model.linearize()
    assert s["model"] == model.name
    assert s["params"] == pytest.approx(dict(model.params), rel=1e-12)
    np.testing.assert_allclose(s["natural_frequencies_hz"], ss.natural_frequencies(), rtol=1e-9)
    np.testing.assert_allclose(s["damping_ratios"], ss.damping_ratios(), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose([m["f_hz"] for m in s["modes"]], ss.natural_frequencies(), rtol=1e-9)
    loads = model.static_loads()
    assert s["static_loads_n"] == pytest.approx(
        {(c or "wheel"): loads[k.static_load] for c, k in model.corner_table.items()}, rel=1e-12
    )
    assert f"{ss.natural_frequencies()[0]:.4f}" in printed


@pytest.mark.parametrize("name", VEHICLE_EXAMPLES)
def test_example_check_prints_parameters_modes_and_loads(name, capsys):
    """``check`` of each example: exit 0, every parameter with its unit, every mode."""
    path = EXAMPLES / f"{name}.toml"
    assert main(["check", str(path)]) == 0
    printed = capsys.readouterr().out
    model = _python_vehicles()[name]()
    assert printed.startswith(f"{path}: valid: {model.name}")
    lines = printed.splitlines()
    for p in model.param_names:
        row = next(line for line in lines if line.split()[:1] == [p])
        assert model.param_info[p].unit in row and model.param_info[p].doc in row
    for f in model.linearize().natural_frequencies():
        assert f"{f:.4f}" in printed
    if model.corner_table:
        assert "static tyre loads [N]:" in printed


@pytest.mark.parametrize("name", VEHICLE_EXAMPLES)
def test_example_validates_with_the_json_schema(name):
    """Each example is valid by the shipped JSON Schema (jsonschema, draft-07)."""
    doc = tomllib.loads((EXAMPLES / f"{name}.toml").read_text())
    jsonschema.Draft7Validator(json.loads(SCHEMA_FILE.read_text())).validate(doc)


def test_the_shipped_schema_is_the_generated_one(capsys):
    """suspopt/cli/vehicle.schema.json is json_schema() and what ``check --schema`` prints;
    it is a valid draft-07 schema."""
    assert SCHEMA_FILE.read_text() == json_schema_text()
    assert main(["check", "--schema"]) == 0
    assert capsys.readouterr().out == SCHEMA_FILE.read_text()
    jsonschema.Draft7Validator.check_schema(json_schema())


# ------------------------------------------------- the schema never refuses more
_EXAMPLE_DOCS = {n: tomllib.loads((EXAMPLES / f"{n}.toml").read_text()) for n in VEHICLE_EXAMPLES}
_VALIDATOR = jsonschema.Draft7Validator(json_schema())
_BAD = st.one_of(
    st.text(max_size=6),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=False, allow_infinity=False, width=32),
    st.lists(st.integers(0, 3), max_size=2),
    st.dictionaries(st.sampled_from(["x", "type", "c"]), st.integers(-2, 2), max_size=2),
)


@st.composite
def mutated(draw):
    """An example document with one key replaced, added or set to a bad value."""
    name = draw(st.sampled_from(VEHICLE_EXAMPLES))
    doc = json.loads(json.dumps(_EXAMPLE_DOCS[name]))
    tables = [doc] + [t for t in _nested(doc)]
    table = draw(st.sampled_from(tables))
    kind = draw(st.sampled_from(["replace", "negative", "unknown"]))
    keys = [k for k, v in table.items() if not isinstance(v, dict)]
    if kind == "unknown" or not keys:
        table[draw(st.from_regex(r"[a-z][a-z0-9_]{0,6}", fullmatch=True))] = draw(_BAD)
    elif kind == "negative":
        k = draw(st.sampled_from(keys))
        table[k] = -abs(table[k]) - 1.0 if isinstance(table[k], float) else draw(_BAD)
    else:
        table[draw(st.sampled_from(keys))] = draw(_BAD)
    return name, doc


def _nested(t):
    for v in t.values():
        if isinstance(v, dict):
            yield v
            yield from _nested(v)


def _cli_rejects(doc) -> bool:
    try:
        check_vehicle(doc, "v.toml", base=EXAMPLES).build()
    except CLIError as exc:
        assert "\n" not in str(exc)
        return True
    return False


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=mutated())
def test_what_the_schema_rejects_the_command_line_rejects(case):
    """A wrong type, an out-of-range value or an unknown key in any example: whenever
    the JSON Schema rejects the file, the command line rejects it too (one line)."""
    name, doc = case
    assume(not _VALIDATOR.is_valid(doc))
    assert _cli_rejects(doc), (name, doc)


@pytest.mark.parametrize(
    ("change", "where"),
    [
        (lambda d: d.update(ms=-1.0), None),
        (lambda d: d.update(ms="heavy"), None),
        (lambda d: d.update(kss=1.0), None),
        (lambda d: d["damper"].update(c=-5.0), "damper"),
        (lambda d: d["damper"].update(type="magic"), "damper"),
        (lambda d: d.update(tyre={"lift_off": 1}), "tyre"),
        (lambda d: d.update(preset="bus"), None),
    ],
)
def test_schema_and_command_line_both_reject(change, where):
    """Mutations of the quarter-car example that both the schema and the CLI reject."""
    doc = json.loads(json.dumps(_EXAMPLE_DOCS["quarter_car"]))
    change(doc)
    assert not _VALIDATOR.is_valid(doc)
    assert _cli_rejects(doc)


# ------------------------------------------------------- the dominant co-ordinate
def _energy_shares(M, K):
    """Undamped modes of M q'' + K q = 0: frequencies [Hz] and m_j u_j² / Σ m u²."""
    w2, U = scipy.linalg.eigh(K, M)
    shares = (np.diag(M)[:, None] * U**2) / np.einsum("ij,ij->j", M @ U, U)
    return np.sqrt(w2) / (2 * np.pi), shares


def test_quarter_car_participation_is_the_kinetic_energy_share():
    """Undamped quarter car: each co-ordinate's participation in each mode is its share of
    the mode's kinetic energy; the body mode is dominated by zs, the wheel hop by zu."""
    p = dict(ms=250.0, mu=35.0, ks=16e3, kt=160e3)
    car = quarter_car(**p, damper=dampers.Linear(c=0.0))
    M = np.diag([p["ms"], p["mu"]])
    K = np.array([[p["ks"], -p["ks"]], [-p["ks"], p["ks"] + p["kt"]]])
    f, shares = _energy_shares(M, K)
    rows = mode_table(car.linearize())
    np.testing.assert_allclose([r["f_hz"] for r in rows], f, rtol=1e-9)
    for k, r in enumerate(rows):
        got = [r["participation"].get(c, 0.0) for c in ("zs", "zu")]
        np.testing.assert_allclose(got, shares[:, k], rtol=1e-6, atol=0.01)
    assert [r["dominant"] for r in rows] == ["zs", "zu"]


def test_half_car_bounce_and_pitch_participation():
    """Undamped pitch half car (eq. 2.9) with a k1 = b k2 (bounce and pitch uncoupled):
    the participations are the kinetic-energy shares of M⁻¹K's modes; bounce is
    dominated by z, pitch by alpha, each wheel hop by its wheel."""
    p = dict(
        m=1100.0, J=1800.0, m1=45.0, m2=50.0, a=1.1, b=1.4, k1=28e3, k2=22e3, k01=190e3, k02=200e3
    )
    zero = dampers.Linear(c=0.0)
    car = half_car(**p, damper_front=zero, damper_rear=zero)
    k1, k2, a, b = p["k1"], p["k2"], p["a"], p["b"]
    K = np.array(
        [
            [k1 + k2, a * k1 - b * k2, -k1, -k2],
            [a * k1 - b * k2, a * a * k1 + b * b * k2, -a * k1, b * k2],
            [-k1, -a * k1, k1 + p["k01"], 0],
            [-k2, b * k2, 0, k2 + p["k02"]],
        ]
    )
    M = np.diag([p["m"], p["J"], p["m1"], p["m2"]])
    f, shares = _energy_shares(M, K)
    rows = mode_table(car.linearize())
    np.testing.assert_allclose([r["f_hz"] for r in rows], f, rtol=1e-9)
    names = ("z", "alpha", "zu[front]", "zu[rear]")
    for k, r in enumerate(rows):
        got = [r["participation"].get(c, 0.0) for c in names]
        np.testing.assert_allclose(got, shares[:, k], rtol=1e-6, atol=0.01)
        assert r["dominant"] == names[int(np.argmax(shares[:, k]))]
    assert {r["dominant"] for r in rows[:2]} == {"z", "alpha"}
    assert {r["dominant"] for r in rows[2:]} == {"zu[front]", "zu[rear]"}
    assert min(r["participation"][r["dominant"]] for r in rows) > 0.9


@settings(max_examples=50, deadline=None)
@given(scale=st.lists(st.floats(1e-3, 1e3), min_size=4, max_size=4))
def test_participation_does_not_depend_on_the_units_of_the_states(scale):
    """D A D⁻¹ (every state rescaled) has the same participation factors; each mode's
    factors sum to 1."""
    car = quarter_car(**presets.QUARTER_CAR, damper=dampers.Linear(c=1500.0))
    A = car.linearize().A
    D = np.diag(scale)
    lam, P = participation(A)
    lam2, P2 = participation(D @ A @ np.linalg.inv(D))
    order, order2 = np.lexsort((lam.imag, lam.real)), np.lexsort((lam2.imag, lam2.real))
    np.testing.assert_allclose(lam[order], lam2[order2], rtol=1e-8)
    np.testing.assert_allclose(P[:, order], P2[:, order2], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(P.sum(axis=0), 1.0, rtol=1e-12)


def test_coordinates_pair_positions_with_rates():
    """A position state and its rate form one co-ordinate; a first-order state is alone."""
    names = ("z", "z_dot", "zu[FL]", "zu_dot[FL]", "c_sa[FL]", "z_bw")
    assert coordinates(names) == [
        ("z", (0, 1)),
        ("zu[FL]", (2, 3)),
        ("c_sa[FL]", (4,)),
        ("z_bw", (5,)),
    ]


# -------------------------------------------------------------- static loads
def test_static_loads_are_the_lever_rule(tmp_path):
    """Full car, half car and half truck: the loads linearize writes are the lever rule."""
    out = tmp_path / "m.json"

    def loads(name):
        assert main(["linearize", "--vehicle", str(EXAMPLES / name), "--json", str(out)]) == 0
        return json.loads(out.read_text())["static_loads_n"]

    c = presets.MIDSIZE_CAR
    wb = c["a"] + c["b"]
    full = loads("full_car.toml")
    assert full["FL"] == pytest.approx(c["m"] * G * c["b"] / (2 * wb) + c["m1"] * G, rel=1e-12)
    assert full["RR"] == pytest.approx(c["m"] * G * c["a"] / (2 * wb) + c["m2"] / 2 * G, rel=1e-12)
    h = presets.HALF_CAR_PITCH
    half = loads("half_car_pitch.toml")
    assert half["front"] == pytest.approx(
        h["m"] * G * h["b"] / (h["a"] + h["b"]) + h["m1"] * G, rel=1e-12
    )
    t = presets.TRACTOR_SEMITRAILER
    truck = loads("half_truck.toml")
    f5 = t["mt"] * G * t["l6"] / (t["l5"] + t["l6"])  # the trailer's weight on the fifth wheel
    assert truck["trailer"] == pytest.approx(t["mt"] * G - f5 + t["mu3"] * G, rel=1e-12)
    # moments about the tractor's rear axle: front axle load
    front = (t["mc"] * G * t["l2"] + f5 * (t["l2"] - t["l4"])) / (t["l1"] + t["l2"])
    assert truck["front"] == pytest.approx(front + t["mu1"] * G, rel=1e-12)
    total = (t["mc"] + t["mt"] + t["mu1"] + t["mu2"] + t["mu3"]) * G
    assert sum(truck.values()) == pytest.approx(total, rel=1e-12)


# ------------------------------------------------------------ damper tables
def test_damper_tables_corner_over_axle_over_vehicle():
    """[damper.FR] over [damper.front] over [damper]; a table without type inherits; a
    table with another type starts from that law's defaults."""
    spec = vehicle_spec(
        {
            "preset": "midsize_car",
            "damper": {
                "type": "linear",
                "c": 2000.0,
                "front": {"c": 1800.0},
                "FR": {"c": 1600.0},
                "rear": {"type": "coulomb", "F0": 100.0},
            },
        }
    )
    p = spec.model.params
    assert (p["c[FL]"], p["c[FR]"]) == (1800.0, 1600.0)
    assert p["F0[rear]"] == 100.0 and p["v_eps[rear]"] == 0.01  # the Coulomb default
    assert spec.damper_summary()["RL"]["type"] == "coulomb"


def test_half_truck_fifth_wheel_and_default_dampers():
    """The truck's suspensions default to linear 1e4 / 2e4 N s/m; [damper] does not cover
    the fifth wheel, [damper.fifth_wheel] does."""
    spec = vehicle_spec({"model": "half_truck", "damper": {"c": 3e4, "type": "linear"}})
    assert (spec.model.params["cf"], spec.model.params["c5"]) == (3e4, 0.0)
    spec = vehicle_spec({"model": "half_truck"})
    assert [spec.model.params[k] for k in ("cf", "cr", "ct")] == [1e4, 2e4, 2e4]
    spec = vehicle_spec({"model": "half_truck", "damper": {"fifth_wheel": {"type": "linear"}}})
    assert spec.model.params["c5"] == 0.0


def test_scaled_damping_every_damper():
    """Every damper's damping parameters are scaled; measured curves alone cannot be."""
    spec = vehicle_spec(
        {"preset": "midsize_car", "damper": {"type": "linear", "rear": {"c": 1800.0}}}
    )
    assert spec.scaled_damping(2.0) == {"c1": 3000.0, "c2": 3600.0}
    path = EXAMPLES / "full_car_damper_curves.csv"
    curves = vehicle_spec({"damper": {"type": "semi_active_curves", "curves": str(path)}})
    with pytest.raises(CLIError, match="no damper of this vehicle"):
        curves.scaled_damping(2.0)


def test_lift_off_reaches_the_model():
    """[tyre] lift_off = true gives tyres that cannot pull (airborne outputs)."""
    spec = vehicle_spec({"preset": "midsize_car", "tyre": {"lift_off": True}})
    assert "airborne[FL]" in spec.model.output_names
    d0 = spec.tyre.static_deflections(spec.model)
    assert d0["FL"] == pytest.approx(spec.model.static_loads()["tyre_force[FL]"] / 200e3)


def _curves_file(tmp_path, text):
    (tmp_path / "c.csv").write_text(text)
    car = tmp_path / "car.toml"
    car.write_text('[damper]\ntype = "semi_active_curves"\ncurves = "c.csv"\n')
    return car


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        (None, "cannot read"),
        ("v,soft\n0,0\n1,1\n", 'no column "hard"'),
        ("v,soft,hard,x\n", 'column "x" is not a column'),
        ("v,soft,hard\n-1,-1,-2\n0,zero,0\n", "soft = 'zero' is not a finite number"),
        ("v,soft,hard\n-1,-1,-2\n-1,0,0\n1,1,2\n", "line 3: v = -1 [m/s] after -1"),
        ("v,soft,hard\n0,0,0\n", "at least 2"),
        ("v,soft,hard\n-1,-1,-2\n1,1,0.5\n", "hard"),
    ],
)
def test_curves_file_mistakes_are_one_line(tmp_path, capsys, text, needle):
    """A missing file, a missing or unknown column, a cell that is not a number, velocities
    that do not increase, too few rows, a hard curve inside the soft one: one line
    naming [damper] curves."""
    car = _curves_file(tmp_path, text) if text is not None else None
    if car is None:
        car = tmp_path / "car.toml"
        car.write_text('[damper]\ntype = "semi_active_curves"\ncurves = "none.csv"\n')
    assert main(["check", str(car)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f'{car}: [damper] curves = "' in err and needle in err, err


@pytest.mark.parametrize(
    ("text", "needles"),
    [
        ('preset = "bus"\n', ['preset = "bus"', "midsize_car", "tractor_semitrailer"]),
        (
            'model = "quarter_car"\npreset = "midsize_car"\n',
            ['preset = "midsize_car"', 'a preset of model = "full_car"', '"quarter_car"'],
        ),
        (
            'model = "full_car"\nrear = "independent"\nE = 1.5\n',
            ["E = 1.5", 'a key of rear = "rigid"'],
        ),
        ('preset = "half_car_roll"\nmode = "pitch"\n', ['mode = "pitch"', "leave mode out"]),
        ('model = "full_car"\n[damper.XX]\ntype = "linear"\n', ["[damper] XX = ", "FL", "front"]),
        ('model = "full_car"\n[damper.FL]\nc = 1.0\n', ["[damper.FL] type is missing"]),
        (
            '[damper]\ntype = "semi_active"\nc_min = 500.0\nc_max = 400.0\n',
            ["[damper] c_max = 400.0", "c_max must be > c_min"],
        ),
        (
            'model = "half_truck"\n[damper.fifth_wheel]\ntype = "semi_active"\n',
            ['[damper.fifth_wheel] type = "semi_active"', "a semi-active damper needs a corner"],
        ),
        ('model = "half_truck"\nl4 = 3.0\n', ["l4 = 3.0", "<= l2 = 2.6 [m]"]),
        ('[damper]\ntype = "maxwell"\nc = 1.0\n', ['[damper] k is missing (type = "maxwell"']),
        ('[tyre]\nenvelopment = "radial_spring"\n', ["[tyre] radius_m is missing"]),
        ('[tyre]\nenvelopment = "moving_average"\nradius_m = 0.01\n', ["[tyre] radius_m = 0.01"]),
        ('model = "single_dof"\n[tyre]\nlift_off = true\n', ["tyre = ", "unknown key"]),
        (
            '[damper]\ntype = "bouc_wen"\ngamma = 1.0\nnu = 1.0\nA = 1.0\nn = 0.5\n',
            ["n = 0.5", ">= 1"],
        ),
    ],
)
def test_vehicle_file_mistakes_are_one_line(tmp_path, capsys, text, needles):
    """Each mistake: exit 2, one line naming the key in its table, the rule and the unit."""
    car = tmp_path / "car.toml"
    car.write_text(text)
    assert main(["check", str(car)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"suspopt check: error: {car}: ")
    for n in needles:
        assert n in err, (n, err)


def test_check_without_a_file_is_exit_2(capsys):
    """``suspopt check`` needs a file or --schema."""
    assert main(["check"]) == 2
    assert "--schema" in capsys.readouterr().err


def test_check_of_a_law_without_a_derivative_at_rest_is_valid(tmp_path, capsys):
    """An MR damper at 0 V has no linearisation at rest: check says so and exits 0;
    linearize refuses it with one line."""
    car = tmp_path / "mr.toml"
    car.write_text('[damper]\ntype = "mr"\n')
    assert main(["check", str(car)]) == 0
    out = capsys.readouterr().out
    assert "modes: none at rest" in out and "static tyre loads" in out
    assert main(["linearize", "--vehicle", str(car)]) == 2
    assert "no derivative" in capsys.readouterr().err


def test_preset_values_are_the_models_presets():
    """``preset`` starts from models.presets; the file's keys override it; the preset sets
    the model and its layout."""
    spec = vehicle_spec({"preset": "midsize_car_independent", "k1": 31e3})
    p = spec.model.params
    assert spec.model.name == "full_car" and "E" not in p and p["k1"] == 31e3
    assert p["m2"] == presets.MIDSIZE_CAR["m2"] / 2
    spec = vehicle_spec({"preset": "half_car_roll"})
    assert spec.model.corners == ("left", "right")
    assert spec.model.params["m"] == pytest.approx(1200.0 * 1.5 / 2.7)
    assert math.isclose(spec.model.params["J"], presets.HALF_CAR_ROLL["J"])

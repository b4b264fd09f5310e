"""Property tests of the command line: every ill-typed or out-of-range value, one line.

Each test writes a valid input file (or valid flags) with exactly one key replaced by a
value that breaks its rule: the wrong type (a string, a bool, a list, a table, a date
where a number is expected...), a number out of its range (with NaN and inf), a name
outside its set, an unknown key. ``suspopt.cli.main`` runs in-process and must answer
with exit status 2, exactly one line on stderr of the form ``suspopt <cmd>: error:
...`` naming the key as written (``[table] key = `` or ``--flag = ``), no traceback,
nothing on stdout and no output written. The checks reject before any model, solver or
array is built, so each example takes milliseconds.

The rules below are this file's own (an independent statement of the documented
ranges), not read from suspopt.cli; ``test_every_key_is_fuzzed`` checks that they
cover every key of the CLI's tables.
"""

from __future__ import annotations

import datetime as dt
import json
import math
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from suspopt import cli
from suspopt.cli import identify as cli_identify
from suspopt.cli import road as cli_road
from suspopt.cli import roads as cli_roads
from suspopt.cli import simulate as cli_simulate
from suspopt.cli.config import schema
from suspopt.cli.config.design import design_catalogue
from suspopt.cli.config.mpc import CONTROLLERS
from suspopt.cli.config.vehicle import DAMPER_KEYS, PRESETS, TYRE_KEYS, VEHICLES

N_EXAMPLES = 200
FUZZ = settings(
    max_examples=N_EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
TMP = Path(tempfile.mkdtemp(prefix="suspopt-fuzz-"))


# ------------------------------------------------------------------- a TOML writer
def toml_string(s: str) -> str:
    """A TOML basic string (every non-ASCII or non-printable character escaped)."""

    def esc(c):
        if c.isascii() and c.isprintable() and c not in '"\\':
            return c
        return f"\\u{ord(c):04x}" if ord(c) < 0x10000 else f"\\U{ord(c):08x}"

    return '"' + "".join(esc(c) for c in s) + '"'


def toml_key(k: str) -> str:
    """A TOML key, quoted unless bare."""
    bare = k and all(c.isascii() and (c.isalnum() or c in "_-") for c in k)
    return k if bare else toml_string(k)


def toml_value(v) -> str:
    """A TOML value (inline tables and arrays for containers)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return toml_string(v)
    if isinstance(v, dict):
        return "{" + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, (dt.datetime, dt.date, dt.time)):
        return v.isoformat()
    raise TypeError(v)


def toml_document(doc: dict) -> str:
    """Top-level scalars first, then one [table] per top-level table (inline below)."""
    lines = [f"{toml_key(k)} = {toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append(f"[{toml_key(k)}]")
            lines += [f"{toml_key(kk)} = {toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------- bad values
text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=8)
dates = st.one_of(st.dates(), st.datetimes(), st.times())
small_list = st.lists(st.one_of(st.integers(-5, 5), st.floats(-5, 5), text), max_size=3)
small_table = st.dictionaries(
    st.from_regex(r"[a-z]{1,4}", fullmatch=True), st.integers(), max_size=2
)
not_number = st.one_of(text, st.booleans(), small_list, small_table, dates)
not_finite = st.sampled_from([math.nan, math.inf, -math.inf])
int64 = st.integers(-(2**63), 2**63 - 1)


def positive_bad():  # a rule "> 0"
    """Positive bad."""
    return st.one_of(
        not_number, not_finite, st.floats(max_value=0.0, allow_nan=False), st.integers(max_value=0)
    )


def nonneg_bad():  # a rule ">= 0"
    """Nonneg bad."""
    return st.one_of(
        not_number,
        not_finite,
        st.floats(max_value=-1e-300, allow_nan=False),
        st.integers(max_value=-1),
    )


def range_bad(lo, hi):  # a rule "in [lo, hi]"
    """Range bad."""
    return st.one_of(
        not_number,
        not_finite,
        st.floats(max_value=lo).filter(lambda x: x < lo),
        st.floats(min_value=hi).filter(lambda x: x > hi),
        st.integers(max_value=math.ceil(lo) - 1),
        st.integers(min_value=math.floor(hi) + 1),
    )


def int_bad(lo, hi=None):  # an integer in [lo, hi]; a float (even 4.0) is not an integer
    """Int bad."""
    out = [
        text,
        st.booleans(),
        small_list,
        small_table,
        dates,
        not_finite,
        st.floats(allow_nan=False, allow_infinity=False),
        st.integers(max_value=lo - 1),
    ]
    if hi is not None:
        out.append(st.integers(min_value=hi + 1, max_value=2**63 - 1))
    return st.one_of(*out)


def seed_bad():
    """Values that are not seeds (integers in [0, 2**32 - 1])."""
    return int_bad(0, 2**32 - 1)


def choice_bad(names, fold=False):
    """Values that are not one of ``names``."""

    def ok(v):
        if not isinstance(v, str):
            return False
        return v in names or (fold and v.upper() in [n.upper() for n in names])

    return st.one_of(text, st.booleans(), int64, st.floats(), small_list, dates).filter(
        lambda v: not ok(v)
    )


def bool_bad():
    """Values that are not true or false."""
    return st.one_of(text, int64, st.floats(), small_list, small_table, dates)


CLASSES = list("ABCDEFGH")

# ------------------------------------------------------------- the rules, by key
VEHICLE_RULES = {
    "model": choice_bad(list(VEHICLES)),
    "preset": choice_bad(list(PRESETS)),
    "ms": positive_bad(),
    "mu": positive_bad(),
    "ks": positive_bad(),
    "kt": positive_bad(),
    "ct": nonneg_bad(),
}


def finite_bad():  # a rule "a finite number"
    """Values that are not finite numbers."""
    return st.one_of(not_number, not_finite)


def at_least_one_bad():  # a rule ">= 1"
    """Values that are not numbers >= 1."""
    return st.one_of(
        not_number,
        not_finite,
        st.floats(max_value=1.0, allow_nan=False).filter(lambda x: x < 1.0),
        st.integers(max_value=0),
    )


# a valid curves file (soft and hard characteristics) for the semi_active_curves damper
VALID_CURVES = TMP / "valid_curves.csv"
VALID_CURVES.write_text("v,soft,hard\n-1,-600,-1200\n-0.1,-100,-300\n0.1,100,300\n1,500,1800\n")
DAMPER_RULES = {
    "linear": {"c": nonneg_bad()},
    "coulomb": {"F0": nonneg_bad(), "v_eps": nonneg_bad(), "v_smooth": positive_bad()},
    "asymmetric": {"c_bump": nonneg_bad(), "c_rebound": nonneg_bad(), "v_smooth": positive_bad()},
    "maxwell": {"c": positive_bad(), "k": positive_bad()},
    "bouc_wen": {
        "gamma": finite_bad(),
        "nu": finite_bad(),
        "A": nonneg_bad(),
        "n": at_least_one_bad(),
        "c0": nonneg_bad(),
        "k0": nonneg_bad(),
        "alpha": nonneg_bad(),
    },
    "semi_active": {
        "c_min": nonneg_bad(),
        "c_max": positive_bad(),
        "tau": nonneg_bad(),
        "command": choice_bad(["coefficient", "force"]),
        "v_eps": positive_bad(),
    },
    "semi_active_curves": {
        # a name that is no readable curves file (missing, a folder, blank), or no string
        "curves": st.one_of(text, st.booleans(), int64, st.floats(), small_list, dates),
        "tau": nonneg_bad(),
        "command": choice_bad(["level", "force"]),
        "v_eps": positive_bad(),
    },
    "mr": {
        **{k: nonneg_bad() for k in ("c0a", "c0b", "k0", "c1b", "k1", "alpha_a", "alpha_b", "A")},
        **{k: positive_bad() for k in ("c1a", "eta", "v_max")},
        **{k: finite_bad() for k in ("x0", "gamma", "beta")},
        "n": at_least_one_bad(),
        "accumulator": bool_bad(),
    },
}
DAMPER_VALID = {
    "linear": {"c": 1500.0},
    "coulomb": {"F0": 100.0},
    "asymmetric": {"c_bump": 1000.0, "c_rebound": 2500.0},
    "maxwell": {"c": 1500.0, "k": 2e5},
    "bouc_wen": {"gamma": 2e-3, "nu": 1e-3, "A": 2e4, "n": 1.0},
    "semi_active": {"c_min": 300.0, "c_max": 4000.0},
    "semi_active_curves": {"curves": str(VALID_CURVES)},
    "mr": {},
}
TYRE_RULES = {
    "lift_off": bool_bad(),
    "envelopment": choice_bad(["none", "radial_spring", "moving_average"]),
    "radius_m": positive_bad(),
    "static_deflection_m": positive_bad(),
    "n_springs": int_bad(8),
}
MPC_RULES = {
    "vehicle": {
        "ms": positive_bad(),
        "mu": positive_bad(),
        "ks": positive_bad(),
        "kt": positive_bad(),
        "ct": nonneg_bad(),
        "c_min": nonneg_bad(),
        "c_max": positive_bad(),
        "tau": nonneg_bad(),
    },
    "road": {
        "class": choice_bad(CLASSES, fold=True),
        "speed_mps": positive_bad(),
        "duration_s": positive_bad(),
        "seed": seed_bad(),
    },
    "controllers": {
        "use": st.one_of(
            st.just([]),
            st.just("passive"),
            text,
            int64,
            st.booleans(),
            small_table,
            st.lists(text, min_size=1, max_size=3).filter(lambda v: not set(v) <= set(CONTROLLERS)),
            st.sampled_from(CONTROLLERS).map(lambda n: [n, n]),
        ),
        "passive_c": st.one_of(
            nonneg_bad(),
            st.floats(4000.0, 1e300, exclude_min=True),
            st.floats(0.0, 300.0, exclude_max=True),
        ),
        "c_sky": nonneg_bad(),
        "c_ground": nonneg_bad(),
        "alpha": range_bad(0.0, 1.0),
    },
    "mpc": {
        "dt": st.one_of(positive_bad(), st.sampled_from([0.0015, 0.0025, 1e-5, 1e-300])),
        "horizon": st.one_of(int_bad(1), st.integers(10**7, 2**63 - 1)),
        "travel_max": positive_bad(),
        "preview": bool_bad(),
        "backend": choice_bad(["daqp", "osqp", "cvxpy"]),
        "formulation": choice_bad(["auto", "condensed", "sparse"]),
    },
    "nmpc": {
        "dt": st.one_of(positive_bad(), st.sampled_from([0.0015, 0.0025, 1e-5])),
        "horizon": st.one_of(int_bad(1), st.integers(10**7, 2**63 - 1)),
        "travel_max": positive_bad(),
        "preview": bool_bad(),
        "method": choice_bad(["rti", "ipopt"]),
        "qp_solver": choice_bad(["auto", "daqp", "osqp", "qpoases", "qrqp"]),
    },
}
QUANTITIES = ["body_acc", "body_acc_w", "susp_defl", "tyre_force", "tyre_force/static"]


def _real(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def valid_cs_bounds(v) -> bool:
    """[lower, upper] of a damping coefficient: numbers, 0 <= lower < upper."""
    return isinstance(v, list) and len(v) == 2 and all(map(_real, v)) and 0 <= v[0] < v[1]


def valid_limit(v) -> bool:
    """A constraint's limit: a number > 0, or ["<=", limit] / [">=", limit]."""
    if isinstance(v, list) and len(v) == 2 and v[0] in ("<=", ">="):
        v = v[1]
    return _real(v) and v > 0


unknown_quantity = text.filter(lambda s: s not in design_catalogue()[0])
DESIGN_RULES = {
    "road": {
        "class": choice_bad(CLASSES, fold=True),
        "speed_mps": positive_bad(),
        "level": choice_bad(["mean", "lower", "upper"]),
    },
    "design": {
        "minimize": st.one_of(
            int64,
            st.floats(),
            st.booleans(),
            small_list,
            dates,
            unknown_quantity,
            st.just({}),
            st.dictionaries(st.sampled_from(QUANTITIES), nonneg_bad(), min_size=1, max_size=2),
            st.dictionaries(st.sampled_from(QUANTITIES), st.just(0.0), min_size=1, max_size=2),
            st.dictionaries(unknown_quantity, st.just(1.0), min_size=1, max_size=1),
        ),
        "over": st.one_of(
            int64,
            st.floats(),
            text,
            st.booleans(),
            small_list,
            dates,
            st.just({}),
            st.fixed_dictionaries(
                {
                    "cs": st.one_of(
                        not_number,
                        int64,
                        st.lists(st.floats(0, 1e4), max_size=1),
                        st.lists(st.floats(0, 1e4), min_size=3, max_size=4),
                        st.tuples(st.floats(0, 1e4), st.floats(0, 1e4))
                        .map(sorted)
                        .map(lambda ab: [ab[1], ab[0]] if ab[0] != ab[1] else [ab[0], ab[0]]),
                        st.tuples(st.floats(-1e4, -1e-3), st.floats(1.0, 1e4)).map(list),
                        st.tuples(not_number, st.floats(0, 1e4)).map(list),
                        st.tuples(st.floats(0, 1e4), not_finite).map(list),
                    ).filter(lambda v: not valid_cs_bounds(v))
                }
            ),
            st.fixed_dictionaries(
                {"ms": st.tuples(st.floats(-1e3, 0.0), st.floats(1.0, 1e3)).map(list)}
            ),
            st.dictionaries(
                text.filter(lambda s: s not in design_catalogue()[1]),
                st.just([1.0, 2.0]),
                min_size=1,
                max_size=1,
            ),
        ),
        "subject_to": st.one_of(
            int64,
            st.floats(),
            text,
            st.booleans(),
            small_list,
            dates,
            st.fixed_dictionaries(
                {
                    "susp_defl": st.one_of(
                        positive_bad(),
                        st.just([]),
                        st.just(["<"]),
                        st.tuples(st.sampled_from(["<", "=", "=<", "le"]), st.floats(0.1, 1.0)).map(
                            list
                        ),
                        st.tuples(st.sampled_from(["<=", ">="]), positive_bad()).map(list),
                        st.lists(st.floats(0.1, 1.0), min_size=3, max_size=3),
                    ).filter(lambda v: not valid_limit(v))
                }
            ),
            st.dictionaries(unknown_quantity, st.just(0.1), min_size=1, max_size=1),
        ),
        "n_starts": st.one_of(int_bad(1), st.integers(10**15, 2**63 - 1)),
        "seed": seed_bad(),
        "method": choice_bad(["auto", "covariance", "psd"]),
        "stop_after_same": int_bad(0),
    },
    "pareto": {
        "objectives": st.one_of(
            text,
            int64,
            st.booleans(),
            small_table,
            dates,
            st.just([]),
            st.lists(st.sampled_from(QUANTITIES), min_size=1, max_size=1),
            st.lists(st.sampled_from(QUANTITIES), min_size=3, max_size=4),
            st.sampled_from(QUANTITIES).map(lambda q: [q, q]),
            st.tuples(st.sampled_from(QUANTITIES), unknown_quantity).map(list),
            st.tuples(st.sampled_from(QUANTITIES), st.one_of(int64, st.booleans())).map(list),
        ),
        "n_points": st.one_of(int_bad(2), st.integers(10**15, 2**63 - 1)),
    },
}
ROAD_FLAGS = {
    "--class": choice_bad(CLASSES, fold=True).map(str),
    "--length-m": st.one_of(
        st.floats(max_value=20.0, exclude_max=True), not_finite, st.floats(1e13, 1e300)
    ).map(repr),
    "--dx-m": st.one_of(
        st.floats(max_value=0.0), st.floats(0.25, 1e300, exclude_min=True), not_finite
    ).map(repr),
    "--seed": st.one_of(
        st.integers(max_value=-1),
        st.integers(min_value=2**32),
        st.floats(allow_nan=False).filter(lambda f: not f.is_integer()),
    ),
    "--tracks": st.one_of(
        st.integers(max_value=0), st.integers(min_value=3), st.floats(allow_nan=False)
    ),
    "--track-m": st.one_of(st.floats(max_value=0.0), not_finite),
    "--method": choice_bad(["ifft", "cosines"]).map(str),
    # a measured road's flags: a bad value, or a good one without --from, is named
    "--units": choice_bad(["m", "mm"]).map(str),
    "--nan": choice_bad(["refuse", "edge"]).map(str),
    "--detrend": choice_bad(["none", "mean", "linear"]).map(str),
}


def _above(lo, hi):
    """Numbers outside (lo, hi], or not finite."""
    return st.one_of(st.floats(max_value=lo), st.floats(min_value=hi, exclude_min=True), not_finite)


SIMULATE_FLAGS = {
    "--road": text.filter(lambda s: s not in ("step", "bump", "pothole", "iso")),
    "--speed-mps": _above(0.0, 200.0),
    "--step-mm": st.one_of(
        st.floats(max_value=-1000.0, exclude_max=True),
        st.floats(min_value=1000.0, exclude_min=True),
        not_finite,
    ),
    "--step-at-s": st.one_of(st.floats(max_value=-1e-300), st.floats(min_value=5.0), not_finite),
    "--duration-s": st.one_of(st.floats(max_value=0.0), not_finite, st.floats(1e25, 1e300)),
    "--dt-s": st.one_of(
        st.floats(max_value=0.0), not_finite, st.floats(min_value=5.0), st.floats(1e-300, 1e-24)
    ),
    "--bump-mm": _above(0.0, 1000.0),
    "--bump-length-m": _above(0.0, 100.0),
    "--bump-at-s": st.one_of(st.floats(max_value=-1e-300), st.floats(min_value=5.0), not_finite),
    "--pothole-mm": _above(0.0, 1000.0),
    "--pothole-length-m": _above(0.0, 100.0),
    "--pothole-at-s": st.one_of(st.floats(max_value=-1e-300), st.floats(min_value=5.0), not_finite),
    "--pothole-shape": choice_bad(["rectangular", "half_sine"]).map(str),
    "--class": choice_bad(CLASSES, fold=True).map(str),
    "--seed": st.one_of(
        st.integers(max_value=-1),
        st.integers(min_value=2**32),
        st.floats(allow_nan=False).filter(lambda f: not f.is_integer()),
    ),
    "--dx-m": st.one_of(
        st.floats(max_value=0.0), st.floats(0.25, 1e300, exclude_min=True), not_finite
    ),
    "--coherence": choice_bad(["isotropic", "none"]).map(str),
    "--units": choice_bad(["m", "mm"]).map(str),
}
IDENTIFY_FLAGS = {
    "--seed": ROAD_FLAGS["--seed"],
    "--q-column": st.one_of(st.just(""), st.just(" "), st.sampled_from(["x", "Q", "force"])),
    "--F-column": st.one_of(st.just(""), st.sampled_from(["f", "q2", "Force"])),
    "--t-column": st.sampled_from(["time", "T", "", " "]),
}


def _number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


junk_flag_text = st.one_of(
    text.filter(lambda s: not _number(s)),
    st.sampled_from(["", " ", "1,5", "0x10", "1e", "--", "nan"]),
)


# ---------------------------------------------------------------------- running
def run(argv, capsys):
    """Run the CLI in-process: (exit status, stdout, stderr)."""
    code = cli.main(argv)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def assert_one_line(code, out, err, cmd, *needles):
    """Exit status 2, one error line naming the needles, no traceback, no stdout."""
    assert code == 2, (code, out, err)
    assert "Traceback" not in err, err
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert err.startswith(f"suspopt {cmd}: error: "), err
    assert out == "", out
    for n in needles:
        assert n in err, (n, err)


def key_needle(table, key) -> str:
    """How a message names ``key`` in ``table`` (``[table] key = ``)."""
    shown = schema.show_key(key)
    return f"[{table}] {shown} = " if table else f": {shown} = "


def unknown_key_name(known):
    """Key names not in ``known``."""
    return st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True).filter(lambda k: k not in known)


# ---------------------------------------------------------------- vehicle files
@st.composite
def bad_vehicle(draw):
    """(document, table, key): a vehicle file with one bad key."""
    dtype = draw(st.sampled_from(list(DAMPER_RULES)))
    doc = {
        "ms": 250.0,
        "mu": 35.0,
        "ks": 16e3,
        "kt": 160e3,
        "ct": 0.0,
        "damper": {"type": dtype, **DAMPER_VALID[dtype]},
    }
    where = draw(st.sampled_from(["top", "damper", "unknown", "unknown_damper", "type", "tyre"]))
    if where == "tyre":
        key = draw(st.sampled_from(list(TYRE_RULES)))
        doc["tyre"] = {key: draw(TYRE_RULES[key])}
        return doc, "tyre", key
    if where == "top":
        key = draw(st.sampled_from(list(VEHICLE_RULES)))
        doc[key] = draw(VEHICLE_RULES[key])
        return doc, None, key
    if where == "damper":
        key = draw(st.sampled_from(list(DAMPER_RULES[dtype])))
        doc["damper"][key] = draw(DAMPER_RULES[dtype][key])
        return doc, "damper", key
    if where == "type":
        doc["damper"]["type"] = draw(choice_bad(list(DAMPER_RULES)))
        return doc, "damper", "type"
    if where == "unknown":
        key = draw(unknown_key_name({*VEHICLE_RULES, "damper", "tyre"}))
        doc[key] = draw(st.one_of(st.floats(0, 1), text))
        return doc, None, key
    key = draw(unknown_key_name({*DAMPER_RULES[dtype], "type"}))
    doc["damper"][key] = 1.0
    return doc, "damper", key


@pytest.mark.parametrize("cmd", ["linearize", "simulate", "demo"])
@FUZZ
@given(case=bad_vehicle())
def test_vehicle_file_fuzz(cmd, case, capsys):
    """A vehicle file with one bad key: linearize, simulate and demo name it, exit 2."""
    doc, table, key = case
    car = TMP / f"car-{cmd}.toml"
    car.write_text(toml_document(doc))
    out = TMP / f"never-{cmd}"
    argv = {
        "linearize": ["linearize", "--vehicle", str(car), "--json", str(out / "m.json")],
        "simulate": ["simulate", "--vehicle", str(car), "--out", str(out / "s.csv")],
        "demo": ["demo", "--vehicle", str(car), "--out", str(out)],
    }[cmd]
    code, o, e = run(argv, capsys)
    assert_one_line(code, o, e, cmd, str(car), key_needle(table, key))
    assert not out.exists()


# -------------------------------------------------------------------- mpc files
@st.composite
def bad_mpc(draw):
    """(document, table, key): an mpc file with one bad key."""
    table = draw(st.sampled_from(list(MPC_RULES)))
    kind = draw(st.sampled_from(["value", "value", "value", "unknown"]))
    use = {"mpc": ["mpc"], "nmpc": ["nmpc"]}.get(table, ["passive"])
    doc = {"road": {"duration_s": 1.0}, "controllers": {"use": use}}
    doc.setdefault(table, {})
    if kind == "unknown":
        key = draw(unknown_key_name(set(MPC_RULES[table])))
        doc[table][key] = 1.0
        return doc, table, key
    key = draw(st.sampled_from(list(MPC_RULES[table])))
    doc[table][key] = draw(MPC_RULES[table][key])
    return doc, table, key


@FUZZ
@given(case=bad_mpc())
def test_mpc_file_fuzz(case, capsys):
    """An mpc file with one bad key: named in its table, exit 2, nothing written."""
    doc, table, key = case
    path = TMP / "mpc.toml"
    path.write_text(toml_document(doc))
    out = TMP / "never-mpc"
    code, o, e = run(["mpc", str(path), "--out", str(out)], capsys)
    assert_one_line(code, o, e, "mpc", str(path), key_needle(table, key))
    assert not out.exists()


def test_mpc_cross_key_rules(capsys, tmp_path):
    """Mpc cross key rules."""
    path = tmp_path / "m.toml"
    cases = [
        ("[vehicle]\nc_max = 200.0\n", "[vehicle] c_max = 200.0: must be > c_min = 300"),
        ("[vehicle]\nc_min = 5000.0\n", "[vehicle] c_min = 5000.0: must be < c_max = 4000"),
        (
            "[vehicle]\nc_min = 2000.0\n",
            "[controllers] passive_c = 1500.0: must be in [c_min, c_max]",
        ),
        (
            "[road]\nduration_s = 0.0105\n[controllers]\nuse = ['mpc']\n",
            "[road] duration_s = 0.0105: must be a whole number of [mpc] dt = 0.005 s",
        ),
        ("[vehicle]\nmu = 1e-12\n", "the car's fastest mode"),
        ("solver = 1\n", "solver = 1: unknown table"),
        ("road = 1\n", "road = 1: must be a table"),
    ]
    for text_, needle in cases:
        path.write_text(text_)
        code, o, e = run(["mpc", str(path), "--out", str(tmp_path / "o")], capsys)
        assert_one_line(code, o, e, "mpc", needle)


# ----------------------------------------------------------------- design files
BASE_DESIGN = {
    "road": {"class": "C", "speed_mps": 20.0},
    "design": {
        "minimize": "body_acc_w",
        "n_starts": 1,
        "over": {"cs": [300.0, 6000.0]},
        "subject_to": {"susp_defl": 0.02},
    },
    "pareto": {"objectives": ["body_acc_w", "susp_defl"], "n_points": 3},
}


@st.composite
def bad_design(draw):
    """(document, table, key): a design file with one bad key."""
    doc = json.loads(json.dumps(BASE_DESIGN))
    table = draw(st.sampled_from([*DESIGN_RULES, "vehicle"]))
    if table == "vehicle":
        doc["vehicle"] = {}
        choice = draw(st.sampled_from(["value", "damper"]))
        if choice == "damper":
            doc["vehicle"]["damper"] = {
                "type": draw(st.sampled_from(["coulomb", "asymmetric"])),
                "F0": 1.0,
                "c_bump": 1.0,
                "c_rebound": 1.0,
            }
            doc["vehicle"]["damper"] = {
                k: v
                for k, v in doc["vehicle"]["damper"].items()
                if k in ("type", *DAMPER_VALID[doc["vehicle"]["damper"]["type"]])
            }
            return doc, "vehicle.damper", "type"
        key = draw(st.sampled_from(list(VEHICLE_RULES)))
        doc["vehicle"][key] = draw(VEHICLE_RULES[key])
        return doc, "vehicle", key
    if draw(st.integers(0, 5)) == 0:
        key = draw(unknown_key_name(set(DESIGN_RULES[table])))
        doc[table][key] = 1.0
        return doc, table, key
    key = draw(st.sampled_from(list(DESIGN_RULES[table])))
    doc[table][key] = draw(DESIGN_RULES[table][key])
    return doc, table, key


@FUZZ
@given(case=bad_design())
def test_design_file_fuzz(case, capsys):
    """A design file with one bad key or entry: named in its table, exit 2."""
    doc, table, key = case
    path = TMP / "design.toml"
    path.write_text(toml_document(doc))
    out = TMP / "never-design"
    code, o, e = run(["design", str(path), "--out", str(out)], capsys)
    assert_one_line(code, o, e, "design", str(path))
    value = doc[table.split(".")[0]] if "." in table else doc[table].get(key)
    sub = f"{table}.{key}"
    if isinstance(value, dict) and value and key in ("over", "subject_to", "minimize"):
        # a bad entry of a table is named in that table ([design.over] cs = ...)
        named = [key_needle(sub, k) for k in value] + [key_needle(table, key)]
        assert any(n in e for n in named), e
    else:
        assert key_needle(table, key) in e, e
    assert not out.exists()


# ------------------------------------------------------------------------ flags
def flag_cases(rules):
    """(flag, text) pairs with a bad value for one of the flags."""
    return st.one_of(
        *[st.tuples(st.just(f), st.one_of(s.map(str), junk_flag_text)) for f, s in rules.items()]
    )


@FUZZ
@given(case=flag_cases(ROAD_FLAGS))
def test_road_flags_fuzz(case, capsys):
    """A bad value of one road flag: ``--flag = value`` named, exit 2."""
    flag, value = case
    if flag == "--tracks" and value.strip() in ("1", "2", "+1", "+2"):
        value = "3"
    if flag in ("--class",) and value.strip().upper() in CLASSES:
        value = "Z"
    if flag == "--method" and value in ("ifft", "cosines"):
        value = "fft"
    extra = ["--tracks", "2"] if flag == "--track-m" else []
    out = TMP / "never-road" / "r.csv"
    code, o, e = run(["road", f"{flag}={value}", *extra, "--out", str(out)], capsys)
    assert_one_line(code, o, e, "road", f"{flag} = ")
    assert not out.parent.exists()


@FUZZ
@given(case=flag_cases(SIMULATE_FLAGS))
def test_simulate_flags_fuzz(case, capsys):
    """A bad value of one simulate flag (its road kind chosen): the flag named, exit 2."""
    flag, value = case
    if flag == "--road" and (value in ("step", "bump", "pothole", "iso") or Path(value).is_file()):
        value = "no-such-road.csv"
    if flag == "--class" and value.strip().upper() in CLASSES:
        value = "Z"
    if flag == "--pothole-shape" and value in ("rectangular", "half_sine"):
        value = "square"
    if flag == "--coherence" and value in ("isotropic", "none"):
        value = "full"
    if flag == "--units" and value in ("m", "mm"):
        value = "km"
    kind = next((k for k, fl in cli_roads.KIND_FLAGS.items() if flag in fl), None)
    road = str(EXAMPLE.parent / "road_profile.csv") if kind == "file" else kind
    extra = ["--road", road] if kind not in (None, "step") else []
    out = TMP / "never-sim" / "s.csv"
    code, o, e = run(
        ["simulate", "--vehicle", str(EXAMPLE), *extra, f"{flag}={value}", "--out", str(out)],
        capsys,
    )
    assert_one_line(code, o, e, "simulate", flag)
    assert not out.parent.exists()


EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "quarter_car.toml"


@pytest.fixture(scope="module")
def rig_csv():
    """A rig record (one sine cycle) for the identify flags."""
    path = TMP / "rig.csv"
    t = [i * 0.01 for i in range(200)]
    q = [math.sin(2 * math.pi * x) for x in t]
    path.write_text("t,q,F\n" + "".join(f"{a},{b},{2 * b}\n" for a, b in zip(t, q, strict=True)))
    return path


@FUZZ
@given(case=flag_cases(IDENTIFY_FLAGS), linear=st.booleans())
def test_identify_flags_fuzz(case, linear, rig_csv, capsys):
    """A bad identify flag (a seed, a column the data lacks): the flag named, exit 2."""
    flag, value = case
    if flag != "--seed" and value in ("t", "q", "F"):
        value = "nope"
    if flag == "--t-column":
        linear = True  # a missing time column is an error only with --linear
    out = TMP / "never-id" / "fit.json"
    argv = ["identify", str(rig_csv), f"{flag}={value}", "--json", str(out)]
    code, o, e = run(argv + (["--linear"] if linear else []), capsys)
    assert_one_line(code, o, e, "identify", flag)
    assert not out.parent.exists()


# --------------------------------------------------------------------- coverage
def test_every_key_is_fuzzed():
    """The rules above cover every key and flag of the CLI's tables."""
    assert set(VEHICLE_RULES) == set(cli.VEHICLE_KEYS)
    assert set(TYRE_RULES) == set(TYRE_KEYS)
    assert {k: set(v) for k, v in DAMPER_RULES.items()} == {
        k: set(v) for k, v in DAMPER_KEYS.items()
    }
    assert {k: set(v) for k, v in MPC_RULES.items()} == {k: set(v) for k, v in cli.MPC_KEYS.items()}
    assert {k: set(v) for k, v in DESIGN_RULES.items()} == {
        k: set(v) for k, v in cli.DESIGN_KEYS.items()
    }
    assert set(ROAD_FLAGS) == set(cli_road.ROAD_FLAGS)
    assert set(SIMULATE_FLAGS) == set(cli_simulate.SIMULATE_FLAGS)
    assert set(IDENTIFY_FLAGS) == set(cli_identify.IDENTIFY_FLAGS)

"""The numbers of the hysteresis studies (their files are checked by tests/test_studies.py).

Oracles: the closed forms of the energy per cycle (pi c omega X², 4 F0 X, bilinear) and
the seed's claims of §2.3.1 about Fig. 2.11-2.14.
"""

import importlib.util
from pathlib import Path

import pytest

STUDIES = Path(__file__).resolve().parents[2] / "studies"


def load(name):
    spec = importlib.util.spec_from_file_location(f"study_{name}", STUDIES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_damper_characteristics_match_closed_forms():
    res = load("damper_characteristics").run(quick=True)
    assert len(res["rows"]) == 5
    for row in res["rows"]:
        assert abs(row["relative_error"]) < 5e-3, row  # the 0.5 %
        assert row["loss_W"] == pytest.approx(row["loss_closed_form_W"], rel=5e-3)


def test_bouc_wen_loops_confirm_the_seed_claims():
    """Every claim holds at the amplitude the study argues for.

    At q0 = 1 the gamma0 claim moves (gamma0 q0 is about 1.6 for n = 1), as the study's
    docstring says.
    """
    res = load("bouc_wen_loops").run(quick=True)
    claims = res["claims"]
    main = {k: v for k, v in claims.items() if not k.endswith("q0 = 1)")}
    assert len(main) == 4
    for text, info in main.items():
        assert info["holds"], (text, info)
    g1 = claims["gamma0 between 2 and 3, then a slight decrease (Fig. 2.12, q0 = 1)"]["gamma0"]
    assert 1.0 <= g1 <= 2.0

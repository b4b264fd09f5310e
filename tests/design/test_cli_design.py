"""`suspopt design CONFIG.toml`: a design file in, design.json (and the front) out."""

import json

import pytest

from suspopt import design
from suspopt.cli import main
from suspopt.models import dampers, quarter_car

CONFIG = """
[vehicle]
ms = 250.0
mu = 35.0
ks = 16e3
kt = 160e3
[vehicle.damper]
type = "linear"
c = 1500.0

[road]
class = "C"
speed_mps = 20.0

[design]
minimize = "body_acc_w"
n_starts = 2
[design.over]
ks = [10e3, 40e3]
cs = [300.0, 6000.0]
[design.subject_to]
susp_defl = 0.012
"tyre_force/static" = ["<=", 0.3]

[pareto]
objectives = ["body_acc_w", "susp_defl"]
n_points = 4
"""


def test_design_command_writes_the_optimum_and_the_front(tmp_path, capsys):
    """Design command writes the optimum and the front."""
    cfg = tmp_path / "design.toml"
    cfg.write_text(CONFIG)
    assert main(["design", str(cfg), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "ks =" in out and "susp_defl" in out and "wrote" in out
    data = json.loads((tmp_path / "out" / "design.json").read_text())
    car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    ref = design.optimize(
        car,
        {"ks": (10e3, 40e3), "cs": (300.0, 6000.0)},
        "body_acc_w",
        {"susp_defl": 0.012, "tyre_force/static": 0.3},
        config=design.DesignConfig(n_starts=2),
    )
    assert data["objective"] == pytest.approx(ref.objective, rel=1e-9)
    assert data["params"]["cs"] == pytest.approx(ref.params["cs"], rel=1e-6)
    assert (tmp_path / "out" / "pareto.png").stat().st_size > 0
    lines = (tmp_path / "out" / "pareto.csv").read_text().splitlines()
    assert lines[0].startswith("body_acc_w,susp_defl,slope") and len(lines) == 5


def test_design_command_bad_files(tmp_path, capsys):
    """Design command bad files."""
    bad = tmp_path / "bad.toml"
    bad.write_text('[design]\nminimise = "body_acc"\n')
    assert main(["design", str(bad)]) == 2
    assert '[design] minimise = "body_acc": unknown key (did you mean "minimize"?)' in (
        capsys.readouterr().err
    )
    bad.write_text("[design.over]\nks = [10e3, 40e3]\n[design.subject_to]\nsusp_defl = 0.001\n")
    assert main(["design", str(bad), "--out", str(tmp_path)]) == 1
    assert "cannot be met" in capsys.readouterr().err
    bad.write_text("[design.over]\nkss = [1.0, 2.0]\n")
    assert main(["design", str(bad)]) == 2
    assert '[design.over] kss = [1.0, 2.0]: unknown parameter (did you mean "ks"?)' in (
        capsys.readouterr().err
    )
    assert main(["design", str(tmp_path / "missing.toml")]) == 2


@pytest.mark.parametrize("stop_after_same", [0, 1])
def test_stop_after_same_key_reaches_the_design(tmp_path, capsys, stop_after_same):
    """``[design] stop_after_same`` sets DesignConfig.stop_after_same, and so the starts solved.

    The quarter car's ride-comfort optimum over cs alone is one point, reached from every
    start: with 1 the first start that reaches it ends the run (the other two are
    skipped); with 0 all three are solved.
    """
    from suspopt.cli import design_spec

    doc = {
        "design": {
            "over": {"cs": [300.0, 6000.0]},
            "subject_to": {"susp_defl": 0.012},
            "n_starts": 3,
            "stop_after_same": stop_after_same,
        }
    }
    spec = design_spec(doc)
    assert spec["config"].stop_after_same == stop_after_same
    assert design_spec({"design": {"over": {"cs": [300.0, 6000.0]}}})["config"].stop_after_same == 2
    res = design.optimize(
        spec["model"],
        spec["over"],
        spec["minimize"],
        spec["subject_to"],
        spec["road"],
        config=spec["config"],
    )
    skipped = [s for s in res.starts if s.status.startswith("Skipped")]
    assert len(skipped) == (2 if stop_after_same == 1 else 0)

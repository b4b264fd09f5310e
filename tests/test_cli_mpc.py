"""suspopt mpc: closed-loop comparison from a TOML file; bad files."""

import csv

import pytest

from suspopt.cli import CLIError, main, mpc_spec
from suspopt.models.semiactive import SemiActive


def test_mpc_command_compares_controllers(tmp_path, capsys):
    """Mpc command compares controllers."""
    cfg = tmp_path / "cmp.toml"
    cfg.write_text(
        '[road]\nclass = "C"\nspeed_mps = 20.0\nduration_s = 2.0\n'
        '[controllers]\nuse = ["passive", "skyhook", "mpc"]\n[mpc]\nhorizon = 10\n'
    )
    out = tmp_path / "out"
    assert main(["mpc", str(cfg), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "skyhook" in printed and str(out / "comparison.csv") in printed
    with (out / "comparison.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["controller"] for r in rows] == ["passive", "skyhook", "mpc"]
    acc = {r["controller"]: float(r["body_acc_rms"]) for r in rows}
    assert acc["mpc"] < acc["passive"]  # the headline result, on a short record


def test_mpc_spec_builds_the_semi_active_car_and_rejects_bad_keys():
    """Mpc spec builds the semi active car and rejects bad keys."""
    spec = mpc_spec({"vehicle": {"c_min": 200.0, "c_max": 5000.0}})
    assert spec["model"].input_names == ("u",)
    assert spec["model"].params["c_max"] == 5000.0
    assert isinstance(SemiActive(c_min=1.0, c_max=2.0), SemiActive)
    with pytest.raises(CLIError, match=r"\[vehicle\] cmax = 1.0: unknown key \(did you"):
        mpc_spec({"vehicle": {"cmax": 1.0}})
    with pytest.raises(CLIError, match=r'\[controllers\] use = \["fuzzy"\]: "fuzzy" is not'):
        mpc_spec({"controllers": {"use": ["fuzzy"]}})
    with pytest.raises(CLIError, match=r"solver = \{\}: unknown table"):
        mpc_spec({"solver": {}})


def test_mpc_file_takes_the_nonlinear_mpc_and_the_power_driven_damper():
    """Mpc file takes the nonlinear mpc and the power driven damper."""
    spec = mpc_spec(
        {
            "vehicle": {"tau": 0.01},
            "controllers": {"use": ["pdd", "nmpc"]},
            "nmpc": {"horizon": 8, "method": "ipopt"},
        }
    )
    from suspopt.control import PowerDriven
    from suspopt.mpc import NonlinearMPC

    assert isinstance(spec["controllers"]["pdd"], PowerDriven)
    nm = spec["controllers"]["nmpc"]
    assert isinstance(nm, NonlinearMPC) and nm.config.horizon == 8
    assert "c_sa" in nm.model.state_names  # the valve lag is in the prediction model
    with pytest.raises(Exception, match="method"):
        mpc_spec({"controllers": {"use": ["nmpc"]}, "nmpc": {"method": "newton"}})


@pytest.mark.parametrize(
    ("formulation", "form"),
    [("condensed", "CondensedQP"), ("sparse", "SparseQP"), ("auto", "CondensedQP")],
)
def test_mpc_formulation_key_reaches_the_mpc(formulation, form):
    """``[mpc] formulation`` sets MPCConfig.formulation, and so the QP the controller solves.

    "auto" with the default daqp back end is the condensed form at every horizon
    (MPCConfig's documented rule).
    """
    spec = mpc_spec(
        {"controllers": {"use": ["mpc"]}, "mpc": {"horizon": 6, "formulation": formulation}}
    )
    mpc = spec["controllers"]["mpc"]
    assert mpc.config.formulation == formulation
    assert type(mpc.qp).__name__ == form
    assert mpc.qp.N == 6


def test_nmpc_qp_solver_key_reaches_the_nonlinear_mpc():
    """``[nmpc] qp_solver`` sets NMPCConfig.qp_solver; left out, the library's "auto" holds."""
    spec = mpc_spec({"controllers": {"use": ["nmpc"]}, "nmpc": {"horizon": 6, "qp_solver": "osqp"}})
    assert spec["controllers"]["nmpc"].config.qp_solver == "osqp"
    spec = mpc_spec({"controllers": {"use": ["nmpc"]}, "nmpc": {"horizon": 6}})
    assert spec["controllers"]["nmpc"].config.qp_solver == "daqp"  # "auto": daqp with RK4

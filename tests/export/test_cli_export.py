"""``suspopt export fmu``: a valid FMU of the vehicle file's model; mistakes are one line."""

from __future__ import annotations

import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from suspopt.cli import main
from suspopt.cli.config.vehicle import read_vehicle_file

fmpy = pytest.importorskip("fmpy")
from fmpy.validation import validate_fmu  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def run(capsys, *argv):
    code = main(list(argv))
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def one_line(err: str) -> str:
    assert "Traceback" not in err, err
    assert err.count("\n") == 1 and err.startswith("suspopt export: error: "), err
    return err


@pytest.mark.parametrize(
    "name,flags", [("quarter_car_semi_active", ()), ("half_car_pitch", ("--dt-s", "5e-4"))]
)
def test_writes_a_valid_fmu_of_the_vehicle(name, flags, tmp_path, capsys):
    vehicle = EXAMPLES / f"{name}.toml"
    out = tmp_path / "sub" / "car.fmu"
    code, stdout, err = run(capsys, "export", "fmu", str(vehicle), "--out", str(out), *flags)
    assert code == 0 and err == "", err
    assert stdout.splitlines()[-1] == f"wrote {out}"
    assert validate_fmu(str(out)) == []
    model = read_vehicle_file(vehicle).build().model
    with zipfile.ZipFile(out) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    dt = float(flags[1]) if flags else 1e-3
    assert float(root.find("DefaultExperiment").get("stepSize")) == dt
    starts = {
        sv.get("name"): float(sv.find("Real").get("start"))
        for sv in root.find("ModelVariables")
        if sv.get("causality") == "parameter"
    }
    assert starts == dict(model.params)
    outputs = [
        sv.get("name") for sv in root.find("ModelVariables") if sv.get("causality") == "output"
    ]
    assert outputs == list(model.output_names)
    assert sorted(p.name for p in out.parent.iterdir()) == ["car.fmu"]


@pytest.mark.parametrize(
    "argv,says",
    [
        (["--out", "{tmp}/car.zip"], "--out = {tmp}/car.zip: must end in .fmu"),
        (["--out", "{tmp}"], "--out = {tmp}: must end in .fmu"),
        (["--out", "{tmp}/folder.fmu"], "names an existing folder"),
        (["--out", "{tmp}/car.fmu", "--dt-s", "-1"], "--dt-s = -1: "),
        (["--out", "{tmp}/car.fmu", "--dt-s", "abc"], "--dt-s = abc: "),
        (["--out", "{tmp}/car.fmu", "--substeps", "0"], "--substeps = 0: "),
        (["--out", "{tmp}/car.fmu", "--substeps", "1.5"], "--substeps = 1.5: "),
    ],
)
def test_bad_flags_are_one_line(argv, says, tmp_path, capsys):
    (tmp_path / "folder.fmu").mkdir()
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code, stdout, err = run(capsys, "export", "fmu", str(EXAMPLES / "quarter_car.toml"), *argv)
    assert code == 2 and stdout == ""
    assert says.replace("{tmp}", str(tmp_path)) in one_line(err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder.fmu"]


def test_a_bad_vehicle_or_format_is_one_line(tmp_path, capsys):
    out = str(tmp_path / "car.fmu")
    code, _, err = run(capsys, "export", "fmu", str(tmp_path / "missing.toml"), "--out", out)
    assert code == 2 and "missing.toml" in one_line(err)
    code, _, err = run(capsys, "export", "fmx", str(EXAMPLES / "quarter_car.toml"), "--out", out)
    assert code == 2 and "invalid choice: 'fmx'" in one_line(err)
    code, _, err = run(capsys, "export", "fmu", str(EXAMPLES / "quarter_car.toml"))
    assert code == 2 and "--out" in one_line(err)
    # the single-DOF car's mode, sqrt(k / m) = 8 1/s, is past RK4's limit at a 1 s step
    code, _, err = run(
        capsys, "export", "fmu", str(EXAMPLES / "single_dof.toml"), "--out", out, "--dt-s", "1"
    )
    assert code == 2 and "Pass substeps >= 4" in one_line(err) and "--dt-s = 1" in err
    assert list(tmp_path.iterdir()) == []


def test_a_failed_compile_is_one_line_and_keeps_the_old_file(tmp_path, capsys, monkeypatch):
    out = tmp_path / "car.fmu"
    out.write_bytes(b"earlier")
    monkeypatch.setenv("CC", shutil.which("false"))
    code, _, err = run(
        capsys, "export", "fmu", str(EXAMPLES / "quarter_car.toml"), "--out", str(out)
    )
    assert code == 1 and "compiling the FMU's binary failed" in one_line(err)
    assert out.read_bytes() == b"earlier" and sorted(p.name for p in tmp_path.iterdir()) == [
        "car.fmu"
    ]


_BAD_DT = st.one_of(
    st.floats(max_value=0.0).map(repr),
    st.sampled_from(["nan", "inf", "-inf", "", "abc", "1e-3s", "[1]", "true"]),
)
_BAD_SUBSTEPS = st.one_of(
    st.integers(max_value=0).map(str),
    st.integers(min_value=1001).map(str),
    st.sampled_from(["1.5", "2.0", "1e3", "", "x", "nan", "true"]),
)


@settings(max_examples=60, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    flag_value=st.one_of(
        _BAD_DT.map(lambda v: ("--dt-s", v)), _BAD_SUBSTEPS.map(lambda v: ("--substeps", v))
    )
)
def test_any_bad_flag_value_is_one_line_naming_it(flag_value, capsys):
    flag, value = flag_value
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "car.fmu"
        code, stdout, err = run(
            capsys,
            "export",
            "fmu",
            str(EXAMPLES / "quarter_car.toml"),
            "--out",
            str(out),
            f"{flag}={value}",
        )
        assert code == 2 and stdout == ""
        assert one_line(err).startswith(f"suspopt export: error: {flag} = "), err
        assert list(Path(tmp).iterdir()) == []


def test_a_controller_of_a_comparison_file_in_the_loop(tmp_path, capsys):
    """``export fmu MPC.toml --controller NAME``: the vehicle of the file with that
    controller in the loop, one co-simulation FMU at the controller's sample time."""
    out = tmp_path / "loop.fmu"
    code, stdout, err = run(
        capsys,
        "export",
        "fmu",
        str(EXAMPLES / "mpc.toml"),
        "--controller",
        "hybrid",
        "--out",
        str(out),
        "--substeps",
        "2",
    )
    assert code == 0, err
    assert "in closed loop with Hybrid(alpha=0.7)" in stdout and "step 0.001 s" in stdout
    assert validate_fmu(str(out)) == []
    md = fmpy.read_model_description(str(out))
    assert md.modelExchange is None
    assert {v.name: v.causality for v in md.modelVariables}["u"] == "output"
    for argv, says in (
        (["--controller", "hybrid", "--dt-s", "0.002"], "a closed-loop FMU steps at the"),
        (["--controller", "nmpc"], "--controller = nmpc: NonlinearMPC has no memoryless law"),
        (["--prefix", "p"], "--prefix is a flag of export controller"),
    ):
        bad = tmp_path / "bad.fmu"
        code, _, err = run(
            capsys, "export", "fmu", str(EXAMPLES / "mpc.toml"), "--out", str(bad), *argv
        )
        assert code == 2 and says in one_line(err)
        assert not bad.exists()

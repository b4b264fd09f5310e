"""The command line's mistakes and failures: one line, the right exit status, no file lost.

Regression tests for the inputs that once ended in a traceback or named the wrong key
(a read-only output, --out naming a folder, a closed stdout pipe, a non-UTF-8 file,
``minimize = 3``, ``subject_to = 4``, string bounds, ``duration_s = 0``, ``speed_mps =
0`` and -20, ``use = 7`` / ``[]`` / ``"passive"``, a huge horizon or road, Ctrl-C, a bad
seed, a stale pareto.csv), and for the output policy: every file written whole or not
at all, a run that fails writes nothing, a command's stale files removed, others kept.

Subprocess tests (Ctrl-C, a closed pipe) run ``python -m suspopt`` for real; the rest
call ``suspopt.cli.main`` in-process.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import suspopt
from suspopt import _resources, cli
from suspopt.cli import demo as cli_demo
from suspopt.cli import identify as cli_identify
from suspopt.cli import io as cli_io
from suspopt.cli import main
from suspopt.cli import road as cli_road
from suspopt.cli import simulate as cli_simulate
from suspopt.cli.config import mpc as mpc_config
from suspopt.cli.config import vehicle as vehicle_config
from suspopt.errors import SolverError

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "quarter_car.toml"


def run(capsys, *argv):
    """Run the CLI in-process: (exit status, stdout, stderr)."""
    code = main(list(argv))
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def one_line(err: str, cmd: str) -> str:
    """Check that stderr is one line of ``suspopt <cmd>:`` without a traceback."""
    assert "Traceback" not in err, err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert err.startswith(f"suspopt {cmd}: "), err
    return err


def leftovers(folder: Path) -> list[str]:
    """Temporary files of a run left in ``folder`` (there must be none)."""
    return (
        sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))
        if (folder.exists())
        else []
    )


def write(path: Path, text: str) -> Path:
    """Write ``text`` to ``path``."""
    path.write_text(text)
    return path


# ------------------------------------------------------------------ outputs first
@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() == 0,
    reason="root writes into a read-only (chmod 500) folder; the cases below under a "
    "regular file and under /proc cover an unwritable output for root",
)
def test_read_only_output_folder(tmp_path, capsys):
    """Read only output folder."""
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        code, out, err = run(capsys, "road", "--length-m", "100", "--out", str(ro / "r.csv"))
        assert code == 2
        assert "--out = " in one_line(err, "road") and "cannot write into the folder" in err
        code, out, err = run(capsys, "demo", "--out", str(ro / "demo"))
        assert code == 2 and "--out = " in one_line(err, "demo")
    finally:
        ro.chmod(0o700)
    assert list(ro.iterdir()) == []


def test_folder_the_probe_cannot_write_into(tmp_path, capsys, monkeypatch):
    """What a read-only folder does for a user other than root (the probe file fails)."""

    def denied(*a, **k):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(cli_io.tempfile, "mkstemp", denied)
    code, out, err = run(capsys, "road", "--length-m", "100", "--out", str(tmp_path / "r.csv"))
    assert code == 2
    assert (
        f"--out = {tmp_path / 'r.csv'}: cannot write into the folder {tmp_path} (Permission denied)"
    ) in one_line(err, "road")


def test_unwritable_outputs(tmp_path, capsys):
    """Unwritable outputs."""
    plain = write(tmp_path / "plain.txt", "a file\n")
    for argv in (
        ["road", "--out", str(plain / "r.csv")],  # a folder under a regular file
        ["linearize", "--vehicle", str(EXAMPLE), "--json", str(plain / "sub" / "m.json")],
        ["demo", "--out", str(plain / "demo")],
        ["road", "--out", "/proc/suspopt-no-such-dir/r.csv"],  # unwritable, even for root
    ):
        code, out, err = run(capsys, *argv)
        assert code == 2, (argv, err)
        flag = "--json" if "--json" in argv else "--out"
        assert f"{flag} = " in one_line(err, argv[0]) and "cannot create the folder" in err
        assert out == ""
    assert plain.read_text() == "a file\n"


@pytest.mark.parametrize(
    "argv",
    [
        ["road", "--out", "{dir}"],
        ["simulate", "--vehicle", str(EXAMPLE), "--out", "{dir}"],
        ["linearize", "--vehicle", str(EXAMPLE), "--json", "{dir}"],
    ],
)
def test_file_output_naming_a_folder(tmp_path, capsys, argv):
    """File output naming a folder."""
    argv = [a.replace("{dir}", str(tmp_path)) for a in argv]
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert "names an existing folder; it must be a file name" in one_line(err, argv[0])
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("cmd", ["demo", "design", "mpc"])
def test_folder_output_naming_a_file(tmp_path, capsys, cmd):
    """Folder output naming a file."""
    plain = write(tmp_path / "plain", "x")
    cfg = write(tmp_path / "d.toml", "[design.over]\ncs = [300.0, 6000.0]\n")
    argv = {"demo": ["demo"], "design": ["design", str(cfg)], "mpc": ["mpc"]}[cmd]
    code, out, err = run(capsys, *argv, "--out", str(plain))
    assert code == 2
    assert f"--out = {plain}: names an existing file" in one_line(err, cmd)


def test_output_that_is_the_input(tmp_path, capsys):
    """Output that is the input."""
    car = write(tmp_path / "car.toml", "ks = 20000.0\n")
    code, out, err = run(capsys, "simulate", "--vehicle", str(car), "--out", str(car))
    assert code == 2 and "is an input file of this run" in one_line(err, "simulate")
    assert car.read_text() == "ks = 20000.0\n"


# ------------------------------------------------------------------ input files
@pytest.mark.parametrize(
    ("data", "needle"),
    [
        ("ms = 250.0 # caf\xe9\n".encode("latin-1"), "not UTF-8 text (byte 0xe9 on line 1)"),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00", "binary file, not UTF-8 text"),
    ],
)
def test_non_utf8_input_files(tmp_path, capsys, data, needle):
    """Non utf8 input files."""
    bad = tmp_path / "bad.toml"
    bad.write_bytes(data)
    for argv, cmd in (
        (["linearize", "--vehicle", str(bad)], "linearize"),
        (["design", str(bad)], "design"),
        (["mpc", str(bad)], "mpc"),
        (["identify", str(bad)], "identify"),
    ):
        code, out, err = run(capsys, *argv)
        assert code == 2, (argv, err)
        assert f"{bad}: " in one_line(err, cmd) and needle in err


def test_utf8_with_byte_order_mark_is_read(tmp_path, capsys):
    """Utf8 with byte order mark is read."""
    car = tmp_path / "car.toml"
    car.write_bytes("\ufeffks = 20000.0\n".encode())
    code, out, err = run(capsys, "linearize", "--vehicle", str(car))
    assert code == 0, err


def test_input_that_is_a_folder_or_missing(tmp_path, capsys):
    """Input that is a folder or missing."""
    for p in (tmp_path, tmp_path / "missing.toml"):
        code, out, err = run(capsys, "mpc", str(p))
        assert code == 2 and f"{p}: cannot read the mpc file" in one_line(err, "mpc")


# ------------------------------------------------------------------ design files
DESIGN = """
[design]
{line}
[design.over]
cs = [300.0, 6000.0]
"""


def design_file(path: Path, line: str = "", extra: str = "") -> Path:
    """A design file with ``line`` in [design] and ``extra`` tables."""
    if "n_starts" not in line:
        line = "n_starts = 1\n" + line
    return write(path, DESIGN.replace("{line}", line) + extra)


@pytest.mark.parametrize(
    ("line", "needle"),
    [
        ("minimize = 3", "[design] minimize = 3: must be a quantity name"),
        ("minimize = true", "[design] minimize = true: must be a quantity name"),
        ("minimize = []", "[design] minimize = []: must be a quantity name"),
        (
            "minimize = 'body_ac'",
            '[design] minimize = "body_ac": unknown quantity (did you mean "body_acc"?)',
        ),
        (
            "minimize = {body_acc_w = -1.0}",
            "[design.minimize] body_acc_w = -1.0: must be a number >= 0",
        ),
        ("minimize = {body_acc_w = 0}", "the weights must not all be 0"),
        ("subject_to = 4", "[design] subject_to = 4: must be a table of quantity = limit"),
        (
            "subject_to = {susp_defl = -0.01}",
            "[design.subject_to] susp_defl = -0.01: must be a limit > 0 [m]",
        ),
        ("subject_to = {susp_defl = ['<', 0.01]}", '[design.subject_to] susp_defl = ["<", 0.01]'),
        ("subject_to = {susp_defl = '0.01'}", '[design.subject_to] susp_defl = "0.01"'),
        ("n_starts = 0", "[design] n_starts = 0: must be an integer >= 1"),
        ("n_starts = 2.0", "[design] n_starts = 2.0: must be an integer >= 1"),
        ("n_starts = 1000000000000000", "[design] n_starts = 1000000000000000"),
        ("seed = -1", "[design] seed = -1: must be an integer in [0, 4294967295]"),
        ("seed = 4294967296", "[design] seed = 4294967296: must be an integer in [0, 4294967295]"),
        ("method = 'fast'", '[design] method = "fast": must be one of "auto", "covariance", "psd"'),
        ("stop_after_same = -1", "[design] stop_after_same = -1: must be an integer >= 0"),
        ("stop_after_same = 1.0", "[design] stop_after_same = 1.0: must be an integer >= 0"),
        ("stop_after_same = true", "[design] stop_after_same = true: must be an integer >= 0"),
    ],
)
def test_design_file_mistakes(tmp_path, capsys, line, needle):
    """Design file mistakes."""
    cfg = design_file(tmp_path / "d.toml", line)
    code, out, err = run(capsys, "design", str(cfg), "--out", str(tmp_path / "o"))
    assert code == 2
    assert needle in one_line(err, "design"), err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("over", "needle"),
    [
        (
            'cs = ["300", "6000"]',
            '[design.over] cs = ["300", "6000"]: must be [lower, upper], '
            "two numbers with lower < upper [N s/m]",
        ),
        ("cs = [6000.0, 300.0]", "[design.over] cs = [6000.0, 300.0]: must be [lower, upper]"),
        ("cs = 300.0", "[design.over] cs = 300.0: must be [lower, upper]"),
        ("ms = [-1.0, 300.0]", "[design.over] ms = [-1.0, 300.0]: both bounds must be > 0 [kg]"),
        (
            "kss = [1.0, 2.0]",
            '[design.over] kss = [1.0, 2.0]: unknown parameter (did you mean "ks"?)',
        ),
    ],
)
def test_design_bounds_mistakes(tmp_path, capsys, over, needle):
    """Design bounds mistakes."""
    cfg = write(tmp_path / "d.toml", f"[design.over]\n{over}\n")
    code, out, err = run(capsys, "design", str(cfg))
    assert code == 2 and needle in one_line(err, "design"), err


def test_design_needs_over_and_a_linear_damper(tmp_path, capsys):
    """Design needs over and a linear damper."""
    cfg = write(tmp_path / "d.toml", "[design]\nn_starts = 1\n")
    code, out, err = run(capsys, "design", str(cfg))
    assert code == 2 and "[design] over is missing" in one_line(err, "design")
    cfg = design_file(tmp_path / "d.toml", extra="[vehicle.damper]\ntype = 'coulomb'\nF0 = 10.0\n")
    code, out, err = run(capsys, "design", str(cfg))
    assert code == 2
    assert (
        '[vehicle.damper] type = "coulomb": must be a linear law ("linear", "maxwell")'
        in one_line(err, "design")
    )


@pytest.fixture(scope="module")
def design_out(tmp_path_factory):
    """A design run into a folder holding an earlier run's front and a user's notes."""
    folder = tmp_path_factory.mktemp("design")
    (folder / "pareto.csv").write_text("an earlier run's front\n")
    (folder / "pareto.png").write_bytes(b"old png")
    (folder / "notes.txt").write_text("mine\n")
    cfg = design_file(folder.parent / "nopareto.toml")
    code = main(["design", str(cfg), "--out", str(folder)])
    return folder, code


def test_design_removes_its_stale_front_and_nothing_else(design_out, capsys):
    """Design removes its stale front and nothing else."""
    folder, code = design_out
    assert code == 0
    assert sorted(p.name for p in folder.iterdir()) == ["design.json", "notes.txt"]
    assert (folder / "notes.txt").read_text() == "mine\n"
    assert json.loads((folder / "design.json").read_text())["params"]["cs"] > 300.0


def test_design_prints_what_it_removed(tmp_path, capsys):
    """Design prints what it removed."""
    (tmp_path / "pareto.csv").write_text("old\n")
    cfg = design_file(tmp_path / "d.toml")
    code, out, err = run(capsys, "design", str(cfg), "--out", str(tmp_path))
    assert code == 0, err
    assert f"wrote {tmp_path / 'design.json'}" in out
    assert f"removed {tmp_path / 'pareto.csv'} (an earlier run's file" in out


def test_design_solver_failure_writes_nothing(tmp_path, capsys):
    """Design solver failure writes nothing."""
    (tmp_path / "design.json").write_text('{"earlier": true}\n')
    cfg = design_file(tmp_path / "d.toml", extra="[design.subject_to]\nsusp_defl = 0.0001\n")
    code, out, err = run(capsys, "design", str(cfg), "--out", str(tmp_path))
    assert code == 1
    assert "cannot be met" in one_line(err, "design")
    assert (tmp_path / "design.json").read_text() == '{"earlier": true}\n'
    assert leftovers(tmp_path) == []


# --------------------------------------------------------------------- mpc files
@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[road]\nduration_s = 0\n", "[road] duration_s = 0: must be a number > 0 [s]"),
        ("[road]\nspeed_mps = 0\n", "[road] speed_mps = 0: must be a number > 0 [m/s]"),
        ("[road]\nspeed_mps = -20\n", "[road] speed_mps = -20: must be a number > 0 [m/s]"),
        ("[road]\nspeed_mps = true\n", "[road] speed_mps = true: must be a number > 0 [m/s]"),
        ("[road]\nseed = -1\n", "[road] seed = -1: must be an integer in [0, 4294967295]"),
        ("[controllers]\nuse = 7\n", "[controllers] use = 7: must be a non-empty list"),
        ("[controllers]\nuse = []\n", "[controllers] use = []: must be a non-empty list"),
        (
            '[controllers]\nuse = "passive"\n',
            '[controllers] use = "passive": must be a non-empty list of different names from '
            "passive, skyhook",
        ),
        ('[controllers]\nuse = ["passive", "passive"]\n', '"passive" appears twice'),
        ('[controllers]\nuse = ["fuzzy"]\n', '"fuzzy" is not allowed'),
        (
            "[mpc]\nhorizon = 1000000000\n",
            "[mpc] horizon = 1000000000 (a plan of 1000000000 stages) needs about",
        ),
        ("[mpc]\nhorizon = 0\n", "[mpc] horizon = 0: must be an integer >= 1 [steps]"),
        ("[mpc]\nhorizon = 20.0\n", "[mpc] horizon = 20.0: must be an integer >= 1 [steps]"),
        ("[road]\nduration_s = 1e9\n", "[road] duration_s = 1e+09 s"),
        ("[vehicle]\ntau = 1e-9\n", "[vehicle] tau = 1e-09: the car's fastest mode"),
        ("[mpc]\ndt = 0.0025\n", "[mpc] dt = 0.0025: must be a whole multiple of 0.001 s"),
        (
            '[mpc]\nformulation = "dense"\n',
            '[mpc] formulation = "dense": must be one of "auto", "condensed", "sparse"',
        ),
        (
            '[mpc]\nformulation = "Sparse"\n',
            '[mpc] formulation = "Sparse": must be one of "auto", "condensed", "sparse" '
            '(did you mean "sparse"?)',
        ),
        (
            '[nmpc]\nqp_solver = "gurobi"\n',
            '[nmpc] qp_solver = "gurobi": must be one of "auto", "daqp", "osqp", "qpoases", "qrqp"',
        ),
        ("vehicle = [1, 2]\n", "vehicle = [1, 2]: must be a table"),
    ],
)
def test_mpc_file_mistakes(tmp_path, capsys, text, needle):
    """Mpc file mistakes."""
    cfg = write(tmp_path / "m.toml", text)
    code, out, err = run(capsys, "mpc", str(cfg), "--out", str(tmp_path / "o"))
    assert code == 2
    assert f"{cfg}: " in one_line(err, "mpc") and needle in err, err
    assert not (tmp_path / "o").exists()


# -------------------------------------------------------------------------- flags
@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["road", "--seed", "-1"], "--seed = -1: must be an integer in [0, 4294967295]"),
        (["road", "--seed", "1.5"], "--seed = 1.5: must be an integer"),
        (["road", "--seed", "4294967296"], "--seed = 4294967296: must be an integer"),
        (["identify", "x.csv", "--seed", "x"], "--seed = x: must be an integer"),
        (["road", "--length-m", "1e12"], "--length-m = 1e+12 m at --dx-m = 0.05 m"),
        (["road", "--length-m", "5"], "--length-m = 5: must be a number >= 20 [m]"),
        (["road", "--dx-m", "1"], "--dx-m = 1: must be a number in (0, 0.25] [m]"),
        (["road", "--length-m", "nan"], "--length-m = nan: must be a number >= 20 [m]"),
        (["road", "--tracks", "3"], "--tracks = 3: must be an integer in [1, 2]"),
        (["road", "--tracks", "2", "--method", "cosines"], '--method = cosines: must be "ifft"'),
        (["road", "--track-m", "2"], "--track-m = 2: is the distance between two tracks"),
        (["road", "--class", "Z"], '--class = Z: must be one of "A"'),
        (["simulate", "--vehicle", str(EXAMPLE), "--dt-s", "5"], "--dt-s = 5: must be shorter"),
        (["simulate", "--vehicle", str(EXAMPLE), "--step-mm", "1e6"], "--step-mm = 1e6"),
        (["simulate", "--vehicle", str(EXAMPLE), "--duration-s", "1e30"], "--duration-s = 1e+30"),
        (["road", "--max-memory-gb", "0"], "--max-memory-gb = 0: must be a number > 0 [GiB]"),
        (["road", "--length-m=-1e3"], "--length-m = -1e3: must be a number >= 20 [m]"),
    ],
)
def test_flag_mistakes(tmp_path, capsys, argv, needle):
    """Flag mistakes."""
    code, out, err = run(
        capsys, *argv, "--out" if argv[0] != "identify" else "--json", str(tmp_path / "o" / "x.csv")
    )
    assert code == 2
    assert needle in one_line(err, argv[0]), err
    assert not (tmp_path / "o").exists()


def test_usage_errors_are_one_line(capsys):
    """Usage errors are one line."""
    for argv in (["road", "--nope"], ["road", "--seed"], ["simulate"], [], ["no-such-command"]):
        code, out, err = run(capsys, *argv)
        assert code == 2, argv
        assert err.count("\n") == 1 and "error:" in err and "--help" in err, err


def test_road_takes_a_lowercase_class(tmp_path, capsys):
    """Road takes a lowercase class."""
    code, out, err = run(
        capsys,
        "road",
        "--class",
        "d",
        "--length-m",
        "100",
        "--seed",
        "1",
        "--out",
        str(tmp_path / "r.csv"),
    )
    assert code == 0, err
    assert (tmp_path / "r.csv").exists()


def test_bad_memory_environment_variable(monkeypatch, capsys):
    """Bad memory environment variable."""
    monkeypatch.setenv("SUSPOPT_MAX_MEMORY_GB", "lots")
    code, out, err = run(capsys, "road", "--length-m", "100")
    assert code == 2 and "SUSPOPT_MAX_MEMORY_GB must be a number" in one_line(err, "road")


def test_max_memory_gb_applies_before_or_after_and_is_restored(tmp_path, capsys):
    """Max memory gb applies before or after and is restored."""
    before = _resources.memory_limit()
    for argv in (["--max-memory-gb", "0.001", "road"], ["road", "--max-memory-gb", "0.001"]):
        code, out, err = run(capsys, *argv, "--length-m", "1e5", "--out", str(tmp_path / "r.csv"))
        assert code == 2
        assert "--length-m = 100000 m" in one_line(err, "road") and "1.02 MiB" in err
    assert _resources.memory_limit() == before


# --------------------------------------------------------------- atomic writes
def _simulate(tmp_path, out):
    return ["simulate", "--vehicle", str(EXAMPLE), "--duration-s", "2", "--out", str(out)]


@pytest.mark.parametrize("failure", [OSError(28, "No space left on device"), KeyboardInterrupt])
def test_a_write_that_fails_midway_leaves_the_old_file(tmp_path, capsys, monkeypatch, failure):
    """A write that fails midway leaves the old file."""
    out = tmp_path / "s.csv"
    out.write_text("the earlier run\n")
    real = cli_simulate.step_chunks

    def failing(*a, **k):
        it = real(*a, **k, chunk=100)
        yield next(it)  # the header and some rows are written ...
        raise failure  # ... then the disk is full, or Ctrl-C

    monkeypatch.setattr(cli_simulate, "step_chunks", failing)
    code, o, err = run(capsys, *_simulate(tmp_path, out))
    if isinstance(failure, OSError):
        assert code == 1
        assert f"cannot write {out} (No space left on device)" in one_line(err, "simulate")
    else:
        assert code == 130 and "interrupted" in one_line(err, "simulate")
    assert out.read_text() == "the earlier run\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.csv"]


def test_a_failure_after_some_files_leaves_the_earlier_run_whole(tmp_path, capsys, monkeypatch):
    """A failure after some files leaves the earlier run whole."""
    assert main(["demo", "--out", str(tmp_path)]) == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert sorted(before) == sorted(cli_demo.DEMO_FILES)
    real = cli_io.Outputs.figure
    calls = []

    def second_figure_fails(self, path, fig, dpi):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(self, path, fig, dpi)

    monkeypatch.setattr(cli_io.Outputs, "figure", second_figure_fails)
    capsys.readouterr()
    code, out, err = run(capsys, "demo", "--out", str(tmp_path), "--vehicle", str(EXAMPLE))
    assert code == 1 and "No space left on device" in one_line(err, "demo")
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    assert "wrote" not in out


def test_written_files_are_whole_and_not_private(tmp_path, capsys):
    """Written files are whole and not private."""
    out = tmp_path / "r.csv"
    code, o, err = run(capsys, "road", "--length-m", "100", "--seed", "2", "--out", str(out))
    assert code == 0, err
    rows = list(csv.reader(out.open()))
    assert rows[0] == ["x", "z"] and len(rows) == 2001
    mask = os.umask(0)
    os.umask(mask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~mask
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("at_s", ["0.5", "0.333", "0.334", "0.666"])
def test_long_simulation_in_pieces_is_the_one_piece_result(tmp_path, capsys, monkeypatch, at_s):
    """Long simulation in pieces is the one piece result, a step at a boundary included.

    With pieces of 333 intervals of 1 ms, a step at 0.333 s or 0.666 s rises between the
    last sample of one piece and the first of the next; the road velocity there is the
    central difference of the whole grid (numpy.gradient), not a one-sided one per piece.
    """
    argv = ["simulate", "--vehicle", str(EXAMPLE), "--duration-s", "2", "--step-at-s", at_s]
    assert main([*argv, "--out", str(tmp_path / "one.csv")]) == 0
    monkeypatch.setattr(cli_simulate, "SIM_CHUNK", 333)
    assert main([*argv, "--out", str(tmp_path / "pieces.csv")]) == 0
    a = list(csv.reader((tmp_path / "one.csv").open()))
    b = list(csv.reader((tmp_path / "pieces.csv").open()))
    assert a[0] == b[0] and len(a) == len(b) == 2002
    A, B = np.array(a[1:], dtype=float), np.array(b[1:], dtype=float)
    np.testing.assert_array_equal(A[:, 0], B[:, 0])
    # same grid, same one-step integrator: equal to rounding (the discretisation is
    # recomputed per piece from a mean step that differs in the last bits)
    np.testing.assert_allclose(B, A, rtol=1e-9, atol=1e-12)


# ------------------------------------------------------------ unexpected errors
def test_unexpected_error_is_one_line_and_debug_shows_it(tmp_path, capsys, monkeypatch):
    """Unexpected error is one line and debug shows it."""

    def boom(*a, **k):
        raise RuntimeError("boom\nsecond line")

    monkeypatch.setattr(vehicle_config.VehicleConfig, "build", boom)
    code, out, err = run(capsys, "linearize", "--vehicle", str(EXAMPLE))
    assert code == 1
    assert "unexpected RuntimeError: boom second line" in one_line(err, "linearize")
    assert "--debug" in err
    for argv in (
        ["--debug", "linearize", "--vehicle", str(EXAMPLE)],
        ["linearize", "--vehicle", str(EXAMPLE), "--debug"],
    ):
        with pytest.raises(RuntimeError, match="boom"):
            main(argv)


def test_solver_failure_is_exit_1(tmp_path, capsys, monkeypatch):
    """Solver failure is exit 1."""

    def fail(*a, **k):
        raise SolverError("the integration diverged", status="bad")

    monkeypatch.setattr(cli_simulate, "step_chunks", fail)
    code, out, err = run(capsys, *_simulate(tmp_path, tmp_path / "s.csv"))
    assert code == 1 and "the integration diverged [status: bad]" in one_line(err, "simulate")
    assert not (tmp_path / "s.csv").exists()


def test_memory_error_is_one_line(tmp_path, capsys, monkeypatch):
    """Memory error is one line."""

    def oom(*a, **k):
        raise MemoryError

    monkeypatch.setattr(cli_simulate, "step_chunks", oom)
    code, out, err = run(capsys, *_simulate(tmp_path, tmp_path / "s.csv"))
    assert code == 1 and "out of memory" in one_line(err, "simulate")


def test_library_warnings_are_one_line(tmp_path, capsys, monkeypatch):
    """Library warnings are one line."""
    real = cli_simulate.step_chunks

    def warn(*a, **k):
        warnings.warn("simulate: the time step is long", suspopt.SuspoptWarning, stacklevel=1)
        yield from real(*a, **k)

    monkeypatch.setattr(cli_simulate, "step_chunks", warn)
    code, out, err = run(capsys, *_simulate(tmp_path, tmp_path / "s.csv"))
    assert code == 0
    assert err == "suspopt simulate: warning: simulate: the time step is long\n"


# ---------------------------------------------------------------- progress bars
def test_progress_bar_on_a_terminal_only(tmp_path, capsys, monkeypatch):
    """Progress bar on a terminal only."""
    monkeypatch.setattr(cli_io, "PROGRESS_DELAY_S", 0.0)
    argv = ["road", "--length-m", "100", "--seed", "1", "--out", str(tmp_path / "r.csv")]
    code, out, err = run(capsys, *argv)  # stderr is not a terminal here: no bar
    assert code == 0 and err == ""
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    code, out, err = run(capsys, *argv)
    assert code == 0 and "road" in err and "steps" in err
    code, out, err = run(capsys, *argv, "--quiet")
    assert code == 0 and err == ""
    code, out, err = run(capsys, "--quiet", *argv)
    assert code == 0 and err == ""


# ------------------------------------------------------------ help stays true
def test_docstring_and_help_name_every_key_and_flag(capsys):
    """Docstring and help name every key and flag."""
    doc = cli.__doc__
    for key in (*cli.VEHICLE_KEYS, "damper", "type"):
        assert key in doc, key
    for keys in vehicle_config.DAMPER_KEYS.values():
        for key in keys:
            assert key in doc, key
    for tables in (cli.DESIGN_KEYS, cli.MPC_KEYS):
        for table, keys in tables.items():
            assert f"[{table}]" in doc, table
            for key in keys:
                assert key in doc, (table, key)
    for name in mpc_config.CONTROLLERS:
        assert name in doc
    for cmd, flags in (
        ("road", cli_road.ROAD_FLAGS),
        ("simulate", cli_simulate.SIMULATE_FLAGS),
        ("identify", cli_identify.IDENTIFY_FLAGS),
    ):
        assert main([cmd, "--help"]) == 0
        text = capsys.readouterr().out
        for flag in flags:
            assert flag in text and flag in doc, flag
        for flag in ("--debug", "--quiet", "--max-memory-gb"):
            assert flag in text
    assert main(["design", "--help"]) == 0
    assert "removes an earlier run's pareto.csv" in " ".join(capsys.readouterr().out.split())


# ------------------------------------------------------------------ subprocesses
def _suspopt(*argv, **kw):
    return subprocess.Popen(
        [sys.executable, "-m", "suspopt", *argv], text=True, stderr=subprocess.PIPE, **kw
    )


def test_closed_stdout_pipe(tmp_path):
    """``suspopt road | head -0``: the reader is gone before the first line."""
    out = tmp_path / "r.csv"
    p = _suspopt(
        "road", "--length-m", "100", "--seed", "1", "--out", str(out), stdout=subprocess.PIPE
    )
    p.stdout.close()  # no reader: every write to stdout fails with EPIPE
    err = p.stderr.read()
    p.wait(timeout=120)
    assert p.returncode == 141, err
    assert err == "", err  # no traceback, no "Exception ignored"
    rows = list(csv.reader(out.open()))  # the run went on and wrote its file whole
    assert rows[0] == ["x", "z"] and len(rows) == 2001


def test_closed_stdout_pipe_on_help():
    """Closed stdout pipe on help."""
    p = _suspopt("--help", stdout=subprocess.PIPE)
    p.stdout.close()
    err = p.stderr.read()
    p.wait(timeout=120)
    # argparse swallows the failed write of the help text itself, so the status is 0
    # (or 141 if the pipe error surfaces at the flush); never a traceback
    assert p.returncode in (0, 141) and err == "", err


def _sigint_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_during_a_run(tmp_path):
    """SIGINT once the run is writing: exit 130, one line, no file, no temporary file."""
    folder = tmp_path / "o"
    p = _suspopt(
        "simulate",
        "--vehicle",
        str(EXAMPLE),
        "--duration-s",
        "1000",
        "--out",
        str(folder / "s.csv"),
        stdout=subprocess.PIPE,
        # a Ctrl-C from a terminal reaches a foreground job, whose SIGINT is at its
        # default; a job started in the background of a non-interactive shell (as a
        # CI runner may start this suite) inherits SIGINT ignored, and Python keeps it so
        preexec_fn=_sigint_default,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None:
        if leftovers(folder):  # the temporary CSV exists: the work has started
            break
        time.sleep(0.01)
    assert p.poll() is None, "the run ended before it could be interrupted"
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert err == "suspopt simulate: interrupted (Ctrl-C); no file of this run was written.\n"
    assert not folder.exists() or list(folder.iterdir()) == []


@pytest.mark.parametrize("wrap", [SystemError, RuntimeError])
def test_a_ctrl_c_turned_into_another_error_is_an_interrupt(monkeypatch, capsys, wrap):
    """A Ctrl-C that C code surfaces as another error chained to the KeyboardInterrupt
    (SystemError: returned a result with an exception set): exit 130, the one line."""

    def interrupted(*args, **kwargs):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise wrap("<built-in method get> returned a result with an exception set") from exc

    monkeypatch.setattr(cli_simulate, "read_vehicle_file", interrupted)
    code = main(["simulate", "--vehicle", str(EXAMPLE), "--out", "never.csv"])
    err = capsys.readouterr().err
    assert code == 130
    assert err == "suspopt simulate: interrupted (Ctrl-C); no file of this run was written.\n"


# ----------------------------------------------------------------------- examples
def test_example_files_pass_the_checks():
    """examples/design.toml and examples/mpc.toml are valid (checked, not run)."""
    import tomllib

    folder = EXAMPLE.parent
    spec = cli.design_spec(tomllib.loads((folder / "design.toml").read_text()), source="d")
    assert spec["over"] == {"ks": (10e3, 40e3), "cs": (300.0, 6000.0)}
    assert spec["pareto"] == {"objectives": ("body_acc_w", "susp_defl"), "n_points": 6}
    plan = mpc_config.check_mpc(tomllib.loads((folder / "mpc.toml").read_text()), "m")
    assert plan.dts["mpc"] == 0.005 and len(plan.dts) == 6


def test_a_symbolic_link_output_stays_a_link(tmp_path, capsys):
    """--out naming a link writes the file it points to (the link is kept)."""
    link = tmp_path / "link.csv"
    link.symlink_to(tmp_path / "real.csv")
    code, out, err = run(capsys, "road", "--length-m", "50", "--seed", "1", "--out", str(link))
    assert code == 0, err
    assert link.is_symlink() and (tmp_path / "real.csv").read_text().startswith("x,z\n")

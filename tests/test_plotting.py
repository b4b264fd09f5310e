"""suspopt.plotting: Axes labelled with units, no figure made when an Axes is given.

The data drawn is the library's own (freqresp, Trajectory, the invariant points' closed
form), and ``import suspopt`` leaves matplotlib out of ``sys.modules``.
"""

from __future__ import annotations

import math
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")  # defensive: conftest sets it too

import matplotlib.pyplot as plt
import numpy as np
import pytest

from suspopt import invariant_points, simulate
from suspopt.models import dampers, quarter_car
from suspopt.plotting import (
    plot_bode,
    plot_invariant_points,
    plot_trajectory,
    signal_unit,
    subplots,
)

MS, MU, KS, KT, CS = 250.0, 35.0, 16e3, 160e3, 1500.0


@pytest.fixture(scope="module")
def car():
    return quarter_car(ms=MS, mu=MU, ks=KS, kt=KT, damper=dampers.Linear(c=CS))


@pytest.fixture(scope="module")
def traj(car):
    t = np.arange(0.0, 2.0, 1e-3)
    return simulate(car, t, w={"zr": 0.01 * (t > 0.5)})


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _n_figures() -> int:
    return len(plt.get_fignums())


# ------------------------------------------------------------------------------ bode
@pytest.mark.parametrize(
    ("output", "ylabel"),
    [
        ("body_acc", "|body_acc / zr| [1/s²]"),
        ("susp_defl", "|susp_defl / zr| [m/m]"),
        ("tyre_force", "|tyre_force / zr| [N/m]"),
    ],
)
def test_plot_bode_labels_and_data(car, output, ylabel):
    ss = car.linearize()
    _, (ax,) = subplots()
    before = _n_figures()
    f = np.logspace(-1, 2, 50)
    got = plot_bode(ss, f, input="zr", output=output, ax=ax, label="nominal", color="k")
    assert got is ax
    assert _n_figures() == before  # drew on the given Axes, made no figure
    assert ax.get_xlabel() == "frequency [Hz]"
    assert ax.get_ylabel() == ylabel
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    (line,) = ax.get_lines()
    assert line.get_label() == "nominal"
    np.testing.assert_array_equal(line.get_xdata(), f)
    np.testing.assert_allclose(
        line.get_ydata(), np.abs(ss.freqresp(f, input="zr", output=output)), rtol=1e-12
    )


def test_plot_bode_makes_figure_without_ax(car):
    before = _n_figures()
    ax = plot_bode(car.linearize(), [1.0, 2.0], input="zr", output="body_acc")
    assert _n_figures() == before + 1
    assert ax.get_ylabel() == "|body_acc / zr| [1/s²]"


def test_plot_bode_unknown_unit_is_plain(car):
    ss = car.linearize()
    from suspopt.linear import StateSpace

    renamed = StateSpace(
        ss.A,
        ss.B,
        ss.C,
        ss.D,
        ss.state_names,
        ss.input_names,
        tuple(f"sig{i}" for i in range(len(ss.output_names))),
    )
    ax = plot_bode(renamed, [1.0, 2.0], input="zr", output="sig0")
    assert ax.get_ylabel() == "|sig0 / zr|"


def test_plot_bode_bad_input(car):
    ss = car.linearize()
    with pytest.raises(ValueError, match="f_hz"):
        plot_bode(ss, [0.0, 1.0], input="zr", output="body_acc")
    with pytest.raises(ValueError, match="unknown output 'z_b'"):
        plot_bode(ss, [1.0], input="zr", output="z_b")
    with pytest.raises(TypeError, match="single signal names"):
        plot_bode(ss, [1.0], input="zr", output=["body_acc", "susp_defl"])


# ------------------------------------------------------------------ invariant points
def test_plot_invariant_points_on_given_axes(car):
    pts = invariant_points(car)
    _, axes = subplots(2, 1)
    before = _n_figures()
    drawn = plot_invariant_points(pts, ax_by_output={"body_acc": axes[0], "susp_defl": axes[1]})
    assert _n_figures() == before
    assert drawn == {"body_acc": axes[0], "susp_defl": axes[1]}
    (hop,) = axes[0].get_lines()
    # closed form (Hedrick & Butsuen): f = sqrt(kt/mu)/2π, |body_acc/zr| = kt/ms
    assert hop.get_xdata()[0] == pytest.approx(math.sqrt(KT / MU) / (2 * math.pi), rel=1e-12)
    assert hop.get_ydata()[0] == pytest.approx(KT / MS, rel=1e-12)
    assert hop.get_marker() == "o"
    assert hop.get_label() == "invariant point"
    (rattle,) = axes[1].get_lines()
    assert rattle.get_ydata()[0] == pytest.approx((MS + MU) / MS, rel=1e-12)
    texts = [t.get_text() for t in axes[0].texts]
    assert any("wheel hop" in t and "10.76 Hz" in t for t in texts)


def test_plot_invariant_points_skips_missing_output(car):
    _, (ax,) = subplots()
    drawn = plot_invariant_points(
        invariant_points(car), ax_by_output={"body_acc": ax}, annotate=False, color="red"
    )
    assert list(drawn) == ["body_acc"]
    assert len(ax.get_lines()) == 1 and not ax.texts


def test_plot_invariant_points_new_figure(car):
    before = _n_figures()
    drawn = plot_invariant_points(invariant_points(car))
    assert _n_figures() == before + 1
    assert drawn["body_acc"].get_ylabel() == "|body_acc / zr| [1/s²]"
    assert drawn["susp_defl"].get_xlabel() == "frequency [Hz]"


def test_plot_invariant_points_rejects_other_objects():
    with pytest.raises(TypeError, match="InvariantPoint"):
        plot_invariant_points([(10.0, 640.0)], ax_by_output={})


# ----------------------------------------------------------------------- trajectory
def test_plot_trajectory_labels_and_data(traj):
    _, (ax,) = subplots()
    before = _n_figures()
    got = plot_trajectory(traj, ["body_pos", "wheel_pos", "body_acc"], ax=ax, label="cs=1500")
    assert got is ax
    assert _n_figures() == before
    assert ax.get_xlabel() == "time [s]"
    assert ax.get_ylabel() == "body_pos, wheel_pos [m]; body_acc [m/s²]"
    lines = ax.get_lines()
    assert [ln.get_label() for ln in lines] == [
        "body_pos [m] (cs=1500)",
        "wheel_pos [m] (cs=1500)",
        "body_acc [m/s²] (cs=1500)",
    ]
    np.testing.assert_array_equal(lines[0].get_xdata(), traj.t)
    np.testing.assert_array_equal(lines[2].get_ydata(), traj["body_acc"])


def test_plot_trajectory_single_name_new_figure(traj):
    before = _n_figures()
    ax = plot_trajectory(traj, "susp_defl", linestyle="--")
    assert _n_figures() == before + 1
    assert ax.get_ylabel() == "susp_defl [m]"
    assert ax.get_lines()[0].get_linestyle() == "--"


def test_plot_trajectory_bad_names(traj):
    with pytest.raises(ValueError, match="unknown signal 'z_b'.*available: body_acc"):
        plot_trajectory(traj, ["body_pos", "z_b"])
    with pytest.raises(ValueError, match="at least one"):
        plot_trajectory(traj, [])


# ---------------------------------------------------------------------------- misc
def test_signal_unit():
    assert signal_unit("body_acc") == "m/s²"
    assert signal_unit("susp_defl[FL]") == "m"
    assert signal_unit("tyre_force[RR]") == "N"
    assert signal_unit("nonsense") is None


def test_subplots_does_not_touch_pyplot():
    before = _n_figures()
    fig, axes = subplots(2, 1, sharex=True)
    assert axes.shape == (2,)
    assert _n_figures() == before
    with pytest.raises(ValueError, match="nrows"):
        subplots(0, 1)


def test_import_suspopt_does_not_import_matplotlib():
    code = (
        "import sys, suspopt, suspopt.cli; "
        "print('matplotlib' in sys.modules, 'suspopt.plotting' in sys.modules)"
    )
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert res.stdout.split() == ["False", "False"]

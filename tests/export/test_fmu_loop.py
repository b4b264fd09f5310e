"""The closed-loop FMU (vehicle plus exported controller): FMPy finds no problem, and
driven by hand with the road it follows suspopt's own closed loop (``evaluate`` with the
recording step equal to the controller's sample time) state for state and command for
command."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from suspopt import export
from suspopt.control import ADD, ClippedLQR, Hybrid, Skyhook, evaluate
from suspopt.models import full_car, presets, quarter_car
from suspopt.models.semiactive import SemiActive
from suspopt.mpc import MPCConfig, SemiActiveMPC
from suspopt.road import iso8608, two_tracks

from .fmi import Slave

fmpy = pytest.importorskip("fmpy")
validation = pytest.importorskip("fmpy.validation")
fmi1 = pytest.importorskip("fmpy.fmi1")
pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler")

SA = SemiActive(c_min=300.0, c_max=4000.0)
CARS = {
    "quarter": quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=SA),
    "quarter_lag": quarter_car(
        ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=SemiActive(300.0, 4000.0, tau=0.008)
    ),
    "full": full_car(**presets.MIDSIZE_CAR, dampers=SA),
}
DT = 1e-3
STEPS = 2000
SUBSTEPS = 2


def reference(car: str, ctrl):
    """suspopt's closed loop of ``ctrl`` on an ISO 8608 road at 20 m/s, one record a sample."""
    model = CARS[car]
    profile = (two_tracks if car == "full" else iso8608)("C", 120.0, 0.05, seed=21)
    ev = evaluate(
        model,
        ctrl,
        road=profile,
        speed_mps=20.0,
        duration_s=STEPS * DT,
        record_dt=DT,
        substeps=SUBSTEPS,
    )
    return ev.runs[0].trajectory


def fmu_run(path, model, traj):
    """The FMU from the reference's initial state, the road set at each sample with its
    slope to the next: the states after each step and the commands it applied."""
    s = Slave(path)
    try:
        s.start(x0=dict(zip(model.state_names, traj.x[:, 0], strict=True)))
        w_names = list(model.disturbance_names)
        w_vr = [s.vr[n] for n in w_names]
        commanded = [n for n in model.input_names if s.causality[n] == "output"]
        X = np.empty((model.nx, STEPS))
        U = np.empty((len(commanded), STEPS))
        for k in range(STEPS):
            s.set(dict(zip(w_names, traj.w[:, k], strict=True)))
            slope = (traj.w[:, k + 1] - traj.w[:, k]) / DT
            s.slave.setRealInputDerivatives(w_vr, [1] * len(w_vr), list(slope))
            s.slave.doStep(k * DT, DT)
            X[:, k] = s.get(model.state_names)
            U[:, k] = s.get(commanded)
        return X, U, commanded, s.log
    finally:
        s.close()


CASES = [("quarter", Hybrid()), ("quarter", Skyhook(mode="on_off")), ("quarter_lag", ADD())]
CASES += [("full", ClippedLQR()), ("full", Hybrid(alpha=0.5))]


@pytest.mark.parametrize(("car", "ctrl"), CASES, ids=[f"{c}-{k.label}" for c, k in CASES])
def test_the_closed_loop_fmu_follows_suspopts_closed_loop(car, ctrl, tmp_path):
    """2000 samples: every state after each step to 1e-8 of its peak, every command to
    1e-8 relative (the same arithmetic in another order: CasADi's C against its VM)."""
    model = CARS[car]
    path = export.fmu(
        export.ClosedLoop(model, ctrl), tmp_path / "loop.fmu", dt=DT, substeps=SUBSTEPS
    )
    assert validation.validate_fmu(str(path)) == []
    traj = reference(car, ctrl)
    X, U, commanded, log = fmu_run(path, model, traj)
    peak = np.maximum(np.max(np.abs(traj.x), axis=1), 1e-300)
    err_x = np.max(np.abs(X - traj.x[:, 1 : STEPS + 1]), axis=1) / peak
    assert err_x.max() < 1e-8, dict(zip(model.state_names, err_x, strict=True))
    # the loop's commands are projected onto [c_min, c_max]; suspopt's loop leaves the
    # clipping to the damper (the states above agree either way)
    ref_u = np.clip([traj.u[model.input_names.index(n), :STEPS] for n in commanded], 300, 4000)
    err_u = np.abs(U - ref_u) / np.maximum(np.abs(ref_u), 1.0)
    assert err_u.max() < 1e-8
    assert np.ptp(U) > 100.0  # the dampers are commanded across their band
    assert not [m for st, m in log if st > 1]  # no error logged


def test_the_loop_is_co_simulation_with_the_commands_as_outputs(tmp_path):
    path = export.fmu(export.ClosedLoop(CARS["quarter"], Hybrid()), tmp_path / "l.fmu", dt=DT)
    md = fmpy.read_model_description(str(path))
    assert md.modelExchange is None and md.coSimulation is not None
    u = next(v for v in md.modelVariables if v.name == "u")
    assert (u.causality, u.unit) == ("output", "N s/m")
    assert "Hybrid(alpha=0.7)" in md.description
    s = Slave(path)
    try:
        s.start()
        with pytest.raises(fmi1.FMICallException):
            s.set({"u": 1000.0})
        assert any("is set by the controller in the loop" in m for _, m in s.log)
    finally:
        s.close()


def test_a_loop_the_fmu_cannot_hold_is_refused(tmp_path):
    car = CARS["quarter"]
    with pytest.raises(ValueError, match=r"dt = 0\.002 s must be the controller's sample time"):
        export.fmu(export.ClosedLoop(car, Hybrid()), tmp_path / "a.fmu", dt=2e-3)
    mpc = SemiActiveMPC(car, config=MPCConfig(dt=0.005, horizon=10, preview=True))
    with pytest.raises(ValueError, match="reads a road preview|no memoryless law"):
        export.fmu(export.ClosedLoop(car, mpc), tmp_path / "b.fmu", dt=0.005)
    with pytest.raises(ValueError, match="controller must be a suspopt controller"):
        export.ClosedLoop(car, "skyhook")
    assert list(tmp_path.iterdir()) == []

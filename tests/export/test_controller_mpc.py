"""The exported QP MPC (suspopt.export.mpc) commands what SemiActiveMPC commands.

The package is compiled with the system C compiler (every warning an error) and run
through ctypes in closed loop with suspopt's plant (``control.evaluate``) on ISO 8608
roads; at every step the Python policy (``backend="daqp"``, the condensed QP) is called
on the same measurements, state and preview, and its force is turned into each damper's
input by the plant's own command map (``Plant.commands``), projected onto the input's
range as the damper does. The reference is therefore the Python controller, computed
with CasADi's bundled daqp (another daqp version than the vendored sources), numpy and
CasADi's virtual machine, not the exported code.
"""

from __future__ import annotations

import ctypes
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from suspopt.control import Plant, evaluate
from suspopt.control.laws import Policy
from suspopt.export import controller
from suspopt.export.package import MANIFEST, build
from suspopt.models import full_car, quarter_car
from suspopt.models.presets import MIDSIZE_CAR
from suspopt.models.semiactive import SemiActive, SemiActiveCurves
from suspopt.mpc import MPCConfig, SemiActiveMPC
from suspopt.road import iso8608, two_tracks

SA = SemiActive(c_min=300.0, c_max=4000.0)
QUARTER = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=SA)
FULL = full_car(**MIDSIZE_CAR, dampers=SA)
_V = np.array([-2.0, -0.5, -0.1, 0.0, 0.1, 0.5, 2.0])
CURVES = SemiActiveCurves(
    soft=(_V, np.array([-500.0, -180.0, -50.0, 0.0, 60.0, 220.0, 600.0])),
    hard=(_V, np.array([-3000.0, -1500.0, -400.0, 0.0, 500.0, 2000.0, 4200.0])),
    command="level",
)
CURVE_CAR = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=CURVES)
LAGGED = quarter_car(
    ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=SemiActive(c_min=300.0, c_max=4000.0, tau=0.01)
)
PREFIX = "sq"
STEPS = 2000  # closed-loop steps of each equivalence run (10 s at 5 ms)
REL = 1e-7  # commands agree to this, relative to the input's range (the issue: 1e-6)


def _cc():
    return shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")


pytestmark = pytest.mark.skipif(_cc() is None, reason="no C compiler")


def package(ctrl, car, folder: Path, *flags: str) -> tuple[Path, Path]:
    """The package written by export.controller, and a shared library of it (more flags)."""
    out = controller(ctrl, car, folder, prefix=PREFIX)
    return out, build(out, folder.parent / f"{folder.name}.so", flags=flags)


class Exported:
    """The exported step through ctypes: ``step(meas, preview) -> (commands, status)``."""

    def __init__(self, folder: Path, lib: Path) -> None:
        self.meta = json.loads((folder / MANIFEST).read_text())
        self.lib = ctypes.CDLL(str(lib))
        vp = ctypes.c_void_p
        size = getattr(self.lib, f"{PREFIX}_memory_size")
        size.restype = ctypes.c_ulong
        self._step = getattr(self.lib, f"{PREFIX}_step")
        self._step.restype, self._step.argtypes = ctypes.c_int, [vp] * 4
        self._reset = getattr(self.lib, f"{PREFIX}_reset")
        self._reset.argtypes = [vp]
        self.mem = ctypes.create_string_buffer(int(size()))
        assert getattr(self.lib, f"{PREFIX}_init")(self.mem) == 0
        self.inputs = [s["name"] for s in self.meta["inputs"]]
        self.preview_rows = [s["name"] for s in self.meta["preview"]]
        self.preview_samples = int(self.meta["preview_samples"])
        self.out = np.zeros(len(self.meta["commands"]))

    def reset(self) -> None:
        self._reset(self.mem)

    def step(self, meas, preview):
        m = np.ascontiguousarray(meas, dtype=float)
        p = np.ascontiguousarray(preview, dtype=float)
        status = self._step(self.mem, m.ctypes.data, p.ctypes.data, self.out.ctypes.data)
        return self.out.copy(), status


class Lockstep(Policy):
    """The exported step in the loop, the Python policy beside it on the same signals.

    Returns the exported commands (the damper inputs, ``kind="input"``) and records, per
    step, the exported and the Python inputs, the exported status and the Python policy's
    fallback flag and plan age. With ``follow_failures`` the Python policy's compiled
    step reports a failure (daqp's iteration limit) wherever the exported one did, so
    both take their fallback on the same steps.
    """

    def __init__(self, exported: Exported, pol, plant: Plant, *, follow_failures=False):
        super().__init__("input", pol.dt)
        self.c, self.pol, self.plant = exported, pol, plant
        self.preview_steps = pol.preview_steps
        m, names = plant.model, list(plant.measurement_names)
        state = [n for n in exported.inputs if n.startswith("state:")]
        self.from_x = [m.state_names.index(n[6:]) for n in state]
        self.from_y = [names.index(n) for n in exported.inputs[len(state) :]]
        self.iw = [m.disturbance_names.index(n[5:]) for n in exported.preview_rows]
        self.n_cols = exported.preview_samples
        self.to_input = plant.commands
        self.iv = plant.velocity_index
        self.isoft = plant.index([c.soft for c in plant.channels])
        self.ihard = plant.index([c.hard for c in plant.channels])
        self.rows = []
        self._c_failed = False
        if follow_failures:
            assert pol._fast is not None
            run, set_plan = pol._fast

            def failing_run(x, w, y, have_plan):
                return -4 if self._c_failed else run(x, w, y, have_plan)

            pol._fast = (failing_run, set_plan)

    def reset(self) -> None:
        super().reset()
        self.pol.reset()
        self.c.reset()
        self.rows = []

    def __call__(self, t, y, x, w):
        meas = np.concatenate([x[self.from_x], y[self.from_y]])
        preview = w[self.iw, : self.n_cols].T.ravel()
        u_c, status = self.c.step(meas, preview)
        self._c_failed = status == 1
        F = self.pol(t, y, x, w)
        p = self.plant
        u_py = self.to_input("force", F, y[self.iv], y[self.isoft], y[self.ihard])
        u_py = np.clip(u_py, p.command_min, p.command_max)  # as the damper projects it
        self.last_fallback = status != 0
        self.rows.append((u_c, u_py, status, self.pol.last_fallback, self.pol.plan_age, y.copy()))
        return u_c


class _Run:
    label = "exported MPC"

    def __init__(self, pol):
        self.pol = pol

    def bind(self, plant):
        return self.pol


def closed_loop(car, road, cfg, folder, *, steps=STEPS, extra=(), follow_failures=False):
    """The exported step in closed loop on ``road`` at 20 m/s for ``steps`` samples."""
    plant = Plant(car)
    ctrl = SemiActiveMPC(car, config=cfg)
    exported = Exported(*package(ctrl, car, folder / "pkg", *extra))
    lock = Lockstep(exported, ctrl.bind(plant), plant, follow_failures=follow_failures)
    evaluate(car, _Run(lock), road=road, speed_mps=20.0, duration_s=steps * cfg.dt)
    return lock, plant


def check_rows(lock, plant, rel=REL):
    """Every exported command the Python one, admissible; the largest relative difference."""
    span = plant.command_max - plant.command_min
    scale = np.where(np.isfinite(span), span, 1.0)
    worst = 0.0
    for u_c, u_py, status, py_fallback, _, y in lock.rows:
        assert bool(status) == bool(py_fallback)
        assert np.all(u_c >= plant.command_min) and np.all(u_c <= plant.command_max)
        for k, ch in enumerate(plant.channels):
            if ch.lower is None:  # a force request: inside the measured band
                lo, hi = sorted((y[lock.isoft[k]], y[lock.ihard[k]]))
                assert lo <= u_c[k] <= hi
        d = np.abs(u_c - u_py) / np.maximum(scale, np.abs(u_py))
        worst = max(worst, float(d.max()))
    print(f"worst relative difference {worst:.3g}")
    assert worst <= rel, worst
    return worst


CASES = {
    "quarter car": (QUARTER, lambda: iso8608("C", 260.0, 0.05, seed=3), {}),
    "full car": (FULL, lambda: two_tracks("C", 260.0, 0.05, seed=3), {}),
    "quarter car, travel limit active": (
        QUARTER,
        lambda: iso8608("D", 260.0, 0.05, seed=5),
        {"travel_max": 0.004},
    ),
    # the other paths of the step: measured curves (their bands tabulated, a level
    # command), the valve lag predicted (the realised force read), no preview (a level
    # road ahead), the affine band (four rows per force, band slacks)
    "quarter car, measured curves": (CURVE_CAR, lambda: iso8608("C", 260.0, 0.05, seed=3), {}),
    "quarter car, valve lag predicted": (
        LAGGED,
        lambda: iso8608("C", 260.0, 0.05, seed=3),
        {},
    ),
    "quarter car, no preview": (
        QUARTER,
        lambda: iso8608("C", 260.0, 0.05, seed=3),
        {"preview": False},
    ),
    "quarter car, affine band": (
        QUARTER,
        lambda: iso8608("C", 260.0, 0.05, seed=3),
        {"band": "affine"},
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_exported_commands_are_the_python_controllers_in_closed_loop(case, tmp_path):
    car, road, kw = CASES[case]
    lock, plant = closed_loop(car, road(), MPCConfig(horizon=20, **kw), tmp_path)
    assert len(lock.rows) == STEPS
    assert not any(r[2] for r in lock.rows)  # no fallback: every step solved
    check_rows(lock, plant)


def test_the_fallback_is_the_python_controllers(tmp_path):
    """daqp held to 20 iterations per solve (where the travel limit binds, a solve needs
    more on most steps): the exported step fails on those; the Python policy is told it
    failed there too (its compiled step's flag), and both apply the previous plan's
    stages, then the passive force."""
    lock, plant = closed_loop(
        QUARTER,
        iso8608("D", 260.0, 0.05, seed=5),
        MPCConfig(horizon=20, travel_max=0.004),
        tmp_path,
        extra=(f"-D{PREFIX.upper()}_MPC_ITER_LIMIT=20",),
        follow_failures=True,
    )
    status = np.array([r[2] for r in lock.rows])
    age = np.array([r[4] for r in lock.rows])
    assert 0 < status.sum() < len(status)  # solved on some steps, failed on others
    assert np.any((status == 1) & (age < 20)) and np.any((status == 1) & (age >= 20))
    check_rows(lock, plant)

"""Golden regression of one MPC closed loop (the only golden file of the project's kind).

Why: the MPC's closed loop has no closed form; the oracle tests pin its QP
(test_qp.py) and its acceptance figures (test_acceptance.py), and this file pins the
whole loop so that a change of formulation, defaults or solver settings shows up.

Regenerate (and say why in the commit) with:

    .venv/bin/python -m tests.mpc.test_golden
"""

from pathlib import Path

import numpy as np

from suspopt.control import evaluate
from suspopt.models import quarter_car
from suspopt.models.semiactive import SemiActive
from suspopt.mpc import MPCConfig, SemiActiveMPC
from suspopt.road import iso8608

GOLDEN = Path(__file__).parent / "data" / "mpc_quarter_car.npz"


def closed_loop():
    """1 s of the default MPC (N = 20 at 5 ms, preview) on ISO class C, seed 5, 20 m/s."""
    car = quarter_car(
        ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=SemiActive(c_min=300.0, c_max=4000.0)
    )
    mpc = SemiActiveMPC(car, config=MPCConfig())
    run = evaluate(
        car, mpc, road=iso8608("C", 60.0, 0.05, seed=5), speed_mps=20.0, duration_s=1.0
    ).runs[0]
    return {
        "t": run.t_control,
        "force": run.realised[0, ::5][:-1],
        "body_acc": run.trajectory["body_acc"][::5][:-1],
    }


def test_mpc_closed_loop_matches_the_golden_record():
    ref = np.load(GOLDEN)
    now = closed_loop()
    np.testing.assert_allclose(now["t"], ref["t"])
    scale = np.abs(ref["force"]).max()
    np.testing.assert_allclose(now["force"], ref["force"], atol=1e-3 * scale)
    np.testing.assert_allclose(
        now["body_acc"], ref["body_acc"], atol=1e-3 * np.abs(ref["body_acc"]).max()
    )


if __name__ == "__main__":
    np.savez_compressed(GOLDEN, **closed_loop())
    print(f"wrote {GOLDEN}")

"""Acceptance of the semi-active MPC on the quarter car (issue 8), 60 s of ISO class C road.

Quarter car ms 250 kg, mu 35 kg, ks 16 kN/m, kt 160 kN/m, damper c in [300, 4000] N s/m,
ISO 8608 class C at 20 m/s for 60 s. The MPC (QP form, OSQP, N = 20 at 5 ms, road
preview, default weights) must give an RMS body acceleration at most 0.70 times that
of the passive damper c = 1500 N s/m with an RMS suspension travel at most 1.25 times the
passive's, and a lower closed-loop value of its own stage cost than the clipped
(continuous) skyhook; every realised force is admissible.
"""

import numpy as np
import pytest

from suspopt.control import Passive, Skyhook, evaluate
from suspopt.models import quarter_car
from suspopt.models.semiactive import SemiActive
from suspopt.mpc import MPCConfig, SemiActiveMPC
from suspopt.road import iso8608

SPEED, DURATION = 20.0, 60.0


@pytest.mark.slow
def test_mpc_acceptance_on_the_quarter_car():
    car = quarter_car(
        ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=SemiActive(c_min=300.0, c_max=4000.0)
    )
    road = iso8608("C", SPEED * DURATION + 60.0, 0.05, seed=1)
    mpc = SemiActiveMPC(car, config=MPCConfig(dt=0.005, horizon=20))
    ev = evaluate(
        car,
        {"passive": Passive(c=1500.0), "skyhook": Skyhook(), "mpc": mpc},
        road=road,
        speed_mps=SPEED,
        duration_s=DURATION,
        weights=mpc.config.weights,
    )
    row = {r["controller"]: r for r in ev.table}
    print(ev.format())
    p, s, m = row["passive"], row["skyhook"], row["mpc"]
    assert m["body_acc_rms"] <= 0.70 * p["body_acc_rms"]
    assert m["susp_defl_rms"] <= 1.25 * p["susp_defl_rms"]
    assert m["cost"] < s["cost"]
    assert m["fallbacks"] == 0
    for run in ev.runs:
        F, v = run.realised, run.velocity
        eps = 1e-9 * (1.0 + 4000.0 * v**2)
        assert np.all(F * v <= 1e-9)
        assert np.all((300.0 * v**2 - eps <= -F * v) & (-F * v <= 4000.0 * v**2 + eps))

"""Full car frequency response and random-road RMS: suspopt against python-control and scipy.

The full car (7DOF, rigid rear axle, 14 states), its four road-displacement inputs to all
its outputs at 1000 frequencies: ``StateSpace.freqresp`` (modal evaluation, vectorised over
frequency) against python-control's ``frequency_response`` and against a plain numpy loop of one
linear solve per frequency, in one process, medians of repeated runs.
Also the time of ``suspopt.linear.rms`` on class C at 20 m/s (PSD integral with the
wheelbase delay and the left/right coherence) and of the quarter car's covariance RMS.

Run: ``.venv/bin/python benchmarks/freqresp.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from suspopt.linear import rms, wheel_layout
from suspopt.models import dampers, full_car, presets, quarter_car

sys.path.insert(0, str(Path(__file__).parent))
from _common import timed  # noqa: E402

INPUTS = ["zr[FL]", "zr[FR]", "zr[RL]", "zr[RR]"]


def main() -> int:
    """Run the comparisons and print the ratios."""
    car = full_car(**presets.MIDSIZE_CAR, dampers=dampers.Linear(c=2500.0))
    ss = car.linearize()
    f = np.logspace(-1, 2, 1000)
    t_so, G = timed(lambda: ss.freqresp(f, input=INPUTS), 50)
    sub = ss.subsystem(inputs=INPUTS)
    print(
        f"full car: {ss.A.shape[0]} states, {len(INPUTS)} road inputs x "
        f"{len(ss.output_names)} outputs x {f.size} frequencies"
    )
    print(f"  suspopt StateSpace.freqresp        {t_so * 1e3:8.3f} ms")

    def numpy_loop():  # what a user writes: one linear solve per frequency
        eye = np.eye(sub.A.shape[0])
        out = np.empty((len(ss.output_names), len(INPUTS), f.size), complex)
        for k, fk in enumerate(f):
            out[:, :, k] = sub.C @ np.linalg.solve(2j * np.pi * fk * eye - sub.A, sub.B) + sub.D
        return out

    t_np, H_np = timed(numpy_loop, 10)
    err = np.max(np.abs(H_np - G)) / np.max(np.abs(G))
    print(
        f"  numpy solve per frequency          {t_np * 1e3:8.3f} ms  "
        f"({t_np / t_so:6.1f}x slower; max rel. difference {err:.1e})"
    )
    try:
        import control
    except ImportError:
        print("  python-control: not installed (pip install control) - skipped")
    else:
        sys_c = sub.to_control()
        t_ct, resp = timed(lambda: control.frequency_response(sys_c, 2 * np.pi * f), 10)
        H_ct = np.asarray(resp.magnitude) * np.exp(1j * np.asarray(resp.phase))
        err = np.max(np.abs(H_ct - G)) / np.max(np.abs(G))
        print(
            f"  python-control frequency_response  {t_ct * 1e3:8.3f} ms  "
            f"({t_ct / t_so:6.1f}x slower; max rel. difference {err:.1e})"
        )
    layout = wheel_layout(car)
    t_rms, _ = timed(lambda: rms(ss, "C", 20.0, layout=layout), 10)
    print(f"  full car RMS (PSD, delay and coherence, 400 frequencies) {t_rms * 1e3:8.2f} ms")
    qc = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    qss = qc.linearize()
    t_cov, _ = timed(
        lambda: rms(qss, "C", 20.0, method="covariance", weighting={"body_acc": "Wk"}), 50
    )
    print(f"  quarter car covariance RMS with Wk {t_cov * 1e3:8.3f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

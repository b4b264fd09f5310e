"""Full car on ISO 8608 roads: output PSDs, weighted RMS and comfort at 10-30 m/s.

Question
    How do ride comfort (ISO 2631-1 Wk-weighted heave, We-weighted pitch and roll),
    suspension travel and road holding of a mid-size car vary with the road class (A-D)
    and the speed (10-30 m/s), with the wheelbase delay and the left/right coherence of
    the road taken into account?
Model
    ``full_car`` (7DOF, rigid rear axle) with typical mid-size car values (body 1200 kg,
    wheelbase 2.7 m, track 1.5 m, ride near 1.5 Hz, wheel hop near 11 Hz), linearised about
    static equilibrium; roads of ISO 8608 classes A-D (geometric-mean Gd(n0), w = 2), two
    tracks 1.5 m apart with the isotropic coherence; RMS by integrating the output PSDs
    (eq. 2.36, multi-input form) over 0.01-10 cycle/m.
Writes
    ``out/studies/full_car_psd/``: ``psd.png`` (PSDs of heave, pitch and roll acceleration on
    class C at 20 m/s; weighted heave RMS against speed per class), ``rms.csv`` (class,
    speed, RMS of the main outputs, comfort words) and ``metadata.json``.

Run ``python studies/full_car_psd.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import suspopt as so
from suspopt.linear import comfort_reaction, output_psd, rms
from suspopt.models import dampers, full_car, presets

sys.path.insert(0, str(Path(__file__).parent))
from _common import save  # noqa: E402

CAR = dict(presets.MIDSIZE_CAR)
WEIGHTS = {"body_acc": "Wk", "pitch_acc": "We", "roll_acc": "We"}


def run(*, quick: bool = False) -> dict:
    """PSDs and the RMS table; numbers only."""
    car = full_car(
        **CAR,
        dampers={
            "FL": dampers.Linear(c=2500.0),
            "FR": dampers.Linear(c=2500.0),
            "RL": dampers.Linear(c=2200.0),
            "RR": dampers.Linear(c=2200.0),
        },
    )
    ss = car.linearize()
    f = np.geomspace(0.2, 100.0, 400 if quick else 1500)
    psd = output_psd(car, f, "C", 20.0, outputs=["body_acc", "pitch_acc", "roll_acc"])
    speeds = (10.0, 20.0, 30.0) if quick else (10.0, 15.0, 20.0, 25.0, 30.0)
    static = car.static_loads()
    rows = []
    for cls in "ABCD":
        for v in speeds:
            r = rms(
                ss,
                cls,
                v,
                weighting=WEIGHTS,
                layout=so.linear.wheel_layout(car),
                n_freq=1000 if quick else 4000,
            )
            rows.append(
                {
                    "class": cls,
                    "speed_mps": v,
                    "body_acc_w": r["body_acc_w"],
                    "pitch_acc_w": r["pitch_acc_w"],
                    "roll_acc_w": r["roll_acc_w"],
                    "susp_defl_FL_mm": 1e3 * r["susp_defl[FL]"],
                    "dlc_FL": r["tyre_force[FL]"] / static["tyre_force[FL]"],
                    "comfort": comfort_reaction(r["body_acc_w"]),
                }
            )
    return {"f": f, "psd": psd, "rows": rows, "speeds": speeds}


def main(argv=None) -> int:
    """Run, plot and save figure, data and metadata."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/studies/full_car_psd"))
    ap.add_argument("--quick", action="store_true", help="fewer speeds and frequencies")
    args = ap.parse_args(argv)
    res = run(quick=args.quick)
    args.out.mkdir(parents=True, exist_ok=True)

    from suspopt.plotting import subplots

    fig, axes = subplots(1, 2, figsize=(12, 4.5))
    ax = axes[0]
    for name, unit in (
        ("body_acc", "(m/s²)²/Hz"),
        ("pitch_acc", "(rad/s²)²/Hz"),
        ("roll_acc", "(rad/s²)²/Hz"),
    ):
        ax.loglog(res["f"], res["psd"][name], label=f"{name} [{unit}]")
    ax.set(xlabel="frequency [Hz]", ylabel="PSD", title="Class C at 20 m/s")
    ax.legend(fontsize=8)
    ax = axes[1]
    for cls in "ABCD":
        rows = [r for r in res["rows"] if r["class"] == cls]
        ax.plot(
            [r["speed_mps"] for r in rows],
            [r["body_acc_w"] for r in rows],
            "o-",
            label=f"class {cls}",
        )
    for lo, word in ((0.315, "a little unc."), (0.8, "uncomfortable"), (2.0, "extremely")):
        ax.axhline(lo, color="grey", lw=0.6, ls=":")
        ax.annotate(word, (res["speeds"][0], lo), fontsize=7, va="bottom")
    ax.set(
        xlabel="speed [m/s]",
        ylabel="RMS body_acc_w (Wk) [m/s²]",
        yscale="log",
        title="ISO 2631-1 comfort",
    )
    ax.legend(fontsize=8)
    for a in axes:
        a.grid(True, which="both", alpha=0.3)
    print(f"{'class':>5} {'V [m/s]':>7} {'a_w [m/s²]':>10}  comfort")
    for r in res["rows"]:
        print(f"{r['class']:>5} {r['speed_mps']:7.0f} {r['body_acc_w']:10.3f}  {r['comfort']}")
    meta = {
        "car": CAR,
        "weightings": WEIGHTS,
        "speeds_mps": list(res["speeds"]),
        "quick": args.quick,
    }
    save(args.out, figures={"psd.png": fig}, tables={"rms.csv": res["rows"]}, metadata=meta)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

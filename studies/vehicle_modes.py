"""Natural frequencies, damping ratios and mode shapes of the ride models.

Question
    Where do the body and wheel modes of a mid-size car and of a tractor-semitrailer lie,
    how well damped are they, and which co-ordinate dominates each mode?
Model
    ``quarter_car``, ``half_car`` (pitch), ``full_car`` (rigid and independent rear) for a
    mid-size passenger car (body 1200 kg, wheelbase 2.7 m, track 1.5 m, ride frequencies
    near 1.2-1.5 Hz and wheel hop near 11 Hz: typical textbook values, e.g. Gillespie,
    Fundamentals of Vehicle Dynamics, 1992, ch. 5), and ``half_truck`` for a
    tractor-semitrailer (typical values of the kind used by Tsampardoukas et al., 2007),
    each linearised about static equilibrium.
Writes
    ``out/studies/vehicle_modes/``: ``modes.png`` (natural frequency against damping
    ratio, every mode of every model, labelled by its dominant co-ordinate),
    ``modes.csv`` (model, f_hz, damping_ratio, dominant co-ordinate) and
    ``metadata.json`` (the parameters of every model, suspopt version).

Run ``python studies/vehicle_modes.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import suspopt as so
from suspopt.models import dampers, full_car, half_car, presets, quarter_car

sys.path.insert(0, str(Path(__file__).parent))
from _common import save  # noqa: E402

# the preset car without its rear-axle entries (each model below sets its own rear)
CAR = {k: v for k, v in presets.MIDSIZE_CAR.items() if k not in ("m2", "J_beta2", "E")}
C_FRONT, C_REAR = 2500.0, 2200.0


def models() -> dict[str, so.Model]:
    """The vehicles of the study."""
    lin = {
        "FL": dampers.Linear(c=C_FRONT),
        "FR": dampers.Linear(c=C_FRONT),
        "RL": dampers.Linear(c=C_REAR),
        "RR": dampers.Linear(c=C_REAR),
    }
    out = {
        "quarter car": quarter_car(
            ms=CAR["m"] * CAR["b"] / (2 * (CAR["a"] + CAR["b"])),
            mu=CAR["m1"],
            ks=CAR["k1"],
            kt=CAR["k01"],
            damper=dampers.Linear(c=C_FRONT),
        ),
        "half car (pitch)": half_car(
            m=CAR["m"],
            J=CAR["J_alpha"],
            m1=2 * CAR["m1"],
            m2=2 * CAR["m1"],
            a=CAR["a"],
            b=CAR["b"],
            k1=2 * CAR["k1"],
            k2=2 * CAR["k2"],
            k01=2 * CAR["k01"],
            k02=2 * CAR["k02"],
            damper_front=dampers.Linear(c=2 * C_FRONT),
            damper_rear=dampers.Linear(c=2 * C_REAR),
        ),
        "full car (rigid rear)": full_car(**CAR, m2=80.0, J_beta2=60.0, E=1.5, dampers=lin),
        "full car (independent)": full_car(
            **CAR, m2=40.0, dampers=lin, rear="independent", k_arb1=1.5e4
        ),
    }
    try:
        from suspopt.models import half_truck
    except ImportError:  # the truck model is not part of this installation
        return out
    out["half truck"] = half_truck(
        **presets.TRACTOR_SEMITRAILER,
        dampers={
            "front": dampers.Linear(c=1.0e4),
            "rear": dampers.Linear(c=2.0e4),
            "trailer": dampers.Linear(c=2.0e4),
        },
    )
    return out


def run(*, quick: bool = False) -> dict:
    """Modes of every model; numbers only (``quick`` changes nothing: it is fast)."""
    vehicles = models()
    rows = []
    for name, model in vehicles.items():
        for mode in model.linearize().modes():
            rows.append(
                {
                    "model": name,
                    "f_hz": mode.f_hz,
                    "damping_ratio": mode.damping_ratio,
                    "dominant": mode.dominant,
                }
            )
    return {"rows": rows, "params": {k: dict(m.params) for k, m in vehicles.items()}}


def main(argv=None) -> int:
    """Run, print the table, plot and save figure, data and metadata."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/studies/vehicle_modes"))
    ap.add_argument("--quick", action="store_true", help="accepted for uniformity; no effect")
    args = ap.parse_args(argv)
    res = run(quick=args.quick)
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"{'model':<24} {'f_n [Hz]':>9} {'zeta':>6}  dominant")
    for r in res["rows"]:
        print(f"{r['model']:<24} {r['f_hz']:9.3f} {r['damping_ratio']:6.3f}  {r['dominant']}")

    from suspopt.plotting import subplots

    fig, (ax,) = subplots(1, 1, figsize=(9, 5.5))
    names = list(res["params"])
    for i, name in enumerate(names):
        pts = [r for r in res["rows"] if r["model"] == name]
        ax.scatter(
            [r["f_hz"] for r in pts],
            [r["damping_ratio"] for r in pts],
            marker="osD^v"[i % 5],
            label=name,
            s=40,
        )
        for r in pts:
            ax.annotate(
                r["dominant"],
                (r["f_hz"], r["damping_ratio"]),
                fontsize=7,
                xytext=(3, 3),
                textcoords="offset points",
            )
    ax.set_xscale("log")
    ax.set_xlabel("undamped natural frequency [Hz]")
    ax.set_ylabel("damping ratio [-]")
    ax.set_title("Ride-model modes, linearised about static equilibrium")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    save(
        args.out,
        figures={"modes.png": fig},
        tables={"modes.csv": res["rows"]},
        metadata={"params": res["params"], "quick": args.quick},
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

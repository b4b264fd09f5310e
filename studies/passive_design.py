"""Passive suspension design: comfort vs road holding fronts and the optimal damping ratio.

Question
    How do ride comfort (ISO 2631-1 Wk-weighted body acceleration) and road holding (the
    dynamic load coefficient, RMS tyre load over static load) trade off for a passive
    suspension on ISO 8608 roads of classes B, C and D at 20 m/s, for a quarter car and for
    a full car's per-axle dampers? And how does the comfort-optimal damping ratio change
    with the road class when the suspension travel is limited?
Model
    ``quarter_car`` with ms = 250 kg, mu = 35 kg, ks = 16 kN/m, kt = 160 kN/m (the
    project's acceptance corner); ``full_car`` with the mid-size car of
    ``studies/full_car_psd.py`` (body 1200 kg, wheelbase 2.7 m). Exact-gradient IPOPT
    (``suspopt.design``): covariance objective for the quarter car, PSD integral with
    wheelbase delay and two-track coherence for the full car. Damping ratio of the
    quarter car ζ = cs / (2 sqrt(ks ms)).
Writes
    ``out/studies/passive_design/``: ``pareto.png`` (quarter-car fronts over (ks, cs) on
    B-D, the full-car front over (c1, c2) on C, the optimal ζ against the road class),
    ``pareto.csv`` (every front point), ``damping.csv`` (class, travel limit, optimal
    ks, cs, ζ, objective, multiplier) and ``metadata.json``.

The classic result it shows: along every front the damping grows from the comfort end to
the road-holding end, and with a fixed RMS travel limit the comfort-optimal damping
ratio rises on rougher roads (the travel constraint becomes active).

Run ``python studies/passive_design.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

import suspopt as so
from suspopt import design
from suspopt.models import dampers, full_car, presets, quarter_car

QCAR = dict(presets.QUARTER_CAR)
FCAR = dict(presets.MIDSIZE_CAR)
SPEED = 20.0  # m/s
CLASSES = ("B", "C", "D")
QBOX = {"ks": (10e3, 40e3), "cs": (300.0, 6000.0)}
FBOX = {"c1": (500.0, 8000.0), "c2": (500.0, 8000.0)}
TRAVEL_RMS_M = 0.015  # RMS travel limit, a third of a ±45 mm usable stroke (3 sigma)


def run(*, quick: bool = False) -> dict:
    """Fronts and damping optima; numbers only."""
    qc = quarter_car(**QCAR, damper=dampers.Linear(c=1500.0))
    cfg = design.DesignConfig(n_starts=1 if quick else 3)
    fronts = {}
    for cls in CLASSES:
        fronts[("quarter_car", cls)] = design.pareto(
            qc,
            QBOX,
            ("body_acc_w", "tyre_force/static"),
            road=(cls, SPEED),
            n_points=4 if quick else 12,
            config=cfg,
        )
    fc = full_car(
        **FCAR,
        dampers={
            "FL": dampers.Linear(c=2500.0),
            "FR": dampers.Linear(c=2500.0),
            "RL": dampers.Linear(c=2200.0),
            "RR": dampers.Linear(c=2200.0),
        },
    )
    fcfg = design.DesignConfig(n_starts=1, n_freq=120 if quick else 400)
    fronts[("full_car", "C")] = design.pareto(
        fc,
        FBOX,
        ("body_acc_w", "tyre_force[RL]/static"),
        road=("C", SPEED),
        n_points=3 if quick else 8,
        config=fcfg,
    )
    damping = []
    for cls in CLASSES:
        res = design.optimize(
            qc, QBOX, "body_acc_w", {"susp_defl": TRAVEL_RMS_M}, road=(cls, SPEED), config=cfg
        )
        ks, cs = res.params["ks"], res.params["cs"]
        con = res.constraints[0]
        damping.append(
            {
                "class": cls,
                "travel_limit_m": TRAVEL_RMS_M,
                "ks": ks,
                "cs": cs,
                "zeta": cs / (2 * math.sqrt(ks * QCAR["ms"])),
                "body_acc_w": res.objective,
                "susp_defl": con.value,
                "multiplier": con.multiplier,
                "iterations": res.iterations,
                "solve_time_s": res.solve_time_s,
            }
        )
    return {"fronts": fronts, "damping": damping}


def main(argv=None) -> int:
    """Run, plot and save figure, data and metadata."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/studies/passive_design"))
    ap.add_argument("--quick", action="store_true", help="fewer front points, one start")
    args = ap.parse_args(argv)
    res = run(quick=args.quick)
    args.out.mkdir(parents=True, exist_ok=True)

    from suspopt.plotting import plot_pareto, subplots

    fig, axes = subplots(1, 3, figsize=(15, 4.5))
    for (vehicle, cls), front in res["fronts"].items():
        ax = axes[0] if vehicle == "quarter_car" else axes[1]
        plot_pareto(front, ax=ax, annotate=next(iter(front.params)), label=f"class {cls}")
    axes[0].set_title(f"Quarter car over (ks, cs) at {SPEED:g} m/s (labels: ks [N/m])")
    axes[1].set_title("Full car over (c1, c2), class C (labels: c1 [N s/m])")
    rows = res["damping"]
    axes[2].plot([r["class"] for r in rows], [r["zeta"] for r in rows], "o-")
    axes[2].set(
        xlabel="ISO 8608 class",
        ylabel="comfort-optimal damping ratio ζ [-]",
        title=f"RMS susp_defl <= {TRAVEL_RMS_M * 1e3:g} mm",
    )
    axes[2].grid(True, alpha=0.3)
    for ax in axes[:2]:
        ax.legend(fontsize=8)
    fig.savefig(args.out / "pareto.png", dpi=110)
    with open(args.out / "pareto.csv", "w", newline="") as fh:
        fields = ["vehicle", "class", "point", "f1", "f2", "slope", "params", "iterations", "warm"]
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        for (vehicle, cls), front in res["fronts"].items():
            for i in range(len(front)):
                w.writerow(
                    {
                        "vehicle": vehicle,
                        "class": cls,
                        "point": i,
                        "f1": front.values[i, 0],
                        "f2": front.values[i, 1],
                        "slope": front.slope[i],
                        "params": ";".join(f"{k}={v[i]:.6g}" for k, v in front.params.items()),
                        "iterations": int(front.iterations[i]),
                        "warm": bool(front.warm[i]),
                    }
                )
    with open(args.out / "damping.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    meta = {
        "suspopt_version": so.__version__,
        "quarter_car": QCAR,
        "full_car": FCAR,
        "speed_mps": SPEED,
        "classes": list(CLASSES),
        "boxes": {"quarter_car": QBOX, "full_car": FBOX},
        "travel_rms_limit_m": TRAVEL_RMS_M,
        "objectives": {k[0]: list(v.objectives) for k, v in res["fronts"].items()},
        "quick": args.quick,
    }
    (args.out / "metadata.json").write_text(json.dumps(meta, indent=2))
    for name in ("pareto.png", "pareto.csv", "damping.csv", "metadata.json"):
        print(f"wrote {args.out / name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

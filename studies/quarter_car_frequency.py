"""Quarter car in frequency: transmissibility, invariant points, comfort vs road holding.

Question
    How does the damping coefficient shape the quarter car's transfer functions around the
    Hedrick-Butsuen invariant points (§2.5.1), and how does it trade ride comfort
    (ISO 2631-1 Wk-weighted body acceleration) against road holding (dynamic tyre load)
    and suspension working space on a random road?
Model
    ``quarter_car`` with ms = 250 kg, mu = 35 kg, ks = 16 kN/m, kt = 160 kN/m (a mid-size
    car corner, the project's acceptance set), linear dampers from 250 to 8000 N s/m; ISO
    8608 class C road (geometric-mean Gd(n0) = 256e-6 m³, w = 2) at 20 m/s; exact RMS by
    covariance (white road velocity).
Writes
    ``out/studies/quarter_car_frequency/``: ``frequency.png`` (|body_acc/zr|, |susp_defl/zr|
    for five dampings with the invariant points; RMS against damping), ``tradeoff.csv``
    (cs, RMS body_acc, body_acc_w, susp_defl, tyre load / static) and ``metadata.json``.

The classic result it shows: the damping that minimises weighted body acceleration is
lower than the one that minimises the dynamic tyre load.

Run ``python studies/quarter_car_frequency.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from suspopt.linear import invariant_points, rms
from suspopt.models import dampers, quarter_car

sys.path.insert(0, str(Path(__file__).parent))
from _common import save  # noqa: E402

CAR = {"ms": 250.0, "mu": 35.0, "ks": 16e3, "kt": 160e3}
ROAD = ("C", 20.0)


def run(*, quick: bool = False) -> dict:
    """Transfer functions, invariant points and the RMS sweep; numbers only."""
    car = quarter_car(**CAR, damper=dampers.Linear(c=1500.0))
    f = np.logspace(-1, 2, 300 if quick else 800)
    family = [375.0, 750.0, 1500.0, 3000.0, 6000.0]
    tf = {c: car.linearize(params={"cs": c}) for c in family}
    points = invariant_points(car, n=3 if quick else 7)
    grid = np.geomspace(250.0, 8000.0, 12 if quick else 60)
    static = car.static_loads()["tyre_force"]
    rows = []
    for c in grid:
        r = rms(car, *ROAD, params={"cs": float(c)}, weighting={"body_acc": "Wk"})
        rows.append(
            {
                "cs": float(c),
                "body_acc": r["body_acc"],
                "body_acc_w": r["body_acc_w"],
                "susp_defl": r["susp_defl"],
                "tyre_load_ratio": r["tyre_force"] / static,
            }
        )
    best = {k: min(rows, key=lambda row: row[k])["cs"] for k in ("body_acc_w", "tyre_load_ratio")}
    return {"f": f, "tf": tf, "points": points, "rows": rows, "best": best}


def main(argv=None) -> int:
    """Run, plot and save figure, data and metadata."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/studies/quarter_car_frequency"))
    ap.add_argument("--quick", action="store_true", help="coarser grids")
    args = ap.parse_args(argv)
    res = run(quick=args.quick)
    args.out.mkdir(parents=True, exist_ok=True)

    from matplotlib.ticker import NullFormatter

    from suspopt.plotting import plot_bode, plot_invariant_points, subplots

    fig, axes = subplots(2, 2, figsize=(12, 8))
    for c, ss in res["tf"].items():
        for ax, out in zip(axes[:2], ("body_acc", "susp_defl"), strict=True):
            plot_bode(ss, res["f"], input="zr", output=out, ax=ax, label=f"cs = {c:g} N s/m")
    plot_invariant_points(res["points"], ax_by_output={"body_acc": axes[0], "susp_defl": axes[1]})
    for ax in axes[:2]:
        ax.legend(fontsize=7)
    cs = [r["cs"] for r in res["rows"]]
    ax = axes[2]
    ax.semilogx(cs, [r["body_acc_w"] for r in res["rows"]], label="body_acc_w (Wk) [m/s²]")
    ax.semilogx(cs, [r["tyre_load_ratio"] for r in res["rows"]], label="RMS tyre load / static [-]")
    for k, style in (("body_acc_w", "C0:"), ("tyre_load_ratio", "C1:")):
        ax.axvline(res["best"][k], color=style[:2], ls=":")
    ax.set(xlabel="cs [N s/m]", title=f"Class {ROAD[0]} road at {ROAD[1]:g} m/s")
    ax.legend(fontsize=8)
    ax = axes[3]
    ax.semilogx(cs, [1e3 * r["susp_defl"] for r in res["rows"]])
    ax.set(xlabel="cs [N s/m]", ylabel="RMS susp_defl [mm]", title="Working space")
    for a in axes:
        a.grid(True, which="both", alpha=0.3)
    for a in axes[2:]:
        a.xaxis.set_minor_formatter(NullFormatter())
    print(
        f"comfort-optimal cs = {res['best']['body_acc_w']:.0f} N s/m, "
        f"road-holding-optimal cs = {res['best']['tyre_load_ratio']:.0f} N s/m"
    )
    meta = {
        "car": CAR,
        "road": {"class": ROAD[0], "speed_mps": ROAD[1]},
        "best_cs": res["best"],
        "quick": args.quick,
        "invariant_points": [p.__dict__ for p in res["points"]],
    }
    save(
        args.out,
        figures={"frequency.png": fig},
        tables={"tradeoff.csv": res["rows"]},
        metadata=meta,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

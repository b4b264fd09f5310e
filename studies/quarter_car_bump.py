"""Quarter car over a bump: damping level and bump/rebound asymmetry.

Question
    When a passenger-car corner crosses a short bump, how do the damping level and the
    asymmetry of the damper (rebound stiffer than bump, as real dampers are) trade peak
    body acceleration against suspension travel and dynamic tyre load?
Model
    ``quarter_car`` (eq. 2.7) with ms = 250 kg, mu = 35 kg, ks = 16 kN/m, kt = 160 kN/m,
    the parameter set of the project's acceptance cases (a mid-size car corner); dampers
    ``Linear(c)`` and ``Asymmetric(c_bump, c_rebound)`` with c_rebound = 3 c_bump and the
    same mean coefficient (c_bump + c_rebound) / 2 = c.
Input
    A half-cosine bump 30 mm high and 1.5 m long crossed at 10 m/s (time signal made here;
    the road module will provide such events), sampled at 5 kHz, 2 s simulated.
Writes
    ``out/studies/quarter_car_bump/``: ``bump.png`` (peak metrics against c for both
    damper families, and body-acceleration histories), ``bump.csv`` (one row per damper),
    ``metadata.json`` (parameters, grid, suspopt version).

Run ``python studies/quarter_car_bump.py [--quick] [--out DIR]``. With strong rebound
damping the asymmetric damper packs down: it cannot extend between the bump's rise and
fall, so its peak compression grows again at the top of the damping range.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import suspopt as so
from suspopt.models import dampers, quarter_car

sys.path.insert(0, str(Path(__file__).parent))
from _common import save  # noqa: E402

CAR = {"ms": 250.0, "mu": 35.0, "ks": 16e3, "kt": 160e3}
G = 9.81  # m/s², standard gravity for the static tyre load
BUMP = {"height_m": 0.03, "length_m": 1.5, "speed_mps": 10.0, "start_s": 0.2}
ASYMMETRY = 3.0  # c_rebound / c_bump, typical of passenger-car dampers


def bump_input(t: np.ndarray) -> np.ndarray:
    """Road height under the tyre [m]: a half-cosine bump (1 - cos) / 2."""
    dur = BUMP["length_m"] / BUMP["speed_mps"]
    tau = (t - BUMP["start_s"]) / dur
    inside = (tau >= 0) & (tau <= 1)
    return np.where(inside, BUMP["height_m"] * 0.5 * (1 - np.cos(2 * np.pi * tau)), 0.0)


def metrics(traj: so.Trajectory) -> dict[str, float]:
    """Peak figures of one run (SI units; tyre load relative to the static load)."""
    static = (CAR["ms"] + CAR["mu"]) * G
    return {
        "peak_body_acc": float(np.max(np.abs(traj["body_acc"]))),
        "max_compression": float(-np.min(traj["susp_defl"])),
        "max_extension": float(np.max(traj["susp_defl"])),
        "min_tyre_load_ratio": float(1.0 + np.min(traj["tyre_force"]) / static),
        "peak_tyre_load_ratio": float(1.0 + np.max(traj["tyre_force"]) / static),
        "wheel_would_lift": bool(np.min(traj["tyre_force"]) < -static),
    }


def run(*, quick: bool = False) -> dict:
    """Simulate every damper of the grid; numbers only."""
    c_grid = np.geomspace(300.0, 6000.0, 4 if quick else 12)
    t = np.arange(0.0, 2.0, 2e-4)
    zr = bump_input(t)
    rows, histories = [], {}
    for family in ("linear", "asymmetric"):
        for c in c_grid:
            if family == "linear":
                damper = dampers.Linear(c=float(c))
            else:
                cb = 2 * c / (1 + ASYMMETRY)
                damper = dampers.Asymmetric(c_bump=float(cb), c_rebound=float(ASYMMETRY * cb))
            traj = so.simulate(quarter_car(**CAR, damper=damper), t, w={"zr": zr})
            rows.append({"family": family, "c_mean": float(c), **metrics(traj)})
            histories[(family, float(c))] = traj["body_acc"]
    return {"t": t, "zr": zr, "c_grid": c_grid, "rows": rows, "histories": histories}


def main(argv=None) -> int:
    """Run, plot and save figure, data and metadata."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/studies/quarter_car_bump"))
    ap.add_argument("--quick", action="store_true", help="a coarse damping grid")
    args = ap.parse_args(argv)
    res = run(quick=args.quick)
    args.out.mkdir(parents=True, exist_ok=True)

    from matplotlib.ticker import NullFormatter

    from suspopt.plotting import subplots

    fig, axes = subplots(2, 2, figsize=(10, 7))
    keys = [
        ("peak_body_acc", "peak |body_acc| [m/s²]"),
        ("max_compression", "max compression of susp_defl [m]"),
        ("min_tyre_load_ratio", "min tyre load / static load [-]"),
    ]
    for ax, (key, label) in zip(axes[:3], keys, strict=True):
        for family, style in (("linear", "o-"), ("asymmetric", "s--")):
            rows = [r for r in res["rows"] if r["family"] == family]
            ax.semilogx([r["c_mean"] for r in rows], [r[key] for r in rows], style, label=family)
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("mean damping coefficient c [N s/m]")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    ax = axes[3]
    c_show = res["c_grid"][len(res["c_grid"]) // 2]
    for family in ("linear", "asymmetric"):
        ax.plot(res["t"], res["histories"][(family, float(c_show))], label=f"{family}")
    ax.set_xlim(BUMP["start_s"] - 0.05, BUMP["start_s"] + 1.0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"body_acc [m/s²] at c = {c_show:.0f} N s/m")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.suptitle("Quarter car over a 30 mm, 1.5 m bump at 10 m/s")
    meta = {
        "car": CAR,
        "bump": BUMP,
        "asymmetry_rebound_over_bump": ASYMMETRY,
        "c_grid": res["c_grid"].tolist(),
        "dt_s": 2e-4,
        "quick": args.quick,
    }
    save(args.out, figures={"bump.png": fig}, tables={"bump.csv": res["rows"]}, metadata=meta)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

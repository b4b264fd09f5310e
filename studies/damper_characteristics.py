"""Damping and work characteristics of the ideal dampers (seed Fig. 2.1-2.2) and an asymmetric one.

Question
    What do the force-velocity (damping) and force-displacement (work) characteristics
    of a linear viscous damper, a Coulomb friction damper and a bilinear asymmetric
    damper look like under harmonic motion, and how much energy does each dissipate per
    cycle, against the closed forms pi c omega X² (viscous), 4 F0 X (Coulomb) and
    pi omega X² (c_bump + c_rebound) / 2 (bilinear)?
Model
    ``dampers.Linear(c=1500)``, ``dampers.Coulomb(F0=300, v_eps=1e-4)`` (a sharp
    smooth sign: 76 % of F0 at 0.1 mm/s) and ``dampers.Asymmetric(c_bump=1000,
    c_rebound=2500)`` under q = X sin(2π f t), X = 25 mm, at f = 1.5 Hz (the body
    resonance of a passenger car) and, for the viscous damper, also 0.75 and 3 Hz
    (its characteristic does not depend on f; its work loop does). Values are typical
    of a passenger-car corner (the quarter-car bump study uses the same dampers).
    Simulated with :func:`suspopt.hysteresis.loop`; E = ∮F dq (eq. 2.4) and
    L(E) = E / T (eq. 2.5).
Writes
    ``out/studies/damper_characteristics/``: ``characteristics.png`` (damping and work
    diagrams, Fig. 2.1-2.2 and the asymmetric damper), ``characteristics.csv`` (one row
    per loop: damper, f, E computed and closed form, loss function), ``metadata.json``
    (parameters, closed forms, suspopt version).

Run ``python studies/damper_characteristics.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from suspopt.hysteresis import loop
from suspopt.models import dampers

sys.path.insert(0, str(Path(__file__).parent))
from _common import save  # noqa: E402

X_M = 0.025  # m, stroke amplitude
F_HZ = 1.5  # Hz, body resonance of a passenger car
C = 1500.0  # N s/m, as in the quarter-car studies
F0 = 300.0  # N, friction level
CB, CR = 1000.0, 2500.0  # N s/m, bump and rebound (rebound 2.5 times stiffer)


def cases() -> list[tuple[str, object, float, float]]:
    """(label, damper, f [Hz], closed-form energy per cycle [J])."""
    out = []
    for f in (0.75, F_HZ, 3.0):
        w = 2 * math.pi * f
        out.append(
            (f"linear viscous c = {C:g} N s/m", dampers.Linear(c=C), f, math.pi * C * w * X_M**2)
        )
    w = 2 * math.pi * F_HZ
    out.append((f"Coulomb F0 = {F0:g} N", dampers.Coulomb(F0=F0, v_eps=1e-4), F_HZ, 4 * F0 * X_M))
    out.append(
        (
            f"asymmetric c_bump = {CB:g}, c_rebound = {CR:g} N s/m",
            dampers.Asymmetric(c_bump=CB, c_rebound=CR),
            F_HZ,
            math.pi * w * X_M**2 * (CB + CR) / 2,
        )
    )
    return out


def run(*, quick: bool = False) -> dict:
    """Every loop with its energy, closed form and loss function; numbers only."""
    rows, loops = [], []
    for label, damper, f, closed in cases():
        lp = loop(damper, q0=X_M, f_hz=f, cycles=2, samples_per_cycle=2000 if quick else 20000)
        rows.append(
            {
                "damper": label,
                "f_hz": f,
                "energy_J": lp.energy,
                "energy_closed_form_J": closed,
                "relative_error": lp.energy / closed - 1.0,
                "loss_W": lp.loss,
                "loss_closed_form_W": closed * f,
            }
        )
        loops.append((label, f, lp))
    return {"rows": rows, "loops": loops}


def main(argv=None) -> int:
    """Run, plot and save figure, data and metadata."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/studies/damper_characteristics"))
    ap.add_argument("--quick", action="store_true", help="fewer samples per cycle")
    args = ap.parse_args(argv)
    res = run(quick=args.quick)
    for r in res["rows"]:
        print(
            f"{r['damper']:<48} f = {r['f_hz']:<4g} Hz  E = {r['energy_J']:8.4f} J "
            f"(closed form {r['energy_closed_form_J']:8.4f} J, {r['relative_error']:+.1e}); "
            f"L(E) = {r['loss_W']:.3f} W"
        )

    from suspopt.plotting import plot_loop, subplots

    fig, axes = subplots(2, 3, figsize=(14, 7.5))
    titles = ["Fig. 2.1 linear viscous", "Fig. 2.2 Coulomb friction", "asymmetric (bilinear)"]
    kinds = ("linear", "Coulomb", "asymmetric")
    for col, (kind, title) in enumerate(zip(kinds, titles, strict=True)):
        for label, f, lp in res["loops"]:
            if not label.startswith(kind):
                continue
            tag = f"f = {f:g} Hz, E = {lp.energy:.2f} J"
            plot_loop(lp, kind="damping", ax=axes[col], label=tag if col == 0 else None)
            plot_loop(lp, kind="work", ax=axes[3 + col], label=tag)
        axes[col].set_title(f"{title}: damping characteristic", fontsize=10)
        axes[3 + col].set_title(f"{title}: work characteristic", fontsize=10)
        axes[3 + col].legend(fontsize=8)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Damper characteristics under q = {X_M * 1e3:g} mm sin(2π f t)")
    meta = {
        "amplitude_m": X_M,
        "f_hz": F_HZ,
        "dampers": {
            "Linear": {"c": C},
            "Coulomb": {"F0": F0, "v_eps": 1e-4},
            "Asymmetric": {"c_bump": CB, "c_rebound": CR},
        },
        "closed_forms": {
            "linear": "pi c omega X^2",
            "Coulomb": "4 F0 X",
            "asymmetric": "pi omega X^2 (c_bump + c_rebound) / 2",
        },
        "max_relative_error": max(abs(r["relative_error"]) for r in res["rows"]),
        "quick": args.quick,
    }
    save(
        args.out,
        figures={"characteristics.png": fig},
        tables={"characteristics.csv": res["rows"]},
        metadata=meta,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

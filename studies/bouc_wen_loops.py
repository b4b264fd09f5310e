"""Bouc-Wen hysteresis loops and how gamma, nu, A and n shape them (seed Fig. 2.8-2.14).

Question
    Does the Bouc-Wen component reproduce the seed's linear, softening and hardening
    loops (Fig. 2.8-2.10), and do its sensitivity sweeps (Fig. 2.11-2.14) confirm the
    seed's claims: the dissipated energy grows with A; it grows with gamma up to a gamma0
    between 2 and 3 (nu = 0.1, n = 1, A = 1) and then slightly decreases; nu = 0 gives a
    linear, nu < 0 a hardening and nu > 0 a softening loop; n matters between 1 and 2
    and little above 2?
Model
    ``dampers.BoucWen`` (eq. 2.6b, alpha = 1, c0 = k0 = 0) under q = q0 sin(2π f t),
    f = 1 Hz, through :func:`suspopt.hysteresis.loop` (the last of 6 cycles from rest);
    energy per cycle E = ∮F dq (eq. 2.4). Parameters as printed in the seed's captions;
    A = 1 makes z and q commensurate (normalised units: q in m, F = z in N).
Amplitude
    The seed does not give q0. For n = 1 eq. 2.6b is invariant under q -> s q, z -> s z
    with gamma, nu -> gamma / s, nu / s, so every loop depends on gamma q0, nu q0 only,
    and the claims depend on q0: gamma0 q0 is about 1.6, so "gamma0 between 2 and 3"
    fixes q0 between 0.53 and 0.8 (we take 0.65 for Fig. 2.12); the n claim needs loops
    that reach the bound (A/(gamma + nu))^(1/n) = 1, i.e. q0 of about 1.5 or more (we
    take 2 for Fig. 2.14). Both sweeps are also run at q0 = 1, the amplitude of the other
    figures, and the study reports what holds there too.
Shape measure
    "Linear, hardening, softening" is read from each loop as the mean of the loading and
    unloading tangent stiffnesses at the loop's tip divided by the tangent stiffness at
    the loading branch's zero-force crossing (= A): 1 linear (the two branches bend
    symmetrically about a straight backbone), < 1 softening, > 1 hardening. The slopes
    are one-sided difference quotients over 1 % and 2 % of the stroke, extrapolated to
    zero (Richardson).
Writes
    ``out/studies/bouc_wen_loops/``: ``loops.png`` (the three seed loops, the four sweeps
    and energy against each swept parameter), ``loops.csv`` (one row per curve: figure,
    parameters, q0, energy [J], shape ratio), ``metadata.json`` (claims and whether they
    hold, gamma0, settings, suspopt version).

Run ``python studies/bouc_wen_loops.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from suspopt.hysteresis import HysteresisLoop, loop
from suspopt.models import dampers

sys.path.insert(0, str(Path(__file__).parent))
from _common import save  # noqa: E402

F_HZ = 1.0  # Hz, the seed's f (§2.3)
CYCLES = 6  # cycles from rest; the last is the loop shown
SEED_LOOPS = {  # Fig. 2.8-2.10 captions
    "Fig. 2.8 linear": {"gamma": 0.9, "nu": 0.0, "A": 1.0, "n": 1.0},
    "Fig. 2.9 softening": {"gamma": 0.75, "nu": 0.25, "A": 1.0, "n": 1.0},
    "Fig. 2.10 hardening": {"gamma": 0.5, "nu": -1.5, "A": 1.0, "n": 1.0},
}
Q0 = {"2.8-2.10": 1.0, "2.11": 1.0, "2.12": 0.65, "2.13": 1.0, "2.14": 2.0}
SWEEPS = {  # figure: (swept parameter, fixed parameters from its caption)
    "2.11": ("A", {"gamma": 0.9, "nu": 0.1, "n": 1.0}),
    "2.12": ("gamma", {"nu": 0.1, "n": 1.0, "A": 1.0}),
    "2.13": ("nu", {"gamma": 0.9, "n": 1.0, "A": 1.0}),
    "2.14": ("n", {"gamma": 0.9, "nu": 0.1, "A": 1.0}),
}


def grids(quick: bool) -> dict[str, np.ndarray]:
    """Values of each swept parameter."""
    if quick:
        return {
            "A": np.array([0.5, 1.0, 2.0]),
            "gamma": np.array([0.0, 0.5, 1.5, 2.5, 3.5, 6.0]),
            "nu": np.array([-1.0, 0.0, 0.5]),
            "n": np.array([1.0, 1.5, 2.0, 3.0, 5.0]),
        }
    return {
        "A": np.array([0.25, 0.5, 1.0, 1.5, 2.0, 3.0]),
        "gamma": np.round(np.arange(0.0, 6.01, 0.25), 2),
        "nu": np.array([-1.5, -1.0, -0.5, 0.0, 0.25, 0.5, 0.8]),
        "n": np.array([1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0]),
    }


def shape_ratio(lp: HysteresisLoop) -> float:
    """Mean tangent stiffness at the tip over the stiffness at F = 0 (module docstring)."""
    q, F = lp.q, lp.F
    tip = int(np.argmax(q))
    load = slice(None, tip + 1)  # the cycle starts at q = 0 rising: loading up to the tip
    qs = np.roll(q, -tip)  # from the tip on: unloading
    Fs = np.roll(F, -tip)
    half = int(np.argmin(qs))
    span = float(np.ptp(q))

    def slope(qq, FF, d):
        """One-sided secant from the end point of the branch over a stroke d."""
        target = qq[-1] - d if qq[-1] > qq[0] else qq[-1] + d
        order = np.argsort(qq)
        Fd = np.interp(target, qq[order], FF[order])
        return (FF[-1] - Fd) / (qq[-1] - target)

    def richardson(qq, FF):
        s1, s2 = slope(qq, FF, 0.01 * span), slope(qq, FF, 0.02 * span)
        return 2 * s1 - s2

    s_load = richardson(q[load], F[load])
    s_unload = richardson(qs[: half + 1][::-1], Fs[: half + 1][::-1])
    # stiffness at the zero-force crossing of the loading branch (the lower half rising)
    lq, lF = np.concatenate([qs[half:], qs[:1]]), np.concatenate([Fs[half:], Fs[:1]])
    k = int(np.argmax(lF >= 0.0))
    s_zero = (lF[k + 1] - lF[k - 1]) / (lq[k + 1] - lq[k - 1])
    return float(0.5 * (s_load + s_unload) / s_zero)


def one_loop(params: dict[str, float], q0: float, quick: bool) -> HysteresisLoop:
    """The steady-state loop of one parameter set."""
    return loop(
        dampers.BoucWen(**params),
        q0=q0,
        f_hz=F_HZ,
        cycles=CYCLES,
        samples_per_cycle=400 if quick else 2000,
    )


def run(*, quick: bool = False) -> dict:
    """Every loop, its energy and shape ratio, and the seed's claims; numbers only."""
    rows, loops = [], {}
    for name, p in SEED_LOOPS.items():
        lp = one_loop(p, Q0["2.8-2.10"], quick)
        loops[("2.8-2.10", name)] = lp
        rows.append(
            {
                "figure": "2.8-2.10",
                "curve": name,
                **p,
                "q0": Q0["2.8-2.10"],
                "energy_J": lp.energy,
                "shape_ratio": shape_ratio(lp),
            }
        )
    g = grids(quick)
    extra = {"2.12": 1.0, "2.14": 1.0}  # the sweeps whose claims depend on q0, also at 1
    for fig, (swept, fixed) in SWEEPS.items():
        for q0 in (Q0[fig], *([extra[fig]] if fig in extra else [])):
            for value in g[swept]:
                p = {**fixed, swept: float(value)}
                lp = one_loop(p, q0, quick)
                if q0 == Q0[fig]:
                    loops[(fig, float(value))] = lp
                rows.append(
                    {
                        "figure": fig,
                        "curve": f"{swept} = {value:g}",
                        **p,
                        "q0": q0,
                        "energy_J": lp.energy,
                        "shape_ratio": shape_ratio(lp),
                    }
                )
    claims = check_claims(rows)
    return {"rows": rows, "loops": loops, "claims": claims, "grids": g}


def _energies(rows, fig, q0, swept):
    sel = [r for r in rows if r["figure"] == fig and r["q0"] == q0]
    sel.sort(key=lambda r: r[swept])
    return np.array([r[swept] for r in sel]), np.array([r["energy_J"] for r in sel])


def check_claims(rows) -> dict:
    """The seed's claims of §2.3.1, each with the numbers it rests on."""
    out = {}
    a, e = _energies(rows, "2.11", Q0["2.11"], "A")
    out["energy grows with A (Fig. 2.11)"] = {
        "holds": bool(np.all(np.diff(e) > 0)),
        "A": a.tolist(),
        "energy_J": e.tolist(),
    }
    for q0 in (Q0["2.12"], 1.0):
        gam, e = _energies(rows, "2.12", q0, "gamma")
        i = int(np.argmax(e))
        out[f"gamma0 between 2 and 3, then a slight decrease (Fig. 2.12, q0 = {q0:g})"] = {
            "holds": bool(
                2.0 <= gam[i] <= 3.0
                and np.all(np.diff(e[: i + 1]) > 0)
                and np.all(np.diff(e[i:]) <= 0)
                and e[-1] > 0.5 * e[i]
            ),
            "gamma0": float(gam[i]),
            "energy_at_gamma0_J": float(e[i]),
            "energy_at_largest_gamma_J": float(e[-1]),
        }
    nus = sorted({r["nu"] for r in rows if r["figure"] == "2.13"})
    ratio = {
        nu: next(r["shape_ratio"] for r in rows if r["figure"] == "2.13" and r["nu"] == nu)
        for nu in nus
    }
    out["nu = 0 linear, nu < 0 hardening, nu > 0 softening (Fig. 2.13)"] = {
        "holds": bool(
            all(
                (abs(s - 1) < 0.02) if nu == 0 else ((s > 1.02) if nu < 0 else (s < 0.98))
                for nu, s in ratio.items()
            )
        ),
        "shape_ratio_by_nu": {f"{nu:g}": s for nu, s in ratio.items()},
    }
    for q0 in (Q0["2.14"], 1.0):
        n, e = _energies(rows, "2.14", q0, "n")
        low = (n >= 1) & (n <= 2)
        high = n >= 2
        change_low = float(np.ptp(e[low]) / np.max(e))
        change_high = float(np.ptp(e[high]) / np.max(e))
        out[f"n matters between 1 and 2, little above 2 (Fig. 2.14, q0 = {q0:g})"] = {
            "holds": bool(change_low > 3 * change_high and change_high < 0.05),
            "relative_energy_change_n_1_to_2": change_low,
            "relative_energy_change_n_above_2": change_high,
        }
    return out


def main(argv=None) -> int:
    """Run, plot and save figure, data and metadata."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/studies/bouc_wen_loops"))
    ap.add_argument("--quick", action="store_true", help="coarse sweeps")
    args = ap.parse_args(argv)
    res = run(quick=args.quick)
    for r in res["rows"]:
        print(
            f"Fig. {r['figure']:<9} {r['curve']:<22} q0 = {r['q0']:<5g} "
            f"E = {r['energy_J']:.4f} J  shape ratio {r['shape_ratio']:.3f}"
        )
    for claim, info in res["claims"].items():
        print(f"{'holds' if info['holds'] else 'FAILS'}: {claim}")

    from suspopt.plotting import plot_loop, subplots

    fig, axes = subplots(2, 3, figsize=(15, 8.5))
    for (figname, key), lp in res["loops"].items():
        if figname == "2.8-2.10":
            plot_loop(lp, ax=axes[0], label=f"{key}, E = {lp.energy:.3f} J")
    axes[0].set_title(f"Fig. 2.8-2.10 (q0 = {Q0['2.8-2.10']:g} m, f = 1 Hz)", fontsize=9)
    for ax, (figname, (swept, fixed)) in zip(axes[1:5], SWEEPS.items(), strict=True):
        curves = [(value, lp) for (fn, value), lp in res["loops"].items() if fn == figname]
        step = max(1, -(-len(curves) // 7))  # at most 7 loops drawn; all are in the CSV
        for value, lp in curves[::step]:
            plot_loop(lp, ax=ax, label=f"{swept} = {value:g}, E = {lp.energy:.3f} J", lw=1.0)
        text = ", ".join(f"{k} = {v:g}" for k, v in fixed.items())
        ax.set_title(f"Fig. {figname}: {swept} swept ({text}; q0 = {Q0[figname]:g} m)", fontsize=9)
    for ax in axes[:5]:
        ax.legend(fontsize=6.5, loc="upper left")
    ax = axes[5]
    for figname, (swept, _) in SWEEPS.items():
        x, e = _energies(res["rows"], figname, Q0[figname], swept)
        ax.plot(x, e / e.max(), "o-", ms=3, label=f"Fig. {figname}: {swept}")
    ax.set_xlabel("swept parameter value")
    ax.set_ylabel("energy per cycle / its maximum [-]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle("Bouc–Wen loops (eq. 2.6b) and energy per cycle (eq. 2.4)")
    meta = {
        "f_hz": F_HZ,
        "cycles": CYCLES,
        "q0_m": Q0,
        "seed_loops": SEED_LOOPS,
        "sweeps": {
            k: {"swept": s, "fixed": f, "values": res["grids"][s].tolist()}
            for k, (s, f) in SWEEPS.items()
        },
        "claims": res["claims"],
        "quick": args.quick,
    }
    save(args.out, figures={"loops.png": fig}, tables={"loops.csv": res["rows"]}, metadata=meta)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Road profiles: pseudo-random, ISO 8608 random, two correlated tracks, discrete events.

Question
    What do the toolkit's road inputs look like, and do the random ones carry the spectra
    they are meant to? Reproduces the seed's Fig. 2.20 (a pseudo-random profile of 20 sines
    with random phases approximating a smooth highway).
Model
    No vehicle: ``suspopt.road`` only. The pseudo-random profile uses Wong's smooth-highway
    PSD S(Ω) = 4.8e-7 Ω^-2.1 (Wong, Theory of Ground Vehicles, after the SAE data) over
    0.05-2 cycle/m; the random roads are ISO 8608 classes C and D (geometric-mean Gd(n0),
    w = 2), 2 km at 5 cm (``--quick``: 500 m); two tracks 1.5 m apart with the isotropic
    coherence; a 0.5 m x 50 mm half-sine bump and a 0.4 m x 30 mm pothole crossed at 10 and
    20 m/s.
Writes
    ``out/studies/road_profiles/``: ``roads.png`` (six panels), ``psd.csv`` (Welch PSDs of
    the class C and D profiles with the class lines), ``octave_errors.csv`` (dB error per
    octave band 0.02-2 cycle/m) and ``metadata.json`` (settings, seeds, suspopt version).

Run ``python studies/road_profiles.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import scipy.signal

from suspopt import road

sys.path.insert(0, str(Path(__file__).parent))
from _common import save  # noqa: E402

SEED = 2026
TRACK_M = 1.5


def octave_errors(profile: road.RoadProfile, road_class: str) -> list[dict]:
    """Welch PSD against the class line, per octave band of 0.02-2 cycle/m [dB]."""
    n, G = road.psd(profile)
    rows = []
    lo = 0.02
    while lo < 2.0 - 1e-9:
        hi = min(2 * lo, 2.0)
        s = (n >= lo) & (n < hi)
        err = 10 * np.log10(G[s].mean() / road.iso8608_psd(n[s], road_class).mean())
        rows.append({"class": road_class, "band_lo": lo, "band_hi": hi, "error_db": float(err)})
        lo = hi
    return rows


def run(*, quick: bool = False) -> dict:
    """Generate every road of the study; numbers only."""
    length = 500.0 if quick else 2000.0
    pseudo = road.multi_harmonic(200.0, 0.05, form="ratio", n_waves=20, seed=SEED)
    iso = {c: road.iso8608(c, length, 0.05, seed=SEED + i) for i, c in enumerate("CD")}
    tracks = road.two_tracks("C", length, 0.05, track_m=TRACK_M, seed=SEED)
    f, coh = scipy.signal.coherence(tracks.track(0), tracks.track(1), fs=20.0, nperseg=1024)
    events = road.flat(40.0, 0.005).with_event(10.0, road.bump(0.5, 0.05))
    events = events.with_event(25.0, road.pothole(0.4, 0.03))
    at_speed = {}
    for v in (10.0, 20.0):
        t = np.arange(0.0, 40.0 / v, 1e-4)
        at_speed[v] = (t, events.at_speed(v, t, start_m=0.0)["zr"])
    return {
        "pseudo": pseudo,
        "iso": iso,
        "psd": {c: road.psd(p) for c, p in iso.items()},
        "octaves": [r for c, p in iso.items() for r in octave_errors(p, c)],
        "tracks": tracks,
        "coherence": (f, coh),
        "events": at_speed,
        "length_m": length,
    }


def main(argv=None) -> int:
    """Run, plot and save figure, data and metadata."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/studies/road_profiles"))
    ap.add_argument("--quick", action="store_true", help="500 m random roads instead of 2 km")
    args = ap.parse_args(argv)
    res = run(quick=args.quick)
    args.out.mkdir(parents=True, exist_ok=True)

    from suspopt.plotting import subplots

    fig, axes = subplots(3, 2, figsize=(12, 11))
    ax = axes[0]
    p = res["pseudo"]
    ax.plot(p.x, 1e3 * p.z, lw=0.8)
    ax.set(
        xlabel="distance [m]",
        ylabel="elevation [mm]",
        title="Pseudo-random profile, 20 sines (cf. seed Fig. 2.20)",
    )
    ax = axes[1]
    for c, prof in res["iso"].items():
        sel = prof.x <= 200.0
        ax.plot(prof.x[sel], 1e3 * prof.z[sel], lw=0.6, label=f"class {c}")
    ax.set(xlabel="distance [m]", ylabel="elevation [mm]", title="ISO 8608 random profiles")
    ax.legend()
    ax = axes[2]
    for c, (n, G) in res["psd"].items():
        s = n > 0
        ax.loglog(n[s], G[s], lw=0.7, label=f"Welch, class {c}")
        ax.loglog(n[s], road.iso8608_psd(n[s], c), "k--", lw=1.0)
    ax.set(
        xlabel="spatial frequency [cycle/m]",
        ylabel="Gd [m³]",
        title="PSD against the class lines (dashed)",
        xlim=(0.01, 10),
    )
    ax.legend()
    ax = axes[3]
    tr = res["tracks"]
    sel = tr.x <= 100.0
    ax.plot(tr.x[sel], 1e3 * tr.track(0)[sel], lw=0.7, label="left")
    ax.plot(tr.x[sel], 1e3 * tr.track(1)[sel], lw=0.7, label="right")
    ax.set(
        xlabel="distance [m]",
        ylabel="elevation [mm]",
        title=f"Two class C tracks {TRACK_M:g} m apart",
    )
    ax.legend()
    ax = axes[4]
    f, coh = res["coherence"]
    ax.semilogx(f[1:], coh[1:], lw=0.8, label="estimated")
    ax.semilogx(f[1:], road.isotropic_coherence(f[1:], TRACK_M), "k--", label="isotropic model")
    ax.set(
        xlabel="spatial frequency [cycle/m]",
        ylabel="coherence [-]",
        title="Left/right coherence",
        ylim=(0, 1.05),
    )
    ax.legend()
    ax = axes[5]
    for v, (t, zr) in res["events"].items():
        ax.plot(t, 1e3 * zr, label=f"{v:g} m/s")
    ax.set(xlabel="time [s]", ylabel="zr [mm]", title="Bump and pothole at speed")
    ax.legend()
    for a in axes:
        a.grid(True, which="both", alpha=0.3)
    n = res["psd"]["C"][0]
    s = n > 0
    psd_rows = [
        {"n_cycle_per_m": a, "G_C_m3": b, "class_C_m3": c, "G_D_m3": d, "class_D_m3": e}
        for a, b, c, d, e in zip(
            n[s],
            res["psd"]["C"][1][s],
            road.iso8608_psd(n[s], "C"),
            res["psd"]["D"][1][s],
            road.iso8608_psd(n[s], "D"),
            strict=True,
        )
    ]
    meta = {
        "seed": SEED,
        "length_m": res["length_m"],
        "dx_m": 0.05,
        "track_m": TRACK_M,
        "worst_octave_error_db": max(abs(r["error_db"]) for r in res["octaves"]),
        "quick": args.quick,
    }
    save(
        args.out,
        figures={"roads.png": fig},
        tables={"psd.csv": psd_rows, "octave_errors.csv": res["octaves"]},
        metadata=meta,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

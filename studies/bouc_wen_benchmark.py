"""The Bouc-Wen system-identification benchmark: reproduce its test data, then identify it.

Question
    (a) Does suspopt's model of the benchmark system, ``single_dof(excitation="force")``
    with a ``BoucWen`` element, simulated with the true parameters, reproduce the
    benchmark's noiseless test outputs (targets: e_RMS < 1e-6 m on the multisine,
    < 1e-5 m on the sine sweep)? (b) Identified as a grey box from estimation data made
    as the benchmark prescribes, how does it compare with the published black-box
    models (PNLSS 1.87e-5 m, dynoNet 4.52e-5 m on the multisine test)?
Model
    m·y'' + c·y' + k·y + z = u, z' = A y' - gamma |y'| z - nu y' |z| (eq. 2.6b with
    n = 1): ``single_dof(m=2, k=5e4, damper=BoucWen(gamma=800, nu=-1100, A=5e4, n=1,
    c0=10), excitation="force")``, the benchmark's mL, kL, cL, alpha, beta·gamma,
    beta·delta (README of ``../shared/data/bouc-wen-benchmark``; Noël and Schoukens,
    2016).
Method
    Inputs given at 750 Hz are upsampled by 20 (15 kHz, the benchmark's own rate):
    band-limited, exactly for the periodic multisine (FFT), by a Kaiser-windowed
    polyphase filter for the sweep; RK4 then integrates with the force linear between
    the 15 kHz samples, and the output is read at the 750 Hz instants. Estimation data
    (never the test files): random-phase multisines 5-150 Hz, 50 N RMS, 8192 samples at
    750 Hz, steady state, band-limited Gaussian output noise of 8e-6 m RMS. The
    identification starts from the best linear approximation (BLA, a frequency-domain
    fit of 1/(k - m ω² + j c ω)), i.e. with the hysteresis switched off (gamma = nu = 0,
    the spring split evenly between k and A), and refines all seven physical
    parameters by Gauss-Newton with exact gradients (``identify_model``). Its e_RMS is
    taken on the benchmark's test signals.
Writes
    ``out/studies/bouc_wen_benchmark/``: ``benchmark.png`` (test outputs and errors,
    e_RMS against the published results), ``benchmark.csv`` (e_RMS by model and test
    signal), ``metadata.json`` (true and identified parameters with standard errors,
    e_RMS, published values, settings, suspopt version).

Without the test data (the folder above or ``$SUSPOPT_BOUC_WEN_DATA``) part (a) is
skipped with the reason printed and in the metadata, and the identified model is
validated on a multisine and a sweep this study generates with the true system instead.
Run ``python studies/bouc_wen_benchmark.py [--quick] [--out DIR]`` (``--quick``: one
estimation realization, a coarser refinement grid).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
import scipy.io
import scipy.signal

import suspopt as so
from suspopt.hysteresis import identify_model
from suspopt.models import dampers, single_dof

sys.path.insert(0, str(Path(__file__).parent))
from _common import save  # noqa: E402

FS = 750.0  # Hz, the benchmark's sample rate
N_PERIOD = 8192  # samples per multisine period
UP = 20  # upsampling factor of the benchmark's integration (15 kHz)
TRUE = {"m": 2.0, "k": 5e4, "c0": 10.0, "gamma": 800.0, "nu": -1100.0, "A": 5e4, "n": 1.0}
PUBLISHED = {"PNLSS": 1.87e-5, "dynoNet": 4.52e-5, "best NFIR": 1.63e-4}  # README, multisine
NOISE_RMS = 8e-6  # m, output noise of the estimation data
RUN_IN_S = 1.0  # s of the periodic input simulated before the fitted period (transient)
SEED = 2016


def data_dir() -> Path:
    """Where the benchmark's test files are looked for."""
    env = os.environ.get("SUSPOPT_BOUC_WEN_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[1].parent / "shared" / "data" / "bouc-wen-benchmark"


def load_test_data() -> tuple[dict[str, np.ndarray] | None, str]:
    """The four test signals, or None and the reason they are missing."""
    folder = data_dir()
    names = ("uval_multisine", "yval_multisine", "uval_sinesweep", "yval_sinesweep")
    missing = [n for n in names if not (folder / f"{n}.mat").is_file()]
    if missing:
        return None, (
            f"benchmark test data not found in {folder} (missing "
            f"{', '.join(n + '.mat' for n in missing)}); set SUSPOPT_BOUC_WEN_DATA to its folder"
        )
    return {n: scipy.io.loadmat(folder / f"{n}.mat")[n].ravel().astype(float) for n in names}, ""


def benchmark_model(p: dict[str, float]) -> so.Model:
    """The benchmark system with parameters ``p`` (keys of TRUE)."""
    bw = dampers.BoucWen(gamma=p["gamma"], nu=p["nu"], A=p["A"], n=p["n"], c0=p["c0"])
    return single_dof(m=p["m"], k=p["k"], damper=bw, excitation="force")


# ------------------------------------------------------------------ signals
def multisine(rng: np.random.Generator) -> np.ndarray:
    """One period of a random-phase multisine, 5-150 Hz, 50 N RMS, 8192 samples."""
    f = np.fft.rfftfreq(N_PERIOD, 1 / FS)
    spec = np.zeros(f.size, complex)
    band = (f >= 5.0) & (f <= 150.0)
    spec[band] = np.exp(2j * np.pi * rng.random(int(band.sum())))
    u = np.fft.irfft(spec, N_PERIOD)
    return u * 50.0 / np.std(u)


def sweep(duration_s: float) -> np.ndarray:
    """A 40 N sine sweep 20 -> 50 Hz at 10 Hz/min from rest, at 750 Hz (test-like)."""
    t = np.arange(int(duration_s * FS)) / FS
    rate = 10.0 / 60.0  # Hz/s
    return 40.0 * np.sin(2 * np.pi * (20.0 * t + 0.5 * rate * t**2))


def band_noise(rng: np.random.Generator, n: int) -> np.ndarray:
    """Gaussian noise band-limited to 5-150 Hz, NOISE_RMS m RMS."""
    f = np.fft.rfftfreq(n, 1 / FS)
    spec = np.fft.rfft(rng.standard_normal(n))
    spec[(f < 5.0) | (f > 150.0)] = 0.0
    e = np.fft.irfft(spec, n)
    return e * NOISE_RMS / np.std(e)


def periodic_record(u: np.ndarray, up: int, run_in_s: float = RUN_IN_S) -> dict:
    """Fine grid for one steady-state period: the period's tail as run-in, then the period.

    Returns ``t`` [s] (0 at the period's start), the force on it and the indices of the
    750 Hz instants of the period.
    """
    fine = scipy.signal.resample(u, u.size * up)  # exact band-limited interpolation
    n_in = int(round(run_in_s * FS)) * up
    w = np.concatenate([fine[-n_in:], fine, fine[:1]])
    t = (np.arange(w.size) - n_in) / (FS * up)
    return {"t": t, "force": w, "index": n_in + np.arange(u.size) * up}


def transient_record(u: np.ndarray, up: int) -> dict:
    """Fine grid for a record from rest (the sweep): band-limited polyphase upsampling."""
    fine = scipy.signal.resample_poly(u, up, 1, window=("kaiser", 10.0))[: (u.size - 1) * up + 1]
    t = np.arange(fine.size) / (FS * up)
    return {"t": t, "force": fine, "index": np.arange(u.size) * up}


def response(model: so.Model, rec: dict) -> np.ndarray:
    """``body_pos`` at the record's 750 Hz instants [m] (RK4, force linear in between)."""
    traj = so.simulate(model, rec["t"], w={"force": rec["force"]}, method="rk4")
    return traj["body_pos"][rec["index"]]


def e_rms(y: np.ndarray, ref: np.ndarray) -> float:
    """The benchmark's figure of merit, sqrt(mean((y - ref)²)) [m]."""
    return float(np.sqrt(np.mean((y - ref) ** 2)))


# ------------------------------------------------------------ identification
def bla(us: list[np.ndarray], ys: list[np.ndarray]) -> dict[str, float]:
    """Best linear approximation: m, K, c of 1/(K - m ω² + j c ω) fitted to Y/U."""
    f = np.fft.rfftfreq(N_PERIOD, 1 / FS)
    band = (f >= 5.0) & (f <= 150.0)
    om = 2 * np.pi * f[band]
    H = np.mean(
        [np.fft.rfft(y)[band] / np.fft.rfft(u)[band] for u, y in zip(us, ys, strict=True)], axis=0
    )
    G = 1.0 / H
    K, m = np.linalg.lstsq(np.column_stack([np.ones_like(om), -(om**2)]), G.real, rcond=None)[0]
    c = float(np.linalg.lstsq(om[:, None], G.imag, rcond=None)[0][0])
    return {"m": float(m), "K": float(K), "c": c}


def identify(quick: bool) -> dict:
    """Make estimation data as the benchmark prescribes and fit the grey-box model."""
    rng = np.random.default_rng(SEED)
    true = benchmark_model(TRUE)
    realizations = 1 if quick else 4
    us, ys, recs = [], [], []
    for _ in range(realizations):
        u = multisine(rng)
        y = response(true, periodic_record(u, UP)) + band_noise(rng, N_PERIOD)
        us.append(u)
        ys.append(y)
    up_fit = 10 if quick else UP
    for u, y in zip(us, ys, strict=True):
        rec = periodic_record(u, up_fit)
        recs.append({"t": rec["t"], "w": {"force": rec["force"]}, "y": y, "y_index": rec["index"]})
    lin = bla(us, ys)
    y_s = float(np.std(np.concatenate(ys)))
    K = lin["K"]
    bounds = {
        "m": (0.5 * lin["m"], 2.0 * lin["m"]),
        "k": (1e-3 * K, 2.0 * K),
        "c0": (0.0, 4.0 * abs(lin["c"])),
        "gamma": (-10.0 / y_s, 10.0 / y_s),
        "nu": (-10.0 / y_s, 10.0 / y_s),
        "A": (0.0, 2.0 * K),
        "n": (1.0, 3.0),
    }
    # start: the BLA with the hysteresis switched off (z = A y), spring split evenly
    start = {
        "m": lin["m"],
        "k": 0.5 * K,
        "c0": abs(lin["c"]),
        "gamma": 0.0,
        "nu": 0.0,
        "A": 0.5 * K,
        "n": 1.0,
    }
    t0 = time.perf_counter()
    fit = identify_model(
        benchmark_model(start),
        recs,
        output="body_pos",
        free=list(TRUE),
        bounds=bounds,
        method="refine",
    )
    seconds = time.perf_counter() - t0
    return {
        "fit": fit,
        "bla": lin,
        "start": start,
        "bounds": bounds,
        "seconds": seconds,
        "realizations": realizations,
        "upsampling_fit": up_fit,
        "estimation_nrmse": fit.nrmse,
    }


def run(*, quick: bool = False) -> dict:
    """Reproduce the test data (when present), identify, validate; numbers only."""
    data, reason = load_test_data()
    true = benchmark_model(TRUE)
    ident = identify(quick)
    fitted = ident["fit"].model
    tests: dict[str, dict] = {}
    if data is not None:
        signals = {
            "multisine": (periodic_record(data["uval_multisine"], UP), data["yval_multisine"]),
            "sinesweep": (transient_record(data["uval_sinesweep"], UP), data["yval_sinesweep"]),
        }
        source = "benchmark test files"
    else:
        rng = np.random.default_rng(SEED + 1)
        u_ms = multisine(rng)
        u_sw = sweep(40.0 if quick else 180.0)
        rec_ms, rec_sw = periodic_record(u_ms, UP), transient_record(u_sw, UP)
        signals = {
            "multisine": (rec_ms, response(true, rec_ms)),
            "sinesweep": (rec_sw, response(true, rec_sw)),
        }
        source = "generated here with the true parameters (test files absent)"
    for name, (rec, y_ref) in signals.items():
        y_true = response(true, rec)
        y_fit = response(fitted, rec)
        tests[name] = {
            "t": np.arange(y_ref.size) / FS,
            "y_ref": y_ref,
            "y_true_params": y_true,
            "y_identified": y_fit,
            "e_rms_true_params": e_rms(y_true, y_ref) if data is not None else None,
            "e_rms_identified": e_rms(y_fit, y_ref),
        }
    return {"tests": tests, "source": source, "skipped": reason, "ident": ident}


def main(argv=None) -> int:
    """Run, plot and save figure, data and metadata."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/studies/bouc_wen_benchmark"))
    ap.add_argument("--quick", action="store_true", help="one realization, coarser fit grid")
    args = ap.parse_args(argv)
    res = run(quick=args.quick)
    if res["skipped"]:
        print(f"part (a) skipped: {res['skipped']}")
    fit = res["ident"]["fit"]
    rows = []
    for name, tr in res["tests"].items():
        if tr["e_rms_true_params"] is not None:
            rows.append(
                {"model": "true parameters", "signal": name, "e_rms_m": tr["e_rms_true_params"]}
            )
        rows.append(
            {"model": "identified grey box", "signal": name, "e_rms_m": tr["e_rms_identified"]}
        )
    for model, value in PUBLISHED.items():
        rows.append({"model": f"{model} (published)", "signal": "multisine", "e_rms_m": value})
    for r in rows:
        print(f"e_RMS {r['model']:<24} {r['signal']:<10} {r['e_rms_m']:.3e} m")

    from suspopt.plotting import subplots

    fig, axes = subplots(2, 2, figsize=(12, 7.5))
    for ax, (name, tr) in zip(axes[:2], res["tests"].items(), strict=True):
        ax.plot(tr["t"], tr["y_ref"] * 1e3, color="0.6", lw=0.6, label="test output")
        err_id = (tr["y_identified"] - tr["y_ref"]) * 1e3
        ax.plot(tr["t"], err_id * 100, lw=0.6, label="identified − test, ×100")
        if tr["e_rms_true_params"] is not None:
            err = (tr["y_true_params"] - tr["y_ref"]) * 1e3
            ax.plot(tr["t"], err * 100, lw=0.6, label="true parameters − test, ×100")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("body_pos [mm]")
        ax.set_title(f"{name} ({res['source']})", fontsize=9)
        ax.legend(fontsize=8, loc="upper right")
        ax.grid(True, alpha=0.3)
    ax = axes[2]
    ms = [r for r in rows if r["signal"] == "multisine"]
    ax.barh([r["model"] for r in ms], [r["e_rms_m"] for r in ms], color="C0")
    ax.set_xscale("log")
    ax.set_xlabel("e_RMS on the multisine test [m]")
    ax.grid(True, axis="x", which="both", alpha=0.3)
    ax = axes[3]
    names = list(TRUE)
    rel = [(fit.params[k] - TRUE[k]) / TRUE[k] * 100 for k in names]
    err = [fit.stderr[k] / abs(TRUE[k]) * 100 for k in names]
    ax.errorbar(range(len(names)), rel, yerr=err, fmt="o", capsize=4)
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xticks(range(len(names)), names)
    ax.set_ylabel("identified − true [% of true], ± 1 s.e.")
    ax.grid(True, alpha=0.3)
    fig.suptitle("Bouc–Wen benchmark (Noël & Schoukens 2016): reproduction and grey-box fit")
    ident = res["ident"]
    meta = {
        "true_params": TRUE,
        "identified_params": {k: fit.params[k] for k in TRUE},
        "identified_stderr": dict(fit.stderr),
        "e_rms_m": {f"{r['model']} / {r['signal']}": r["e_rms_m"] for r in rows},
        "published_multisine_e_rms_m": PUBLISHED,
        "validation_source": res["source"],
        "part_a_skipped": res["skipped"] or None,
        "estimation": {
            "realizations": ident["realizations"],
            "samples_per_period": N_PERIOD,
            "band_hz": [5.0, 150.0],
            "force_rms_N": 50.0,
            "noise_rms_m": NOISE_RMS,
            "seed": SEED,
            "nrmse": ident["estimation_nrmse"],
        },
        "method": {
            "simulation": f"RK4 at {UP}x {FS:g} Hz, force linear between samples",
            "fit_upsampling": ident["upsampling_fit"],
            "start": ident["start"],
            "bla": ident["bla"],
            "bounds": ident["bounds"],
            "refinement": fit.message,
            "simulations": fit.n_simulations,
            "seconds": ident["seconds"],
        },
        "quick": args.quick,
    }
    save(
        args.out,
        figures={"benchmark.png": fig},
        tables={"benchmark.csv": rows},
        metadata=meta,
        dpi=120,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

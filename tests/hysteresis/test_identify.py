"""Bouc-Wen identification (global stage + exact-gradient refinement) and grey-box fits.

Oracles: the parameters the data were made with (loops of the seed's Fig. 2.8-2.10 from
:func:`loop`, and, for a motion that is not a sine, an independent scipy solve_ivp of
eq. 2.6b); the scaling law of alpha (z -> s z, A -> s A, gamma, nu -> gamma, nu /
s^(n-1)); the statistics of a least-squares fit (errors within a few standard errors).
"""

import json
import math

import numpy as np
import pytest
import scipy.integrate

import suspopt as so
from suspopt.cli import main
from suspopt.hysteresis import identify_bouc_wen, identify_model, loop, nrmse
from suspopt.models import dampers, single_dof

SEED_LOOPS = {  # Fig. 2.8-2.10 captions
    "linear": dict(gamma=0.9, nu=0.0, A=1.0, n=1.0),
    "softening": dict(gamma=0.75, nu=0.25, A=1.0, n=1.0),
    "hardening": dict(gamma=0.5, nu=-1.5, A=1.0, n=1.0),
}
NAMES = ("gamma", "nu", "A", "n")


def one_cycle(p, q0=1.0, samples=500):
    return loop(dampers.BoucWen(**p), q0=q0, f_hz=1.0, cycles=6, samples_per_cycle=samples)


@pytest.mark.parametrize("name", list(SEED_LOOPS))
def test_recovers_seed_parameters_from_one_clean_cycle(name):
    """Bounds alone, no starting guess: gamma, nu, A, n to 2 % (absolute 0.02 for nu = 0)."""
    p = SEED_LOOPS[name]
    lp = one_cycle(p)
    fit = identify_bouc_wen(lp.q, lp.F, lp.t)
    for k in NAMES:
        assert fit.params[k] == pytest.approx(p[k], rel=0.02, abs=0.02 if p[k] == 0 else 0)
        assert fit.params[k] == pytest.approx(p[k], rel=1e-4, abs=1e-4)  # what it achieves
    assert fit.params["alpha"] == 1.0 and fit.params["c0"] == fit.params["k0"] == 0.0
    assert fit.fitted == NAMES and set(fit.stderr) == set(NAMES)
    assert fit.nrmse < 1e-5
    assert isinstance(fit.damper, dampers.BoucWen) and fit.damper.gamma == fit.params["gamma"]
    np.testing.assert_allclose(fit.loop.F, lp.F, atol=1e-5 * np.ptp(lp.F))
    np.testing.assert_allclose(fit.loop.states["z_bw"], lp.states["z_bw"], atol=1e-5 * np.ptp(lp.F))


@pytest.mark.parametrize("name", list(SEED_LOOPS))
def test_noisy_cycle_fits_clean_loop_and_predicts_twice_the_amplitude(name):
    """2 % Gaussian force noise: the clean loop within 1.5 %, twice the amplitude within 3 %.

    NRMSE of the fit against the clean loop < 1.5 %, the loop at twice the amplitude
    predicted with NRMSE < 3 %, parameter errors within 4 standard errors.
    """
    p = SEED_LOOPS[name]
    lp = one_cycle(p)
    rng = np.random.default_rng(7)
    noisy = lp.F + 0.02 * np.std(lp.F) * rng.standard_normal(lp.F.size)
    fit = identify_bouc_wen(lp.q, noisy, lp.t, seed=1)
    assert nrmse(fit.loop.F, lp.F) < 0.015
    assert 0.015 < fit.nrmse < 0.025  # against the noisy data: the noise level, 2 %
    big_true = one_cycle(p, q0=2.0)
    big_fit = one_cycle(dict(fit.params), q0=2.0)
    assert nrmse(big_fit.F, big_true.F) < 0.03
    for k in NAMES:
        assert abs(fit.params[k] - p[k]) < 4 * fit.stderr[k] + 1e-9, (k, fit.params[k])


def test_standard_errors_scale_with_the_noise():
    p = SEED_LOOPS["softening"]
    lp = one_cycle(p)
    e = np.random.default_rng(3).standard_normal(lp.F.size) * np.std(lp.F)
    se = [identify_bouc_wen(lp.q, lp.F + s * e, lp.t).stderr["gamma"] for s in (0.01, 0.04)]
    assert se[1] / se[0] == pytest.approx(4.0, rel=0.2)


def test_any_motion_not_only_a_sine():
    """Two-tone motion with four reversals; F from an independent solve_ivp of eq. 2.6b."""
    p = dict(gamma=1.2, nu=0.4, A=3.0, n=1.6)
    t = np.linspace(0.0, 2.0, 1601)
    q = 0.6 * np.sin(2 * np.pi * t) + 0.3 * np.sin(2 * np.pi * 2.5 * t + 0.4)
    qd = 0.6 * 2 * np.pi * np.cos(2 * np.pi * t) + 0.3 * 5 * np.pi * np.cos(5 * np.pi * t + 0.4)

    def rhs(tt, z):
        v = np.interp(tt, t, qd)
        zz = z[0]
        return [
            -p["gamma"] * abs(v) * zz * abs(zz) ** (p["n"] - 1)
            - p["nu"] * v * abs(zz) ** p["n"]
            + p["A"] * v
        ]

    F = scipy.integrate.solve_ivp(
        rhs, (0.0, 2.0), [0.0], t_eval=t, rtol=1e-11, atol=1e-13, method="DOP853", max_step=1e-3
    ).y[0]
    fit = identify_bouc_wen(q, F, t)
    for k in NAMES:
        assert fit.params[k] == pytest.approx(p[k], rel=0.01)
    assert fit.z0 == pytest.approx(0.0, abs=1e-3)


def test_without_times_the_fit_is_the_same():
    """The law is rate-independent: t=None (unit spacing) gives the same parameters."""
    lp = one_cycle(SEED_LOOPS["hardening"], samples=300)
    a = identify_bouc_wen(lp.q, lp.F, lp.t)
    b = identify_bouc_wen(lp.q, lp.F)
    for k in NAMES:
        assert b.params[k] == pytest.approx(a.params[k], rel=1e-6, abs=1e-9)


@pytest.mark.parametrize(
    "p",
    [
        dict(gamma=0.75, nu=0.25, A=1.0, n=1.0, c0=0.3, k0=0.2),
        dict(gamma=0.5, nu=-1.5, A=1.0, n=1.0, c0=0.1, k0=0.0),  # hardening, no spring
    ],
    ids=["softening", "hardening"],
)
def test_extended_form_fits_c0_and_k0(p):
    lp = loop(dampers.BoucWen(**p), q0=1.0, f_hz=1.5, cycles=6, samples_per_cycle=800)
    fit = identify_bouc_wen(lp.q, lp.F, lp.t, fit_linear=True)
    assert fit.fitted == (*NAMES, "c0", "k0")
    for k in p:
        assert fit.params[k] == pytest.approx(p[k], rel=0.01, abs=1e-3 if p[k] == 0 else 0)
    assert fit.nrmse < 1e-4


def test_fixed_alpha_follows_the_scaling_law():
    """Fixing alpha = s gives A / s, gamma s^(n-1), nu s^(n-1): the same force."""
    p = dict(gamma=0.9, nu=0.1, A=1.0, n=2.0)
    lp = one_cycle(p, samples=300)
    s = 2.5
    fit = identify_bouc_wen(lp.q, lp.F, lp.t, alpha=s)
    assert fit.params["alpha"] == s
    assert fit.params["A"] == pytest.approx(p["A"] / s, rel=1e-4)
    assert fit.params["gamma"] == pytest.approx(p["gamma"] * s, rel=1e-4)
    assert fit.params["nu"] == pytest.approx(p["nu"] * s, rel=1e-3)
    again = loop(fit.damper, q0=1.0, f_hz=1.0, cycles=6, samples_per_cycle=300)
    assert nrmse(again.F, lp.F) < 1e-5
    assert fit.z0 == pytest.approx(lp.states["z_bw"][0] / s, rel=1e-3)


def test_bounds_and_refine_only():
    p = SEED_LOOPS["softening"]
    lp = one_cycle(p, samples=300)
    fit = identify_bouc_wen(lp.q, lp.F, lp.t, bounds={"n": (1.0, 1.0)})  # n fixed
    assert "n" not in fit.fitted and fit.params["n"] == 1.0
    assert fit.params["gamma"] == pytest.approx(0.75, rel=1e-4)
    ref = identify_bouc_wen(
        lp.q, lp.F, lp.t, method="refine", guess={"gamma": 0.6, "nu": 0.3, "A": 1.2, "n": 1.1}
    )
    assert ref.params["nu"] == pytest.approx(0.25, rel=1e-3)
    ga = identify_bouc_wen(lp.q, lp.F, lp.t, method="ga", seed=3)
    assert ga.params["gamma"] == pytest.approx(0.75, rel=0.1)
    again = identify_bouc_wen(lp.q, lp.F, lp.t, method="ga", seed=3)
    assert again.params == ga.params  # reproducible


def test_bad_input():
    lp = one_cycle(SEED_LOOPS["softening"], samples=100)
    q, F, t = lp.q, lp.F, lp.t
    with pytest.raises(ValueError, match="same length; q has 101, F has 100 samples"):
        identify_bouc_wen(q, F[:-1])
    with pytest.raises(ValueError, match="at least one full cycle of q.*travel is 1.50 times"):
        identify_bouc_wen(q[:76], F[:76])  # three quarters of a cycle: 0 -> q0 -> -q0
    with pytest.raises(ValueError, match="travel is 1.00 times"):
        identify_bouc_wen(q[25:76], F[25:76])  # one stroke, q0 -> -q0
    bad = F.copy()
    bad[10] = np.nan
    with pytest.raises(ValueError, match="F must be finite; got nan at index 10"):
        identify_bouc_wen(q, bad)
    with pytest.raises(
        ValueError,
        match=r"bounds\['n'\] must lie within n >= 1 \[-\].*"
        r"got \(0.5, 0.9\)",
    ):
        identify_bouc_wen(q, F, bounds={"n": (0.5, 0.9)})
    with pytest.raises(ValueError, match=r"bounds\['A'\] must be finite with lower <= upper"):
        identify_bouc_wen(q, F, bounds={"A": (2.0, 1.0)})
    with pytest.raises(ValueError, match="bounds for unknown or unfitted parameter 'c0'"):
        identify_bouc_wen(q, F, bounds={"c0": (0.0, 1.0)})
    with pytest.raises(ValueError, match="fit_linear=True needs the sample times t"):
        identify_bouc_wen(q, F, fit_linear=True)
    with pytest.raises(ValueError, match="unknown method 'gradient'"):
        identify_bouc_wen(q, F, method="gradient")
    with pytest.raises(ValueError, match="t must be strictly increasing"):
        identify_bouc_wen(q, F, t[::-1])
    with pytest.raises(ValueError, match="at least 20 samples"):
        identify_bouc_wen(q[:10], F[:10])
    with pytest.raises(TypeError):
        identify_bouc_wen(q, F, sed=1)


def test_cli_identify(tmp_path, capsys):
    lp = one_cycle(SEED_LOOPS["linear"], samples=300)
    data = tmp_path / "rig.csv"
    np.savetxt(
        data, np.column_stack([lp.t, lp.q, lp.F]), delimiter=",", header="t,q,F", comments=""
    )
    out = tmp_path / "fit.json"
    assert main(["identify", str(data), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "gamma = 0.9" in text and "(fixed)" in text and str(out) in text
    res = json.loads(out.read_text())
    assert res["params"]["gamma"] == pytest.approx(0.9, rel=1e-4)
    assert set(res["stderr"]) == set(NAMES)
    assert main(["identify", str(data), "--F-column", "force"]) == 2
    assert "no column 'force' (--F-column); columns: t, q, F" in capsys.readouterr().err
    short = tmp_path / "short.csv"
    np.savetxt(
        short, np.column_stack([lp.q[:40], lp.F[:40]]), delimiter=",", header="q,F", comments=""
    )
    assert main(["identify", str(short)]) == 2
    assert "at least one full cycle" in capsys.readouterr().err


# ------------------------------------------------------------------ grey box
def test_identify_model_linear_oscillator():
    """The k and c of a mass-spring-damper from its response to a two-tone force."""
    true = single_dof(m=2.0, k=5e4, damper=dampers.Linear(c=10.0), excitation="force")
    t = np.arange(0.0, 1.0, 2e-4)
    u = 50.0 * np.sin(2 * np.pi * 30.0 * t) + 20.0 * np.sin(2 * np.pi * 47.0 * t)
    y = so.simulate(true, t, w={"force": u}, method="rk4", substeps=2)["body_pos"]
    rec = [{"t": t, "w": {"force": u}, "y": y[::5], "y_index": np.arange(0, t.size, 5)}]
    start = single_dof(m=2.0, k=3e4, damper=dampers.Linear(c=30.0), excitation="force")
    fit = identify_model(
        start,
        rec,
        output="body_pos",
        free=["k", "c"],
        bounds={"k": (1e4, 1e5), "c": (0.0, 50.0)},
        substeps=2,
        maxiter=30,
    )
    assert fit.params["k"] == pytest.approx(5e4, rel=1e-8)
    assert fit.params["c"] == pytest.approx(10.0, rel=1e-6)
    assert fit.model.params["k"] == fit.params["k"]
    assert fit.nrmse < 1e-7
    with pytest.raises(ValueError, match=r"bounds\['k'\] must lie within the admissible range"):
        identify_model(start, rec, output="body_pos", free=["k"], bounds={"k": (0.0, 1e5)})
    with pytest.raises(ValueError, match="unknown output 'z'"):
        identify_model(start, rec, output="z", free=["k"], bounds={"k": (1.0, 1e5)})
    with pytest.raises(ValueError, match="bounds must give"):
        identify_model(start, rec, output="body_pos", free=["k", "m"], bounds={"k": (1.0, 2.0)})
    with pytest.raises(ValueError, match="unknown disturbance 'zr'"):
        identify_model(
            start,
            [{"t": t, "w": {"zr": u}, "y": y}],
            output="body_pos",
            free=["k"],
            bounds={"k": (1.0, 2.0)},
        )


def test_identify_model_gauss_newton_on_bouc_wen_oscillator():
    """The benchmark's structure, short record: 7 parameters from a 25 % wrong start."""
    truth = dict(m=2.0, k=5e4, c0=10.0, gamma=800.0, nu=-1100.0, A=5e4, n=1.0)

    def build(p):
        bw = dampers.BoucWen(gamma=p["gamma"], nu=p["nu"], A=p["A"], n=p["n"], c0=p["c0"])
        return single_dof(m=p["m"], k=p["k"], damper=bw, excitation="force")

    t = np.arange(0.0, 0.6, 1.0 / 6000)
    u = 40.0 * np.sin(2 * np.pi * 25.0 * t) + 30.0 * np.sin(2 * np.pi * 61.0 * t + 1.0)
    y = so.simulate(build(truth), t, w={"force": u}, method="rk4")["body_pos"]
    idx = np.arange(0, t.size, 8)
    start = {k: v * (1.25 if k != "n" else 1.0) for k, v in truth.items()}
    bounds = {k: (min(0.5 * v, 2 * v), max(0.5 * v, 2 * v)) for k, v in truth.items()}
    bounds["n"] = (1.0, 2.0)
    fit = identify_model(
        build(start),
        [{"t": t, "w": {"force": u}, "y": y[idx], "y_index": idx}],
        output="body_pos",
        free=list(truth),
        bounds=bounds,
        method="refine",
    )
    for k, v in truth.items():
        assert fit.params[k] == pytest.approx(v, rel=1e-4), k
    assert all(math.isfinite(s) for s in fit.stderr.values())

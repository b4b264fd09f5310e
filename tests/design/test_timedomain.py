"""suspopt.design.optimize_time_domain: multiple-shooting design on a road record.

Oracles: the covariance and PSD optima of suspopt.design.optimize (a different
transcription: frequency domain, no time stepping), plain suspopt.simulate of the optimal
design (the same RK4 discretisation, but a separate compiled loop), and the starting
design simulated on the same record.

The road record: one ISO 8608 class C realisation (ifft method: deterministic amplitudes
sqrt(2 ∫Gd dn) per bin, random phases) that is exactly periodic over its 300 m = 15 s at
20 m/s, preceded by 4 s of its own tail and averaged over the 15 s period only. For a
periodic steady state the mean square over one period is Σ_k |H(f_k)|² A_k²/2, whatever
the phases, so the record reproduces the band integral of the PSD up to the 1/15 Hz
frequency grid and the decay of the start-up transient (e^{-2 s⁻¹ · 4 s} in amplitude at
ζω ≈ 2 s⁻¹ for cs ≈ 1000 N s/m). Measured over seeds 0-4: cs within 0.05 % of the optimum
on the hard 0.01-10 cycle/m band (like the ifft road; found here by the trapezoid of
``output_psd`` over that band and a root of the active constraint) and 2.25-2.3 % above
the optimum of ``design.optimize``, whose road (rms's, either method) has a first-order
low cut at 0.2 Hz that removes ~3 % of the road power near the 1.2 Hz body mode; hence
the tolerances 0.5 % (band) and 3 % (low cut).
"""

import math

import numpy as np
import pytest

from suspopt import SolverError, design, simulate
from suspopt.models import dampers, quarter_car
from suspopt.road import iso8608

CAR = {"ms": 250.0, "mu": 35.0, "ks": 16e3, "kt": 160e3}
V, DT, PERIOD_S, SETTLE_S = 20.0, 2e-3, 15.0, 4.0  # m/s, s, s, s
LIMIT = 0.012  # m RMS suspension travel, active on class C at 20 m/s (tests/design/test_optimize)
CS_BOX = {"cs": (300.0, 6000.0)}


def _record(seed=3):
    n, ns = round(PERIOD_S / DT), round(SETTLE_S / DT)
    z = iso8608("C", length_m=V * PERIOD_S, dx_m=V * DT, seed=seed).track(0)
    assert z.size == n
    zr = np.concatenate([z[-ns:], z, z[:1]])  # periodic continuation, both ends included
    t = np.arange(zr.size) * DT
    zr_dot = np.gradient(zr, t)  # unused by the model (ct = 0), given for completeness
    return t, {"zr": zr, "zr_dot": zr_dot}


T, ROAD = _record()
MEASURED = T >= SETTLE_S - 1e-9


def _rms(traj, name):
    """RMS of a simulated signal over the measured period."""
    return math.sqrt(np.mean(traj[name][MEASURED] ** 2))


@pytest.fixture(scope="module")
def linear_opt():
    """The linear quarter car's time-domain optimum (shared by three tests)."""
    car = quarter_car(**CAR, damper=dampers.Linear(c=1500.0))
    res = design.optimize_time_domain(
        car, CS_BOX, "body_acc", {"susp_defl": LIMIT}, road=ROAD, t=T, settle_s=SETTLE_S
    )
    return car, res


def _band_rms(car, cs, output):
    """RMS of an output on the class C road cut hard to 0.01-10 cycle/m (the ifft road's
    band): the trapezoid of the ISO spectrum's output PSD over the band."""
    from suspopt.linear import output_psd

    f = np.geomspace(0.01 * V, 10.0 * V, 6000)
    S = output_psd(car, f, "C", V, params={"cs": cs}, outputs=[output])[output]
    return math.sqrt(np.trapezoid(S, f))


def _band_optimum(car):
    """cs, objective and multiplier on the band: the active travel limit fixes cs (body
    acceleration falls as cs falls), d objective* / d limit = J'(cs) / g'(cs)."""
    import scipy.optimize

    cs = scipy.optimize.brentq(
        lambda c: _band_rms(car, c, "susp_defl") - LIMIT, *CS_BOX["cs"], xtol=1e-6
    )
    h = 1e-4 * cs
    dJ = (_band_rms(car, cs + h, "body_acc") - _band_rms(car, cs - h, "body_acc")) / (2 * h)
    dg = (_band_rms(car, cs + h, "susp_defl") - _band_rms(car, cs - h, "susp_defl")) / (2 * h)
    return cs, _band_rms(car, cs, "body_acc"), abs(dJ / dg)


def test_linear_optimum_matches_frequency_domain_design(linear_opt):
    """Linear damper: cs, objective and multiplier agree with the frequency-domain optima."""
    car, res = linear_opt
    assert res.status == "Solve_Succeeded" and res.converged
    assert res.iterations < 40
    assert res.n_intervals == math.ceil((T.size - 1) / 100)
    cov = design.optimize(
        car,
        CS_BOX,
        "body_acc",
        {"susp_defl": LIMIT},
        road=("C", V),
        config=design.DesignConfig(n_starts=1, method="covariance"),
    )
    band_cs, band_objective, band_multiplier = _band_optimum(car)
    cs = res.params["cs"]
    assert cs == pytest.approx(cov.params["cs"], rel=0.03)
    assert cs == pytest.approx(band_cs, rel=0.005)
    assert res.objective == pytest.approx(band_objective, rel=0.005)
    (c,) = res.constraints
    assert c.name == "susp_defl" and c.active and c.multiplier > 0
    assert c.value == pytest.approx(LIMIT, rel=1e-6)
    # d(objective*)/d(limit): 42.49 here vs 42.36 from a forward difference of two
    # time-domain solves (0.1 % step)
    assert c.multiplier == pytest.approx(band_multiplier, rel=0.02)


def test_objective_equals_plain_simulation(linear_opt):
    """The NLP's RMS values are those of suspopt.simulate (same RK4) to 1e-6."""
    car, res = linear_opt
    traj = simulate(res.apply(car), T, w=ROAD, method="rk4")
    assert res.objective == pytest.approx(_rms(traj, "body_acc"), rel=1e-6)
    assert res.quantities["susp_defl"] == pytest.approx(_rms(traj, "susp_defl"), rel=1e-6)
    start = simulate(car, T, w=ROAD, method="rk4")
    assert res.start_objective == pytest.approx(_rms(start, "body_acc"), rel=1e-6)


def test_asymmetric_damper_improves_on_start_and_on_linear_equivalent(linear_opt):
    """Asymmetric damper: converges, beats its start and the linear-equivalent design."""
    car = quarter_car(**CAR, damper=dampers.Asymmetric(c_bump=1000.0, c_rebound=3000.0))
    box = {"c_bump": (200.0, 6000.0), "c_rebound": (200.0, 6000.0)}
    res = design.optimize_time_domain(
        car, box, "body_acc", {"susp_defl": LIMIT}, road=ROAD, t=T, settle_s=SETTLE_S
    )
    assert res.status == "Solve_Succeeded" and res.iterations < 40
    assert "tanh" in res.smoothing  # the NLP used the smooth blend and says so
    opt = simulate(car, T, w=ROAD, method="rk4", params=res.params)  # exact bilinear law
    start = simulate(car, T, w=ROAD, method="rk4")
    assert _rms(opt, "body_acc") < 0.9 * _rms(start, "body_acc")
    assert _rms(opt, "susp_defl") <= LIMIT * (1 + 1e-4)  # smooth vs exact law: |v| < mm/s
    # Linear-equivalent design: c_bump = c_rebound = the linear time-domain optimum, which
    # meets the same limit on the same record; the asymmetric optimum is no worse.
    c_lin = linear_opt[1].params["cs"]
    lin = simulate(car, T, w=ROAD, method="rk4", params={"c_bump": c_lin, "c_rebound": c_lin})
    assert _rms(lin, "susp_defl") == pytest.approx(LIMIT, rel=1e-5)
    assert res.objective <= _rms(lin, "body_acc") * (1 + 1e-6)


def test_exact_law_and_solver_failure():
    """smooth=False keeps the bilinear law; a stopped IPOPT raises with its status."""
    car = quarter_car(**CAR, damper=dampers.Asymmetric(c_bump=1000.0, c_rebound=3000.0))
    t = T[:1001]
    road = {k: v[:1001] for k, v in ROAD.items()}
    res = design.optimize_time_domain(
        car, {"c_rebound": (200.0, 6000.0)}, road=road, t=t, smooth=False, shooting_interval=50
    )
    assert res.smoothing == "" and res.n_intervals == 20
    traj = simulate(car, t, w=road, method="rk4", params=res.params)
    assert res.objective == pytest.approx(math.sqrt(np.mean(traj["body_acc"] ** 2)), rel=1e-6)
    with pytest.raises(SolverError, match="IPOPT did not converge") as err:
        design.optimize_time_domain(
            car, {"c_rebound": (200.0, 6000.0)}, road=road, t=t, solver_options={"max_iter": 1}
        )
    assert err.value.status == "Maximum_Iterations_Exceeded"


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"over": {"c_typo": (1.0, 2.0)}}, "unknown parameter 'c_typo'"),
        ({"over": {"cs": (2000.0, 1000.0)}}, "lower < upper"),
        ({"over": {"cs": (1000.0, 1000.0)}}, "lower < upper"),
        ({"over": {}}, "non-empty dict"),
        ({"over": {"cs": (-1.0, 1000.0)}}, "bounds must be"),
        ({"t": np.r_[T[:-1], T[-1] + 1e-3]}, "t must be uniform"),
        ({"minimize": "body_jerk"}, "unknown output 'body_jerk'"),
        ({"subject_to": {"susp_defl": -0.01}}, r"an upper limit must be > 0 \[m\]"),
        ({"shooting_interval": 0}, "shooting_interval must be an integer >= 1"),
        ({"settle_s": 1e3}, "settle_s must leave at least 2 samples"),
        ({"solver_options": {"no_such_option": 1}}, "unknown or ill-typed IPOPT option"),
    ],
)
def test_bad_input(kwargs, match):
    """Bad names, bounds, grids and options raise ValueError with the rule."""
    car = quarter_car(**CAR, damper=dampers.Linear(c=1500.0))
    args = {"over": CS_BOX, "t": T, "road": ROAD, **kwargs}
    over = args.pop("over")
    with pytest.raises(ValueError, match=match):
        design.optimize_time_domain(car, over, **args)

"""Statistical linearisation of nonlinear dampers against closed forms and simulation."""

import math
import warnings

import numpy as np
import pytest

import suspopt as so
from suspopt.errors import SuspoptWarning
from suspopt.linear import equivalent_damping, equivalent_linearisation
from suspopt.models import dampers, quarter_car
from suspopt.road import iso8608

P = dict(ms=250.0, mu=35.0, ks=16e3, kt=160e3)


@pytest.mark.parametrize("sigma", [0.05, 0.3, 1.0])
def test_closed_forms_of_the_gaussian_expectation(sigma):
    """Bilinear: -E[F v]/σ² = (c_b + c_r)/2; ideal Coulomb: F0 E|v|/σ² = F0 sqrt(2/π)/σ."""
    asym = quarter_car(**P, damper=dampers.Asymmetric(c_bump=900.0, c_rebound=2700.0))
    assert equivalent_damping(asym, sigma) == pytest.approx(1800.0, rel=1e-10)
    coul = quarter_car(**P, damper=dampers.Coulomb(F0=250.0, v_eps=0.0))
    # the sign law is discontinuous: Gauss-Hermite converges slowly, 2 % is what 80 nodes give
    assert equivalent_damping(coul, sigma, n_nodes=200) == pytest.approx(
        250.0 * math.sqrt(2 / math.pi) / sigma, rel=0.02
    )
    lin = quarter_car(**P, damper=dampers.Linear(c=1234.0))
    assert equivalent_damping(lin, sigma) == pytest.approx(1234.0, rel=1e-12)


@pytest.mark.parametrize(
    "damper, tol",
    [
        (dampers.Asymmetric(c_bump=800.0, c_rebound=2400.0), 0.08),
        (dampers.Coulomb(F0=200.0, v_eps=0.02), 0.12),
    ],  # dry friction: ~10 % on tyre load
    ids=["asymmetric", "coulomb"],
)
def test_equivalent_rms_against_a_long_nonlinear_simulation(damper, tol):
    """The error of statistical linearisation itself (few %), not of the code: RMS of the
    equivalent linear car vs 120 s of the nonlinear car on a class C road at 20 m/s."""
    car = quarter_car(**P, damper=damper)
    eq = equivalent_linearisation(car, "C", 20.0)
    t = np.arange(0.0, 130.0, 1e-3)
    w = iso8608("C", 2800.0, 0.05, seed=5).at_speed(20.0, t)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SuspoptWarning)
        traj = so.simulate(car, t, w=w, substeps=2)
    steady = t > 10.0
    for out in ("body_acc", "susp_defl", "tyre_force"):
        sim = np.std(traj[out][steady])
        assert eq.rms[out] == pytest.approx(sim, rel=tol), out
    assert eq.c_eq == pytest.approx(equivalent_damping(car, eq.sigma_v), rel=1e-6)


def test_bad_input():
    # a damper on the road: its velocity RMS is infinite on the ISO road without upper limit
    with pytest.raises(ValueError, match="follows the road velocity directly"):
        equivalent_linearisation(so.single_dof(m=1.0, k=1.0, damper=dampers.Linear(c=1.0)))
    car = quarter_car(**P, damper=dampers.Linear(c=1.0))
    with pytest.raises(ValueError, match=r"sigma_v must be finite and > 0 \[m/s\]"):
        equivalent_damping(car, 0.0)

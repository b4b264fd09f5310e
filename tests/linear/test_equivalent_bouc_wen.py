"""Wen's equivalent linearisation of the n = 1 Bouc-Wen damper on a quarter car.

Oracles: a Monte-Carlo expectation over jointly Gaussian samples (numpy only, not the
closed form) for the coefficients, and a long simulation of the nonlinear car for the RMS.
"""

import math
import warnings

import numpy as np
import pytest

import suspopt as so
from suspopt.errors import SuspoptWarning
from suspopt.linear import (
    BoucWenEquivalent,
    bouc_wen_coefficients,
    equivalent_linearisation,
)
from suspopt.models import dampers, quarter_car
from suspopt.road import iso8608

P = dict(ms=250.0, mu=35.0, ks=16e3, kt=160e3)
# z is the hysteretic force [N] (alpha = 1): initial stiffness 40 kN/m, bound
# A / (gamma + nu) = 400 N reached after ~1 cm of stroke, i.e. about the RMS deflection on
# a class C road at 20 m/s, so the car runs through real loops; gamma >= |nu| makes them
# dissipative. A 500 N s/m parallel dashpot keeps the wheel hop damped.
GAMMA, NU, A = 60.0, 40.0, 4e4
BW = dampers.BoucWen(gamma=GAMMA, nu=NU, A=A, n=1.0, c0=500.0)


@pytest.mark.parametrize("rho", [0.6, 0.0, -0.3])
def test_coefficients_equal_the_monte_carlo_gaussian_expectations(rho):
    """Ce = -E[∂f/∂q'], Ke = -E[∂f/∂z], and (Stein) -Σ⁻¹ E[f (q', z)], by 2·10⁶ samples.

    The Monte-Carlo standard error is 0.1-0.4 % (seen over seeds); 1.5 % is ~4-5 of them.
    """
    sv, sz = 0.3, 180.0
    rng = np.random.default_rng(1)
    cov = np.array([[sv**2, rho * sv * sz], [rho * sv * sz, sz**2]])
    X = rng.multivariate_normal([0.0, 0.0], cov, size=2_000_000).T
    v, z = X
    Ce, Ke = bouc_wen_coefficients(sv, sz, rho * sv * sz, GAMMA, NU, A)
    # the hysteretic part of Ce, Ce + A, is what the closed form says something about
    dfdv = -GAMMA * np.sign(v) * z - NU * np.abs(z)  # ∂f/∂q' without the constant A
    dfdz = -GAMMA * np.abs(v) - NU * v * np.sign(z)
    assert Ce + A == pytest.approx(-np.mean(dfdv), rel=0.015)
    assert Ke == pytest.approx(-np.mean(dfdz), rel=0.015)
    f = -GAMMA * np.abs(v) * z - NU * v * np.abs(z)  # f - A q', linear part taken out
    # Stein: E[f x] = Σ E[∇f]; the sample Σ (a control variate) halves the scatter
    grad = np.linalg.solve(X @ X.T / v.size, X @ f / v.size)
    assert Ce + A == pytest.approx(-grad[0], rel=0.015)
    assert Ke == pytest.approx(-grad[1], rel=0.015)


def test_coefficients_by_hand():
    """Uncorrelated q', z: Ce = sqrt(2/π) nu σ_z - A, Ke = sqrt(2/π) gamma σ_q'."""
    Ce, Ke = bouc_wen_coefficients(0.5, 100.0, 0.0, gamma=2.0, nu=3.0, A=1000.0)
    assert Ce == pytest.approx(math.sqrt(2 / math.pi) * 300.0 - 1000.0, rel=1e-14)
    assert Ke == pytest.approx(math.sqrt(2 / math.pi) * 1.0, rel=1e-14)


def test_equivalent_rms_against_a_long_nonlinear_simulation():
    """Equivalent linear car vs 120 s of the nonlinear car, class C road at 20 m/s.

    This measures the error of Gaussian closure itself, not of the code. Measured:
    body_acc -2.1 %, susp_defl -2.2 %, tyre_force -0.1 %, sigma_z -5.8 %, E(q' z) +5 %.
    Gaussian closure of hysteretic oscillators is approximate, of the order of 10 % in
    RMS (Wen 1980 compares it with simulation); the 120 s record adds ~2 % scatter.
    6 % on the vehicle outputs and 10 % on z leave room for both. This test catches gross
    errors (without the sqrt(2/π) factor: body_acc -6.8 %, z -18 %; nu with the wrong sign
    in Ce: z +30 %) but not all (the sign of nu in Ke: z +8 %): the Monte-Carlo test above
    is the guard on the formulas.
    """
    car = quarter_car(**P, damper=BW)
    eq = equivalent_linearisation(car, "C", 20.0)
    b = eq.bouc_wen
    assert isinstance(b, BoucWenEquivalent)
    t = np.arange(0.0, 130.0, 1e-3)
    w = iso8608("C", 2800.0, 0.05, seed=5).at_speed(20.0, t)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SuspoptWarning)
        traj = so.simulate(car, t, w=w, substeps=2)
    steady = t > 10.0
    for out in ("body_acc", "susp_defl", "tyre_force"):
        assert eq.rms[out] == pytest.approx(np.std(traj[out][steady]), rel=0.06), out
    z, v = traj["z_bw"][steady], traj["damper_vel"][steady]
    assert b.sigma_z == pytest.approx(np.std(z), rel=0.10)
    assert b.cov_vz == pytest.approx(np.cov(v, z)[0, 1], rel=0.10)
    # the least-squares viscous equivalent of the whole force, from the simulated record
    F = traj["damper_force"][steady]
    assert eq.c_eq == pytest.approx(-np.mean(F * v) / np.mean(v * v), rel=0.06)


def test_fixed_point_is_consistent():
    """The returned coefficients are Wen's of the returned moments; c_eq = -E[F q']/σ²."""
    eq = equivalent_linearisation(
        quarter_car(**P, damper=BW), "C", 20.0, weighting={"body_acc": "Wk"}
    )
    b = eq.bouc_wen
    Ce, Ke = bouc_wen_coefficients(eq.sigma_v, b.sigma_z, b.cov_vz, GAMMA, NU, A)
    assert (b.Ce, b.Ke) == pytest.approx((Ce, Ke), rel=1e-6)
    assert eq.rms["damper_vel"] == pytest.approx(eq.sigma_v, rel=1e-10)
    assert "body_acc_w" in eq.rms and "z_bw" in eq.model.state_names
    assert eq.c_eq == pytest.approx(500.0 + b.cov_vz / eq.sigma_v**2, rel=1e-12)
    assert abs(b.cov_vz) <= eq.sigma_v * b.sigma_z
    # memoryless laws keep the old record
    assert (
        equivalent_linearisation(quarter_car(**P, damper=dampers.Linear(c=1500.0))).bouc_wen is None
    )


def test_bad_input():
    """A Bouc-Wen n != 1, a law without hysteresis and impossible moments are refused."""
    car = quarter_car(**P, damper=dampers.BoucWen(gamma=60.0, nu=40.0, A=4e4, n=2.0))
    with pytest.raises(ValueError, match=r"n must be 1 \[-\] \(only n = 1 has the closed form"):
        equivalent_linearisation(car)
    car = quarter_car(**P, damper=dampers.BoucWen(gamma=0.0, nu=0.0, A=4e4, n=1.0))
    with pytest.raises(ValueError, match="gamma or nu != 0"):
        equivalent_linearisation(car)
    with pytest.raises(ValueError, match=r"sigma_z must be finite and > 0 \[unit of z\]; got 0.0"):
        bouc_wen_coefficients(0.3, 0.0, 0.0, GAMMA, NU, A)
    with pytest.raises(ValueError, match=r"\|cov_vz\| <= sigma_v sigma_z"):
        bouc_wen_coefficients(0.3, 100.0, 31.0, GAMMA, NU, A)

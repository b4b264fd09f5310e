"""A passive damper law defined here, with no library edit, through equivalent linearisation.

The law is the quadratic (orifice) damper F = -c2 v |v|, a Component of this file. For a
Gaussian relative velocity of RMS σ its statistically equivalent viscous coefficient has
the closed form c_eq = E[|v|³] c2 / σ² = 2 sqrt(2/π) c2 σ. The full car and the half
truck take it at every corner; the equivalent linear vehicles are checked against long
simulations of the nonlinear ones on ISO 8608 class C roads (two coherent tracks for the
full car).
"""

import math
import warnings
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pytest

import suspopt as so
from suspopt.errors import SuspoptWarning
from suspopt.linear import equivalent_damping, equivalent_linearisation, rms, wheel_layout
from suspopt.models import Attachment, Component, ParamInfo, dampers, presets
from suspopt.road import iso8608, two_tracks


@dataclass(frozen=True)
class Quadratic(Component):
    """Orifice damper: F = -c2 v |v| on the upper body [N], c2 in N s²/m²."""

    c2: float

    def attach(self, defl, vel, ctx) -> Attachment:
        c2 = ctx.param("c2", self.c2, ParamInfo("N s²/m²", "quadratic damping coefficient"))
        return Attachment(force=-c2 * vel * ca.fabs(vel))


CAR_LAWS = {"FL": Quadratic(6000.0), "FR": Quadratic(6000.0), "RL": Quadratic(5000.0)}
CAR_LAWS["RR"] = Quadratic(5000.0)
TRUCK_LAWS = {"front": Quadratic(6e4), "rear": Quadratic(1.2e5), "trailer": Quadratic(6e4)}


def full_car():
    return so.full_car(**presets.MIDSIZE_CAR, dampers=CAR_LAWS)


def half_truck():
    return so.half_truck(**presets.TRACTOR_SEMITRAILER, dampers=TRUCK_LAWS)


def _simulate(model, road, seconds=130.0):
    """The nonlinear vehicle on the road at 20 m/s, its first 10 s dropped."""
    lay = wheel_layout(model)
    t = np.arange(0.0, seconds, 1e-3)
    w = road.at_speed(20.0, t, lay.offsets_m, tracks=lay.tracks, names=lay.labels)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SuspoptWarning)
        traj = so.simulate(model, t, w=w, substeps=2)
    return lambda out: np.std(traj[out][t > 10.0])


@pytest.mark.parametrize("make", [full_car, half_truck], ids=["full_car", "half_truck"])
def test_the_fixed_point_has_the_closed_form_of_the_quadratic_law(make):
    """At every corner c_eq = 2 sqrt(2/π) c2 σ_v, σ_v the equivalent vehicle's own."""
    model = make()
    laws = CAR_LAWS if model.name == "full_car" else TRUCK_LAWS
    eq = equivalent_linearisation(model, "C", 20.0)
    for corner, law in laws.items():
        sigma = eq.sigma_v[corner]
        # 80 Gauss-Hermite nodes on |v|³, not smooth at 0: 6e-5 off the closed form
        assert eq.c_eq[corner] == pytest.approx(
            2 * math.sqrt(2 / math.pi) * law.c2 * sigma, rel=5e-4
        ), corner
        assert eq.rms[f"damper_vel[{corner}]"] == pytest.approx(sigma, rel=1e-6), corner
        assert equivalent_damping(model, sigma, damper=corner) == pytest.approx(
            eq.c_eq[corner], rel=1e-6
        )
    # the equivalent model is the vehicle with viscous dampers of those coefficients
    if model.name == "full_car":
        c = {k: dampers.Linear(c=eq.c_eq[k]) for k in laws}
        ref = so.full_car(**presets.MIDSIZE_CAR, dampers=c)
    else:
        c = {k: dampers.Linear(c=eq.c_eq[k]) for k in laws}
        ref = so.half_truck(**presets.TRACTOR_SEMITRAILER, dampers=c)
    r = rms(ref, "C", 20.0)
    for out in ("body_acc", "pitch_acc", *(f"tyre_force[{k}]" for k in laws)):
        assert eq.rms[out] == pytest.approx(r[out], rel=1e-9), out


def test_full_car_against_a_long_nonlinear_simulation():
    """RMS of the equivalent full car vs 120 s of the nonlinear one on two coherent tracks.

    The error of statistical linearisation itself, as in the quarter-car test (8 % there
    for a 1:3 bilinear law). Measured: body and pitch accelerations -1 to -3 %, suspension
    deflections -2 %, tyre forces within 1 %; the 120 s record adds ~2 % scatter.
    """
    model = full_car()
    eq = equivalent_linearisation(model, "C", 20.0)
    sim = _simulate(model, two_tracks("C", 2800.0, 0.05, track_m=1.5, seed=5))
    outs = ["body_acc", "pitch_acc", "roll_acc"]
    for c in CAR_LAWS:
        outs += [f"susp_defl[{c}]", f"tyre_force[{c}]", f"damper_vel[{c}]"]
    for out in outs:
        assert eq.rms[out] == pytest.approx(sim(out), rel=0.08), out


def test_half_truck_against_a_long_nonlinear_simulation():
    """RMS of the equivalent half truck vs 120 s of the nonlinear one on one track.

    Measured: trailer accelerations -2 to -3 %, deflections, tyre forces, damper
    velocities and the fifth-wheel force -1 to -4 %: 8 % as in the quarter-car test. The
    tractor's heave and pitch accelerations come out -8 % and -10 %, the method's own error:
    the part of the law that no viscous coefficient captures, F + c_eq v (uncorrelated with
    v, std sqrt(3 - 8/π) c2 σ² ≈ 1.9 kN front and 4.0 kN rear here), is broad-band and acts
    on the light, heavily damped tractor body directly (with half these c2 it reaches
    -17 %). 15 % for those two leaves room for it and the record's ~2 % scatter.
    """
    model = half_truck()
    eq = equivalent_linearisation(model, "C", 20.0)
    assert eq.c_eq["fifth_wheel"] == 0.0  # the default fifth wheel: c5 = 0, no damping
    sim = _simulate(model, iso8608("C", 2800.0, 0.05, seed=5))
    for out in ("body_acc", "pitch_acc"):
        assert eq.rms[out] == pytest.approx(sim(out), rel=0.15), out
    outs = ["trailer_acc", "trailer_pitch_acc", "fifth_wheel_force"]
    for c in TRUCK_LAWS:
        outs += [f"susp_defl[{c}]", f"tyre_force[{c}]", f"damper_vel[{c}]"]
    for out in outs:
        assert eq.rms[out] == pytest.approx(sim(out), rel=0.08), out

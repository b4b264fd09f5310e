"""New components written outside the library work everywhere without a library edit.

Two parts, each self-contained under its heading: a new semi-active damper (an
electro-rheological damper, one class) through every classic law, both MPCs, the Kalman
observer and ``control.evaluate`` on the quarter car and the full car; and a new passive law
(a quadratic orifice damper, one class) through equivalent linearisation on the full car and
the half truck.
"""


# =======================================================================================
# A new semi-active damper: an electro-rheological damper defined here, as one class
# =======================================================================================
#
# The law (illustrative, in the spirit of ER dampers' Bingham models): the force on the
# body is F = -(c0 v + a E_f² tanh(v / v0)), E_f the field the fluid sees [kV/mm], which
# follows the commanded field E in [0, E_max] with a first-order lag tau. The band at
# velocity v runs from -c0 v (no field) to -(c0 v + a E_max² tanh(v / v0)) (full field).
# With ``law="linear"`` the field adds a viscous coefficient instead, F = -(c0 + a E_f) v:
# with c0 = c_min and a E_max = c_max - c_min that is exactly SemiActive(c_min, c_max, tau)
# with the field in place of the coefficient, the reference the closed loops must
# reproduce. Everything the tests assert comes from these closed forms (numpy), or from
# that SemiActive damper's runs.

import math
import warnings
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pytest

import suspopt as so
from suspopt.control import (
    ADD,
    ClippedLQR,
    Groundhook,
    Hybrid,
    KalmanObserver,
    Observed,
    Passive,
    PowerDriven,
    Skyhook,
    evaluate,
)
from suspopt.errors import SuspoptWarning
from suspopt.linear import equivalent_damping, equivalent_linearisation, rms, wheel_layout
from suspopt.models import Attachment, Component, ParamInfo, dampers, full_car, presets, quarter_car
from suspopt.models.channels import REQUEST, V_GUARD, VELOCITY, ActuatorChannel, Lag
from suspopt.models.presets import MIDSIZE_CAR
from suspopt.models.semiactive import SemiActive
from suspopt.mpc import MPCConfig, NMPCConfig, NonlinearMPC, SemiActiveMPC
from suspopt.road import iso8608, two_tracks


@dataclass(frozen=True)
class ERDamper(Component):
    """Electro-rheological damper commanded by its field E [kV/mm] (test component)."""

    c0: float = 400.0  # N s/m, the fluid's viscous part
    a: float = 100.0  # N/(kV/mm)² (tanh law) or N s/(m kV/mm) (linear law)
    v0: float = 0.1  # m/s, the yield smoothing velocity
    E_max: float = 4.0  # kV/mm
    tau: float = 0.0  # s
    law: str = "tanh"

    def _field_force(self, v, E, a, v0):
        if self.law == "linear":
            return a * E * v
        return a * E**2 * ca.tanh(v / v0)

    def attach(self, defl, vel, ctx):
        c0 = ctx.param("c0", self.c0, ParamInfo("N s/m", "ER viscous coefficient", 0, False))
        a = ctx.param("a", self.a, ParamInfo("-", "ER field gain"))
        v0 = ctx.param("v0", self.v0, ParamInfo("m/s", "ER yield smoothing velocity"))
        E_max = ctx.param("E_max", self.E_max, ParamInfo("kV/mm", "largest field"))
        E = ctx.input("u")
        v = VELOCITY

        def clip(x):
            return ca.fmin(ca.fmax(x, 0.0), E_max)

        roles = {"E_max": E_max}
        lag, rhs, E_eff = None, (), clip(E)
        if self.tau > 0.0:
            tau = ctx.param("tau", self.tau, ParamInfo("s", "field response time constant"))
            roles["tau"] = tau
            s = ctx.state("E_er")
            lag = Lag(s, clip(E), tau)
            rhs, E_eff = (lag.rhs(vel),), clip(s)
        # the field that realises a force request, and a level (position in the band)
        inverse = {}
        if self.law == "linear":  # and a coefficient, c0 + a E
            c_req = -REQUEST * v / ca.fmax(v**2, V_GUARD**2)
            E_force = clip((c_req - c0) / a)
            E_level = ca.fmin(ca.fmax(REQUEST, 0.0), 1.0) * E_max
            inverse["coefficient"] = clip((REQUEST - c0) / a)
        else:
            t = ca.tanh(v / v0)
            g = ca.tanh(V_GUARD / v0)
            yield_req = (-REQUEST - c0 * v) * t / ca.fmax(t * t, g * g)
            E_force = ca.sqrt(ca.fmin(ca.fmax(yield_req / a, 0.0), E_max**2))
            E_level = ca.sqrt(ca.fmin(ca.fmax(REQUEST, 0.0), 1.0)) * E_max
        channel = ActuatorChannel(
            symbol=E,
            command="field",
            unit="kV/mm",
            vel=vel,
            force_law=-(c0 * v + self._field_force(v, E_eff, a, v0)),
            soft_law=-c0 * v,
            hard_law=-(c0 * v + self._field_force(v, E_max, a, v0)),
            requested_law=-(c0 * v + self._field_force(v, E, a, v0)),
            inverse={**inverse, "force": E_force, "level": E_level},
            lower=0.0,
            upper=E_max,
            lag=lag,
            roles=roles,
        )
        return channel.attachment(state_rhs=rhs)


QC = {"ms": 250.0, "mu": 35.0, "ks": 16e3, "kt": 160e3}
FULL = dict(MIDSIZE_CAR)
ER = ERDamper()
LAWS = [
    Passive(c=1500.0),
    Skyhook(),
    Skyhook(mode="on_off"),
    Groundhook(),
    Groundhook(mode="on_off"),
    Hybrid(),
    ADD(),
    PowerDriven(),
    ClippedLQR(),
]
SPEED = 20.0


def er_band(v, d=ER):
    """The ER damper's band [N] from its closed form: (lower, upper) ends at velocity v."""
    soft = -d.c0 * v
    hard = -(d.c0 * v + d.a * d.E_max**2 * np.tanh(v / d.v0))
    return np.minimum(soft, hard), np.maximum(soft, hard)


def check_inside(run, d=ER, tol=1e-7):
    lo, hi = er_band(run.velocity, d)
    assert np.all(run.realised >= lo - tol), run.controller
    assert np.all(run.realised <= hi + tol), run.controller
    assert np.all(run.realised * run.velocity <= 1e-9), run.controller  # only dissipates
    assert run.metrics["max_band_distance_N"] < 1e-7, run.controller


def test_the_channel_is_declared_and_collected():
    car = quarter_car(**QC, damper=ERDamper(tau=0.01))
    (ch,) = car.channels
    assert (ch.input, ch.command, ch.unit, ch.lag_state) == ("u", "field", "kV/mm", "E_er")
    assert (ch.force, ch.velocity, ch.soft, ch.hard) == (
        "damper_force",
        "damper_vel",
        "damper_force_soft",
        "damper_force_hard",
    )
    assert dict(ch.params) == {"E_max": "E_max", "tau": "tau"} and not ch.coefficient_band
    assert [c.name for c in car.constraints] == [
        "semi_active[u].field.lower",
        "semi_active[u].field.upper",
    ]
    fc = full_car(**FULL, dampers=ER)
    assert [c.input for c in fc.channels] == ["u[FL]", "u[FR]", "u[RL]", "u[RR]"]
    assert [c.corner for c in fc.channels] == ["FL", "FR", "RL", "RR"]


def test_every_classic_law_keeps_the_er_damper_in_its_band_on_the_quarter_car():
    car = quarter_car(**QC, damper=ERDamper(tau=0.005))
    ev = evaluate(car, LAWS, road=iso8608("C", 40.0, 0.05, seed=3), speed_mps=SPEED, duration_s=0.4)
    for run in ev.runs:
        check_inside(run)
        E = run.trajectory.u[0]
        assert np.all((E >= 0.0) & (E <= ER.E_max)), run.controller  # the field's range
    assert np.ptp(ev.run("Skyhook on-off").trajectory.u[0]) == pytest.approx(ER.E_max)


def test_a_force_request_inside_the_band_is_the_force_realised():
    """Without a lag, the field the conversion picks realises the request exactly."""
    car = quarter_car(**QC, damper=ER)
    for law in (Skyhook(c_sky=2500.0), ClippedLQR(), Hybrid()):
        run = evaluate(
            car, law, road=iso8608("C", 40.0, 0.05, seed=5), speed_mps=SPEED, duration_s=0.4
        ).runs[0]
        req, F, v = run.commands[0], run.realised[0, :-1], run.velocity[0, :-1]
        lo, hi = er_band(v)
        inside = (req > lo + 1.0) & (req < hi - 1.0) & (np.abs(v) > 1e-3)
        assert inside.sum() > 20, law.label
        np.testing.assert_allclose(F[inside], req[inside], rtol=1e-9, atol=1e-6)
        # outside it, the nearest end of the band
        low, high = (req < lo - 1.0), (req > hi + 1.0)
        np.testing.assert_allclose(F[low], lo[low], atol=1e-6)
        np.testing.assert_allclose(F[high], hi[high], atol=1e-6)


def _twin(c_min=300.0, c_max=4000.0, tau=0.01, E_max=4.0):
    """The ER damper with the linear law and SemiActive(c_min, c_max, tau): the same car."""
    er = ERDamper(c0=c_min, a=(c_max - c_min) / E_max, E_max=E_max, tau=tau, law="linear")
    return er, SemiActive(c_min=c_min, c_max=c_max, tau=tau)


@pytest.mark.parametrize("build", ["quarter", "full"])
def test_an_er_damper_configured_as_a_linear_band_reproduces_that_dampers_runs(build):
    er, sa = _twin()
    if build == "quarter":
        cars = [quarter_car(**QC, damper=d) for d in (er, sa)]
        road, laws, T = iso8608("C", 40.0, 0.05, seed=2), LAWS, 0.3
    else:
        cars = [full_car(**FULL, dampers=d) for d in (er, sa)]
        road = two_tracks("C", 40.0, 0.05, track_m=1.5, seed=2)
        laws, T = [Skyhook(), ADD(), ClippedLQR()], 0.2
    runs = [evaluate(c, laws, road=road, speed_mps=SPEED, duration_s=T).runs for c in cars]
    for r_er, r_sa in zip(*runs, strict=True):
        scale = np.max(np.abs(r_sa.realised))
        np.testing.assert_allclose(r_er.realised, r_sa.realised, atol=1e-6 * scale)
        acc_er, acc_sa = r_er.trajectory["body_acc"], r_sa.trajectory["body_acc"]
        np.testing.assert_allclose(acc_er, acc_sa, atol=1e-6 * np.max(np.abs(acc_sa)))
        # the field is the coefficient above c_min in units of (c_max - c_min) / E_max
        c = r_sa.trajectory.u
        E = r_er.trajectory.u
        expect = np.clip((np.clip(c, 300.0, 4000.0) - 300.0) / (3700.0 / 4.0), 0.0, 4.0)
        np.testing.assert_allclose(E, expect, atol=1e-5 * 4.0)


@pytest.mark.parametrize("build", ["quarter", "full"])
def test_both_mpcs_drive_the_er_damper(build):
    if build == "quarter":
        car = quarter_car(**QC, damper=ERDamper(tau=0.005))
        road = iso8608("C", 40.0, 0.05, seed=4)
    else:
        car = full_car(**FULL, dampers=ERDamper(tau=0.005))
        road = two_tracks("C", 40.0, 0.05, track_m=1.5, seed=4)
    ctrls = [
        SemiActiveMPC(car, config=MPCConfig(horizon=5)),
        NonlinearMPC(car, config=NMPCConfig(horizon=4, method="rti")),
    ]
    ev = evaluate(car, ctrls, road=road, speed_mps=SPEED, duration_s=0.1)
    for run in ev.runs:
        check_inside(run)
        E = run.trajectory.u
        assert np.all((E >= 0.0) & (E <= ER.E_max)), run.controller
        assert run.fallbacks == 0, run.controller
    plan = NonlinearMPC(car, config=NMPCConfig(horizon=4)).plan()
    assert np.all((plan.commands >= 0.0) & (plan.commands <= ER.E_max))


@pytest.mark.parametrize("build", ["quarter", "full"])
def test_the_observer_drives_the_er_damper(build):
    noise = {"body_acc": 0.3, "susp_defl": 2e-3}
    if build == "quarter":
        car = quarter_car(**QC, damper=ERDamper(tau=0.005))
        road = iso8608("C", 60.0, 0.05, seed=1)
        ctrls = [Observed(ClippedLQR(), KalmanObserver(noise, speed_mps=SPEED))]
        ctrls.append(Observed(Skyhook(mode="on_off"), KalmanObserver(noise, speed_mps=SPEED)))
        ctrls.append(ClippedLQR())
    else:
        car = full_car(**FULL, dampers=ERDamper(tau=0.005))
        road = two_tracks("C", 60.0, 0.05, track_m=1.5, seed=1)
        ctrls = [Observed(ClippedLQR(), KalmanObserver(noise, speed_mps=SPEED))]
    ev = evaluate(
        car, ctrls, road=road, speed_mps=SPEED, duration_s=0.3, sensor_noise=noise, seed=2
    )
    for run in ev.runs:
        check_inside(run)
        assert 0.2 < run.metrics["body_acc_rms"] < 3.0, run.controller  # a sane ride


def test_the_er_twin_of_a_band_damper_is_observed_as_that_damper():
    """The filter models the ER twin exactly as the band damper: the same closed loop."""
    er, sa = _twin(tau=0.0)
    noise = {"body_acc": 0.3, "susp_defl": 2e-3}
    road = iso8608("C", 60.0, 0.05, seed=6)
    runs = [
        evaluate(
            quarter_car(**QC, damper=d),
            Observed(ClippedLQR(), KalmanObserver(noise, speed_mps=SPEED)),
            road=road,
            speed_mps=SPEED,
            duration_s=0.3,
            sensor_noise=noise,
            seed=3,
        ).runs[0]
        for d in (er, sa)
    ]
    scale = np.max(np.abs(runs[1].realised))
    np.testing.assert_allclose(runs[0].realised, runs[1].realised, atol=1e-6 * scale)


# =======================================================================================
# A new passive law: the quadratic (orifice) damper defined here, as one class
# =======================================================================================
#
# A passive damper law defined here, with no library edit, through equivalent linearisation.
#
# The law is the quadratic (orifice) damper F = -c2 v |v|, a Component of this file. For a
# Gaussian relative velocity of RMS σ its statistically equivalent viscous coefficient has
# the closed form c_eq = E[|v|³] c2 / σ² = 2 sqrt(2/π) c2 σ. The full car and the half
# truck take it at every corner; the equivalent linear vehicles are checked against long
# simulations of the nonlinear ones on ISO 8608 class C roads (two coherent tracks for the
# full car).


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


def quadratic_full_car():
    return so.full_car(**presets.MIDSIZE_CAR, dampers=CAR_LAWS)


def quadratic_half_truck():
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


@pytest.mark.parametrize(
    "make", [quadratic_full_car, quadratic_half_truck], ids=["full_car", "half_truck"]
)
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
    model = quadratic_full_car()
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
    model = quadratic_half_truck()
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

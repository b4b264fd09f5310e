"""Closed-loop evaluation: the plant is the model, the forces are admissible, the table adds up."""

from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import suspopt as so
from suspopt.control import (
    ADD,
    ClippedLQR,
    Controller,
    Groundhook,
    Hybrid,
    Passive,
    Plant,
    Policy,
    PowerDriven,
    Skyhook,
    Weights,
    evaluate,
    format_table,
)
from suspopt.linear import weight_time_history
from suspopt.models import dampers, full_car, quarter_car
from suspopt.models.semiactive import SemiActive, band
from suspopt.mpc import MPCConfig, NMPCConfig, NonlinearMPC, SemiActiveMPC
from suspopt.road import bump, flat, iso8608
from tests.models.test_vehicles import CAR as FULL

QC = dict(ms=250.0, mu=35.0, ks=16e3, kt=160e3)
C_MIN, C_MAX = 300.0, 4000.0
ROAD = iso8608("C", 120.0, 0.05, seed=4)


def qc(**kw):
    return quarter_car(**QC, damper=SemiActive(c_min=C_MIN, c_max=C_MAX, **kw))


def test_passive_run_equals_simulate_of_the_linear_damper():
    """The closed loop with a constant coefficient is suspopt.simulate of Linear(c) on
    the same road samples (an independent path: the compiled fixed-step loop).
    """
    ev = evaluate(qc(), Passive(c=1500.0), road=ROAD, speed_mps=20.0, duration_s=1.0)
    run = ev.runs[0]
    traj = run.trajectory
    w = {n: traj[n] for n in ("zr", "zr_dot")}
    lin = so.simulate(
        quarter_car(**QC, damper=dampers.Linear(c=1500.0)),
        traj.t,
        w=w,
        x0=traj.x[:, 0],
        method="rk4",
    )
    for name in ("body_acc", "susp_defl", "tyre_force", "damper_force"):
        np.testing.assert_allclose(traj[name], lin[name], rtol=1e-9, atol=1e-9)
    # table entries from the histories (Wk weighting by suspopt.linear, energy ∫ c v² dt)
    r = run.metrics
    assert r["body_acc_rms"] == pytest.approx(np.sqrt(np.mean(lin["body_acc"] ** 2)))
    aw = weight_time_history(lin["body_acc"], lin.t, "Wk")
    assert r["body_acc_w_rms"] == pytest.approx(np.sqrt(np.mean(aw**2)))
    v = lin["damper_vel"]
    assert r["energy_J"] == pytest.approx(np.trapezoid(1500.0 * v**2, lin.t), rel=1e-9)
    static = (250.0 + 35.0) * 9.80665
    assert r["tyre_load_rms_ratio"] == pytest.approx(
        np.sqrt(np.mean(lin["tyre_force"] ** 2)) / static
    )
    assert r["susp_defl_peak"] == pytest.approx(np.max(np.abs(lin["susp_defl"])))


def test_requested_and_realised_forces():
    """Force-commanded damper: realised = projection of the request at every sample;
    coefficient-commanded: realised = -clip(c) v while the request is -c v.
    """
    ev = evaluate(
        qc(command="force"), Skyhook(c_sky=8000.0), road=ROAD, speed_mps=20.0, duration_s=1.0
    )
    run = ev.runs[0]
    lo, hi = band(run.velocity, C_MIN, C_MAX)
    np.testing.assert_allclose(run.realised, np.clip(run.requested, lo, hi), atol=1e-9)
    assert np.any(np.abs(run.realised - run.requested) > 1.0)  # the projection did act
    ev = evaluate(qc(), Skyhook(mode="on_off"), road=ROAD, speed_mps=20.0, duration_s=1.0)
    run = ev.runs[0]
    level = run.commands[0]  # on-off: 1 hard, 0 soft
    assert set(np.unique(level)) <= {0.0, 1.0}
    c_held = np.append(C_MIN + level * (C_MAX - C_MIN), C_MIN + level[-1] * (C_MAX - C_MIN))
    np.testing.assert_allclose(run.realised[0], -c_held * run.velocity[0], atol=1e-9)
    np.testing.assert_allclose(run.requested[0], run.realised[0], atol=1e-9)


def test_table_roads_and_names():
    roads = [ROAD, flat(120.0, 0.05).with_event(30.0, bump(1.0, 0.04))]
    ev = evaluate(
        qc(),
        {"soft": Passive(c=C_MIN), "sky": Skyhook()},
        road=roads,
        speed_mps=25.0,
        duration_s=0.5,
        weights=Weights(),
    )
    assert [(r["controller"], r["road"]) for r in ev.table] == [
        ("soft", ROAD.label),
        ("soft", roads[1].label),
        ("sky", ROAD.label),
        ("sky", roads[1].label),
    ]
    assert ev.run("sky", 1).road == roads[1].label
    assert "cost" in ev.table[0] and ev.table[0]["fallbacks"] == 0
    text = format_table(ev.table)
    assert text.splitlines()[0].startswith("controller") and "body_acc_rms [m/s²]" in text
    with pytest.raises(KeyError, match="available: soft, sky"):
        ev.run("mpc")


def test_full_car_with_four_dampers():
    car = full_car(
        **FULL,
        m2=80.0,
        J_beta2=60.0,
        E=1.5,
        dampers=SemiActive(c_min=300.0, c_max=4000.0, tau=0.01),
    )
    road = so.road.two_tracks("C", 100.0, 0.05, track_m=1.5, seed=2)
    ev = evaluate(
        car,
        [Skyhook(), SemiActiveMPC(car, config=MPCConfig(horizon=10))],
        road=road,
        speed_mps=20.0,
        duration_s=0.3,
    )
    for run in ev.runs:
        assert run.realised.shape == (4, 301)
        assert run.metrics["max_band_distance_N"] <= 1e-9


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(duration_s=0.0105), "whole number"),
        (dict(record_dt=0.0007), "whole multiple"),
        (dict(speed_mps=-1.0), "speed_mps must be finite and > 0"),
        (dict(duration_s=100.0), "outside the profile"),
    ],
)
def test_bad_input(kwargs, match):
    args = dict(road=ROAD, speed_mps=20.0, duration_s=0.1)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        evaluate(qc(), Skyhook(dt=0.002), **args)


def test_bad_types():
    with pytest.raises(TypeError, match="controllers"):
        evaluate(qc(), ["skyhook"], road=ROAD, speed_mps=20.0, duration_s=0.1)
    with pytest.raises(TypeError, match="RoadProfile"):
        evaluate(qc(), Skyhook(), road=np.zeros(10), speed_mps=20.0, duration_s=0.1)
    with pytest.raises(ValueError, match="no semi-active damper"):
        evaluate(
            quarter_car(**QC, damper=dampers.Linear(c=1.0)),
            Skyhook(),
            road=ROAD,
            speed_mps=20.0,
            duration_s=0.1,
        )


CONTROLLERS = [
    Skyhook(),
    Skyhook(mode="on_off"),
    Groundhook(),
    Groundhook(mode="on_off"),
    Hybrid(),
    ADD(),
    PowerDriven(),
    ClippedLQR(),
]


@settings(max_examples=12)
@given(
    road_class=st.sampled_from("ABCD"),
    seed=st.integers(0, 2**16),
    speed=st.floats(10.0, 30.0),
    ms=st.floats(150.0, 600.0),
    ks=st.floats(8e3, 6e4),
    c_min=st.floats(0.0, 1e3),
    span=st.floats(200.0, 8e3),
    tau=st.sampled_from([0.0, 0.005, 0.02]),
    command=st.sampled_from(["coefficient", "force"]),
)
def test_every_controller_only_ever_realises_admissible_forces(
    road_class, seed, speed, ms, ks, c_min, span, tau, command
):
    """Acceptance: F v <= 1e-9 and c_min v² - eps <= -F v <= c_max v² + eps at every
    sample of every run, for every controller, any road and any parameters.
    """
    c_max = c_min + span
    car = quarter_car(
        ms=ms,
        mu=40.0,
        ks=ks,
        kt=2e5,
        damper=SemiActive(c_min=c_min, c_max=c_max, tau=tau, command=command),
    )
    road = iso8608(road_class, 30.0, 0.05, seed=seed)
    mpc = SemiActiveMPC(car, config=MPCConfig(horizon=8))
    nmpc = NonlinearMPC(car, config=NMPCConfig(horizon=8))
    passive = Passive(c=c_min + 0.5 * span)  # a passive setting must lie in the band
    ctrls = [passive, *CONTROLLERS, mpc, nmpc]
    ev = evaluate(car, ctrls, road=road, speed_mps=speed, duration_s=0.4)
    for run in ev.runs:
        F, v = run.realised, run.velocity
        eps = 1e-9 * (1.0 + c_max * v**2)
        assert np.all(F * v <= 1e-9), run.controller
        assert np.all(c_min * v**2 - eps <= -F * v), run.controller
        assert np.all(-F * v <= c_max * v**2 + eps), run.controller
        assert run.metrics["max_band_distance_N"] <= 1e-9 * (1 + c_max), run.controller


def test_half_car_and_half_truck():
    """Every corner builder takes the damper; the laws and both MPCs run on each."""
    from suspopt.models import half_car
    from suspopt.models.half_truck import half_truck
    from tests.models.test_half_truck import TRUCK

    sa = SemiActive(c_min=300.0, c_max=4000.0)
    hc = half_car(
        m=1200.0,
        J=2000.0,
        m1=40.0,
        m2=40.0,
        a=1.2,
        b=1.5,
        k1=30e3,
        k2=25e3,
        k01=200e3,
        k02=200e3,
        damper_front=sa,
        damper_rear=sa,
    )
    st = SemiActive(c_min=5e3, c_max=6e4)
    tr = half_truck(**TRUCK, dampers={"front": dampers.Linear(c=1e4), "rear": st, "trailer": st})
    for car, n in ((hc, 2), (tr, 2)):
        ctrls = [
            Hybrid(c_sky=3e4),
            PowerDriven(),
            SemiActiveMPC(car, config=MPCConfig(horizon=5)),
            NonlinearMPC(car, config=NMPCConfig(horizon=5)),
        ]
        ev = evaluate(
            car, ctrls, road=iso8608("C", 100.0, 0.05, seed=1), speed_mps=20.0, duration_s=0.2
        )
        for run in ev.runs:
            assert run.realised.shape[0] == n
            assert run.metrics["max_band_distance_N"] <= 1e-9
            assert run.fallbacks == 0


# ------------------------------------------------------------------------ sensor noise
@dataclass(frozen=True, kw_only=True)
class _Recorder(Controller):
    """A constant coefficient that logs every (y, x, w now) it is called with."""

    c: float = 1500.0
    dt: float = 1e-3
    log: list = field(default_factory=list, compare=False)
    _KIND = "coefficient"

    def bind(self, plant):
        self.log.clear()

        def law(t, y, x, w):
            self.log.append((np.array(y), np.array(x), np.array(w[:, 0])))
            return np.full(plant.n_channels, self.c)

        return Policy("coefficient", self.dt, law)


def _noise_seen(rec, plant):
    """y seen minus the noise-free measurement of the true state with the input in force
    (zero before the first command, then the constant c), per sample."""
    out = []
    for k, (y, x, w) in enumerate(rec.log):
        u = np.zeros(1) if k == 0 else np.array([rec.c])
        out.append(y - np.asarray(plant.measure(x, u, w, plant.p)).ravel())
    return np.array(out)


def test_sensor_noise_has_the_requested_std_and_is_shared_by_the_controllers():
    car = qc()
    plant = Plant(car)
    a, b = _Recorder(), _Recorder(dt=2e-3)
    noise = {"body_acc": 0.2, "damper_vel": 0.01}
    ev = evaluate(
        car, {"a": a, "b": b}, road=ROAD, speed_mps=20.0, duration_s=4.0, sensor_noise=noise, seed=3
    )
    na, nb = _noise_seen(a, plant), _noise_seen(b, plant)
    assert na.shape == (4000, len(plant.measurement_names))
    for name, std in noise.items():
        i = plant.measurement_names.index(name)
        # 4000 independent draws: the sample std within 5 % (3 standard errors), mean ~ 0
        assert np.std(na[:, i]) == pytest.approx(std, rel=0.05)
        assert abs(np.mean(na[:, i])) < 4 * std / np.sqrt(4000)
        assert abs(np.corrcoef(na[1:, i], na[:-1, i])[0, 1]) < 0.1  # white
        # the slower controller sees the same realisation at its own instants
        np.testing.assert_array_equal(nb[:, i], na[::2, i])
    quiet = [i for i, n in enumerate(plant.measurement_names) if n not in noise]
    np.testing.assert_allclose(na[:, quiet], 0.0, atol=1e-9)
    # the recorded truth is the noise-free run (a constant coefficient ignores y)
    clean = evaluate(car, {"a": _Recorder()}, road=ROAD, speed_mps=20.0, duration_s=4.0)
    np.testing.assert_array_equal(ev.run("a").trajectory.x, clean.run("a").trajectory.x)
    # reproducible by seed, different for another seed
    again = _Recorder()
    evaluate(car, again, road=ROAD, speed_mps=20.0, duration_s=0.2, sensor_noise=noise, seed=3)
    np.testing.assert_array_equal(_noise_seen(again, plant), na[:200])
    evaluate(car, again, road=ROAD, speed_mps=20.0, duration_s=0.2, sensor_noise=noise, seed=4)
    assert not np.allclose(_noise_seen(again, plant), na[:200])


def test_sensor_noise_names_without_corner():
    """A name without its corner applies to every corner; a full name wins over it."""
    from suspopt.control.observer import resolve_signals

    names = ("body_acc", "sprung_acc[FL]", "sprung_acc[FR]", "susp_defl[FL]")
    got = resolve_signals(
        "evaluate", "sensor_noise", {"sprung_acc": 0.1, "sprung_acc[FR]": 0.3}, names
    )
    assert got == {1: 0.1, 2: 0.3}


@pytest.mark.parametrize(
    "noise, error, match",
    [
        ({"z_b": 0.1}, ValueError, "unknown sensor_noise signal 'z_b'; available: body_acc"),
        ({"body_acc": -0.1}, ValueError, r"sensor_noise\['body_acc'\] must be"),
        ({"body_acc": float("nan")}, ValueError, r"sensor_noise\['body_acc'\] must be"),
        ([0.1], TypeError, "sensor_noise must be a dict"),
    ],
)
def test_bad_sensor_noise(noise, error, match):
    with pytest.raises(error, match=match):
        evaluate(qc(), Skyhook(), road=ROAD, speed_mps=20.0, duration_s=0.1, sensor_noise=noise)


def test_bad_seed():
    with pytest.raises(TypeError, match=r"seed must be None or an integer in \[0, 4294967295\]"):
        evaluate(
            qc(),
            Skyhook(),
            road=ROAD,
            speed_mps=20.0,
            duration_s=0.1,
            sensor_noise={"body_acc": 0.1},
            seed=1.5,
        )


def test_a_plant_too_stiff_for_a_fixed_step_is_refused_up_front():
    """A 1 ns valve lag is a mode at 1e9 1/s: a million RK4 steps per millisecond, which
    would be unrolled symbolically (a hang); refused with the number and the cause."""
    car = quarter_car(**QC, damper=SemiActive(c_min=300.0, c_max=4000.0, tau=1e-9))
    with pytest.raises(ValueError, match=r"needs \d+ RK4 steps per record_dt = 0.001 s"):
        evaluate(car, Skyhook(), road=ROAD, speed_mps=20.0, duration_s=0.1)
    with pytest.raises(ValueError, match=r"substeps must be an integer in \[1, 1000\]"):
        evaluate(qc(), Skyhook(), road=ROAD, speed_mps=20.0, duration_s=0.1, substeps=5000)

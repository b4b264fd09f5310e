"""A vehicle built with ModelBuilder that declares its facts works like a shipped one.

The user's car is a two-axle "bicycle" pitch-plane car written from scratch (not with a
shipped builder); with the rear axle's values it also gives a quarter car. Oracles: the
shipped builders (an independent construction of the same equations), closed forms of the
static quantities, and the refusals of a vehicle that declares nothing.
"""

import math

import pytest

import suspopt as so
from suspopt import design
from suspopt.linear import equivalent_linearisation, layout_parameters, rms, wheel_layout
from suspopt.models import ParamInfo, dampers
from suspopt.models.builder import ModelBuilder
from suspopt.models.tyres import PointContact

G = 9.80665
QC = dict(ms=250.0, mu=35.0, ks=16e3, kt=160e3)


def user_quarter_car(damper, *, declare=True):
    """The quarter car of eq. 2.7, written by a user."""
    b = ModelBuilder("my_corner")
    ms = b.param("ms", QC["ms"], ParamInfo("kg", "body mass"))
    mu = b.param("mu", QC["mu"], ParamInfo("kg", "wheel mass"))
    ks = b.param("ks", QC["ks"], ParamInfo("N/m", "spring"))
    g = b.param("g", G, ParamInfo("m/s²", "gravity"))
    zs, vs, zu, vu = (b.state(n) for n in ("zs", "zs_dot", "zu", "zu_dot"))
    zr, vr = b.disturbance("zr"), b.disturbance("zr_dot")
    attach = b.damper if declare else b.attach
    d = attach(damper, zs - zu, vs - vu, lambda n: {"c": "cs"}.get(n, n))
    load = (ms + mu) * g
    b.static("tyre_force", load)
    t = b.attach(PointContact(kt=QC["kt"]), zu - zr, vu - vr, lambda n: n, preload=load)
    if declare:
        b.wheels((None,), (0.0,))
        b.corner(None, spring="ks", tyre="kt", unsprung_mass=mu, static_load="tyre_force")

    def dynamics(smooth):
        F = -ks * (zs - zu) + d.force
        acc_s, acc_u = F / ms, (t.force - F) / mu
        outs = {"body_acc": acc_s, "susp_defl": zs - zu, "tyre_force": t.force}
        outs.update({"damper_force": d.force, "damper_vel": vs - vu})
        return [vs, acc_s, vu, acc_u], outs

    return b.build(dynamics)


HC = dict(m=1200.0, J=2000.0, m1=40.0, m2=45.0, a=1.2, b=1.5, k1=30e3, k2=25e3)
HC.update(k01=200e3, k02=210e3)


def user_pitch_car(front, rear):
    """A pitch-plane car (eq. 2.9, ISO 8855 pitch) written by a user, wheels a + b apart."""
    b = ModelBuilder("my_pitch_car")
    P = {k: b.param(k, v, ParamInfo("-", k)) for k, v in HC.items() if not k.startswith("k0")}
    g = b.param("g", G, ParamInfo("m/s²", "gravity"))
    z, vz, th, vth = (b.state(n) for n in ("z", "z_dot", "alpha", "alpha_dot"))
    arms = {"front": -P["a"], "rear": P["b"]}
    L = P["a"] + P["b"]
    loads = {"front": P["m"] * g * P["b"] / L + P["m1"] * g}
    loads["rear"] = P["m"] * g * P["a"] / L + P["m2"] * g
    parts = {}
    for i, (c, comp) in enumerate((("front", front), ("rear", rear)), start=1):
        zu, vu = b.state(f"zu[{c}]"), b.state(f"zu_dot[{c}]")
        zr, vr = b.disturbance(f"zr[{c}]"), b.disturbance(f"zr_dot[{c}]")
        defl, vel = z + arms[c] * th - zu, vz + arms[c] * vth - vu
        d = b.damper(comp, defl, vel, lambda n, c=c: f"{n}[{c}]", corner=c)
        b.static(f"tyre_force[{c}]", loads[c])
        tyre = PointContact(kt=HC[f"k0{i}"])
        t = b.attach(tyre, zu - zr, vu - vr, {"kt": f"k0{i}", "ct": f"c0{i}"}.get,
                     corner=c, preload=loads[c])  # fmt: skip
        b.corner(c, spring=f"k{i}", tyre=f"k0{i}", unsprung_mass=P[f"m{i}"],
                 static_load=f"tyre_force[{c}]")  # fmt: skip
        parts[c] = (zu, vu, defl, vel, d, t, P[f"k{i}"], P[f"m{i}"])
    b.wheels(("front", "rear"), (0.0, L))

    def dynamics(smooth):
        force = moment = 0
        rhs, outs = [], {}
        for c, (_, vu, defl, vel, d, t, k, mu) in parts.items():
            F = -k * defl + d.force
            force, moment = force + F, moment + arms[c] * F
            rhs += [vu, (t.force - F) / mu]
            outs.update({f"susp_defl[{c}]": defl, f"tyre_force[{c}]": t.force})
            outs.update({f"damper_force[{c}]": d.force, f"damper_vel[{c}]": vel})
        acc, acc_th = force / P["m"], moment / P["J"]
        return [vz, acc, vth, acc_th, *rhs], {"body_acc": acc, "pitch_acc": acc_th, **outs}

    return b.build(dynamics, corners=("front", "rear"))


def shipped_pitch_car(front, rear):
    return so.half_car(**HC, damper_front=front, damper_rear=rear)


def test_user_quarter_car_matches_the_shipped_one():
    mine = user_quarter_car(dampers.Linear(c=1500.0))
    ship = so.quarter_car(**QC, damper=dampers.Linear(c=1500.0))
    assert wheel_layout(mine) == wheel_layout(ship)
    a = rms(mine, "C", 20.0, weighting={"body_acc": "Wk"})
    b = rms(ship, "C", 20.0, weighting={"body_acc": "Wk"})
    for out in ("body_acc", "body_acc_w", "susp_defl", "tyre_force", "damper_vel"):
        assert a[out] == pytest.approx(b[out], rel=1e-10), out
    # design: static quantities by closed forms (spring carries ms g; ride rate in series)
    q = design.DesignProblem(
        mine, {"ks": (1e4, 3e4)}, "body_acc_w", report=("static_deflection", "ride_frequency_hz")
    ).evaluate()
    K = QC["ks"] * QC["kt"] / (QC["ks"] + QC["kt"])
    assert q["static_deflection"] == pytest.approx(QC["ms"] * G / QC["ks"], rel=1e-12)
    assert q["ride_frequency_hz"] == pytest.approx(math.sqrt(K / QC["ms"]) / (2 * math.pi))
    assert q["body_acc_w"] == pytest.approx(b["body_acc_w"], rel=1e-8)


def test_user_quarter_car_equivalent_linearisation_matches_the_shipped_one():
    law = dampers.Coulomb(F0=200.0, v_eps=0.02)
    mine = equivalent_linearisation(user_quarter_car(law), "C", 20.0)
    ship = equivalent_linearisation(so.quarter_car(**QC, damper=law), "C", 20.0)
    assert mine.c_eq == pytest.approx(ship.c_eq, rel=1e-7)
    assert mine.rms["body_acc"] == pytest.approx(ship.rms["body_acc"], rel=1e-7)


def test_user_pitch_car_matches_the_shipped_half_car():
    """Wheelbase delay, layout parameters, PSD design check, statics, linearisation."""
    lin = dampers.Linear(c=2000.0)
    mine, ship = user_pitch_car(lin, lin), shipped_pitch_car(lin, lin)
    over = {"a": 1.4}
    assert wheel_layout(mine, over).offsets_m == pytest.approx((0.0, 2.9), rel=1e-15)
    assert layout_parameters(mine) == ("a", "b")
    a = rms(mine, "C", 15.0, method="psd")
    b = rms(ship, "C", 15.0, method="psd")
    for out in ("body_acc", "pitch_acc", "susp_defl[rear]", "tyre_force[front]"):
        assert a[out] == pytest.approx(b[out], rel=1e-9), out
    with pytest.raises(ValueError, match="a, b set the wheelbase delays"):
        design.DesignProblem(mine, {"a": (1.0, 1.4), "b": (1.2, 1.6)}, "body_acc")
    q = design.DesignProblem(mine, {"k1": (1e4, 5e4)}, "static_deflection[front]").evaluate()
    spring_load = HC["m"] * G * HC["b"] / (HC["a"] + HC["b"])  # the body's share at the front
    assert q["static_deflection[front]"] == pytest.approx(spring_load / HC["k1"], rel=1e-12)
    bump = dampers.Asymmetric(c_bump=900.0, c_rebound=2700.0)
    fric = dampers.Coulomb(F0=180.0, v_eps=0.02)
    e1 = equivalent_linearisation(user_pitch_car(bump, fric), "C", 20.0)
    e2 = equivalent_linearisation(shipped_pitch_car(bump, fric), "C", 20.0)
    for c in ("front", "rear"):
        assert e1.c_eq[c] == pytest.approx(e2.c_eq[c], rel=1e-7), c
    assert e1.c_eq["front"] == pytest.approx(1800.0, rel=1e-9)  # (c_bump + c_rebound) / 2


def test_a_vehicle_without_facts_is_told_what_to_declare():
    bare = user_quarter_car(dampers.Coulomb(F0=200.0), declare=False)
    with pytest.raises(ValueError, match=r"declares no wheel layout; declare one with"):
        rms(bare, "C", 20.0, linearisation="small_signal")
    with pytest.raises(ValueError, match=r"declares no dampers .*ModelBuilder.damper"):
        equivalent_linearisation(bare)
    bare = user_quarter_car(dampers.Linear(c=1500.0), declare=False)
    with pytest.raises(ValueError, match="declares no wheel layout"):
        design.DesignProblem(bare, {"ks": (1e4, 3e4)}, "body_acc")
    # ... and a declaration naming what the model lacks is refused when it is built
    b = ModelBuilder("bad")
    k = b.param("k", 1.0, ParamInfo("N/m", "spring"))
    z, v = b.state("z"), b.state("z_dot")
    b.wheels(("L",), (0.0,))
    with pytest.raises(ValueError, match=r"no road input zr\[L\], zr_dot\[L\]"):
        b.build(lambda smooth: ([v, -k * z], {"z": z}))

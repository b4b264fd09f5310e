"""Half truck builder (eq. 2.31-2.32) against an independent numpy construction and statics."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import suspopt as so
from suspopt.models import dampers
from suspopt.models.half_truck import half_truck

G = 9.80665
# Typical tractor-semitrailer values (loaded two-axle tractor, one trailer axle group
# lumped), of the order used in half-truck ride studies; not taken from the code under test.
TRUCK = dict(
    mc=4500.0,  # kg
    Jc=15e3,  # kg m²
    mt=30e3,  # kg
    Jt=4e5,  # kg m²
    mu1=550.0,  # kg
    mu2=1000.0,  # kg
    mu3=1000.0,  # kg
    kf=4e5,  # N/m
    kr=1e6,  # N/m
    kt=1e6,  # N/m
    k5=2e7,  # N/m
    ktf=2e6,  # N/m
    ktr=4e6,  # N/m
    ktt=4e6,  # N/m
    l1=1.2,  # m
    l2=2.6,  # m
    l4=2.4,  # m
    l5=5.5,  # m
    l6=4.5,  # m
)
C = dict(cf=1e4, cr=2e4, ct=2e4)  # N s/m
CORNERS = ("front", "rear", "trailer")
ZR = [f"zr[{c}]" for c in CORNERS]


def linear_dampers(cf=C["cf"], cr=C["cr"], ct=C["ct"]):
    return {
        "front": dampers.Linear(c=cf),
        "rear": dampers.Linear(c=cr),
        "trailer": dampers.Linear(c=ct),
    }


def truck(**kw):
    args = {**TRUCK, "dampers": linear_dampers()}
    args.update(kw)
    return half_truck(**args)


# -------------------------------------------------------------------------------------
# Independent construction of eq. 2.31-2.32, q = [xc, θc, xt, θt, xwf, xwr, xwt]
# -------------------------------------------------------------------------------------
XC, THC, XT, THT, XWF, XWR, XWT = range(7)


def seed_matrices(p, *, lever5, c5=0.0, ctf=0.0, ctr=0.0, ctt=0.0):
    """M, K, C and the road input matrices of eq. 2.31-2.32, written out literally.

    ``lever5`` is the tractor lever in the fifth-wheel deflection F_s6, F_d6: the seed
    writes l2 there (and l4 in the moment); the consistent model uses l4. Each force of
    eq. 2.32 is a row vector over q (or q'); the generalised forces of eq. 2.31 are
    Q = S q + D q' + E z + E_dot z', so K = -S and C = -D. Tyre damping c_t is an
    extension (the seed has none): F_tX = ktX (zX - xwX) + ctX (zX' - xwX').
    """
    e = np.eye(7)
    l1, l2, l4, l5, l6 = (p[k] for k in ("l1", "l2", "l4", "l5", "l6"))
    rel_f = e[XWF] - e[XC] + l1 * e[THC]  # x_wf - x_c + l1 θc
    rel_r = e[XWR] - e[XC] - l2 * e[THC]
    rel_t = e[XWT] - e[XT] - l6 * e[THT]
    rel_6 = e[XC] + lever5 * e[THC] - e[XT] + l5 * e[THT]
    Fsf, Fdf = p["kf"] * rel_f, p["cf"] * rel_f
    Fsr, Fcr = p["kr"] * rel_r, p["cr"] * rel_r  # F_c_rear = F_dr for a passive damper
    Fst, Fct = p["kt"] * rel_t, p["ct"] * rel_t  # F_c_trailer = F_dt
    Fs6, Fd6 = p["k5"] * rel_6, c5 * rel_6
    Ftf, Ftr, Ftt = -p["ktf"] * e[XWF], -p["ktr"] * e[XWR], -p["ktt"] * e[XWT]  # q part
    Dtf, Dtr, Dtt = -ctf * e[XWF], -ctr * e[XWR], -ctt * e[XWT]
    S = np.array(
        [
            Fsf + Fsr - Fs6,
            Fsr * l2 - Fs6 * l4 - Fsf * l1,
            Fst + Fs6,
            Fst * l6 - Fs6 * l5,
            Ftf - Fsf,
            Ftr - Fsr,
            Ftt - Fst,
        ]
    )
    D = np.array(
        [
            Fdf + Fcr - Fd6,
            Fcr * l2 - Fd6 * l4 - Fdf * l1,
            Fct + Fd6,
            Fct * l6 - Fd6 * l5,
            Dtf - Fdf,
            Dtr - Fcr,
            Dtt - Fct,
        ]
    )
    E = np.zeros((7, 3))  # road displacements z_f, z_r, z_t
    E[XWF, 0], E[XWR, 1], E[XWT, 2] = p["ktf"], p["ktr"], p["ktt"]
    E_dot = np.zeros((7, 3))
    E_dot[XWF, 0], E_dot[XWR, 1], E_dot[XWT, 2] = ctf, ctr, ctt
    M = np.diag([p[k] for k in ("mc", "Jc", "mt", "Jt", "mu1", "mu2", "mu3")])
    return M, -S, -D, E, E_dot


def first_order(M, K, Cm, E, E_dot):
    """A, B in the model's order: states interleaved (pos, vel), inputs (z, z') per wheel."""
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((7, 7)), np.eye(7)], [-Mi @ K, -Mi @ Cm]])
    B = np.vstack([np.zeros((7, 6)), Mi @ np.hstack([E, E_dot])])
    perm = [i // 2 + (7 if i % 2 else 0) for i in range(14)]  # xc, xc_dot, θc, θc_dot...
    perm_w = [0, 3, 1, 4, 2, 5]  # zr[front], zr_dot[front], zr[rear], ...
    return A[np.ix_(perm, perm)], B[np.ix_(perm, perm_w)]


def close(a, b, rtol=1e-10):
    scale = max(np.max(np.abs(b)), 1e-300)
    np.testing.assert_allclose(a, b, rtol=rtol, atol=rtol * 1e-2 * scale)


# -------------------------------------------------------------------------------------
def test_names_parameters_and_outputs():
    m = truck()
    assert m.name == "half_truck" and m.corners == CORNERS
    assert m.state_names == (
        "xc", "xc_dot", "theta_c", "theta_c_dot", "xt", "xt_dot", "theta_t", "theta_t_dot",
        "xwf", "xwf_dot", "xwr", "xwr_dot", "xwt", "xwt_dot",
    )  # fmt: skip
    assert m.disturbance_names == (
        "zr[front]", "zr_dot[front]", "zr[rear]", "zr_dot[rear]", "zr[trailer]", "zr_dot[trailer]",
    )  # fmt: skip
    assert m.input_names == ()
    expected = {**TRUCK, **C, "c5": 0.0, "ctf": 0.0, "ctr": 0.0, "ctt": 0.0, "g": G}
    assert dict(m.params) == expected
    for name in (
        "body_acc", "pitch_acc", "trailer_acc", "trailer_pitch_acc", "fifth_wheel_force",
        "body_pos", "pitch", "trailer_pos", "trailer_pitch",
    ):  # fmt: skip
        assert name in m.output_names
    for c in CORNERS:
        for out in ("susp_defl", "tyre_force", "damper_force", "damper_vel", "wheel_pos"):
            assert f"{out}[{c}]" in m.output_names
    assert m.is_linear and m.is_smooth
    # one component everywhere; state-carrying components get per-corner names
    m2 = truck(
        dampers=dampers.Maxwell(c=1e4, k=5e6),
        fifth_wheel_damper=dampers.Maxwell(c=1e5, k=1e8),
    )
    assert m2.state_names[14:] == tuple(f"s_damper[{c}]" for c in (*CORNERS, "fifth_wheel"))
    # a damper's coefficient c takes the seed's name whatever the law, as in every builder
    assert [m2.params[k] for k in ("cf", "cr", "ct", "c5")] == [1e4, 1e4, 1e4, 1e5]
    for c in (*CORNERS, "fifth_wheel"):
        assert f"k_series[{c}]" in m2.params
    # a single Linear gets the seed's three names; an explicit Linear fifth wheel is c5
    m3 = truck(dampers=dampers.Linear(c=1.5e4), fifth_wheel_damper=dampers.Linear(c=3e4))
    assert [m3.params[k] for k in ("cf", "cr", "ct", "c5")] == [1.5e4, 1.5e4, 1.5e4, 3e4]


@pytest.mark.parametrize("tyre_c", [(0.0, 0.0, 0.0), (500.0, 800.0, 900.0)])
@pytest.mark.parametrize("c5", [0.0, 5e4])
def test_matrices_equal_seed_equations_when_l4_equals_l2(c5, tyre_c):
    """With l4 = l2 the model is eq. 2.31-2.32 literally."""
    p = {**TRUCK, "l4": TRUCK["l2"], **C}
    ctf, ctr, ctt = tyre_c
    m = truck(l4=p["l4"], c5=c5, ctf=ctf, ctr=ctr, ctt=ctt)
    ss = m.linearize()
    A, B = first_order(*seed_matrices(p, lever5=p["l2"], c5=c5, ctf=ctf, ctr=ctr, ctt=ctt))
    close(ss.A, A)
    close(ss.B, B)
    # a few outputs straight from eq. 2.32
    x = np.random.default_rng(1).standard_normal(14) * 1e-2
    w = np.random.default_rng(2).standard_normal(6) * 1e-2
    y = dict(zip(ss.output_names, ss.C @ x + ss.D @ w, strict=True))
    q, qd = x[0::2], x[1::2]
    zf, zf_dot = w[0], w[1]
    rel_f = q[XWF] - q[XC] + p["l1"] * q[THC]
    rel_f_dot = qd[XWF] - qd[XC] + p["l1"] * qd[THC]
    assert y["susp_defl[front]"] == pytest.approx(-rel_f, rel=1e-12)
    assert y["damper_force[front]"] == pytest.approx(p["cf"] * rel_f_dot, rel=1e-12)  # F_df
    assert y["tyre_force[front]"] == pytest.approx(
        p["ktf"] * (zf - q[XWF]) + ctf * (zf_dot - qd[XWF]), rel=1e-12
    )
    rel6 = q[XC] + p["l2"] * q[THC] - q[XT] + p["l5"] * q[THT]
    rel6_dot = qd[XC] + p["l2"] * qd[THC] - qd[XT] + p["l5"] * qd[THT]
    assert y["fifth_wheel_force"] == pytest.approx(
        p["k5"] * rel6 + c5 * rel6_dot, rel=1e-12
    )  # F_s6 + F_d6
    assert y["damper_vel[trailer]"] == pytest.approx(  # the seed's trailer_relative_velocity
        qd[XT] + p["l6"] * qd[THT] - qd[XWT], rel=1e-12
    )


def test_fifth_wheel_at_l4_keeps_stiffness_symmetric():
    """With l4 != l2, M·(∂acc/∂q) is symmetric (a potential energy exists); the seed's
    literal l2-in-the-deflection version is not."""
    p = {**TRUCK, **C}
    assert p["l4"] != p["l2"]
    c5 = 5e4
    ss = truck(c5=c5).linearize()
    M, K_lit, C_lit, _, _ = seed_matrices(p, lever5=p["l2"], c5=c5)
    K_model = -M @ ss.A[1::2, 0::2]  # acceleration rows, position columns
    C_model = -M @ ss.A[1::2, 1::2]
    for mat in (K_model, C_model):
        np.testing.assert_allclose(mat, mat.T, rtol=0, atol=1e-9 * np.max(np.abs(mat)))
    # the seed taken literally: K[θc, xc] = k5 l4 but K[xc, θc] = k5 l2
    assert K_lit[THC, XC] - K_lit[XC, THC] == pytest.approx(p["k5"] * (p["l4"] - p["l2"]))
    asym = np.max(np.abs(K_lit - K_lit.T)) / np.max(np.abs(K_lit))
    assert asym > 1e-3
    assert np.max(np.abs(C_lit - C_lit.T)) > 1e-3 * np.max(np.abs(C_lit))
    # and the model is the hand-built one with the fifth wheel at l4 throughout
    A, B = first_order(*seed_matrices(p, lever5=p["l4"], c5=c5))
    close(ss.A, A)
    close(ss.B, B)


def test_dc_gains_follow_the_road_rigidly():
    """Three axles and the fifth wheel carry the two bodies statically determinately, so
    any static road displacement moves the bodies rigidly with no change of any load."""
    ss = truck(c5=5e4).linearize()
    per_corner = ("wheel_pos", "susp_defl", "tyre_force")
    outs = ["body_pos", "trailer_pos", "pitch", "trailer_pitch", "body_acc", "pitch_acc",
            "trailer_acc", "trailer_pitch_acc", "fifth_wheel_force",
            *(f"{o}[{c}]" for o in per_corner for c in CORNERS)]  # fmt: skip
    dc = ss.dcgain(input=ZR, output=outs)  # (n_out, 3)
    together = dict(zip(outs, dc.sum(axis=1), strict=True))
    for name in ("body_pos", "trailer_pos", *(f"wheel_pos[{c}]" for c in CORNERS)):
        assert together[name] == pytest.approx(1.0, rel=1e-9)
    for name in set(outs) - {"body_pos", "trailer_pos"} - {f"wheel_pos[{c}]" for c in CORNERS}:
        assert together[name] == pytest.approx(0.0, abs=1e-9 * (1e7 if "force" in name else 1))
    # front wheel alone raised by 1 m: kinematics of the rigid tractor and trailer
    l1, l2, l4, l5, l6 = (TRUCK[k] for k in ("l1", "l2", "l4", "l5", "l6"))
    front = dict(zip(outs, dc[:, 0], strict=True))
    theta_c = -1.0 / (l1 + l2)
    h5 = (l2 - l4) / (l1 + l2)  # the fifth wheel's rise
    assert front["body_pos"] == pytest.approx(l2 / (l1 + l2), rel=1e-9)
    assert front["pitch"] == pytest.approx(theta_c, rel=1e-9)
    assert front["trailer_pitch"] == pytest.approx(-h5 / (l5 + l6), rel=1e-9)
    assert front["trailer_pos"] == pytest.approx(l6 * h5 / (l5 + l6), rel=1e-9)
    for c in CORNERS:
        assert abs(front[f"tyre_force[{c}]"]) < 1e-6  # N, of loads ~1e5 N


@pytest.mark.parametrize("l4", [2.4, 2.6, 0.0, -0.8])
def test_static_loads_are_the_moment_balance(l4):
    p = {**TRUCK, "l4": l4}
    loads = truck(l4=l4).static_loads()
    assert set(loads) == {f"tyre_force[{c}]" for c in CORNERS}
    total = (p["mc"] + p["mt"] + p["mu1"] + p["mu2"] + p["mu3"]) * G
    assert sum(loads.values()) == pytest.approx(total, rel=1e-12)
    # unknowns: suspension loads R_f, R_r, R_t on the bodies and the fifth-wheel load F5
    # on the trailer; force and moment balance of tractor and trailer about their CGs
    l1, l2, l5, l6 = p["l1"], p["l2"], p["l5"], p["l6"]
    A = np.array(
        [
            [1.0, 1.0, 0.0, -1.0],  # tractor: R_f + R_r - F5 = mc g
            [-l1, l2, 0.0, -l4],  # tractor moment
            [0.0, 0.0, 1.0, 1.0],  # trailer: R_t + F5 = mt g
            [0.0, 0.0, l6, -l5],  # trailer moment
        ]
    )
    Rf, Rr, Rt, _ = np.linalg.solve(A, [p["mc"] * G, 0.0, p["mt"] * G, 0.0])
    ref = [Rf + p["mu1"] * G, Rr + p["mu2"] * G, Rt + p["mu3"] * G]
    got = [loads[f"tyre_force[{c}]"] for c in CORNERS]
    np.testing.assert_allclose(got, ref, rtol=1e-12)
    # symbolic in the parameters: an empty trailer moves the load
    empty = truck(l4=l4).static_loads({"mt": 7000.0})
    assert sum(empty.values()) == pytest.approx(total - 23000.0 * G, rel=1e-12)


@st.composite
def truck_params(draw):
    """Realistic tractor-semitrailer ranges (empty to laden trailer)."""
    f = st.floats
    l1 = draw(f(0.8, 1.8))
    l2 = draw(f(2.0, 4.0))
    return dict(
        mc=draw(f(3000.0, 8000.0)),
        Jc=draw(f(5e3, 4e4)),
        mt=draw(f(5e3, 4e4)),
        Jt=draw(f(5e4, 8e5)),
        mu1=draw(f(300.0, 800.0)),
        mu2=draw(f(600.0, 1500.0)),
        mu3=draw(f(600.0, 1500.0)),
        kf=draw(f(2e5, 8e5)),
        kr=draw(f(4e5, 2e6)),
        kt=draw(f(4e5, 2e6)),
        k5=draw(f(1e6, 5e7)),
        ktf=draw(f(1e6, 3e6)),
        ktr=draw(f(2e6, 6e6)),
        ktt=draw(f(2e6, 6e6)),
        l1=l1,
        l2=l2,
        l4=min(l2, -l1 + draw(f(0.05, 1.0)) * (l1 + l2)),  # -l1 < l4 <= l2
        l5=draw(f(3.0, 7.0)),
        l6=draw(f(2.0, 6.0)),
        c5=draw(f(0.0, 1e5)),
        dampers={c: dampers.Linear(c=draw(f(3e3, 5e4))) for c in CORNERS},
    )


@given(truck_params())
def test_passive_truck_is_stable(p):
    ss = half_truck(**p).linearize()
    assert ss.is_stable()
    dc = ss.dcgain(input=ZR, output=["body_pos", "trailer_pos", "pitch"]).sum(axis=1)
    np.testing.assert_allclose(dc, [1.0, 1.0, 0.0], atol=1e-8)


def _road(t, speed_mps, delay_front_m):
    """A 4 cm (1 - cos) bump 1.5 m long, reached by the front wheel after delay_front_m."""
    s = speed_mps * t - delay_front_m
    return np.where((s > 0) & (s < 1.5), 0.02 * (1 - np.cos(2 * np.pi * s / 1.5)), 0.0)


def test_any_damper_anywhere_asymmetric_rear_and_trailer():
    cb, cr = 1e4, 3e4
    m = truck(
        dampers={
            "front": dampers.Linear(c=1e4),
            "rear": dampers.Asymmetric(c_bump=cb, c_rebound=cr),
            "trailer": dampers.Asymmetric(c_bump=1.2e4, c_rebound=3.5e4),
        }
    )
    assert not m.is_linear and not m.is_smooth
    assert {"cf", "c_bump[rear]", "c_rebound[rear]", "c_bump[trailer]"} <= set(m.params)
    assert "cr" not in m.params and "ct" not in m.params  # the kt/ct trailer names stay apart
    V = 15.0  # m/s
    p = TRUCK
    t = np.arange(0.0, 2.5, 1e-3)
    w = {
        "zr[front]": _road(t, V, 1.0),
        "zr[rear]": _road(t, V, 1.0 + p["l1"] + p["l2"]),
        "zr[trailer]": _road(t, V, 1.0 + p["l1"] + p["l4"] + p["l5"] + p["l6"]),
    }
    traj = so.simulate(m, t, w=w)
    for c in ("rear", "trailer"):
        v = traj[f"damper_vel[{c}]"]
        assert v.max() > 0.05 and v.min() < -0.05  # both bump and rebound visited
    v, F = traj["damper_vel[rear]"], traj["damper_force[rear]"]
    np.testing.assert_allclose(F, -np.where(v > 0, cr, cb) * v, rtol=1e-12, atol=1e-9)
    assert np.all(np.isfinite(traj.x)) and abs(traj["body_pos"][-1]) < 2e-3


def test_lift_off_trailer_wheel_in_a_pothole():
    """A trailer wheel dropped into a deep pothole leaves the road: its tyre force never
    goes below minus its static load, and `airborne[trailer]` flags it."""
    m = truck(lift_off=True)
    assert not m.is_linear
    assert {f"airborne[{c}]" for c in CORNERS} <= set(m.output_names)
    static = m.static_loads()["tyre_force[trailer]"]
    t = np.arange(0.0, 1.0, 5e-4)
    zt = np.where((t > 0.2) & (t < 0.3), -0.1, 0.0)  # 10 cm deep, 100 ms: beyond the
    # trailer tyre's static deflection static/ktt (about 4 cm)
    traj = so.simulate(m, t, w={"zr[trailer]": zt})
    F = traj["tyre_force[trailer]"]
    assert F.min() == pytest.approx(-static, rel=1e-12)
    air = traj["airborne[trailer]"].astype(bool)
    assert air.any() and air.mean() < 0.2
    np.testing.assert_allclose(F[air], -static, rtol=1e-12)
    lin = so.simulate(truck(), t, w={"zr[trailer]": zt})
    assert lin["tyre_force[trailer]"].min() < -static  # a linear tyre would pull


@pytest.mark.parametrize(
    "kw, match",
    [
        (
            {"l4": 3.2},
            r"half_truck: l4 must satisfy -l1 < l4 <= l2 \(the fifth wheel sits on the "
            r"tractor between its axles\) \[m\]; got l4=3.2 with l1=1.2, l2=2.6\.",
        ),
        ({"l4": -1.2}, r"l4 must satisfy -l1 < l4 <= l2 .*got l4=-1.2 with l1=1.2"),
        ({"l5": 0.0}, r"half_truck: l5 must be finite and > 0 \[m\]; got 0.0"),
        ({"l1": -1.2}, r"half_truck: l1 must be finite and > 0 \[m\]; got -1.2"),
        ({"l4": math.nan}, r"half_truck: l4 must be finite \[m\]; got nan"),
        ({"mt": -3e4}, r"half_truck: mt must be finite and > 0 \[kg\]; got -30000.0"),
        ({"Jc": 0.0}, r"half_truck: Jc must be finite and > 0 \[kg m²\]; got 0.0"),
        ({"ktt": 0.0}, r"half_truck: ktt must be finite and > 0 \[N/m\]; got 0.0"),
        ({"ctr": -1.0}, r"half_truck: ctr must be finite and >= 0 \[N s/m\]; got -1.0"),
        ({"c5": -1.0}, r"half_truck: c5 must be finite and >= 0 \[N s/m\]; got -1.0"),
        (
            {"dampers": {"front": dampers.Linear(c=1e4), "rear": dampers.Linear(c=2e4)}},
            r"half_truck: dampers by corner must name exactly front, rear, trailer; "
            r"missing 'trailer'\.",
        ),
        (
            {"dampers": {**linear_dampers(), "fifth": dampers.Linear(c=1.0)}},
            r"half_truck: dampers by corner must name exactly front, rear, trailer; "
            r"unknown 'fifth'\.",
        ),
        (
            {"c5": 1e4, "fifth_wheel_damper": dampers.Linear(c=1e4)},
            r"half_truck: give the fifth-wheel damping either as c5 or as fifth_wheel_damper",
        ),
    ],
)
def test_bad_input_raises(kw, match):
    with pytest.raises(ValueError, match=match):
        truck(**kw)


def test_bad_types_raise_and_edge_geometry_is_allowed():
    with pytest.raises(TypeError, match="half_truck: dampers must be a component"):
        truck(dampers=1e4)
    with pytest.raises(TypeError, match="expected a damper or tyre component"):
        truck(fifth_wheel_damper=1e4)
    with pytest.raises(TypeError):
        truck(cs=1e4)  # no catch-all keywords
    assert truck(l4=TRUCK["l2"]).linearize().is_stable()  # fifth wheel over the rear axle
    assert truck(l4=-1.0).linearize().is_stable()  # ahead of the tractor's CG

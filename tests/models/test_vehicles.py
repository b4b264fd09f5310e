"""Half car and full car against independent numpy constructions of eq. 2.9 and 2.10-2.30."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from suspopt.models import dampers, full_car, half_car, quarter_car

G0 = 9.80665
# A mid-size car (typical values): body 1200 kg, wheelbase 2.7 m, track 1.5 m.
CAR = dict(
    m=1200.0,
    m1=40.0,
    J_alpha=2000.0,
    J_beta=500.0,
    a=1.2,
    b=1.5,
    d1=0.75,
    d2=0.70,
    k1=30e3,
    k2=25e3,
    k01=200e3,
    k02=220e3,
)
C1, C2 = 2500.0, 2200.0
F = np.logspace(-1, 1.7, 120)


def make_full(rear="rigid", dampers_=None, **kw):
    extra = dict(m2=80.0, J_beta2=60.0, E=1.5) if rear == "rigid" else dict(m2=40.0)
    d = dampers_ or {
        "FL": dampers.Linear(c=C1),
        "FR": dampers.Linear(c=C1),
        "RL": dampers.Linear(c=C2),
        "RR": dampers.Linear(c=C2),
    }
    return full_car(**{**CAR, **extra, **kw}, dampers=d, rear=rear)


def seed_full_car_matrices(p, rear, c01=0.0, c02=0.0):
    """M, Pᵀ K P, Pᵀ C P of eq. 2.15-2.24 (numpy, literal), plus anti-roll bars."""
    a, b, d1, d2 = p["a"], p["b"], p["d1"], p["d2"]
    k1, k2, k01, k02 = p["k1"], p["k2"], p["k01"], p["k02"]
    c1, c2 = p["c1"], p["c2"]
    if rear == "rigid":
        E = p["E"]
        P = np.array(
            [
                [1, 0, 0, 0, -a, d1, 0],
                [1, 0, 0, 0, -a, -d1, 0],
                [1, 0, 0, 0, b, d2, 0],
                [1, 0, 0, 0, b, -d2, 0],
                [0, 1, 0, 0, 0, 0, 0],
                [0, 0, 1, 0, 0, 0, 0],
                [0, 0, 0, 1, 0, 0, E / 2],
                [0, 0, 0, 1, 0, 0, -E / 2],
            ],
            dtype=float,
        )
        M = np.diag([p["m"], p["m1"], p["m1"], p["m2"], p["J_alpha"], p["J_beta"], p["J_beta2"]])
    else:  # q = [z, zFL, zFR, zRL, zRR, alpha, beta]
        P = np.zeros((8, 7))
        P[:4, 0] = 1
        P[:4, 5] = [-a, -a, b, b]
        P[:4, 6] = [d1, -d1, d2, -d2]
        P[4:, 1:5] = np.eye(4)
        M = np.diag([p["m"], p["m1"], p["m1"], p["m2"], p["m2"], p["J_alpha"], p["J_beta"]])

    def suspension(s1, s2, t1, t2):  # the pattern of eq. 2.23
        K = np.zeros((8, 8))
        for i, (s, t) in enumerate([(s1, t1), (s1, t1), (s2, t2), (s2, t2)]):
            K[i, i] += s
            K[i, i + 4] -= s
            K[i + 4, i] -= s
            K[i + 4, i + 4] += s + t
        return K

    K = suspension(k1, k2, k01, k02)
    C = suspension(c1, c2, c01, c02)
    for kb, d, (left, r) in ((p["k_arb1"], d1, (0, 1)), (p["k_arb2"], d2, (2, 3))):
        v = np.zeros(8)
        v[[left, r, left + 4, r + 4]] = [1, -1, -1, 1]
        K += kb / (2 * d) ** 2 * np.outer(v, v)
    return M, P.T @ K @ P, P.T @ C @ P


def first_order(M, K, C):
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])


@pytest.mark.parametrize("arb", [(0.0, 0.0), (8e3, 3e3)], ids=["no_bars", "anti_roll_bars"])
@pytest.mark.parametrize("rear", ["rigid", "independent"])
def test_full_car_eigenvalues_equal_seed_matrices(rear, arb):
    car = make_full(rear, k_arb1=arb[0], k_arb2=arb[1], c01=50.0, c02=60.0)
    M, K, C = seed_full_car_matrices(dict(car.params), rear, c01=50.0, c02=60.0)
    ref = np.linalg.eigvals(first_order(M, K, C))
    got = car.linearize().poles()
    key = lambda lam: np.lexsort((lam.imag, lam.real))  # noqa: E731
    np.testing.assert_allclose(got[key(got)], ref[key(ref)], rtol=1e-8)


def test_full_car_matches_half_car_on_identical_tracks():
    """Same road left and right: the full car's heave and pitch equal the half car's with
    the axles' masses, springs, dampers and tyres lumped (m1, k, c, k0 doubled)."""
    for rear, m2_half in (("rigid", 80.0), ("independent", 80.0)):
        full = make_full(rear) if rear == "rigid" else make_full(rear)
        half = half_car(
            m=CAR["m"],
            J=CAR["J_alpha"],
            m1=2 * CAR["m1"],
            m2=m2_half,
            a=CAR["a"],
            b=CAR["b"],
            k1=2 * CAR["k1"],
            k2=2 * CAR["k2"],
            k01=2 * CAR["k01"],
            k02=2 * CAR["k02"],
            damper_front=dampers.Linear(c=2 * C1),
            damper_rear=dampers.Linear(c=2 * C2),
        )
        fs, hs = full.linearize(), half.linearize()
        for out in ("body_acc", "pitch_acc", "body_pos", "pitch"):
            Gf = fs.freqresp(F, input=["zr[FL]", "zr[FR]", "zr[RL]", "zr[RR]"], output=out)[0]
            Gh = hs.freqresp(F, input=["zr[front]", "zr[rear]"], output=out)[0]
            np.testing.assert_allclose(Gf[0] + Gf[1], Gh[0], rtol=1e-9, atol=1e-12, err_msg=out)
            np.testing.assert_allclose(Gf[2] + Gf[3], Gh[1], rtol=1e-9, atol=1e-12, err_msg=out)
            Groll = fs.freqresp(F, input=["zr[FL]", "zr[FR]"], output="roll")[0]
            np.testing.assert_allclose(Groll[0] + Groll[1], 0.0, atol=1e-12)


def test_half_car_equals_eq_2_9_with_iso_pitch_sign():
    p = dict(
        m=1100.0, J=1800.0, m1=45.0, m2=50.0, a=1.1, b=1.4, k1=28e3, k2=24e3, k01=190e3, k02=200e3
    )
    c1, c2 = 2100.0, 1900.0
    car = half_car(**p, damper_front=dampers.Linear(c=c1), damper_rear=dampers.Linear(c=c2))
    # eq. 2.9 in q = [z, alpha_seed, z3, z4] with alpha_seed = -alpha_ISO
    m, J, m1, m2, a, b = (p[k] for k in ("m", "J", "m1", "m2", "a", "b"))
    k1, k2, k01, k02 = (p[k] for k in ("k1", "k2", "k01", "k02"))
    K = np.array(
        [
            [k1 + k2, a * k1 - b * k2, -k1, -k2],
            [a * k1 - b * k2, a * a * k1 + b * b * k2, -a * k1, b * k2],
            [-k1, -a * k1, k1 + k01, 0],
            [-k2, b * k2, 0, k2 + k02],
        ]
    )
    C = np.array(
        [
            [c1 + c2, a * c1 - b * c2, -c1, -c2],
            [a * c1 - b * c2, a * a * c1 + b * b * c2, -a * c1, b * c2],
            [-c1, -a * c1, c1, 0],
            [-c2, b * c2, 0, c2],
        ]
    )
    M = np.diag([m, J, m1, m2])
    A_seed = first_order(M, K, C)  # states [z, a, z3, z4, z', a', z3', z4']
    S = np.diag([1, -1, 1, 1, 1, -1, 1, 1.0])  # flip the pitch angle to ISO 8855
    order = [0, 4, 1, 5, 2, 6, 3, 7]  # to the model's (pos, vel) pairs
    A_ref = (S @ A_seed @ S)[np.ix_(order, order)]
    np.testing.assert_allclose(car.linearize().A, A_ref, rtol=1e-12, atol=1e-9)


def symmetric_half_car(J, a, **kw):
    """A half car with equal corners: 1000 kg body, a = b, 40 kg wheels, 25 and 200 kN/m."""
    return half_car(
        m=1000.0,
        J=J,
        m1=40.0,
        m2=40.0,
        a=a,
        b=a,
        k1=25e3,
        k2=25e3,
        k01=200e3,
        k02=200e3,
        damper_front=dampers.Linear(c=2000.0),
        damper_rear=dampers.Linear(c=2000.0),
        **kw,
    )


def test_symmetric_half_car_heave_equals_quarter_car():
    """a = b, equal axles: in-phase inputs excite no pitch; heave is a quarter car's."""
    half = symmetric_half_car(J=1500.0, a=1.3)
    quarter = quarter_car(ms=500.0, mu=40.0, ks=25e3, kt=200e3, damper=dampers.Linear(c=2000.0))
    G = half.linearize().freqresp(F, input=["zr[front]", "zr[rear]"], output="body_acc")[0]
    Gq = quarter.linearize().freqresp(F, input="zr", output="body_acc")
    np.testing.assert_allclose(G[0] + G[1], Gq, rtol=1e-9)
    Gp = half.linearize().freqresp(F, input=["zr[front]", "zr[rear]"], output="pitch_acc")[0]
    np.testing.assert_allclose(Gp[0] + Gp[1], 0.0, atol=1e-9)


def test_roll_mode_names_and_antisymmetric_input_is_pure_roll():
    car = symmetric_half_car(J=450.0, a=0.75, mode="roll")
    assert car.corners == ("left", "right") and "roll_acc" in car.output_names
    assert "beta" in car.state_names
    G = car.linearize().freqresp(F, input=["zr[left]", "zr[right]"], output=["body_acc", "roll"])
    np.testing.assert_allclose(G[0, 0] - G[0, 1], 0.0, atol=1e-9)
    assert np.all(np.abs(G[1, 0, :5] - G[1, 1, :5]) > 0)
    # left road up rolls the body left side up: positive roll (ISO 8855) at low frequency
    assert G[1, 0, 0].real > 0


@given(
    m=st.floats(800.0, 2500.0),
    k1=st.floats(1.5e4, 6e4),
    k2=st.floats(1.5e4, 6e4),
    c1=st.floats(500.0, 6000.0),
    c2=st.floats(500.0, 6000.0),
    a=st.floats(0.9, 1.8),
    rear=st.sampled_from(["rigid", "independent"]),
)
def test_full_car_properties_for_any_parameters(m, k1, k2, c1, c2, a, rear):
    """Stable; all wheels in phase: DC gain 1 for heave, 0 for angles and accelerations;
    a symmetric car on identical tracks does not roll; static loads sum to the weight."""
    d = {
        "FL": dampers.Linear(c=c1),
        "FR": dampers.Linear(c=c1),
        "RL": dampers.Linear(c=c2),
        "RR": dampers.Linear(c=c2),
    }
    car = make_full(rear, dampers_=d, m=m, k1=k1, k2=k2, a=a)
    ss = car.linearize()
    assert ss.is_stable()
    ins = ["zr[FL]", "zr[FR]", "zr[RL]", "zr[RR]"]
    dc = ss.dcgain(input=ins, output=["body_pos", "pitch", "roll", "body_acc", "pitch_acc"])
    np.testing.assert_allclose(dc.sum(axis=1), [1, 0, 0, 0, 0], atol=1e-9)
    Gr = ss.freqresp(F[::10], input=ins, output="roll")[0]
    np.testing.assert_allclose(Gr[0] + Gr[1], 0.0, atol=1e-12)
    mass = m + 2 * car.params["m1"] + (car.params["m2"] * (1 if rear == "rigid" else 2))
    assert sum(car.static_loads().values()) == pytest.approx(mass * G0, rel=1e-12)


def test_static_loads_follow_the_axle_moment_balance():
    car = make_full("independent")
    loads = car.static_loads()
    front_axle = CAR["m"] * G0 * CAR["b"] / (CAR["a"] + CAR["b"])
    assert loads["tyre_force[FL]"] == pytest.approx(front_axle / 2 + 40.0 * G0, rel=1e-12)
    assert loads["tyre_force[RR]"] == pytest.approx(
        (CAR["m"] * G0 - front_axle) / 2 + 40.0 * G0, rel=1e-12
    )
    half = half_car(
        m=1000.0,
        J=1500.0,
        m1=40.0,
        m2=45.0,
        a=1.0,
        b=1.5,
        k1=25e3,
        k2=25e3,
        k01=200e3,
        k02=200e3,
        damper_front=dampers.Linear(c=2000.0),
        damper_rear=dampers.Linear(c=2000.0),
    )
    assert half.static_loads()["tyre_force[front]"] == pytest.approx((600.0 + 40.0) * G0)


def test_damper_naming_by_axle_or_corner():
    shared = make_full("independent", dampers_=dampers.Asymmetric(c_bump=1000.0, c_rebound=3000.0))
    assert {"c_bump[front]", "c_rebound[rear]"} <= set(shared.params)
    assert "c_bump[FL]" not in shared.params
    per = make_full(
        "rigid",
        dampers_={
            "FL": dampers.Linear(c=2000.0),
            "FR": dampers.Linear(c=2400.0),
            "RL": dampers.Maxwell(c=2000.0, k=1e5),
            "RR": dampers.Maxwell(c=2000.0, k=1e5),
        },
    )
    assert {"c[FL]", "c[FR]", "c2", "k_series[rear]"} <= set(per.params)
    assert {"s_damper[RL]", "s_damper[RR]"} <= set(per.state_names)
    # the corners of an axle share the symbol: changing c2 changes both rear dampers
    p = per.param_values({"c2": 5000.0})
    assert p[per.param_names.index("c2")] == 5000.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(a=0.0), r"full_car: a must be finite and > 0 \[m\]; got 0.0"),
        (dict(E=-1.5), r"full_car: E must be finite and > 0 \[m\]; got -1.5"),
        (dict(E=None), "rear='rigid' needs J_beta2 .* and E"),
        (dict(m=-5.0), r"full_car: m must be finite and > 0 \[kg\]"),
        (dict(rear="twist_beam"), "unknown rear 'twist_beam'; available: rigid, independent"),
        (dict(k_arb1=-1.0), r"k_arb1 must be finite and >= 0 \[N m/rad\]"),
    ],
)
def test_full_car_bad_input(kwargs, match):
    base = dict(**CAR, m2=80.0, J_beta2=60.0, E=1.5, dampers=dampers.Linear(c=C1))
    base.update(kwargs)
    with pytest.raises(ValueError, match=match):
        full_car(**base)


def test_bad_corner_dicts():
    base = dict(**CAR, m2=40.0, rear="independent")
    with pytest.raises(
        ValueError,
        match=r"dampers by corner must name exactly FL, FR, RL, RR; "
        r"missing 'RR'; unknown 'rr'",
    ):
        full_car(
            **base,
            dampers={
                "FL": dampers.Linear(c=1.0),
                "FR": dampers.Linear(c=1.0),
                "RL": dampers.Linear(c=1.0),
                "rr": dampers.Linear(c=1.0),
            },
        )
    with pytest.raises(TypeError, match="dampers must be a component"):
        full_car(**base, dampers=2500.0)
    with pytest.raises(ValueError, match="half_car: a must be finite and > 0"):
        half_car(
            m=1e3,
            J=1e3,
            m1=40.0,
            m2=40.0,
            a=-1.0,
            b=1.0,
            k1=1e4,
            k2=1e4,
            k01=1e5,
            k02=1e5,
            damper_front=dampers.Linear(c=1.0),
            damper_rear=dampers.Linear(c=1.0),
        )
    with pytest.raises(ValueError, match="half_car: unknown mode 'yaw'"):
        half_car(
            m=1e3,
            J=1e3,
            m1=40.0,
            m2=40.0,
            a=1.0,
            b=1.0,
            k1=1e4,
            k2=1e4,
            k01=1e5,
            k02=1e5,
            damper_front=dampers.Linear(c=1.0),
            damper_rear=dampers.Linear(c=1.0),
            mode="yaw",
        )

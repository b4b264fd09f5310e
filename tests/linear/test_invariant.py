"""Hedrick-Butsuen invariant points of the quarter car."""

import math

import numpy as np
import pytest
from hypothesis import given, settings

from suspopt.linear import invariant_points
from suspopt.models import dampers, quarter_car, single_dof
from tests import strategies as S

MS, MU, KT = 250.0, 35.0, 160e3


@settings(max_examples=60)
@given(ks=S.spring_stiffness, cs=S.damping)
def test_wheel_hop_and_rattle_space_points_hold_for_any_suspension(ks, cs):
    """|body_acc/zr| = kt/ms at sqrt(kt/mu)/2π and |susp_defl/zr| = (ms+mu)/ms at
    sqrt(kt/(ms+mu))/2π, whatever ks and cs (Hedrick and Butsuen 1988)."""
    ss = quarter_car(ms=MS, mu=MU, ks=ks, kt=KT, damper=dampers.Linear(c=cs)).linearize()
    f_wh = math.sqrt(KT / MU) / (2 * math.pi)
    f_rs = math.sqrt(KT / (MS + MU)) / (2 * math.pi)
    H_acc = ss.freqresp([f_wh], input="zr", output="body_acc")
    H_defl = ss.freqresp([f_rs], input="zr", output="susp_defl")
    assert abs(H_acc[0]) == pytest.approx(KT / MS, rel=1e-9)
    assert abs(H_defl[0]) == pytest.approx((MS + MU) / MS, rel=1e-9)


@pytest.mark.parametrize(
    "damper",
    [
        dampers.Linear(c=1500.0),
        dampers.Asymmetric(c_bump=800.0, c_rebound=2400.0),
        dampers.Coulomb(F0=80.0, v_eps=0.05),
    ],
    ids=["linear", "asymmetric", "coulomb"],
)
def test_invariant_points_found_and_verified(damper):
    car = quarter_car(ms=MS, mu=MU, ks=16e3, kt=KT, damper=damper)
    wh, rs = invariant_points(car)
    assert (wh.name, wh.output, wh.input) == ("wheel_hop", "body_acc", "zr")
    assert wh.f_hz == pytest.approx(math.sqrt(KT / MU) / (2 * math.pi), rel=1e-15)
    assert wh.magnitude == pytest.approx(KT / MS, rel=1e-15)
    assert (rs.name, rs.output) == ("rattle_space", "susp_defl")
    assert rs.f_hz == pytest.approx(math.sqrt(KT / (MS + MU)) / (2 * math.pi), rel=1e-15)
    assert rs.magnitude == pytest.approx((MS + MU) / MS, rel=1e-15)
    assert wh.max_deviation < 1e-9 and rs.max_deviation < 1e-9
    assert wh.n_checked >= 7 * 7


def test_points_move_off_with_tyre_damping():
    """With tyre damping there is no invariant point: the curves of different cs differ there."""
    f_wh = math.sqrt(KT / MU) / (2 * math.pi)
    mags = [
        abs(
            quarter_car(ms=MS, mu=MU, ks=16e3, kt=KT, ct=300.0, damper=dampers.Linear(c=c))
            .linearize()
            .freqresp([f_wh], "zr", "body_acc")[0]
        )
        for c in (500.0, 3000.0)
    ]
    assert abs(mags[0] - mags[1]) / mags[1] > 1e-3
    car = quarter_car(ms=MS, mu=MU, ks=16e3, kt=KT, ct=300.0, damper=dampers.Linear(c=1500.0))
    with pytest.raises(ValueError, match=r"only without tyre damping; got ct=300.0 N s/m"):
        invariant_points(car)


def test_invariant_points_needs_a_quarter_car():
    with pytest.raises(ValueError, match="needs a quarter car.*lacks ms, mu, ks, kt"):
        invariant_points(single_dof(m=100.0, k=1e4, damper=dampers.Linear(c=100.0)))
    car = quarter_car(ms=MS, mu=MU, ks=16e3, kt=KT, damper=dampers.Linear(c=1500.0))
    with pytest.raises(ValueError, match="spread must be finite and > 1; got 0.5"):
        invariant_points(car, spread=0.5)
    assert np.isfinite(invariant_points(car, n=2)[0].max_deviation)


def test_numerical_finder_recovers_the_quarter_car_points():
    from suspopt.linear import find_invariant_points

    car = quarter_car(ms=MS, mu=MU, ks=16e3, kt=KT, damper=dampers.Linear(c=1500.0))
    box = {"ks": (1e4, 3e4), "cs": (500.0, 4000.0)}
    (wh,) = find_invariant_points(car, "body_acc", "zr", box)
    assert wh.f_hz == pytest.approx(math.sqrt(KT / MU) / (2 * math.pi), rel=1e-6)
    assert wh.magnitude == pytest.approx(KT / MS, rel=1e-6)
    assert wh.max_deviation < 1e-6
    (rs,) = find_invariant_points(car, "susp_defl", "zr", box)
    assert rs.f_hz == pytest.approx(math.sqrt(KT / (MS + MU)) / (2 * math.pi), rel=1e-6)
    assert find_invariant_points(car, "tyre_force", "zr", box) == []  # none for tyre load


def test_numerical_finder_on_a_half_car_front_suspension():
    """At s² = -k01/m1 the front wheel equation fixes the front suspension force at -k01 zr:
    nothing downstream depends on the front spring and damper, so body_acc/zr[front] has an
    invariant point at the front wheel-hop frequency sqrt(k01/m1)/2π."""
    from suspopt.linear import find_invariant_points
    from suspopt.models import half_car

    hc = half_car(
        m=1200.0,
        J=2000.0,
        m1=40.0,
        m2=45.0,
        a=1.2,
        b=1.5,
        k1=30e3,
        k2=25e3,
        k01=200e3,
        k02=210e3,
        damper_front=dampers.Linear(c=2500.0),
        damper_rear=dampers.Linear(c=2200.0),
    )
    pts = find_invariant_points(hc, "body_acc", "zr[front]", {"k1": (2e4, 4e4), "c1": (1e3, 4e3)})
    assert len(pts) == 1
    assert pts[0].f_hz == pytest.approx(math.sqrt(200e3 / 40.0) / (2 * math.pi), rel=1e-6)
    assert pts[0].max_deviation < 1e-6
    with pytest.raises(ValueError, match="unknown parameter 'kz'"):
        find_invariant_points(hc, "body_acc", "zr[front]", {"kz": (1.0, 2.0)})

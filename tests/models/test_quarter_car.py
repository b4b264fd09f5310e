"""Quarter car and 1DOF builders against the closed-form 2DOF/1DOF equations (eq. 2.7)."""

import math

import numpy as np
import pytest
from hypothesis import given

from suspopt.models import dampers, quarter_car, single_dof
from tests import strategies as S
from tests.oracles import quarter_car_matrices, quarter_car_tf

CAR = dict(ms=250.0, mu=35.0, ks=16e3, kt=160e3)
F = np.logspace(-1, 2, 400)  # 0.1-100 Hz


def car(c=1500.0, **kw):
    return quarter_car(**{**CAR, **kw}, damper=dampers.Linear(c=c))


def test_names_and_parameters():
    m = car()
    assert m.state_names == ("zs", "zs_dot", "zu", "zu_dot")
    assert m.disturbance_names == ("zr", "zr_dot")
    assert m.input_names == ()
    for name in (
        "body_acc",
        "susp_defl",
        "tyre_force",
        "damper_force",
        "damper_vel",
        "body_pos",
        "wheel_pos",
    ):
        assert name in m.output_names
    assert dict(m.params) == {
        "ms": 250.0,
        "mu": 35.0,
        "ks": 16e3,
        "cs": 1500.0,
        "kt": 160e3,
        "ct": 0.0,
        "g": 9.80665,
    }
    assert m.is_linear and m.is_smooth


@pytest.mark.parametrize("ct", [0.0, 300.0])
@pytest.mark.parametrize("cs", [0.0, 1500.0, 6000.0])
def test_transfer_functions_equal_closed_form(cs, ct):
    m = car(c=cs, ct=ct)
    ss = m.linearize()
    ref = quarter_car_tf(F, 250.0, 35.0, 16e3, cs, 160e3, ct)
    s = 2j * np.pi * F
    for out, H_ref in ref.items():
        G = ss.freqresp(F, input=["zr", "zr_dot"], output=out)  # (1, 2, n_f)
        H = G[0, 0] + s * G[0, 1]  # road velocity is s times road displacement
        np.testing.assert_allclose(H, H_ref, rtol=1e-9, atol=1e-12 * np.max(np.abs(H_ref)))


def test_matrices_equal_seed_equations():
    ss = car(c=1200.0, ct=150.0).linearize()
    A, B = quarter_car_matrices(250.0, 35.0, 16e3, 1200.0, 160e3, 150.0)
    np.testing.assert_allclose(ss.A, A, rtol=1e-14)
    np.testing.assert_allclose(ss.B, B, rtol=1e-14)


@given(
    ms=S.sprung_mass,
    mu=S.unsprung_mass,
    ks=S.spring_stiffness,
    kt=S.tyre_stiffness,
    cs=S.damping.filter(lambda c: c >= 10.0),
)
def test_passive_quarter_car_is_stable_with_unit_dc_gain(ms, mu, ks, kt, cs):
    ss = quarter_car(ms=ms, mu=mu, ks=ks, kt=kt, damper=dampers.Linear(c=cs)).linearize()
    assert ss.is_stable()
    assert ss.dcgain(input="zr", output="body_pos") == pytest.approx(1.0, rel=1e-9)
    assert ss.dcgain(input="zr", output="wheel_pos") == pytest.approx(1.0, rel=1e-9)
    assert ss.dcgain(input="zr", output="body_acc") == pytest.approx(0.0, abs=1e-9)


def test_undamped_natural_frequencies_equal_2dof_eigenproblem():
    ss = car(c=0.0).linearize()
    M = np.diag([250.0, 35.0])
    K = np.array([[16e3, -16e3], [-16e3, 16e3 + 160e3]])
    omega2 = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    np.testing.assert_allclose(ss.natural_frequencies(), np.sqrt(omega2) / (2 * np.pi), rtol=1e-10)
    np.testing.assert_allclose(ss.damping_ratios(), 0.0, atol=1e-12)


def test_with_params_is_a_new_model_and_validates():
    m = car()
    m2 = m.with_params(ks=20e3)
    assert m.params["ks"] == 16e3 and m2.params["ks"] == 20e3
    with pytest.raises(ValueError, match=r"ks must be finite and > 0 \[N/m\]; got -1"):
        m.with_params(ks=-1.0)
    with pytest.raises(TypeError, match="unknown parameter 'kz'.*available: ms, mu"):
        m.with_params(kz=1.0)
    with pytest.raises(TypeError):
        m.params["ks"] = 1.0  # read-only mapping


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"ms": 0.0}, r"quarter_car: ms must be finite and > 0 \[kg\]; got 0.0"),
        ({"mu": -35.0}, r"quarter_car: mu must be finite and > 0 \[kg\]; got -35.0"),
        ({"ks": math.nan}, r"quarter_car: ks must be finite and > 0 \[N/m\]; got nan"),
        ({"kt": 0.0}, r"kt must be finite and > 0 \[N/m\]; got 0.0"),
        ({"ct": -1.0}, r"ct must be finite and >= 0 \[N s/m\]; got -1.0"),
    ],
)
def test_bad_parameters_raise(kw, match):
    with pytest.raises(ValueError, match=match):
        car(**kw)


def test_bad_damper_values_raise():
    with pytest.raises(
        ValueError, match=r"dampers.Linear: c must be finite and >= 0 \[N s/m\]; got -5"
    ):
        dampers.Linear(c=-5.0)
    with pytest.raises(ValueError, match=r"dampers.Asymmetric: c_rebound must be finite"):
        dampers.Asymmetric(c_bump=1000.0, c_rebound=math.inf)
    with pytest.raises(ValueError, match="dampers.Coulomb: F0 must be finite and >= 0"):
        dampers.Coulomb(F0=-1.0)
    with pytest.raises(TypeError, match="expected a damper or tyre component"):
        quarter_car(**CAR, damper=1500.0)


@pytest.mark.parametrize("c", [0.0, 40.0, 400.0])
def test_single_dof_base_and_force_excitation_closed_form(c):
    m, k = 100.0, 1e4
    s = 2j * np.pi * F
    base = single_dof(m=m, k=k, damper=dampers.Linear(c=c)).linearize()
    G = base.freqresp(F, input=["zr", "zr_dot"], output="body_pos")
    np.testing.assert_allclose(
        G[0, 0] + s * G[0, 1], (c * s + k) / (m * s**2 + c * s + k), rtol=1e-9
    )
    force = single_dof(m=m, k=k, damper=dampers.Linear(c=c), excitation="force").linearize()
    assert force.input_names == ("force",)
    H = force.freqresp(F, input="force", output="body_pos")
    np.testing.assert_allclose(H, 1.0 / (m * s**2 + c * s + k), rtol=1e-9)
    with pytest.raises(
        ValueError, match="single_dof: unknown excitation 'road'; available: base, force"
    ):
        single_dof(m=m, k=k, damper=dampers.Linear(c=c), excitation="road")


def test_static_load_is_the_corner_weight():
    m = car()
    assert m.static_loads() == {"tyre_force": pytest.approx((250.0 + 35.0) * 9.80665, rel=1e-15)}
    assert m.static_loads({"ms": 400.0})["tyre_force"] == pytest.approx(435.0 * 9.80665)


def test_lift_off_tyre_cannot_pull():
    """A wheel dropped into a deep pothole leaves the road: the tyre force never goes below
    minus the static load, and `airborne` flags the time off the road."""
    import suspopt as so

    m = quarter_car(**CAR, damper=dampers.Linear(c=1500.0), lift_off=True)
    assert not m.is_linear and "airborne" in m.output_names
    static = (250.0 + 35.0) * 9.80665
    t = np.arange(0.0, 1.0, 1e-4)
    zr = np.where((t > 0.2) & (t < 0.3), -0.08, 0.0)  # an 8 cm deep, 100 ms pothole
    traj = so.simulate(m, t, w={"zr": zr})
    F = traj["tyre_force"]
    assert F.min() == pytest.approx(-static, rel=1e-12)
    air = traj["airborne"].astype(bool)
    assert 0.0 < air.mean() < 0.2
    np.testing.assert_allclose(F[air], -static, rtol=1e-12)
    # while airborne the wheel is in free flight: m_u z_u'' = spring + damper forces only
    lin = so.simulate(car(), t, w={"zr": zr})
    assert lin["tyre_force"].min() < -static  # the linear tyre pulls the wheel down

"""ISO 2631-1 weightings against the standard's Table 3; VDV; comfort reactions."""

import numpy as np
import pytest

from suspopt.linear import comfort_reaction, vdv, weight_time_history, weighting
from tests.linear.iso2631_table3 import F_NOMINAL, WD, WK


@pytest.mark.parametrize("name, table", [("Wk", WK), ("Wd", WD)])
def test_magnitude_equals_iso_2631_table_3(name, table):
    """Table 3 gives 3 significant figures: allow 0.5 % (1 % below 10, 2 % below 1)."""
    H = np.abs(weighting(name).freqresp(F_NOMINAL, "a", "a_w")) * 1000
    tab = np.array(table)
    tol = np.where(tab < 1, 0.02, np.where(tab < 10, 0.01, 0.005))
    np.testing.assert_array_less(np.abs(H / tab - 1), tol)


def test_weightings_are_stable_filters_with_the_right_asymptotes():
    for name in ("Wk", "Wd", "Wc", "We", "Wj", "Wf"):
        ss = weighting(name)
        assert ss.is_stable(), name
        assert abs(ss.freqresp([1e-4], "a", "a_w")[0]) < 1e-3  # band-limited below f1
        assert abs(ss.freqresp([1e4], "a", "a_w")[0]) < 1e-3  # and above f2
    # Wk between the upward step and 12.5 Hz: close to 1; below the step: (2.37/3.35)^2
    assert abs(weighting("Wk").freqresp([1.0], "a", "a_w")[0]) == pytest.approx(
        (2.37 / 3.35) ** 2, rel=0.05
    )


def test_weighted_time_history_of_a_sine():
    t = np.arange(0.0, 30.0, 5e-4)
    for f, gain in ((5.0, 1.039), (1.0, 0.482)):  # Table 3, Wk
        aw = weight_time_history(2.0 * np.sin(2 * np.pi * f * t), t, "Wk")
        steady = aw[t > 10.0]
        assert np.sqrt(2 * np.mean(steady**2)) == pytest.approx(2.0 * gain, rel=0.005)


def test_vdv_closed_forms():
    t = np.linspace(0.0, 16.0, 16001)
    assert vdv(np.full_like(t, 1.5), t) == pytest.approx(1.5 * 16**0.25, rel=1e-12)
    # a sine of amplitude A over T: (3/8 A^4 T)^(1/4)
    a = 2.0 * np.sin(2 * np.pi * 4.0 * t)
    assert vdv(a, t) == pytest.approx((3 / 8 * 2.0**4 * 16.0) ** 0.25, rel=1e-4)


def test_comfort_words_follow_annex_c():
    assert comfort_reaction(0.1) == "not uncomfortable"
    assert comfort_reaction(0.4) == "a little uncomfortable"
    assert comfort_reaction(0.7) == "fairly uncomfortable"
    assert comfort_reaction(0.9) == "fairly uncomfortable / uncomfortable"
    assert comfort_reaction(1.3) == "uncomfortable / very uncomfortable"
    assert comfort_reaction(3.0) == "extremely uncomfortable"


def test_bad_input():
    with pytest.raises(ValueError, match="unknown weighting 'Wz'; available: Wk, Wd"):
        weighting("Wz")
    with pytest.raises(ValueError, match=r"a_w_rms must be finite and >= 0 \[m/s²\]; got -1"):
        comfort_reaction(-1.0)
    with pytest.raises(ValueError, match="a and t must be 1-D of equal length"):
        weight_time_history(np.zeros(5), np.arange(4.0), "Wk")


def test_wk_is_the_cascade_scipy_realises_from_the_annex_a_polynomials():
    """The filter (realised without scipy.signal) against Annex A's four transfer functions
    realised by scipy.signal.tf2ss in tests/design/oracle.py: the same response."""
    from tests.design.oracle import wk_filter

    A, B, C, D = wk_filter()
    f = np.geomspace(0.01, 1000.0, 200)
    ref = np.array(
        [(C @ np.linalg.solve(2j * np.pi * x * np.eye(A.shape[0]) - A, B) + D)[0, 0] for x in f]
    )
    ss = weighting("Wk")
    assert ss.A.shape == A.shape
    # 1e-8: the dense solve of the oracle loses digits deep in the high-pass stop band
    np.testing.assert_allclose(ss.freqresp(f, "a", "a_w"), ref, rtol=1e-8, atol=0)

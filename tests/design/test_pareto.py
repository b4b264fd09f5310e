"""Pareto fronts by ε-constraint: against independent formulas and brute-force grids."""

import numpy as np
import pytest
import scipy.optimize

from suspopt import design
from suspopt.models import dampers, quarter_car

from .oracle import G, batch_unweighted, quarter_car_rms

CAR = {"ms": 250.0, "mu": 35.0, "ks": 16e3, "kt": 160e3}
STATIC = (CAR["ms"] + CAR["mu"]) * G  # static tyre load [N]


def car():
    return quarter_car(**CAR, damper=dampers.Linear(c=1500.0))


def indep(cs, ks=CAR["ks"], weighted=False):
    return quarter_car_rms(CAR["ms"], CAR["mu"], ks, cs, CAR["kt"], weighted=weighted)


def test_damping_front_between_comfort_and_road_holding():
    """Over cs alone the front is the damping range between the comfort optimum and the
    road-holding optimum (the classic result: the first lies below the second); each point
    is the damping whose DLC equals ε (root of the independent formula)."""
    front = design.pareto(
        car(), {"cs": (100.0, 1e4)}, ("body_acc_w", "tyre_force/static"), n_points=7
    )
    cs = front.params["cs"]
    assert np.all(np.diff(cs) > 0)  # more damping along the front...
    assert np.all(np.diff(front.values[:, 0]) > 0)  # ...worse comfort
    assert np.all(np.diff(front.values[:, 1]) < 0)  # ...better road holding
    c_comfort = scipy.optimize.minimize_scalar(
        lambda c: indep(c, weighted=True)["body_acc"],
        bounds=(100, 1e4),
        method="bounded",
        options={"xatol": 1e-6},
    ).x
    c_hold = scipy.optimize.minimize_scalar(
        lambda c: indep(c)["tyre_force"],
        bounds=(100, 1e4),
        method="bounded",
        options={"xatol": 1e-6},
    ).x
    assert c_comfort < c_hold
    assert cs[0] == pytest.approx(c_comfort, rel=1e-3)
    assert cs[-1] == pytest.approx(c_hold, rel=1e-3)
    for c, (f1, f2) in zip(cs[1:-1], front.values[1:-1], strict=True):
        root = scipy.optimize.brentq(
            lambda x, f2=f2: indep(x)["tyre_force"] / STATIC - f2, c_comfort, c_hold, xtol=1e-9
        )
        assert c == pytest.approx(root, rel=1e-6)
        assert f1 == pytest.approx(indep(c, weighted=True)["body_acc"], rel=1e-8)
    assert front.warm[1:-1].all()


def test_two_parameter_front_is_not_dominated_by_a_brute_force_grid():
    """Comfort vs working space over (ks, cs): no grid design beats a front point in both."""
    box = {"ks": (10e3, 40e3), "cs": (300.0, 6000.0)}
    front = design.pareto(car(), box, ("body_acc", "susp_defl"), n_points=6)
    ks, cs = np.meshgrid(np.linspace(*box["ks"], 120), np.geomspace(*box["cs"], 120))
    acc, defl = batch_unweighted(CAR["ms"], CAR["mu"], ks, cs, CAR["kt"])
    for f1, f2 in front.values:
        feasible = defl <= f2
        assert acc[feasible].min() >= f1 * (1 - 1e-9)
        assert acc[feasible].min() <= f1 * (1 + 1e-2)  # and the grid comes close
    # the ε multiplier is the front's slope: re-optimise at ε ± 0.2 %
    eps = front.values[2, 1]
    d = 2e-3 * eps
    f_up, f_dn = (
        design.optimize(car(), box, "body_acc", {"susp_defl": e}).objective
        for e in (eps + d, eps - d)
    )
    assert front.slope[2] == pytest.approx((f_up - f_dn) / (2 * d), rel=1e-3)
    assert front.slope[0] == 0.0 and np.isnan(front.slope[-1])
    assert all(it <= 15 for it, w in zip(front.iterations, front.warm, strict=True) if w)
    rows = front.rows()
    assert len(rows) == 6 and {"body_acc", "susp_defl", "ks", "cs", "slope"} <= set(rows[0])


def test_pareto_bad_input():
    with pytest.raises(ValueError, match="n_points must be an integer >= 2"):
        design.pareto(car(), {"cs": (100.0, 1e4)}, n_points=1)
    with pytest.raises(ValueError, match="must differ"):
        design.pareto(car(), {"cs": (100.0, 1e4)}, ("body_acc", "body_acc"))
    with pytest.raises(ValueError, match="unknown quantity"):
        design.pareto(car(), {"cs": (100.0, 1e4)}, ("body_acc", "comfort"))

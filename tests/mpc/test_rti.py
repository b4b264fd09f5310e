"""The nonlinear MPC's condensed real-time iteration (``qp_solver="daqp"``, the default).

Its QP step against an independent solve of the same multiple-shooting QP (qpOASES's
exact active set on the sparse QP, states not eliminated), with the travel limit and
the command bounds active; the compiled driver's QP against the symbolic condensing; its
closed loop against the RTI + OSQP path's; the compiled library reused by a new process;
the daqp-package and virtual-machine fallbacks.
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from suspopt import _compile
from suspopt.control import Weights, evaluate
from suspopt.models import full_car, half_truck, quarter_car
from suspopt.models.dampers import Linear
from suspopt.models.presets import MIDSIZE_CAR, TRACTOR_SEMITRAILER
from suspopt.models.semiactive import SemiActive
from suspopt.mpc import NMPCConfig, NonlinearMPC
from suspopt.mpc.rti import CondensedRTI, condensed_qp
from suspopt.road import iso8608, two_tracks

C_MIN, C_MAX = 300.0, 4000.0
QUARTER = quarter_car(
    ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=SemiActive(c_min=C_MIN, c_max=C_MAX, tau=0.01)
)
FORCE = quarter_car(
    ms=250.0,
    mu=35.0,
    ks=16e3,
    kt=160e3,
    damper=SemiActive(c_min=C_MIN, c_max=C_MAX, command="force"),
)


def _truck():
    sa = SemiActive(c_min=2e3, c_max=3e4)
    return half_truck(
        **TRACTOR_SEMITRAILER, dampers={"front": Linear(c=1e4), "rear": sa, "trailer": sa}
    )


def _steps(model, cfg, seed):
    """One RTI step of the condensed path and of qpOASES on the sparse QP, same start."""
    fast, z0, theta = _start(model, cfg, seed)
    ref = NonlinearMPC(model, config=NMPCConfig(**{**_kw(cfg), "qp_solver": "qpoases"})).policy()
    assert isinstance(fast.solver, CondensedRTI)
    za, oka, _, _ = fast.solver.solve(z0, theta)
    zb, okb, _, _ = ref.solver.solve(z0, theta)
    assert oka and okb
    return fast.tr, z0, za, zb


def _start(model, cfg, seed):
    """A policy and a hard (z, theta): travel limits reached, commands off centre."""
    pol = NonlinearMPC(model, config=cfg).policy()
    tr = pol.tr
    rng = np.random.default_rng(seed)
    x = rng.normal(size=tr.nx) * tr.x_scale * 3.0
    for ch in NonlinearMPC(model).plant.channels:  # valve states inside their range
        if ch.lag is not None:
            i = tr.model.state_names.index(ch.lag_state)
            x[i] = rng.uniform(0.1, 0.9) * tr.x_scale[i]
    W = rng.normal(size=(tr.nw, tr.N + 1)) * 0.02
    u0 = np.where(np.isfinite(tr.lb_u), 0.5 * (tr.lb_u + tr.ub_u), 0.0)
    z = tr.initial_guess(0.5 * x, u0)
    z[tr.n_states :] += rng.uniform(-0.3, 0.3, size=tr.nz - tr.n_states)
    return pol, np.clip(z, tr.lbz, tr.ubz), pol._theta(x, W)


def _kw(cfg):
    return {f: getattr(cfg, f) for f in ("horizon", "travel_max", "travel_weight", "preview")}


@pytest.mark.parametrize(
    ("model", "horizon", "seed"),
    [(QUARTER, 20, 0), (QUARTER, 8, 1), (FORCE, 12, 2), (_truck(), 8, 3)],
    ids=["quarter-N20", "quarter-N8", "force-commanded", "half-truck"],
)
def test_condensed_step_equals_the_sparse_qp_step(model, horizon, seed):
    cfg = NMPCConfig(horizon=horizon, travel_max=0.01)
    tr, z0, za, zb = _steps(model, cfg, seed)
    step = zb - z0
    np.testing.assert_allclose(za - z0, step, atol=1e-6 * np.max(np.abs(step)))
    # the step reaches the travel limit (slacks > 0) and the command bounds
    assert np.max(zb[tr.n_states + tr.nu * tr.N :]) > 1e-3
    U = zb[tr.n_states : tr.n_states + tr.nu * tr.N] * np.tile(tr.u_scale, tr.N)
    lb, ub = np.tile(tr.lb_u, tr.N), np.tile(tr.ub_u, tr.N)
    at = np.isclose(U, lb, rtol=0, atol=1e-6 * (ub - lb)) | np.isclose(
        U, ub, rtol=0, atol=1e-6 * (ub - lb)
    )
    assert at.any()


@pytest.mark.slow
def test_condensed_step_equals_the_sparse_qp_step_full_car():
    car = full_car(**MIDSIZE_CAR, dampers=SemiActive(c_min=C_MIN, c_max=C_MAX, tau=0.01))
    tr, z0, za, zb = _steps(car, NMPCConfig(horizon=10, travel_max=0.01), 4)
    step = zb - z0
    np.testing.assert_allclose(za - z0, step, atol=1e-6 * np.max(np.abs(step)))
    assert np.max(zb[tr.n_states + tr.nu * tr.N :]) > 1e-3


@pytest.mark.skipif(_compile._compiler() is None, reason="no C compiler")
@pytest.mark.parametrize(
    ("model", "horizon", "seed"),
    [(QUARTER, 12, 5), (FORCE, 6, 6), (_truck(), 5, 7)],
    ids=["quarter", "force-commanded", "half-truck"],
)
def test_compiled_driver_qp_equals_the_symbolic_condensing(model, horizon, seed):
    """The driver's C loops build the QP the MX graph of ``condensed_qp`` builds."""
    cfg = NMPCConfig(horizon=horizon, travel_max=0.01)
    pol, z, theta = _start(model, cfg, seed)
    assert pol.solver.one_call
    H, f, A, lo, up, T, t = (a.copy() for a in pol.solver.qp(z, theta))
    ref = condensed_qp(pol.tr, cfg.travel_weight, cfg.travel_max)  # CasADi's VM
    Hr, fr, Atr, lbA, ubA, lbv, ubv, Tr, tr_ = (np.array(a) for a in ref(z, theta))
    scale = np.max(np.abs(Hr))
    np.testing.assert_allclose(H, Hr, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(f, fr.ravel(), rtol=0, atol=1e-12 * np.max(np.abs(fr)))
    np.testing.assert_allclose(A, Atr.T, rtol=0, atol=1e-12 * np.max(np.abs(Atr)))
    np.testing.assert_allclose(lo, np.concatenate([lbv.ravel(), lbA.ravel()]), atol=1e-12)
    np.testing.assert_allclose(up, np.concatenate([ubv.ravel(), ubA.ravel()]), atol=1e-12)
    np.testing.assert_allclose(T, Tr, rtol=0, atol=1e-12 * np.max(np.abs(Tr)))
    np.testing.assert_allclose(t, tr_.ravel(), rtol=0, atol=1e-12 * np.max(np.abs(tr_)))


def test_a_setting_the_driver_lacks_takes_the_daqp_package_to_the_same_step():
    cfg = NMPCConfig(horizon=10, travel_max=0.01)
    pol, z, theta = _start(QUARTER, cfg, 8)
    slow = NonlinearMPC(
        QUARTER, config=NMPCConfig(horizon=10, travel_max=0.01, solver_options={"sing_tol": 1e-11})
    ).policy()
    assert not slow.solver.one_call
    za, oka, _, _ = pol.solver.solve(z, theta)
    zb, okb, _, _ = slow.solver.solve(z, theta)
    assert oka and okb
    step = zb - z
    np.testing.assert_allclose(za - z, step, rtol=0, atol=1e-8 * np.max(np.abs(step)))


def _closed_loop(car, road, seconds):
    ctrls = {
        "daqp": NonlinearMPC(car),
        "osqp": NonlinearMPC(car, config=NMPCConfig(qp_solver="osqp")),
    }
    ev = evaluate(car, ctrls, road=road, speed_mps=20.0, duration_s=seconds, weights=Weights())
    rows = {r["controller"]: r for r in ev.table}
    for i, name in enumerate(ctrls):
        run = ev.runs[i]
        assert rows[name]["fallbacks"] == 0 and rows[name]["max_band_distance_N"] < 1e-9
        assert np.all((run.commands >= C_MIN) & (run.commands <= C_MAX))
    assert ctrls["daqp"].label == "NMPC (rti/daqp, N=20, preview)"
    return rows


def test_closed_loop_cost_equals_the_osqp_path_quarter_car():
    rows = _closed_loop(QUARTER, iso8608("C", 120.0, 0.05, seed=1), 2.0)
    assert rows["daqp"]["cost"] == pytest.approx(rows["osqp"]["cost"], rel=0.01)


@pytest.mark.slow
def test_closed_loop_cost_equals_the_osqp_path_full_car():
    car = full_car(**MIDSIZE_CAR, dampers=SemiActive(c_min=C_MIN, c_max=C_MAX, tau=0.01))
    rows = _closed_loop(car, two_tracks("C", 100.0, 0.05, track_m=1.5, seed=1), 0.5)
    assert rows["daqp"]["cost"] == pytest.approx(rows["osqp"]["cost"], rel=0.01)


def test_defaults_and_choices():
    assert NMPCConfig().qp_solver == "daqp"
    assert NMPCConfig(integrator="radau").qp_solver == "osqp"
    with pytest.raises(ValueError, match="daqp settings"):
        NonlinearMPC(QUARTER, config=NMPCConfig(solver_options={"nope": 1})).policy()


_BUILD = textwrap.dedent(
    """
    import json, sys
    import numpy as np
    from suspopt import _compile
    from suspopt.models import quarter_car
    from suspopt.models.semiactive import SemiActive
    from suspopt.mpc import NonlinearMPC
    if sys.argv[1] == "forbid":
        def no_compiler(*a, **k):
            raise AssertionError("compiled again")
        _compile.subprocess.run = no_compiler
    car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
                      damper=SemiActive(c_min=300.0, c_max=4000.0, tau=0.01))
    pol = NonlinearMPC(car).policy()
    plan = pol.solve(np.array([0.0, 0.3, 0.0, -0.2, 0.0]), np.zeros((2, 1)))
    print(json.dumps({"path": str(pol.solver.path), "u": plan.commands.tolist()}))
    """
)


def _run(env, mode):
    out = subprocess.run(
        [sys.executable, "-c", _BUILD, mode], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(_compile._compiler() is None, reason="no C compiler")
def test_a_new_process_reuses_the_compiled_library(tmp_path):
    env = {**os.environ, "SUSPOPT_CACHE": str(tmp_path)}
    first = _run(env, "build")
    libs = sorted(tmp_path.glob("*.so"))
    assert [str(p) for p in libs] == [first["path"]]
    before = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in tmp_path.iterdir()}
    second = _run(env, "forbid")  # gcc may not run: the library comes from the cache
    after = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in tmp_path.iterdir()}
    assert second["path"] == first["path"] and after == before
    assert second["u"] == first["u"]
    # without a compiler: CasADi's virtual machine, the same plan
    vm = _run({**env, "SUSPOPT_JIT": "0"}, "forbid")
    assert vm["path"] == "None"
    np.testing.assert_allclose(vm["u"], first["u"], rtol=1e-9)


def test_compiled_functions_equal_the_virtual_machine():
    x, y = ca.SX.sym("x", 3), ca.SX.sym("y", 2)
    f = ca.Function(
        "f_test_rti", [x, y], [ca.vertcat(ca.sin(x) * y[0], y[1] ** 3), ca.mtimes(x, y.T)]
    )
    a, b = np.array([0.1, -2.0, 3.0]), np.array([1.5, -0.5])
    got = _compile.compiled_function(f)(a, b)
    want = [np.array(o) for o in f(a, b)]
    np.testing.assert_allclose(got[0], want[0].ravel(), rtol=1e-14)
    np.testing.assert_allclose(got[1], want[1], rtol=1e-14)
    np.testing.assert_allclose(got[1], np.outer(a, b), rtol=1e-14)
    sp = ca.Function("g_test_rti", [x], [ca.jacobian(ca.sin(x), x)])  # diagonal: sparse
    with pytest.raises(ValueError, match="sparse"):
        _compile.compiled_function(sp)


_CALLER = """
CASADI_SYMBOL_EXPORT double so_sep_call(double a, double b) {
  const double *arg[2] = {&a, &b};
  double out;
  double *res[1] = {&out};
  return so_sep_f(arg, res, 0, 0, 0) ? -1.0 : out;
}
"""


@pytest.mark.skipif(_compile._compiler() is None, reason="no C compiler")
def test_separate_translation_units_link_into_one_library(tmp_path, monkeypatch):
    import ctypes

    monkeypatch.setenv("SUSPOPT_CACHE", str(tmp_path))
    a, b = ca.SX.sym("a"), ca.SX.sym("b")
    f = ca.Function("so_sep_f", [a, b], [ca.sin(a) * b**2])
    lib = _compile.compiled_library(_CALLER, name="sep", functions=(f,), separate=True)
    call = lib.lib.so_sep_call
    call.restype, call.argtypes = ctypes.c_double, [ctypes.c_double, ctypes.c_double]
    assert call(0.7, -1.5) == pytest.approx(np.sin(0.7) * 2.25, rel=1e-14)
    assert [p.name for p in tmp_path.glob("sep_*.so")] == [Path(lib.path).name]
    # a unit that does not compile: no library, and no compile folder left behind
    broken = _compile.compiled_library(
        _CALLER + "int so_sep_broken( {", name="sep", functions=(f,), separate=True
    )
    assert broken is None
    assert not list(tmp_path.glob("tmp-compile-*"))

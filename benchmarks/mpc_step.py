"""Per-step time of suspopt's MPCs, QP and nonlinear, against their own fallbacks and the anchors.

Closed loops on ISO 8608 class C at 20 m/s record the (measurement, state, road window)
of every 5 ms step; every method of a table then takes those steps in order (warm starts
see a realistic sequence), the methods interleaved round-robin within each step (the
order rotating) so the noise of a shared machine hits every method alike. Times are the
medians and 99th percentiles of the wall time of the whole controller call
(``time.perf_counter``, first call excluded); each row's ratio is to suspopt's default
for the same vehicle, measured in the same run.

Vehicles: the quarter car (ms 250 kg, mu 35 kg, ks 16 kN/m, kt 160 kN/m), the full car
(1200 kg, four independent corners) with c in [300, 4000] N s/m, and the half truck
(:data:`suspopt.models.presets.TRACTOR_SEMITRAILER`) with three semi-active axles, c in
[2, 30] kN s/m. The NMPC tables put a 10 ms valve lag on every damper
(``SemiActive(..., tau=0.01)``); the prediction is the bilinear F = -c v.

Tables:

1. QP MPC (:class:`suspopt.mpc.SemiActiveMPC`, horizon 20), the default configuration
   against ``backend="daqp"`` and ``backend="osqp"``; ``|dF0|`` is the largest distance
   over the checked steps of the QP's first force from the exact optimum of the same QP
   (the QP data the controller built at that step, solved by Clarabel's interior point
   to 1e-10).
2. The horizon scan: the full car's QP MPC at N = 10, 20, 40, 80, the default
   configuration, ``formulation="condensed"`` / ``"sparse"`` and ``backend="hpipm"``
   (HPIPM on the sparse form), and the least-squares slope of log(median step time)
   against log(N) of each.
3. NMPC (:class:`suspopt.mpc.NonlinearMPC`, RTI), the default configuration against
   ``NMPCConfig(qp_solver="osqp")``, and acados on the same problem
   (``benchmarks/_acados_anchor.py``: RTI, full-condensing HPIPM, Gauss-Newton) when it
   loads, with its own C time; the closed-loop cost of each (``suspopt.control.evaluate``,
   mean stage cost with the default weights) shows the rows solve the same problem.
4. do-mpc (IPOPT, orthogonal collocation) on the quarter car's QP problem when
   ``import do_mpc`` works (timed after suspopt's row, not interleaved: each do-mpc step
   needs the QP's predicted velocities for its force band).

A configuration a controller does not know (an older suspopt) prints "not available".
Benchmarks are not tests.

Run: ``python benchmarks/mpc_step.py`` (``--quick``: about a minute, fewer steps);
``pip install -e '.[bench]'`` for do-mpc, acados as in ``benchmarks/_acados_anchor.py``.

Measured with the one-call RTI sample, the HPIPM back end and the daqp QP back end in
main, the tables run one after another (``--only qp``, ``--only horizon``, ``--only
nmpc``; 2000 steps each; acados installed beside the environment as in
``benchmarks/README.md``) on a 2-core machine otherwise idle (load average about 1: the
benchmark itself); the do-mpc rows are from an earlier full run under load (about 2):

    QP MPC, quarter car, 2000 steps; |dF0|: first force - exact QP optimum
      method                                     med [ms] p99 [ms]  /dflt  |dF0| [N]
      MPC (daqp, N=20, preview) [default]           0.018    0.062   1.00  9.3e-05 (500 steps)
      MPC (daqp, N=20, preview) [daqp]              0.016    0.060   0.92  9.3e-05 (500 steps)
      MPC (osqp, N=20, preview) [osqp]              0.117    0.301   6.64  1.16 (500 steps)
    QP MPC, full car, 2000 steps; |dF0|: first force - exact QP optimum
      method                                     med [ms] p99 [ms]  /dflt  |dF0| [N]
      MPC (daqp, N=20, preview) [default]           0.253    0.408   1.00  0.005 (500 steps)
      MPC (daqp, N=20, preview) [daqp]              0.244    0.401   0.97  0.005 (500 steps)
      MPC (osqp, N=20, preview) [osqp]              1.330    3.016   5.27  150 (500 steps)
    QP MPC, half truck, 2000 steps; |dF0|: first force - exact QP optimum
      method                                     med [ms] p99 [ms]  /dflt  |dF0| [N]
      MPC (daqp, N=20, preview) [default]           0.108    0.424   1.00  0.0765 (500 steps)
      MPC (daqp, N=20, preview) [daqp]              0.105    0.398   0.97  0.0765 (500 steps)
      MPC (osqp, N=20, preview) [osqp]              0.526    2.082   4.88  2.01e+03 (500 steps)
    QP MPC horizon scan, full car, 2000 steps: the default config and each formulation
      method                                     med [ms] p99 [ms]  /dflt
      MPC (daqp, N=10, preview) [default]           0.103    0.166   0.38
      MPC (daqp, N=10, preview) [condensed]         0.074    0.129   0.27
      MPC (sparse/osqp, N=10, preview) [sparse]     1.706    3.285   6.31
      MPC (sparse/hpipm, N=10, preview) [hpipm]     1.535    2.829   5.68
      MPC (daqp, N=20, preview) [default]           0.270    0.464   1.00
      MPC (daqp, N=20, preview) [condensed]         0.255    0.444   0.94
      MPC (sparse/osqp, N=20, preview) [sparse]     3.061    6.331  11.32
      MPC (sparse/hpipm, N=20, preview) [hpipm]     2.991    5.807  11.06
      MPC (daqp, N=40, preview) [default]           2.318    4.416   8.57
      MPC (daqp, N=40, preview) [condensed]         2.312    4.458   8.55
      MPC (sparse/osqp, N=40, preview) [sparse]     7.473   23.462  27.64
      MPC (sparse/hpipm, N=40, preview) [hpipm]     6.741   12.603  24.93
      MPC (sparse/hpipm, N=80, preview) [default]   14.950   27.843  55.28
      MPC (daqp, N=80, preview) [condensed]        31.846   46.627 117.76
      MPC (sparse/osqp, N=80, preview) [sparse]    19.932   53.685  73.71
      MPC (sparse/hpipm, N=80, preview) [hpipm]    15.031   28.264  55.58
      [default] log-log slope of the median step time against N: 2.47
      [condensed] log-log slope of the median step time against N: 2.94
      [sparse] log-log slope of the median step time against N: 1.19
      [hpipm] log-log slope of the median step time against N: 1.10
    NMPC (RTI), quarter car, valve lag 10 ms, 2000 steps; cost: 10 s closed loop
      method                                     med [ms] p99 [ms]  /dflt     cost  /dflt  fb
      NMPC (rti/daqp, N=20, preview) [default]      0.165    0.303   1.00   1.4980 1.0000   0
      NMPC (rti/osqp, N=20, preview) [osqp]         1.530    3.949   9.25   1.4980 1.0000   0
      acados RTI/HPIPM, N=20 [acados]               1.330    2.113   8.04   1.4982 1.0001   0
          its own C time (time_tot)                 0.267    0.481   1.61
      acados RTI/HPIPM, N=20 [acados, no shift]     0.587    0.911   3.55   1.5775 1.0531   0
          its own C time (time_tot)                 0.265    0.436   1.60
      [acados] code generation and gcc build: 2.0 s
      [acados, no shift] code generation and gcc build: 2.1 s
      [acados]: warm start shifted by one stage as suspopt's (get/set per stage)
      [acados, no shift]: acados's own warm start (the last solution)
    NMPC (RTI), full car, valve lag 10 ms, 2000 steps; cost: 10 s closed loop
      method                                     med [ms] p99 [ms]  /dflt     cost  /dflt  fb
      NMPC (rti/daqp, N=20, preview) [default]      0.887    1.474   1.00   1.1336 1.0000   0
      NMPC (rti/osqp, N=20, preview) [osqp]        26.279  131.290  29.64   1.1342 1.0005   0
      acados RTI/HPIPM, N=20 [acados]               2.724    4.012   3.07   1.1338 1.0001   0
          its own C time (time_tot)                 1.538    2.759   1.73
      acados RTI/HPIPM, N=20 [acados, no shift]     2.209    3.386   2.49   1.1942 1.0534   0
          its own C time (time_tot)                 1.848    2.999   2.08
      [acados] code generation and gcc build: 3.9 s
      [acados, no shift] code generation and gcc build: 4.1 s
      [acados]: warm start shifted by one stage as suspopt's (get/set per stage)
      [acados, no shift]: acados's own warm start (the last solution)
    NMPC (RTI), half truck, valve lag 10 ms, 2000 steps; cost: 10 s closed loop
      method                                     med [ms] p99 [ms]  /dflt     cost  /dflt  fb
      NMPC (rti/daqp, N=20, preview) [default]      0.861    1.823   1.00   2.5769 1.0000   0
      NMPC (rti/osqp, N=20, preview) [osqp]        13.900   89.266  16.14   2.5805 1.0014   0
    do-mpc, quarter car QP problem (200 steps)
      method                                     med [ms] p99 [ms]  /dflt
      MPC (daqp, N=20, preview) [default]           0.024    0.059   1.00
      do-mpc (IPOPT, collocation)                  37.220   45.094 1523.84
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from suspopt.control import Plant, Weights, evaluate
from suspopt.models import full_car, half_truck, quarter_car
from suspopt.models.presets import TRACTOR_SEMITRAILER
from suspopt.models.semiactive import SemiActive, band
from suspopt.mpc import MPCConfig, NMPCConfig, NonlinearMPC, SemiActiveMPC
from suspopt.mpc.qp import nominal_forces
from suspopt.road import iso8608, two_tracks

SPEED = 20.0
DT = 0.005
TAU = 0.01  # s: valve lag of the NMPC tables (as in the examples)
HORIZONS = (10, 20, 40, 80)
TABLES = ("qp", "horizon", "nmpc", "do-mpc")  # the tables, in the order printed
#: The horizon scan's methods: MPCConfig keywords of each.
HORIZON_METHODS = {
    "default": {},
    "condensed": {"formulation": "condensed"},
    "sparse": {"formulation": "sparse"},
    "hpipm": {"backend": "hpipm"},
}


# ---------------------------------------------------------------------------- vehicles
def vehicle(name: str, tau: float = 0.0):
    """The vehicle ``name`` with semi-active dampers of valve lag ``tau`` [s]."""
    if name == "quarter car":
        sa = SemiActive(c_min=300.0, c_max=4000.0, tau=tau)
        return quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=sa)
    if name == "full car":
        return full_car(
            m=1200.0,
            m1=40.0,
            m2=40.0,
            J_alpha=2000.0,
            J_beta=500.0,
            a=1.2,
            b=1.5,
            d1=0.75,
            d2=0.75,
            k1=30e3,
            k2=25e3,
            k01=200e3,
            k02=200e3,
            rear="independent",
            dampers=SemiActive(c_min=300.0, c_max=4000.0, tau=tau),
        )
    sa = SemiActive(c_min=2e3, c_max=3e4, tau=tau)
    return half_truck(**TRACTOR_SEMITRAILER, dampers={"front": sa, "rear": sa, "trailer": sa})


def road(name: str, seconds: float):
    """ISO 8608 class C, with the preview and the wheelbase to spare."""
    length = SPEED * seconds + 100.0
    if name == "full car":
        return two_tracks("C", length, 0.05, track_m=1.5, seed=1)
    return iso8608("C", length, 0.05, seed=1)


VEHICLES = ("quarter car", "full car", "half truck")


# ---------------------------------------------------------------------------- recording
class _Recorder:
    """A policy wrapper that records what the controllers will see at every step."""

    def __init__(self, pol, preview_steps: int):
        self.pol, self.seen = pol, []
        self.kind, self.dt, self.preview_steps = pol.kind, pol.dt, preview_steps
        self.fallbacks, self.last_fallback = 0, False

    def reset(self):
        self.pol.reset()

    def __call__(self, t, y, x, w):
        self.seen.append((y.copy(), x.copy(), w.copy()))
        return self.pol(t, y, x, w[:, : self.pol.preview_steps + 1])


class _Wrap:
    label = "record"

    def __init__(self, pol):
        self.pol = pol

    def bind(self, plant):
        return self.pol


def record(car, rd, seconds: float, preview: int):
    """(measurement, state, road window of ``preview`` steps) of each step of a loop."""
    mpc = SemiActiveMPC(car, config=MPCConfig(dt=DT, horizon=20))
    rec = _Recorder(mpc.bind(Plant(car)), preview)
    evaluate(car, _Wrap(rec), road=rd, speed_mps=SPEED, duration_s=seconds)
    return rec.seen


# ---------------------------------------------------------------------------- timing
def stats(times) -> tuple[float, float]:
    """Median and 99th percentile [s], without the first call."""
    t = np.asarray(times[1:])
    return float(np.median(t)), float(np.percentile(t, 99))


def interleaved(policies: dict, seen, hooks=None) -> dict:
    """Per-step wall times of each policy, round-robin over the steps (order rotating)."""
    names = list(policies)
    times = {n: [] for n in names}
    for i, (y, x, w) in enumerate(seen):
        for j in range(len(names)):
            n = names[(i + j) % len(names)]
            pol = policies[n]
            t0 = time.perf_counter()
            pol(0.0, y, x, w[:, : pol.preview_steps + 1])
            times[n].append(time.perf_counter() - t0)
            if hooks and n in hooks:
                hooks[n](x, w)
    return times


def build(make):
    """``make()``, or the reason it is not available (a setting this suspopt lacks)."""
    try:
        return make(), None
    except (TypeError, ValueError) as e:
        msg = str(e)
        return None, f"not available ({msg if len(msg) <= 64 else msg[:61] + '...'})"


# ---------------------------------------------------------------------------- accuracy
class ExactCheck:
    """Distance of a QP policy's first force from the exact optimum of the QP it solved.

    After each step, the QP of that step is formed again from the public pieces of the
    policy (``pol.qp.vectors`` of the measured state and road window, with the previous
    plan shifted as the nominal forces) and solved with Clarabel to 1e-10; the policy's
    planned first force (``pol.F_plan``, before the projection onto the measured band) is
    compared with it. Any back end qualifies (the check does not look inside it); where
    the policy lacks these pieces (another version of suspopt), :attr:`available` is
    False and the column prints n/a.
    """

    def __init__(self, pol, max_checks: int):
        import clarabel
        import scipy.sparse as sp

        self.errors: list[float] = []
        self.max_checks = max_checks
        self.pol = pol
        self.available = all(hasattr(pol, a) for a in ("qp", "F_plan", "ix", "iw")) and all(
            hasattr(pol.qp, a) for a in ("P", "A", "vectors", "forces", "nd", "N", "nx")
        )
        self.available = self.available and getattr(pol, "f_lag", np.zeros(0)).size == 0
        if not self.available:
            return
        self.clarabel, self.sp, self.qp = clarabel, sp, pol.qp
        self.P = sp.triu(sp.csc_matrix(pol.qp.P)).tocsc()
        self.A = sp.csc_matrix(pol.qp.A)
        self.F_before = None
        s = clarabel.DefaultSettings()
        s.verbose = False
        s.tol_gap_abs = s.tol_gap_rel = s.tol_feas = 1e-10
        s.tol_ktratio = 1e-10
        self.settings = s

    def before(self):
        """Keep the plan the next step starts from (its nominal forces)."""
        if self.available:
            F = self.pol.F_plan
            self.F_before = None if F is None else np.array(F)

    def __call__(self, x, w):
        """Check the step just taken from state ``x`` and road ``w`` (up to max_checks)."""
        pol, qp = self.pol, self.qp if self.available else None
        if qp is None or len(self.errors) >= self.max_checks:
            self.before()
            return
        if pol.last_fallback or pol.F_plan is None:
            self.before()
            return
        nd, N = qp.nd, qp.N
        F_prev = self.F_before
        F_nom = nominal_forces(F_prev, N, nd)
        theta = np.concatenate([x[pol.ix], w[pol.iw, : N + 1].T.ravel()])
        q, lb, ub = qp.vectors(theta, F_nom)
        try:
            self.errors.append(self._error(q, lb, ub, np.asarray(pol.F_plan)[:nd]))
        except (AttributeError, TypeError, ValueError):  # QP data of another shape
            self.available = False
            self.errors.clear()
        self.before()

    def _error(self, q, lb, ub, F0) -> float:
        """|first force - exact first force| [N], worst damper."""
        big = 1e29  # the QP's infinity (±1e30)
        up, lo = ub < big, lb > -big
        A = self.sp.vstack([self.A[up], -self.A[lo]]).tocsc()
        b = np.concatenate([ub[up], -lb[lo]])
        cones = [self.clarabel.NonnegativeConeT(len(b))]
        sol = self.clarabel.DefaultSolver(self.P, q, A, b, cones, self.settings).solve()
        z_star = np.array(sol.x)
        nd = self.qp.nd
        return float(np.max(np.abs(F0 - self.qp.forces(z_star)[:nd])))

    @property
    def worst(self) -> float | None:
        """Largest |dF0| [N] over the checked steps, None if unavailable."""
        return max(self.errors) if self.errors else None


# ---------------------------------------------------------------------------- do-mpc
def time_do_mpc(car, seen, n_steps):
    """The quarter car's QP problem in do-mpc: continuous model, collocation, IPOPT."""
    import casadi as ca
    import do_mpc

    plant = Plant(car)
    ss = plant.force_model()
    mpc = SemiActiveMPC(car, config=MPCConfig(dt=DT, horizon=20))
    cfg = mpc.config
    N, dt = cfg.horizon, cfg.dt
    model = do_mpc.model.Model("continuous")
    x = model.set_variable("_x", "x", (4, 1))
    F = model.set_variable("_u", "F")
    zr = model.set_variable("_tvp", "zr")
    zrd = model.set_variable("_tvp", "zr_dot")
    model.set_variable("_tvp", "F_lo")
    model.set_variable("_tvp", "F_hi")
    w = ca.vertcat(zr, zrd)
    model.set_rhs("x", ca.DM(ss.A) @ x + ca.DM(ss.B[:, :1]) * F + ca.DM(ss.B[:, 1:]) @ w)
    i_acc, i_defl = ss.output_names.index("body_acc"), ss.output_names.index("susp_defl")
    model.set_expression("acc", ca.DM(ss.C[i_acc : i_acc + 1]) @ x + ss.D[i_acc, 0] * F)
    model.set_expression("defl", ca.DM(ss.C[i_defl : i_defl + 1]) @ x)
    model.setup()
    ctrl = do_mpc.controller.MPC(model)
    ctrl.settings.n_horizon = N
    ctrl.settings.t_step = dt
    ctrl.settings.store_full_solution = False
    ctrl.settings.nlpsol_opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes"}
    wts = cfg.weights.outputs
    lterm = wts["body_acc"] * model.aux["acc"] ** 2 + wts["susp_defl"] * model.aux["defl"] ** 2
    ctrl.set_objective(lterm=lterm, mterm=ca.DM(0))
    ctrl.set_rterm(F=0.0)
    u_F, tv = model.u["F"], model.tvp
    ctrl.set_nl_cons("F_upper", u_F - tv["F_hi"], ub=0.0)
    ctrl.set_nl_cons("F_lower", tv["F_lo"] - u_F, ub=0.0)
    tvp = ctrl.get_tvp_template()
    state = {"w": np.zeros((2, N + 1)), "v": np.zeros(N)}

    def tvp_fun(t_now):
        W, v_hat = state["w"], state["v"]
        lo, hi = band(v_hat, plant.c_min[0], plant.c_max[0])
        for k in range(N + 1):
            j = min(k, W.shape[1] - 1)
            tvp["_tvp", k, "zr"] = W[0, j]
            tvp["_tvp", k, "zr_dot"] = W[1, j]
            tvp["_tvp", k, "F_lo"] = lo[min(k, N - 1)]
            tvp["_tvp", k, "F_hi"] = hi[min(k, N - 1)]
        return tvp

    ctrl.set_tvp_fun(tvp_fun)
    ctrl.setup()
    ref = mpc.bind(plant)  # the predicted velocities that set the band (not timed)
    times = []
    for _y, xs, W in seen[:n_steps]:
        W = W[:, : N + 1]
        plan = ref.solve(xs, W)
        state["w"], state["v"] = W, plan.velocity[0]
        t0 = time.perf_counter()
        ctrl.make_step(xs[:4].reshape(-1, 1))
        times.append(time.perf_counter() - t0)
    return times


# ---------------------------------------------------------------------------- tables
def fmt_row(name, med, p99, base, extra=""):
    """One table line: name, median and p99 [ms], ratio to the default, extra columns."""
    ratio = f"{med / base:6.2f}" if base else f"{'':6}"
    return f"  {name:<42} {med * 1e3:8.3f} {p99 * 1e3:8.3f} {ratio}  {extra}".rstrip()


HEAD = f"  {'method':<42} {'med [ms]':>8} {'p99 [ms]':>8} {'/dflt':>6}"


def qp_table(name, seconds, n_checks, out):
    """The QP MPC rows of one vehicle: default against OSQP, with the accuracy."""
    car = vehicle(name)
    seen = record(car, road(name, seconds), seconds, 20)
    plant = Plant(car)
    variants = {
        "default": lambda: MPCConfig(dt=DT, horizon=20),
        "daqp": lambda: MPCConfig(dt=DT, horizon=20, backend="daqp"),
        "osqp": lambda: MPCConfig(dt=DT, horizon=20, backend="osqp"),
    }
    pols, labels, checks, skipped = {}, {}, {}, []
    for key, make_cfg in variants.items():
        mpc, why = build(lambda make_cfg=make_cfg: SemiActiveMPC(car, config=make_cfg()))
        if mpc is None:
            skipped.append((key, why))
            continue
        pol = mpc.bind(plant)
        pols[key], labels[key] = pol, f"{mpc.label} [{key}]"
        checks[key] = ExactCheck(pol, n_checks)
    times = interleaved(pols, seen, hooks=checks)
    base = stats(times["default"])[0] if "default" in times else None
    out.append(f"QP MPC, {name}, {len(seen)} steps; |dF0|: first force - exact QP optimum")
    out.append(HEAD + "  |dF0| [N]")
    for key in pols:
        worst = checks[key].worst
        acc = "n/a" if worst is None else f"{worst:.3g} ({len(checks[key].errors)} steps)"
        out.append(fmt_row(labels[key], *stats(times[key]), base, acc))
    for key, why in skipped:
        out.append(f"  [{key}] {why}")
    return seen


def horizon_table(seconds, out):
    """The full car's default QP MPC at N = 10 ... 80 and the log-log slope."""
    name = "full car"
    car = vehicle(name)
    seen = record(car, road(name, seconds), seconds, max(HORIZONS))
    plant = Plant(car)
    pols, labels, skipped = {}, {}, set()
    for N in HORIZONS:
        for form, kw in HORIZON_METHODS.items():
            mpc, why = build(
                lambda N=N, kw=kw: SemiActiveMPC(car, config=MPCConfig(dt=DT, horizon=N, **kw))
            )
            if mpc is None:
                skipped.add(f"  [{form}] {why}")
                continue
            pols[N, form], labels[N, form] = mpc.bind(plant), f"{mpc.label} [{form}]"
    times = interleaved(pols, seen)
    base = stats(times[20, "default"])[0]
    out.append(
        f"QP MPC horizon scan, full car, {len(seen)} steps: the default config and each formulation"
    )
    out.append(HEAD)
    for key in pols:
        out.append(fmt_row(labels[key], *stats(times[key]), base))
    out.extend(sorted(skipped))
    for form in HORIZON_METHODS:
        Ns = [N for N in HORIZONS if (N, form) in pols]
        if len(Ns) < 2:
            continue
        meds = [stats(times[N, form])[0] for N in Ns]
        slope = np.polyfit(np.log(Ns), np.log(meds), 1)[0]
        out.append(f"  [{form}] log-log slope of the median step time against N: {slope:.2f}")


def nmpc_table(name, seconds, cost_seconds, acados, out):
    """The NMPC rows of one vehicle (valve lag on): default, OSQP, acados; costs."""
    car = vehicle(name, tau=TAU)
    seen = record(car, road(name, seconds), seconds, 20)
    plant = Plant(car)
    ctrls, skipped = {}, []
    for key, make_cfg in (
        ("default", lambda: NMPCConfig(dt=DT, horizon=20)),
        ("osqp", lambda: NMPCConfig(dt=DT, horizon=20, qp_solver="osqp")),
    ):
        mpc, why = build(lambda make_cfg=make_cfg: NonlinearMPC(car, config=make_cfg()))
        if mpc is None:
            skipped.append((key, why))
        else:
            ctrls[key] = mpc
    notes = []
    if acados is not None and name in ("quarter car", "full car"):
        for key, shift in (("acados", True), ("acados, no shift", False)):
            tag = name.split()[0] + ("" if shift else "_noshift")
            try:
                with contextlib.redirect_stdout(io.StringIO()):  # its CasADi-version notice
                    a = acados.AcadosNMPC(car, NMPCConfig(dt=DT, horizon=20), name=tag, shift=shift)
            except Exception as e:  # noqa: BLE001 - an anchor that fails is reported
                skipped.append((key, f"failed: {type(e).__name__}: {e}"))
                continue
            ctrls[key] = a
            notes.append(f"  [{key}] code generation and gcc build: {a.build_s:.1f} s")
        notes.append("  [acados]: warm start shifted by one stage as suspopt's (get/set per stage)")
        notes.append("  [acados, no shift]: acados's own warm start (the last solution)")
    pols = {k: c.bind(plant) for k, c in ctrls.items()}
    times = interleaved(pols, seen)
    base = stats(times["default"])[0] if "default" in times else None
    # the closed-loop cost of each, on its own run (not timed)
    rd = road(name, cost_seconds)
    ev = evaluate(
        car,
        {k: c for k, c in ctrls.items()},
        road=rd,
        speed_mps=SPEED,
        duration_s=cost_seconds,
        weights=Weights(),
    )
    cost = {row["controller"]: row["cost"] for row in ev.table}
    fb = {row["controller"]: row["fallbacks"] for row in ev.table}
    out.append(
        f"NMPC (RTI), {name}, valve lag {TAU * 1e3:g} ms, {len(seen)} steps; "
        f"cost: {cost_seconds:g} s closed loop"
    )
    out.append(HEAD + f"  {'cost':>7} {'/dflt':>6} {'fb':>3}")
    c0 = cost.get("default")
    for key, c in ctrls.items():
        rel = f"{cost[key] / c0:6.4f}" if c0 else f"{'':6}"
        extra = f"{cost[key]:7.4f} {rel} {fb[key]:3d}"
        out.append(fmt_row(f"{c.label} [{key}]", *stats(times[key]), base, extra))
        if key.startswith("acados"):
            med, p99 = stats(pols[key].c_times)
            out.append(fmt_row("    its own C time (time_tot)", med, p99, base))
    for key, why in skipped:
        out.append(f"  [{key}] {why}")
    out.extend(notes)


def main(argv=None) -> int:
    """Record the loops, run every method interleaved, print the tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps (about a minute)")
    ap.add_argument(
        "--only",
        choices=TABLES,
        action="append",
        help="print only these tables (repeatable; default all)",
    )
    args = ap.parse_args(argv)
    q = args.quick
    only = set(args.only or TABLES)
    # seconds of 5 ms steps: QP tables, horizon scan, NMPC tables, NMPC closed-loop cost
    qp_s, hz_s, nl_s, cost_s = (1.0, 0.5, 0.3, 0.5) if q else (10.0, 10.0, 10.0, 10.0)
    n_checks = 100 if q else 500
    out: list[str] = []

    def show():
        print("\n".join(out), flush=True)
        out.clear()

    for name in VEHICLES if "qp" in only else ():
        qp_table(name, qp_s, n_checks, out)
        show()
    if "horizon" in only:
        horizon_table(hz_s, out)
        show()
    if "nmpc" in only:
        nmpc_tables(nl_s, cost_s, out, show)
    if "do-mpc" in only:
        do_mpc_table(qp_s, q, out)
    show()
    return 0


def nmpc_tables(nl_s, cost_s, out, show):
    """The NMPC table of each vehicle, with the acados rows when it loads."""
    try:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import _acados_anchor as acados

        acados.load()
    except ImportError as e:
        acados = None
        out.append(f"acados: not available ({e})")
    for name in VEHICLES:
        nmpc_table(name, nl_s, cost_s, acados, out)
        show()


def do_mpc_table(qp_s, q, out):
    """do-mpc on the quarter car's QP problem, when it is installed."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import do_mpc  # noqa: F401
        have_do_mpc = True
    except ImportError:
        have_do_mpc = False
        out.append("do-mpc: not installed (pip install -e '.[bench]'), skipped")
    if have_do_mpc:
        car = vehicle("quarter car")
        seen = record(car, road("quarter car", qp_s), qp_s, 20)
        pol = SemiActiveMPC(car, config=MPCConfig(dt=DT, horizon=20)).bind(Plant(car))
        n_do = 30 if q else 200
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t_do = time_do_mpc(car, seen, n_do)
        t_so = interleaved({"default": pol}, seen[:n_do])["default"]
        out.append(f"do-mpc, quarter car QP problem ({n_do} steps)")
        out.append(HEAD)
        out.append(fmt_row(pol.mpc.label + " [default]", *stats(t_so), stats(t_so)[0]))
        out.append(fmt_row("do-mpc (IPOPT, collocation)", *stats(t_do), stats(t_so)[0]))


if __name__ == "__main__":
    raise SystemExit(main())

"""The QP MPC as C: :class:`~suspopt.mpc.SemiActiveMPC`'s real-time step for a package.

:func:`mpc_code` turns a :class:`~suspopt.mpc.SemiActiveMPC` (the daqp back end on the
condensed QP) bound to a plant into the :class:`~suspopt.export.package.ControllerCode`
that :func:`suspopt.export.controller` writes out. The step does what the Python policy
does (:mod:`suspopt.mpc.controller`, the compiled daqp step of
:mod:`suspopt.mpc.backends`):

- the QP's vectors (linear cost, the band along the velocity predicted with the previous
  plan shifted, the travel rows) are CasADi's generated C of the same expressions
  (``PREFIX_mpc_qp.c``, with the damper's command-to-input map of
  :func:`~suspopt.export.package.input_stage`); the QP's fixed matrices (Hessian,
  general rows) are tables (``PREFIX_mpc_tables.h``, every number written to round trip);
- daqp, the dual active-set solver, as C source (``daqp 0.11.0``, MIT, vendored under
  ``export/daqp``), its workspace inside the controller's state (no allocation at all:
  the arrays daqp's own set-up would allocate are members of ``PREFIX_mpc``), the
  Hessian factorised at init, hot-started from the last working set: first the QP
  without the travel slacks, the whole QP where a travel row is violated;
- the fallback of :class:`~suspopt.mpc.predictive.PredictivePolicy`: after a failed
  solve the previous plan's next stage while it lasts, then the passive force
  -c_passive v (the middle of the band for a measured-curve damper); every force
  projected onto the band between the measured soft and hard forces, then turned into
  the damper's input.

The hand-written C (``export/mpc.c``) is the same for every vehicle; the vehicle's sizes
go into a generated ``PREFIX_mpc_data.h``, the state struct into ``PREFIX_mpc.h``; the
package's ``PREFIX_t`` holds that struct as aligned storage (``PREFIX.h`` includes no
solver header), checked to fit when the package compiles.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from ..control.plant import Plant
from ..models.core import road_signal
from ..mpc.backends import daqp_split
from ..mpc.controller import SemiActiveMPC
from ..mpc.qp import BIG, V_GRID
from .ccode import generated
from .package import (
    CODE_WRITERS,
    ControllerCode,
    Signal,
    input_stage,
    measured,
    road_input,
    state_input,
)

__all__ = ["DAQP_FILES", "mpc_code"]

_HERE = Path(__file__).parent
#: The vendored daqp sources (``export/daqp``) shipped in a package, with the licence.
DAQP_FILES = tuple(
    sorted(p.name for p in (_HERE / "daqp").iterdir() if p.suffix in (".c", ".h"))
) + ("LICENSE",)
#: The version of the vendored daqp.
DAQP_VERSION = "0.11.0"
#: daqp's infinity (``DAQP_INF``): a bound beyond it is absent.
DAQP_INF = 1e30
#: daqp fixes a row whose bounds lie closer than its zero tolerance as an equality; each
#: interval is kept at least this wide (as the Python step's driver does).
MIN_WIDTH = 1e-10
#: daqp's iteration limit per solve (the default of the daqp CasADi bundles, which the
#: Python step uses); ``-D<PREFIX>_MPC_ITER_LIMIT=...`` (the prefix in capitals) at build
#: time overrides it.
ITER_LIMIT = 1000


def _if(cond, a, b):
    """``if_else`` that takes a plain bool too (a constant bound)."""
    if isinstance(cond, (bool, np.bool_)):
        return a if cond else b
    return ca.if_else(cond, a, b)


def _check(ctrl) -> None:
    if not isinstance(ctrl, SemiActiveMPC):
        raise TypeError(f"mpc_code: ctrl must be a SemiActiveMPC; got {type(ctrl).__name__}.")
    c = ctrl.config
    if c.backend != "daqp" or ctrl.formulation != "condensed":
        raise ValueError(
            "export.controller: the export takes the condensed daqp QP "
            "(MPCConfig(backend='daqp', formulation='condensed' or 'auto' where it keeps "
            f"the condensed form)); got backend={c.backend!r}, formulation="
            f"{c.formulation!r} (solved as {ctrl.formulation!r} by {ctrl.solver!r})."
        )


def _functions(qp, split, stage: ca.Function) -> tuple[ca.Function, ...]:
    """CasADi Functions of the step: the QP's vectors, the check rows, the input map."""
    N, nd = qp.N, qp.nd
    nf, n = N * nd, qp.n_z
    nrow = qp.A.shape[0]
    nth = qp.G.shape[1]
    A = qp.A.toarray()
    theta = ca.MX.sym("theta", nth)
    fnom = ca.MX.sym("fnom", nf)
    g = ca.mtimes(ca.sparsify(ca.DM(qp.G)), theta)
    vhat = g[nf : 2 * nf] + ca.mtimes(ca.sparsify(ca.DM(qp.Vu)), fnom)
    # the measured-curve dampers' bands at the predicted velocities (held past the grid)
    curve = []
    for i, rows in enumerate(qp.curve_rows):
        vr = ca.fmin(ca.fmax(vhat[[int(r) for r in rows]], V_GRID[0]), V_GRID[-1])
        for tab, end in ((qp.curve_lo, "lo"), (qp.curve_hi, "hi")):
            ip = ca.interpolant(f"PREFIX_mpc_band_{end}{i}", "linear", [V_GRID], tab[i])
            curve.append(ip.map(N)(vr.T).T)
    # the rest, elementwise (SX): q, the rows' bounds, daqp's bounds of each problem
    gs = ca.SX.sym("g", g.shape[0])
    vs = ca.SX.sym("vhat", nf)
    cs = [ca.SX.sym(f"c{k}", N) for k in range(len(curve))]
    q = ca.vertcat(gs[:nf] * qp.F_scale, ca.DM(qp.q_const[nf:]))
    vc, dc = gs[nf : 2 * nf], gs[2 * nf :]
    lo = [None] * nrow
    up = [None] * nrow
    ncmin, ncmax = -qp.c_min / qp.F_scale, -qp.c_max / qp.F_scale
    if qp.band == "affine":
        for i in range(nf):
            pos = vs[i] >= 0.0
            a_off, c_off = ncmin[i] * vc[i], ncmax[i] * vc[i]
            lo[i], up[i] = -BIG, ca.if_else(pos, a_off, BIG)
            lo[nf + i], up[nf + i] = ca.if_else(pos, -BIG, a_off), BIG
            lo[2 * nf + i], up[2 * nf + i] = ca.if_else(pos, c_off, -BIG), BIG
            lo[3 * nf + i], up[3 * nf + i] = -BIG, ca.if_else(pos, BIG, c_off)
    else:
        for i in range(nf):
            vp = ca.fmax(vs[i], 0.0)
            vn = vs[i] - vp
            lo[i] = ncmax[i] * vp + ncmin[i] * vn
            up[i] = ncmin[i] * vp + ncmax[i] * vn
        for i, rows in enumerate(qp.curve_rows):
            for k, r in enumerate(rows):
                lo[int(r)], up[int(r)] = cs[2 * i][k], cs[2 * i + 1][k]
    nb, ns = qp.n_band_rows, dc.shape[0]
    for i in range(ns):
        lo[nb + i], up[nb + i] = -BIG, (qp.travel_max - dc[i]) / qp.S_scale
        lo[nb + ns + i] = (-qp.travel_max - dc[i]) / qp.S_scale
        up[nb + ns + i] = BIG
    for i in range(qp.l_bounds.size):
        lo[nb + 2 * ns + i], up[nb + 2 * ns + i] = qp.l_bounds[i], qp.u_bounds[i]

    def daqp_bounds(nv, bounds):
        bound_row, bound_a, general = bounds
        bl, bu = [], []
        for j in range(nv):
            r = int(bound_row[j])
            if r < 0:
                bl.append(-DAQP_INF)
                bu.append(DAQP_INF)
                continue
            a = float(bound_a[j])
            lj = _if(lo[r] <= -BIG, -DAQP_INF, lo[r] / a)
            uj = _if(up[r] >= BIG, DAQP_INF, up[r] / a)
            bl.append(lj)
            bu.append(_if(uj - lj < MIN_WIDTH, lj + MIN_WIDTH, uj))
        for r in general:
            r = int(r)
            bl.append(lo[r])
            bu.append(_if(up[r] - lo[r] < MIN_WIDTH, lo[r] + MIN_WIDTH, up[r]))
        return ca.vertcat(*[ca.SX(b) for b in bl]), ca.vertcat(*[ca.SX(b) for b in bu])

    nr = split.n_red
    blr, bur = daqp_bounds(nr, split.reduced) if nr else (ca.SX(0, 1), ca.SX(0, 1))
    blf, buf = daqp_bounds(n, split.full)
    chk = [int(r) for r in split.check_rows]
    chk_lo = ca.vertcat(*[ca.SX(lo[r]) for r in chk]) if chk else ca.SX(0, 1)
    chk_up = ca.vertcat(*[ca.SX(up[r]) for r in chk]) if chk else ca.SX(0, 1)
    outs = [q, blr, bur, blf, buf, chk_lo, chk_up]
    post = ca.Function("PREFIX_mpc_bounds", [gs, vs, *cs], [ca.densify(ca.SX(o)) for o in outs])
    vectors = ca.Function(
        "PREFIX_mpc_vectors",
        [theta, fnom],
        post(g, vhat, *curve),
        ["theta", "fnom"],
        ["f", "bl_red", "bu_red", "bl_full", "bu_full", "chk_lo", "chk_up"],
    )
    xr = ca.MX.sym("x_red", nr)
    A_chk = A[np.ix_(chk, range(nr))] if chk else np.zeros((0, nr))
    check = ca.Function(
        "PREFIX_mpc_check",
        [xr],
        [ca.densify(ca.mtimes(ca.sparsify(ca.DM(A_chk)), xr))],
    )
    ins = stage.sx_in()
    inp = ca.Function("PREFIX_mpc_input", ins, [ca.densify(stage(*ins))])
    return vectors, check, inp


def _c_array(ctype: str, name: str, values) -> str:
    vals = list(values)
    if not vals:
        vals = [0]
    if ctype == "double":
        body = [repr(float(v)) for v in vals]
    else:
        body = [str(int(v)) for v in vals]
    lines = []
    for i in range(0, len(body), 8):
        lines.append("  " + ", ".join(body[i : i + 8]))
    return f"static const {ctype} {name}[{len(vals)}] = {{\n" + ",\n".join(lines) + "\n};\n"


def _daqp_members(p: str, n: int, m: int, ms: int) -> list[tuple[str, str, int]]:
    """(C type, name, length) of each array of one daqp problem in ``PREFIX_mpc``.

    The arrays daqp's own set-up would allocate (no soft constraints), and the problem's.
    """
    mg = m - ms
    d, i = "double", "int"
    return [
        (d, f"{p}_f", n),
        (d, f"{p}_bu", m),
        (d, f"{p}_bl", m),
        (i, f"{p}_qsense", m),
        (d, f"{p}_x", n + 1),
        (d, f"{p}_rlam", m + 1),
        (d, f"{p}_lam", n + 1),
        (d, f"{p}_lam_star", n + 1),
        (d, f"{p}_D", n + 1),
        (d, f"{p}_xldl", n + 1),
        (d, f"{p}_zldl", n + 1),
        (d, f"{p}_L", (n + 1) * (n + 2) // 2),
        (d, f"{p}_u", n),
        (d, f"{p}_xold", n),
        (i, f"{p}_WS", n + 1),
        (i, f"{p}_prox", n),
        (d, f"{p}_scaling", m),
        (d, f"{p}_M", n * mg),
        (d, f"{p}_Mu", mg),
        (d, f"{p}_dupper", m),
        (d, f"{p}_dlower", m),
        (i, f"{p}_sense", m),
        (d, f"{p}_Rinv", (n + 1) * n // 2),
        (d, f"{p}_v", n),
    ]


#: Room in the state for daqp's own structs (workspace, problem, result, settings) of
#: the two problems and the other scalars, beyond the arrays counted exactly [bytes];
#: the C checks at compile time that ``PREFIX_mpc`` fits.
STRUCT_ROOM = 4096


def mpc_code(ctrl, plant: Plant) -> ControllerCode:
    """The C of ``ctrl``'s real-time step on ``plant``, for an exported package.

    Parameters
    ----------
    ctrl : SemiActiveMPC
        The controller: the daqp back end on the condensed QP (any band, preview or
        not, with or without the predicted valve lag).
    plant : Plant
        The vehicle it runs on (the measurements' names and the dampers' inputs).

    Returns
    -------
    ControllerCode
        Inputs: the prediction's states (``x:<state>``), each lagged damper's realised
        force where a lag is predicted, each damper's soft and hard force and velocity
        (and what the input map reads); preview: the prediction model's road inputs at
        the N + 1 samples of the horizon (now only, without preview); commands: each
        damper's input.

    Raises
    ------
    ValueError
        A back end other than daqp or the sparse form.

    Examples
    --------
    >>> from suspopt.control import Plant
    >>> from suspopt.models import quarter_car
    >>> from suspopt.models.semiactive import SemiActive
    >>> from suspopt.mpc import MPCConfig, SemiActiveMPC
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=SemiActive(c_min=300.0, c_max=4000.0))
    >>> code = mpc_code(SemiActiveMPC(car, config=MPCConfig(horizon=10)), Plant(car))
    >>> [s.name for s in code.commands], code.preview_samples
    (['u'], 11)
    """
    _check(ctrl)
    pol = ctrl.bind(plant)  # checks the plant against the prediction model
    qp = ctrl.qp
    cfg = ctrl.config
    m = plant.model
    split = daqp_split(qp)
    N, nd = qp.N, qp.nd
    nf, n = N * nd, qp.n_z
    nw = qp.nw
    # the measurement vector: the states, the lagged forces, then the signals read
    states = [m.state_names[i] for i in pol.ix]
    lag_names = [m.output_names[i] for i in pol.f_lag]
    stage, used = input_stage(plant, "force")
    signals: list[str] = []
    for c in plant.channels:
        for s in (c.soft, c.hard, c.velocity):
            if s not in signals:
                signals.append(s)
    for s in (*lag_names, *used):
        if s not in signals:
            signals.append(s)
    roads = [m.disturbance_names[i] for i in pol.iw]
    # without preview the road now is an input (a level road ahead at its height)
    road_now = [] if cfg.preview else [f"road:{r}" for r in roads]
    names = [f"state:{s}" for s in states] + signals + road_now

    def at(sig: str) -> int:
        return names.index(sig)

    inputs = [state_input(plant, int(i)) for i in pol.ix]
    inputs += [measured(plant, sig) for sig in signals]
    inputs += [] if cfg.preview else [road_input(plant, int(i)) for i in pol.iw]
    preview = []
    for r in roads if cfg.preview else ():
        unit, what = road_signal(r)
        w = plant.model.disturbance_names.index(r)
        preview.append(Signal(f"road:{r}", unit, f"{what} under the wheel", "w", w))
    commands = []
    for ch, lo, hi in zip(plant.channels, plant.command_min, plant.command_max, strict=True):
        where = f" at {ch.corner}" if ch.corner else ""
        if np.isfinite(lo) and np.isfinite(hi):
            band = f"in [{lo:g}, {hi:g}] {ch.unit}".rstrip()
        else:
            band = f"in the band between {ch.soft} and {ch.hard}"
        commands.append(Signal(ch.input, ch.unit, f"{ch.command} of the damper{where}, {band}"))
    fns = _functions(qp, split, stage)
    qp_c, qp_h = generated("PREFIX_mpc_qp", fns, {"casadi_int": "int"})
    sz = {k: max(int(getattr(f, f"sz_{k}")()) for f in fns) for k in ("arg", "res", "iw", "w")}
    A = qp.A.toarray()
    H = qp.P.toarray()
    nr = split.n_red
    rgen, fgen = split.reduced[2], split.full[2]
    mr, mf = nr + rgen.size, n + fgen.size
    nchk = split.check_rows.size
    nxp = len(states) + len(lag_names)
    band = [bool(c.coefficient_band) for c in plant.channels]
    c_pas = pol.c_passive
    rate = np.zeros(nw, dtype=int)
    rate[pol.rate_rows] = 1
    defines = [
        ("N", N, "horizon [steps]"),
        ("ND", nd, "dampers"),
        ("NF", nf, "forces in the plan: N ND"),
        ("NZ", n, "the QP's variables: forces, band and travel slacks"),
        ("NR", nr, "variables of the QP without travel slacks (0: no such QP)"),
        ("MR", mr, "its rows: simple bounds, then general rows"),
        ("MF", mf, "the whole QP's rows"),
        ("NCHK", nchk, "rows with a travel slack"),
        ("NTHETA", qp.G.shape[1], "the prediction's start and the road over the horizon"),
        ("NXP", nxp, "the prediction's start"),
        ("NW", nw, "road inputs per sample"),
        ("PREVIEW", int(cfg.preview), "1: the road ahead previewed"),
        ("NUSED", max(len(used), 1), "measurements the input map reads"),
        ("F_SCALE", repr(qp.F_scale), "the QP's force unit [N]"),
        ("SZ_ARG", sz["arg"], "CasADi's work sizes"),
        ("SZ_RES", sz["res"], ""),
        ("SZ_IW", max(sz["iw"], 1), ""),
        ("SZ_W", max(sz["w"], 1), ""),
    ]
    data_h = "".join(
        [
            "/* Generated by suspopt.export.mpc: the sizes of this controller's QP. */\n",
            "#ifndef PREFIXU_MPC_DATA_H\n#define PREFIXU_MPC_DATA_H\n",
            *(
                f"#define PREFIXU_MPC_{k} {v}" + (f" /* {t} */\n" if t else "\n")
                for k, v, t in defines
            ),
            "/* daqp's iterations per solve */\n",
            "#ifndef PREFIXU_MPC_ITER_LIMIT\n",
            f"#define PREFIXU_MPC_ITER_LIMIT {ITER_LIMIT}\n#endif\n",
            "#endif\n",
        ]
    )
    tables = "".join(
        [
            "/* Generated by suspopt.export.mpc: the QP's fixed matrices (row-major) and the\n"
            "   positions of the step's signals in meas. Included by PREFIX_mpc.c only. */\n",
            "#ifndef PREFIXU_MPC_TABLES_H\n#define PREFIXU_MPC_TABLES_H\n",
            _c_array("double", "PREFIX_mpc_H_red", H[:nr, :nr].ravel()),
            _c_array("double", "PREFIX_mpc_A_red", A[np.ix_(rgen, range(nr))].ravel()),
            _c_array("double", "PREFIX_mpc_H_full", H.ravel()),
            _c_array("double", "PREFIX_mpc_A_full", A[fgen].ravel()),
            _c_array(
                "int",
                "PREFIX_mpc_theta_meas",
                [*range(len(states)), *(at(s) for s in lag_names)],
            ),
            _c_array("int", "PREFIX_mpc_isoft", [at(c.soft) for c in plant.channels]),
            _c_array("int", "PREFIX_mpc_ihard", [at(c.hard) for c in plant.channels]),
            _c_array("int", "PREFIX_mpc_iv", [at(c.velocity) for c in plant.channels]),
            _c_array("int", "PREFIX_mpc_band", band),
            _c_array("double", "PREFIX_mpc_c_passive", np.where(band, c_pas, 0.0)),
            _c_array("int", "PREFIX_mpc_rate_row", rate),
            _c_array("int", "PREFIX_mpc_road_meas", [at(r) for r in road_now]),
            _c_array("int", "PREFIX_mpc_used_meas", [at(s) for s in used]),
            "#endif\n",
        ]
    )
    arrays = _daqp_members("red", nr, mr, nr) + _daqp_members("full", n, mf, n)
    arrays += [
        ("double", "theta", qp.G.shape[1]),
        ("double", "fnom", nf),
        ("double", "fprev", nf),
        ("double", "z", n),
        ("double", "chk_lo", nchk),
        ("double", "chk_up", nchk),
        ("double", "chk_ax", nchk),
        ("casadi_int", "iw", sz["iw"]),
        ("casadi_real", "w", sz["w"]),
    ]
    members = [f"  {t} {name}[{max(size, 1)}];" for t, name, size in arrays]
    room = sum(8 * max(size, 1) for _, _, size in arrays) + STRUCT_ROOM
    mpc_h = "\n".join(
        [
            "/* Generated by suspopt.export.mpc: the QP MPC's memory (daqp's workspace",
            "   included: nothing is allocated) and its calls. */",
            "#ifndef PREFIXU_MPC_H",
            "#define PREFIXU_MPC_H",
            '#include "api.h"',
            '#include "PREFIX_mpc_data.h"',
            '#include "PREFIX_mpc_qp.h"',
            "typedef struct {",
            "  DAQPWorkspace work;",
            "  DAQPProblem qp;",
            "  DAQPResult res;",
            "  DAQPSettings settings;",
            "  int ok; /* daqp's set-up flag (< 0: none) */",
            "} PREFIX_mpc_daqp;",
            "typedef struct {",
            "  PREFIX_mpc_daqp red, full; /* without the travel slacks; the whole QP */",
            *members,
            "  int have_plan; /* a plan was solved for since the reset */",
            "  int age; /* steps since it was */",
            "  int flag; /* daqp's exit flag at the last step (> 0: optimal) */",
            "  int full_solve; /* the last step solved the whole QP */",
            "} PREFIX_mpc;",
            "/* PREFIX_t holds it as aligned storage (PREFIX.h includes no solver header) */",
            "#define PREFIXU_MPC(c) ((PREFIX_mpc *) (void *) (c)->mpc)",
            "int PREFIX_mpc_init(PREFIX_mpc *s);",
            "void PREFIX_mpc_reset(PREFIX_mpc *s);",
            "int PREFIX_mpc_step(PREFIX_mpc *s, const double *meas, const double *preview,",
            "                    double *commands);",
            "#endif",
            "",
        ]
    )
    files = {
        "PREFIX_mpc.c": (_HERE / "mpc.c").read_text(),
        "PREFIX_mpc.h": mpc_h,
        "PREFIX_mpc_data.h": data_h,
        "PREFIX_mpc_tables.h": tables,
        "PREFIX_mpc_qp.c": qp_c,
        "PREFIX_mpc_qp.h": qp_h,
    }
    for name in DAQP_FILES:
        files[name] = (_HERE / "daqp" / name).read_text()
    label = (
        f"SemiActiveMPC(N={N}, daqp{', preview' if cfg.preview else ''}"
        f"{', lag' if lag_names else ''})"
    )
    return ControllerCode(
        label=label,
        dt=cfg.dt,
        inputs=tuple(inputs),
        preview=tuple(preview),
        preview_samples=N + 1 if cfg.preview else 0,
        commands=tuple(commands),
        files=files,
        includes=("PREFIX_mpc.h",),
        state=f"  union {{ double d; long long l; void *p; }} mpc[{(room + 7) // 8}];\n",
        init=(
            "  (void) sizeof(char[sizeof(PREFIX_mpc) <= sizeof c->mpc ? 1 : -1]);\n"
            "  if (PREFIX_mpc_init(PREFIXU_MPC(c)) != 0) return -1;\n"
        ),
        reset="  PREFIX_mpc_reset(PREFIXU_MPC(c));\n",
        step="  status = PREFIX_mpc_step(PREFIXU_MPC(c), meas, preview, commands);\n",
        behaviour=_behaviour(ctrl, plant, nr, lag_names),
    )


def _at(c) -> str:
    return f" at {c.corner}" if c.corner else ""


def _behaviour(ctrl, plant, nr, lag_names) -> str:
    cfg = ctrl.config
    N = cfg.horizon
    road = (
        f"the road under each wheel at the {N + 1} samples now, dt, ..., N dt ahead (the preview)"
        if cfg.preview
        else "the road under each wheel now (without preview the road ahead is taken as "
        "level at its current height, its rates zero)"
    )
    return "\n\n".join(
        [
            f"Model predictive control of the semi-active dampers "
            f"(suspopt's `SemiActiveMPC`, horizon N = {N} at dt = {cfg.dt:g} s, band "
            f"`{cfg.band}`): from the plant states in `meas`"
            + (
                f", the lagged dampers' realised forces ({', '.join(lag_names)})"
                if lag_names
                else ""
            )
            + f" and {road} it forms the condensed QP's vectors (CasADi's generated C, "
            "`PREFIX_mpc_qp.c`: the linear cost, each damper's band along the relative velocity "
            "predicted with the previous plan shifted by one step, the soft travel "
            "limit), solves it with daqp (a dual active-set solver, exact; C sources "
            f"of daqp {DAQP_VERSION}, MIT, shipped with their licence), hot-started from "
            "the last working set"
            + (
                ": first without the travel slacks and, where that solution leaves a "
                "travel row violated, the whole QP"
                if nr
                else ""
            )
            + ". The first planned force is projected onto the band between the measured "
            "soft and hard forces and turned into each damper's input (its own inverse "
            "of the force, projected onto its admissible set), so every command is "
            "admissible.",
            "**Fallback.** When daqp does not report success (its exit flag <= 0, e.g. "
            f"its iteration limit, {ITER_LIMIT} per solve, `-DPREFIXU_MPC_ITER_LIMIT=...` "
            "to change it) or the solution is not finite, the step applies the previous "
            "plan's next stage while it lasts (N - 1 steps after the last success), else "
            "the passive force -c_passive v (c_passive the middle of the band; the "
            "middle of the band for a measured-curve damper), projected and mapped as "
            "above; `status` is then 1. The next solve still starts from the last "
            "successful plan shifted.",
            "**Memory.** No allocation, at init or after: daqp's workspace (the arrays "
            "its own set-up would allocate) is part of the state struct; init sets it "
            "up and factorises the Hessian once (init returns -1 if daqp refuses the "
            "QP). The QP's fixed matrices are `static const` tables (`PREFIX_mpc_tables.h`). "
            "reset forgets the plan and the working sets.",
        ]
    )


CODE_WRITERS[SemiActiveMPC] = mpc_code  # export.controller writes the QP MPC with this module

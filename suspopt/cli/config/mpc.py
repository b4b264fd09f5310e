"""The mpc file of ``suspopt mpc``: checked (every key and the rules between them), then built.

:data:`MPC_KEYS` declares the tables ``[vehicle]`` (the quarter car with a semi-active
damper: the vehicle file's keys, and ``c_min``, ``c_max`` with the units and ranges of
the damper's ``ParamInfo``), ``[road]``, ``[controllers]``, ``[mpc]`` and ``[nmpc]``
(defaults from :class:`suspopt.mpc.MPCConfig` and :class:`suspopt.mpc.NMPCConfig`).
:func:`check_mpc` is a pure pass returning an :class:`MpcPlan`; :func:`build_mpc` makes
the model, the controllers and the road.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from types import MappingProxyType
from typing import Any

import numpy as np

from ..._integrators import MAX_SUBSTEPS
from ...models.semiactive import SemiActive
from .schema import (
    ROAD_CLASS,
    SEED,
    Bool,
    Choice,
    CLIError,
    Integer,
    Key,
    NameList,
    Real,
    default_note,
    fail,
    nonneg,
    param_check,
    positive,
    read_table,
    show,
    table_of,
    unknown_keys,
    within_memory,
)
from .vehicle import DEFAULT_DAMPING, VEHICLE_KEYS, VEHICLES

__all__ = [
    "CONTROLLERS",
    "MPC_KEYS",
    "MpcPlan",
    "RECORD_DT",
    "build_mpc",
    "check_mpc",
    "mpc_spec",
]

#: The controllers ``[controllers] use`` can name.
CONTROLLERS = (
    "passive",
    "skyhook",
    "skyhook_on_off",
    "groundhook",
    "hybrid",
    "add",
    "pdd",
    "lqr",
    "mpc",
    "nmpc",
)
#: The band of the semi-active damper when the file leaves it out [N s/m].
C_MIN, C_MAX = 300.0, 4000.0
#: The recording step of the closed loop and the classic laws' sample time [s].
RECORD_DT = 1e-3
#: Memory of the closed loop per recorded sample and run [bytes] (states, outputs,
#: inputs, road, forces, bands: about 30 signals of the semi-active quarter car), with
#: one more run's worth of working arrays.
_BYTES_PER_RECORD = 40 * 8
#: Memory of the linear MPC per horizon step squared [bytes] (the condensed QP's dense
#: prediction and output blocks, about 13 (N + 1) rows by 3 N columns, and temporaries).
_BYTES_PER_STAGE2 = 2048
#: Memory of the nonlinear MPC per horizon step [bytes] (a stage's expression graph, its
#: Jacobians and its dense Gauss-Newton block).
_BYTES_PER_NMPC_STAGE = 2**20
#: Spacing of the mpc command's road [m].
_MPC_DX = 0.05


def _config_default(cls, name: str):
    f = {f.name: f for f in fields(cls)}[name]
    return f.default


def _mpc_keys() -> Mapping[str, Mapping[str, Key]]:
    from ...mpc import MPCConfig, NMPCConfig

    car = VEHICLES["quarter_car"]
    veh = {k: VEHICLE_KEYS[k] for k in car.params}
    band = car.param_info(SemiActive(c_min=C_MIN, c_max=C_MAX))  # names and units

    def horizon_keys(cls):
        return {
            "dt": Key(
                positive("s"), _config_default(cls, "dt"), "sample time, a whole multiple of 1 ms"
            ),
            "horizon": Key(
                Integer(1, unit="steps"), _config_default(cls, "horizon"), "prediction horizon"
            ),
            "travel_max": Key(
                positive("m"), _config_default(cls, "travel_max"), "soft travel limit"
            ),
            "preview": Key(Bool(), _config_default(cls, "preview"), "road ahead known"),
        }

    return MappingProxyType(
        {
            "vehicle": MappingProxyType(
                {
                    **veh,
                    "c_min": Key(param_check(band["c_min"]), C_MIN, "soft damping"),
                    "c_max": Key(param_check(band["c_max"]), C_MAX, "hard damping, > c_min"),
                    # 0 (no lag) is admissible here: then tau is not a model parameter
                    "tau": Key(nonneg("s"), _config_default(SemiActive, "tau"), "valve lag"),
                }
            ),
            "road": MappingProxyType(
                {
                    "class": Key(ROAD_CLASS, "C", "ISO 8608 class"),
                    "speed_mps": Key(positive("m/s"), 20.0, "forward speed"),
                    "duration_s": Key(positive("s"), 10.0, "length of each run"),
                    "seed": Key(SEED, 1, "seed of the road"),
                }
            ),
            "controllers": MappingProxyType(
                {
                    "use": Key(
                        NameList(CONTROLLERS),
                        ("passive", "skyhook", "mpc"),
                        "the controllers to compare",
                    ),
                    "passive_c": Key(
                        nonneg("N s/m"), DEFAULT_DAMPING, "passive coefficient, in [c_min, c_max]"
                    ),
                    "c_sky": Key(nonneg("N s/m"), 4000.0, "skyhook gain"),
                    "c_ground": Key(nonneg("N s/m"), 2000.0, "groundhook gain"),
                    "alpha": Key(Real(0.0, 1.0, unit="-"), 0.7, "hybrid's share of skyhook"),
                }
            ),
            "mpc": MappingProxyType(
                {
                    **horizon_keys(MPCConfig),
                    "backend": Key(
                        Choice(("osqp", "cvxpy")),
                        _config_default(MPCConfig, "backend"),
                        "QP back end",
                    ),
                }
            ),
            "nmpc": MappingProxyType(
                {
                    **horizon_keys(NMPCConfig),
                    "method": Key(
                        Choice(("rti", "ipopt")),
                        _config_default(NMPCConfig, "method"),
                        "NLP method",
                    ),
                    "qp_solver": Key(
                        Choice(("osqp", "qpoases", "qrqp")),
                        _config_default(NMPCConfig, "qp_solver"),
                        "QP solver",
                    ),
                }
            ),
        }
    )


#: The keys of an mpc file, by table.
MPC_KEYS: Mapping[str, Mapping[str, Key]] = _mpc_keys()


def _whole(x: float, step: float) -> bool:
    m = x / step
    return abs(m - round(m)) <= 1e-6 * max(1.0, abs(m)) and round(m) >= 1


def _fastest_mode(v: Mapping[str, float]) -> float:
    """|λ| of the quarter car's fastest mode at the hard setting, with the valve lag [1/s]."""
    ms, mu, ks, kt, ct, c = (v[k] for k in ("ms", "mu", "ks", "kt", "ct", "c_max"))
    A = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-ks / ms, -c / ms, ks / ms, c / ms],
            [0.0, 0.0, 0.0, 1.0],
            [ks / mu, c / mu, -(ks + kt) / mu, -(c + ct) / mu],
        ]
    )
    with np.errstate(all="ignore"):
        try:
            lam = float(np.max(np.abs(np.linalg.eigvals(A))))
        except (np.linalg.LinAlgError, ValueError):
            lam = math.inf
    if not math.isfinite(lam):
        lam = math.inf
    if v["tau"] > 0:
        lam = max(lam, 1.0 / v["tau"])
    return lam


@dataclass(frozen=True)
class MpcPlan:
    """A checked mpc file: every table with its defaults, and what the user wrote.

    Attributes
    ----------
    where : str
        The file, for messages.
    tables : mapping
        Every table of :data:`MPC_KEYS` with its values, defaults filled in.
    given : mapping
        The tables as the user wrote them (what the messages and the MPC configurations
        take).
    dts : mapping of str to float
        The sample time of each controller used [s].
    road_length_m : float
        The road the runs need, with the preview [m].
    """

    where: str
    tables: Mapping[str, Mapping[str, Any]]
    given: Mapping[str, Mapping[str, Any]]
    dts: Mapping[str, float]
    road_length_m: float


def check_mpc(config: Mapping[str, Any], where: str) -> MpcPlan:
    """Check every key of an mpc file and the rules between them (nothing is built).

    Parameters
    ----------
    config : mapping
        The parsed TOML document.
    where : str
        The file, for messages.

    Returns
    -------
    MpcPlan

    Raises
    ------
    CLIError
        As :func:`mpc_spec`.
    """
    unknown_keys(where, None, config, tuple(MPC_KEYS), what="table")
    given = {name: table_of(where, None, name, config.get(name, {})) for name in MPC_KEYS}
    t = {name: read_table(where, name, given[name], keys) for name, keys in MPC_KEYS.items()}
    v, r, c = t["vehicle"], t["road"], t["controllers"]
    gv, gr, gc = given["vehicle"], given["road"], given["controllers"]
    # the band of the semi-active damper
    if not v["c_min"] < v["c_max"]:
        if "c_max" in gv or "c_min" not in gv:
            raise fail(
                where,
                "vehicle",
                "c_max",
                v["c_max"],
                f"must be > c_min = {v['c_min']:g}{default_note(gv, 'c_min')} [N s/m]",
            )
        raise fail(
            where,
            "vehicle",
            "c_min",
            v["c_min"],
            f"must be < c_max = {v['c_max']:g}{default_note(gv, 'c_max')} [N s/m]",
        )
    if not v["c_min"] <= c["passive_c"] <= v["c_max"]:
        note = "" if "passive_c" in gc else " (the default; give passive_c)"
        raise fail(
            where,
            "controllers",
            "passive_c",
            c["passive_c"],
            f"must be in [c_min, c_max] = [{v['c_min']:g}, {v['c_max']:g}] [N s/m]{note}",
        )
    # sample times: every controller's a whole multiple of the recording step, and the
    # run a whole number of each
    used = c["use"]
    dts = {name: RECORD_DT for name in used}
    for name in ("mpc", "nmpc"):
        if name in used:
            dt = t[name]["dt"]
            if not _whole(dt, RECORD_DT):
                raise fail(
                    where,
                    name,
                    "dt",
                    dt,
                    f"must be a whole multiple of {RECORD_DT:g} s (the recording step "
                    "of the closed loop)",
                )
            dts[name] = dt
    dur = r["duration_s"]
    for name, dt in dts.items():
        if not _whole(dur, dt):
            of = (
                f"[{name}] dt = {dt:g} s"
                if name in ("mpc", "nmpc")
                else (f"the {RECORD_DT:g} s sample time of {name}")
            )
            raise fail(where, "road", "duration_s", dur, f"must be a whole number of {of}")
    # sizes: each MPC's QP, the records of the runs, the road (the run plus the preview)
    previews = {"": 0.0}
    for name in ("mpc", "nmpc"):
        if name in used:
            N = t[name]["horizon"]
            need = (
                float(N) ** 2 * _BYTES_PER_STAGE2
                if name == "mpc"
                else float(N) * _BYTES_PER_NMPC_STAGE
            )
            within_memory(where, need, f"[{name}] horizon = {N} (a plan of {N} stages)")
            if t[name]["preview"]:
                previews[name] = N * t[name]["dt"]
    n_rec = dur / RECORD_DT + 1
    within_memory(
        where,
        n_rec * (len(used) + 1) * _BYTES_PER_RECORD,
        f"[road] duration_s = {dur:g} s ({n_rec:.4g} samples at the {RECORD_DT:g} s "
        f"recording step, for {len(used)} controllers)",
    )
    ahead = max(previews, key=previews.get)
    preview = previews[ahead]
    length = r["speed_mps"] * (dur + max(2.0, preview + 1.0)) + 20.0
    n_road = length / _MPC_DX
    if preview > dur:
        shown = f"[{ahead}] horizon = {t[ahead]['horizon']} (a preview of {preview:g} s)"
    elif "speed_mps" in gr or "duration_s" not in gr:
        shown = f"[road] speed_mps = {r['speed_mps']:g} m/s"
    else:
        shown = f"[road] duration_s = {dur:g} s"
    within_memory(
        where,
        n_road * 8 * 24,
        f"{shown} (a road of {length:.4g} m for {r['speed_mps']:g} m/s over {dur:g} s and "
        f"the preview: {n_road:.4g} samples at {_MPC_DX:g} m)",
    )
    # the integrator
    lam = _fastest_mode(v)
    if not lam * RECORD_DT <= MAX_SUBSTEPS:
        wrote = [k for k in ("ms", "mu", "ks", "kt", "ct", "c_max", "tau") if k in gv]
        keys = ", ".join(f"{k} = {show(gv[k])}" for k in wrote) or "the defaults"
        raise CLIError(
            f"{where}: [vehicle] {keys}: the car's fastest mode (|λ| = {lam:.3g} 1/s, with "
            f"c_max and tau) needs more than {MAX_SUBSTEPS} RK4 substeps per "
            f"{RECORD_DT:g} s recording step; check the masses, stiffnesses, c_max and tau"
        )
    return MpcPlan(where, t, given, dts, length)


def build_mpc(plan: MpcPlan) -> dict:
    """The model, the controllers and the road of a checked mpc file.

    Parameters
    ----------
    plan : MpcPlan
        The file, checked by :func:`check_mpc`.

    Returns
    -------
    dict
        As :func:`mpc_spec`.
    """
    from ... import control, mpc, road

    t, given = plan.tables, plan.given
    v, r, c = t["vehicle"], t["road"], t["controllers"]
    # the MPC configurations take what the user wrote (the library keeps its defaults)
    mpc_args = {k: t["mpc"][k] for k in given["mpc"]}
    nmpc_args = {k: t["nmpc"][k] for k in given["nmpc"]}
    try:
        damper = SemiActive(c_min=v["c_min"], c_max=v["c_max"], tau=v["tau"])
        car = VEHICLES["quarter_car"]
        model = car.builder(**{k: v[k] for k in car.params}, damper=damper)
        make = {
            "passive": lambda: control.Passive(c=c["passive_c"]),
            "skyhook": lambda: control.Skyhook(c_sky=c["c_sky"]),
            "skyhook_on_off": lambda: control.Skyhook(c_sky=c["c_sky"], mode="on_off"),
            "groundhook": lambda: control.Groundhook(c_ground=c["c_ground"]),
            "hybrid": lambda: control.Hybrid(
                c_sky=c["c_sky"], c_ground=c["c_ground"], alpha=c["alpha"]
            ),
            "add": lambda: control.ADD(),
            "pdd": lambda: control.PowerDriven(),
            "lqr": lambda: control.ClippedLQR(),
            "mpc": lambda: mpc.SemiActiveMPC(model, config=mpc.MPCConfig(**mpc_args)),
            "nmpc": lambda: mpc.NonlinearMPC(model, config=mpc.NMPCConfig(**nmpc_args)),
        }
        controllers = {name: make[name]() for name in c["use"]}
        profile = road.iso8608(r["class"], plan.road_length_m, _MPC_DX, seed=r["seed"])
    except (TypeError, ValueError) as exc:  # pragma: no cover - the checks cover the rules
        raise CLIError(f"{plan.where}: {exc}") from None
    return {
        "model": model,
        "controllers": controllers,
        "road": profile,
        "speed_mps": float(r["speed_mps"]),
        "duration_s": float(r["duration_s"]),
    }


def mpc_spec(config: Mapping[str, Any], *, source: str = "config") -> dict:
    """Read a semi-active comparison file (``suspopt mpc``) into library objects.

    Tables: ``[vehicle]`` (quarter car ``ms, mu, ks, kt, ct`` [kg, N/m, N s/m] and the
    semi-active damper ``c_min, c_max`` [N s/m], ``tau`` [s]), ``[road]`` (ISO 8608
    ``class``, ``speed_mps`` [m/s], ``duration_s`` [s], ``seed``), ``[controllers]``
    (``use``: names from passive, skyhook, skyhook_on_off, groundhook, hybrid, add, pdd
    (power-driven damper), lqr, mpc, nmpc; ``passive_c``, ``c_sky``, ``c_ground``
    [N s/m], ``alpha``), ``[mpc]`` (``dt`` [s], ``horizon``, ``travel_max`` [m],
    ``preview``, ``backend``) and ``[nmpc]`` (the nonlinear MPC: ``dt``, ``horizon``,
    ``travel_max``, ``preview``, ``method``, ``qp_solver``); keys, ranges and defaults
    in the :mod:`suspopt.cli` docstring and :data:`MPC_KEYS`. Missing keys keep defaults (the
    acceptance quarter car, c in [300, 4000] N s/m, class C at 20 m/s). Every key is
    checked before anything is built.

    Parameters
    ----------
    config : mapping
        The parsed TOML document.
    source : str
        Where it came from, for messages.

    Returns
    -------
    dict
        ``model``, ``controllers`` (dict name -> controller), ``road`` (RoadProfile),
        ``speed_mps``, ``duration_s``.

    Raises
    ------
    CLIError
        An unknown table or key, a value out of its range, rules between keys broken
        (c_min < c_max, passive_c in the band, sample times), a request beyond the
        memory budget; the message names the key as written, in its table.

    Examples
    --------
    >>> spec = mpc_spec({"controllers": {"use": ["passive", "skyhook"]}})
    >>> sorted(spec["controllers"])
    ['passive', 'skyhook']
    """
    return build_mpc(check_mpc(config, source))

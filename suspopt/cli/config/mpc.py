"""The mpc file of ``suspopt mpc``: checked (every key and the rules between them), then built.

:data:`MPC_KEYS` declares the tables ``[vehicle]``, ``[road]``, ``[controllers]``,
``[mpc]`` and ``[nmpc]`` (defaults from :class:`suspopt.mpc.MPCConfig` and
:class:`suspopt.mpc.NMPCConfig`). ``[vehicle]`` is a vehicle file's table
(:mod:`suspopt.cli.config.vehicle`: any model, preset, dampers per corner or axle) whose
vehicle has at least one semi-active damper; without a ``[vehicle.damper]`` table its
keys ``c_min``, ``c_max`` [N s/m] and ``tau`` [s] give every corner a coefficient-band
damper (:class:`~suspopt.models.semiactive.SemiActive`), the shorthand :data:`MPC_KEYS`
lists with the quarter car's keys. :func:`check_mpc` checks every key and builds the
vehicle (cheap: no controller, no NLP) into an :class:`MpcPlan`; :func:`build_mpc` makes
the controllers and the road.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from ..._integrators import MAX_SUBSTEPS
from ...models import Model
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
    config_default,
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
from .spec import VehicleSpec
from .vehicle import DEFAULT_DAMPING, VEHICLE_KEYS, VEHICLES, check_vehicle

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
#: Memory of the closed loop per recorded signal and sample of a run [bytes] (states,
#: outputs, inputs, road, forces and bands), with one more run's worth of working arrays
#: (about 30 signals of the semi-active quarter car take 40 * 8 bytes a sample).
_BYTES_PER_SIGNAL = 8 * 4 / 3
#: Memory of the linear MPC per horizon step squared [bytes], for the semi-active quarter
#: car (the condensed QP's dense prediction and output blocks, about 13 (N + 1) rows by
#: 3 N columns, and temporaries); a larger vehicle scales it by its states and dampers.
_BYTES_PER_STAGE2 = 2048
#: Memory of the nonlinear MPC per horizon step [bytes], for the semi-active quarter car
#: (a stage's expression graph, its Jacobians and its dense Gauss-Newton block); a larger
#: vehicle scales it by its states and dampers.
_BYTES_PER_NMPC_STAGE = 2**20
#: The keys of the shorthand semi-active damper of a ``[vehicle]`` table.
_BAND = ("c_min", "c_max", "tau")
#: Spacing of the mpc command's road [m].
_MPC_DX = 0.05


def _mpc_keys() -> Mapping[str, Mapping[str, Key]]:
    from ...mpc import QP_BACKENDS, QP_SOLVERS, MPCConfig, NMPCConfig
    from ...mpc.controller import FORMULATIONS

    car = VEHICLES["quarter_car"]
    veh = {k: VEHICLE_KEYS[k] for k in car.params}
    band = car.param_info(SemiActive(c_min=C_MIN, c_max=C_MAX))  # names and units

    def horizon_keys(cls):
        return {
            "dt": Key(
                positive("s"), config_default(cls, "dt"), "sample time, a whole multiple of 1 ms"
            ),
            "horizon": Key(
                Integer(1, unit="steps"), config_default(cls, "horizon"), "prediction horizon"
            ),
            "travel_max": Key(
                positive("m"), config_default(cls, "travel_max"), "soft travel limit"
            ),
            "preview": Key(Bool(), config_default(cls, "preview"), "road ahead known"),
        }

    return MappingProxyType(
        {
            # the quarter car's keys (any vehicle-file key is taken: check_vehicle) and
            # the shorthand damper of a [vehicle] without a [vehicle.damper] table
            "vehicle": MappingProxyType(
                {
                    **veh,
                    "c_min": Key(param_check(band["c_min"]), C_MIN, "soft damping"),
                    "c_max": Key(param_check(band["c_max"]), C_MAX, "hard damping, > c_min"),
                    # 0 (no lag) is admissible here: then tau is not a model parameter
                    "tau": Key(nonneg("s"), config_default(SemiActive, "tau"), "valve lag"),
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
                        Choice(QP_BACKENDS),
                        config_default(MPCConfig, "backend"),
                        "QP back end",
                    ),
                    "formulation": Key(
                        Choice(FORMULATIONS),
                        config_default(MPCConfig, "formulation"),
                        "QP form: states eliminated or kept",
                    ),
                }
            ),
            "nmpc": MappingProxyType(
                {
                    **horizon_keys(NMPCConfig),
                    "method": Key(
                        Choice(("rti", "ipopt")),
                        config_default(NMPCConfig, "method"),
                        "NLP method",
                    ),
                    "qp_solver": Key(
                        Choice(QP_SOLVERS),
                        config_default(NMPCConfig, "qp_solver"),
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


def _fastest_mode(model: Model, hi: np.ndarray) -> float:
    """|λ| of the vehicle's fastest mode with every damper at its hard setting [1/s].

    The Jacobian at rest (the equilibrium, lag states at their targets) with every input
    at the top of its range ``hi`` (:func:`suspopt.control.plant.command_bounds`; a
    force request at 0), so a valve lag's 1/tau is among its eigenvalues.
    """
    p = model.param_values()
    u = np.where(np.isfinite(hi), hi, 0.0)
    with np.errstate(all="ignore"):
        try:
            x = model.equilibrium(u=u)
            A = np.array(model.jacobians(x, u, np.zeros(model.nw), p)[0], dtype=float)
            lam = float(np.max(np.abs(np.linalg.eigvals(A.reshape(model.nx, model.nx)))))
        except (np.linalg.LinAlgError, ValueError, RuntimeError):
            lam = math.inf
    return lam if math.isfinite(lam) else math.inf


def _vehicle(where: str, given: Mapping[str, Any], base: Path | None) -> tuple[VehicleSpec, dict]:
    """``[vehicle]``: the built vehicle and the shorthand band's values (defaults filled).

    Raises
    ------
    CLIError
        A bad vehicle key, the band keys beside a ``[vehicle.damper]`` table, c_min not
        below c_max, or a vehicle without a semi-active damper.
    """
    shorthand = {k: given[k] for k in _BAND if k in given}
    band = read_table(where, "vehicle", shorthand, {k: MPC_KEYS["vehicle"][k] for k in _BAND})
    table = {k: v for k, v in given.items() if k not in _BAND}
    if "damper" in table and shorthand:
        k = next(iter(shorthand))
        raise fail(
            where,
            "vehicle",
            k,
            shorthand[k],
            "the keys c_min, c_max and tau give the damper of a [vehicle] without a "
            '[vehicle.damper] table; write them in [vehicle.damper] (type = "semi_active")',
        )
    if "damper" not in table:
        if not band["c_min"] < band["c_max"]:
            if "c_max" in given or "c_min" not in given:
                raise fail(
                    where,
                    "vehicle",
                    "c_max",
                    band["c_max"],
                    f"must be > c_min = {band['c_min']:g}{default_note(given, 'c_min')} [N s/m]",
                )
            raise fail(
                where,
                "vehicle",
                "c_min",
                band["c_min"],
                f"must be < c_max = {band['c_max']:g}{default_note(given, 'c_max')} [N s/m]",
            )
        table["damper"] = {"type": "semi_active", **band}
    checked = check_vehicle(table, where, "vehicle", base=base, also=_BAND)
    return _semi_active(checked.build(f"{where} [vehicle]"), f"{where}: [vehicle.damper]"), band


def _semi_active(spec: VehicleSpec, named: str) -> VehicleSpec:
    """``spec``, or the CLIError of a vehicle without a semi-active damper."""
    if not spec.model.channels:
        raise CLIError(
            f"{named}: the vehicle has no semi-active damper; a closed-loop comparison "
            'needs one: type = "semi_active", "semi_active_curves" or "mr" at a corner, an '
            "axle or every corner"
        )
    return spec


def _passive_band(where: str, model: Model, passive_c: float, given: Mapping, bounds):
    """Refuse ``[controllers] passive_c`` outside a coefficient-band damper's range.

    ``bounds`` is ``(lo, hi)`` of the inputs (:func:`suspopt.control.plant.command_bounds`).
    """
    lo, hi = bounds
    note = "" if "passive_c" in given else " (the default; give passive_c)"
    for ch in model.channels:
        if ch.command != "coefficient":
            continue  # a passive coefficient is realised as the force nearest -c v
        j = model.input_names.index(ch.symbol.name())
        if not lo[j] <= passive_c <= hi[j]:
            at = "" if ch.corner is None else f" of the damper at {ch.corner}"
            raise fail(
                where,
                "controllers",
                "passive_c",
                passive_c,
                f"must be in [c_min, c_max] = [{lo[j]:g}, {hi[j]:g}] [N s/m]{at}{note}",
            )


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
        The road the runs need, with the preview and the wheelbase [m].
    vehicle : VehicleSpec
        The vehicle of ``[vehicle]``, built (its dampers' channels, its wheel layout).
    """

    where: str
    tables: Mapping[str, Mapping[str, Any]]
    given: Mapping[str, Mapping[str, Any]]
    dts: Mapping[str, float]
    road_length_m: float
    vehicle: VehicleSpec


def check_mpc(
    config: Mapping[str, Any],
    where: str,
    *,
    base: Path | None = None,
    vehicle: tuple[Mapping[str, Any], Path] | None = None,
) -> MpcPlan:
    """Check every key of an mpc file and the rules between them (only the vehicle is built).

    Parameters
    ----------
    config : mapping
        The parsed TOML document.
    where : str
        The file, for messages.
    base : Path, optional
        The folder the vehicle's damper curves files are relative to (the mpc file's;
        None: the working folder).
    vehicle : tuple, optional
        ``(document, path)`` of a vehicle file (``suspopt mpc --vehicle``) that describes
        the vehicle instead of ``[vehicle]`` (then absent); its curves files are relative
        to its own folder.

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
    t = {
        name: read_table(where, name, given[name], keys)
        for name, keys in MPC_KEYS.items()
        if name != "vehicle"
    }
    if vehicle is None:
        spec, band = _vehicle(where, given["vehicle"], base)
        named = f"{where}: [vehicle]"
    else:
        doc, path = vehicle
        if given["vehicle"]:
            raise CLIError(
                f"{where}: [vehicle] and --vehicle {path} both describe the vehicle; "
                "give one of them"
            )
        named = str(path)
        spec = _semi_active(check_vehicle(doc, named, base=path.parent).build(), named)
        band = read_table(where, "vehicle", {}, {k: MPC_KEYS["vehicle"][k] for k in _BAND})
    t["vehicle"] = {**band, **spec.model.params}
    model = spec.model
    if spec.tyre.envelopment != "none":
        raise CLIError(
            f"{named}: [tyre] envelopment = {spec.tyre.envelopment!r}: suspopt mpc drives "
            "every wheel with the road itself (the closed loop takes one profile for all "
            'wheels); leave envelopment out (or "none") for mpc'
        )
    r, c = t["road"], t["controllers"]
    gv, gr, gc = given["vehicle"], given["road"], given["controllers"]
    from ...control.plant import command_bounds

    bounds = command_bounds(model, model.param_values())
    _passive_band(where, model, c["passive_c"], gc, bounds)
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
    size = max(1.0, model.nx / 5.0) * len(model.channels)  # against the quarter car's
    previews = {"": 0.0}
    for name in ("mpc", "nmpc"):
        if name in used:
            N = t[name]["horizon"]
            need = (
                float(N) ** 2 * _BYTES_PER_STAGE2 * size
                if name == "mpc"
                else float(N) * _BYTES_PER_NMPC_STAGE * size
            )
            within_memory(where, need, f"[{name}] horizon = {N} (a plan of {N} stages)")
            if t[name]["preview"]:
                previews[name] = N * t[name]["dt"]
    n_rec = dur / RECORD_DT + 1
    signals = model.nx + model.ny + model.nu + 2 * model.nw
    within_memory(
        where,
        n_rec * (len(used) + 1) * _BYTES_PER_SIGNAL * signals,
        f"[road] duration_s = {dur:g} s ({n_rec:.4g} samples at the {RECORD_DT:g} s "
        f"recording step, for {len(used)} controllers)",
    )
    ahead = max(previews, key=previews.get)
    preview = previews[ahead]
    from ...linear import wheel_layout

    layout = wheel_layout(model)
    length = r["speed_mps"] * (dur + max(2.0, preview + 1.0)) + 20.0 + max(layout.offsets_m)
    n_road = length / _MPC_DX
    if preview > dur:
        shown = f"[{ahead}] horizon = {t[ahead]['horizon']} (a preview of {preview:g} s)"
    elif "speed_mps" in gr or "duration_s" not in gr:
        shown = f"[road] speed_mps = {r['speed_mps']:g} m/s"
    else:
        shown = f"[road] duration_s = {dur:g} s"
    within_memory(
        where,
        n_road * 8 * 24 * (2 if 1 in layout.tracks else 1),
        f"{shown} (a road of {length:.4g} m for {r['speed_mps']:g} m/s over {dur:g} s and "
        f"the preview: {n_road:.4g} samples at {_MPC_DX:g} m)",
    )
    # the integrator
    lam = _fastest_mode(model, bounds[1])
    if not lam * RECORD_DT <= MAX_SUBSTEPS:
        wrote = [k for k, v in (vehicle[0] if vehicle else gv).items() if isinstance(v, float)]
        keys = ", ".join(f"{k} = {show((vehicle[0] if vehicle else gv)[k])}" for k in wrote)
        raise CLIError(
            f"{named} {keys or 'the defaults'}: the car's fastest mode (|λ| = {lam:.3g} 1/s, every "
            f"damper hard, with its valve lag) needs more than {MAX_SUBSTEPS} RK4 substeps "
            f"per {RECORD_DT:g} s recording step; check the masses, stiffnesses, the "
            "dampers' hard settings and lags"
        )
    return MpcPlan(where, t, given, dts, length, spec)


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
    from ...linear import wheel_layout

    t, given = plan.tables, plan.given
    r, c = t["road"], t["controllers"]
    # the MPC configurations take what the user wrote (the library keeps its defaults)
    mpc_args = {k: t["mpc"][k] for k in given["mpc"]}
    nmpc_args = {k: t["nmpc"][k] for k in given["nmpc"]}
    try:
        model = plan.vehicle.model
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
        layout = wheel_layout(model)
        if 1 in layout.tracks:  # left and right wheel paths, the isotropic coherence
            profile = road.two_tracks(
                r["class"], plan.road_length_m, _MPC_DX, layout.track_m, seed=r["seed"]
            )
        else:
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
    ``preview``, ``backend``, ``formulation``) and ``[nmpc]`` (the nonlinear MPC:
    ``dt``, ``horizon``, ``travel_max``, ``preview``, ``method``, ``qp_solver``); keys,
    ranges and defaults in the :mod:`suspopt.cli` docstring and :data:`MPC_KEYS`. Missing
    keys keep defaults (the acceptance quarter car, c in [300, 4000] N s/m, class C at
    20 m/s). Every key is checked before anything is built.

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

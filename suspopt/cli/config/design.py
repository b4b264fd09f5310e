"""The design file of ``suspopt design``: checked against the design's names, then built.

:data:`DESIGN_KEYS` declares the tables ``[road]``, ``[design]`` and ``[pareto]`` (the
``[vehicle]`` table is the vehicle file's, :mod:`suspopt.cli.config.vehicle`: any model
whose dampers are linear laws). The keys whose rule needs the design's names
(quantities, parameters) are checked by :func:`design_spec` against
:func:`design_catalogue` of the file's vehicle: the quantities of
:func:`suspopt.design.problem.quantity_names` and the parameters, with the units and
ranges of their ``ParamInfo``. In ``[design.subject_to]`` a quantity of an axle
(``susp_defl[front]`` on a full car) stands for that quantity at each of the axle's
corners, one constraint each.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from ...design.config import DesignConfig
from .schema import (
    REQUIRED,
    ROAD_CLASS,
    SEED,
    Bad,
    Check,
    Choice,
    CLIError,
    Integer,
    Key,
    Real,
    check_key,
    config_default,
    did_you_mean,
    fail,
    nonneg,
    positive,
    read_table,
    show,
    table_of,
    unknown_keys,
    within_memory,
)
from .vehicle import DEFAULT_DAMPING, VEHICLES, check_vehicle

if TYPE_CHECKING:
    from ...models import Model

__all__ = ["DESIGN_KEYS", "design_catalogue", "design_spec"]

_DESIGN_TABLES = ("vehicle", "road", "design", "pareto")
#: Memory kept per IPOPT solve of the design (its start record, the result) [bytes].
BYTES_PER_SOLVE = 16 * 1024


class _ByHand(Check):
    """The check of a key whose rule needs the design's names: :func:`design_spec`."""

    def __init__(self, rule: str):
        self.rule = rule

    def __call__(self, value):
        return value


#: The keys of a design file, by table (``[vehicle]``: :data:`VEHICLE_KEYS`).
DESIGN_KEYS: Mapping[str, Mapping[str, Key]] = MappingProxyType(
    {
        "road": MappingProxyType(
            {
                "class": Key(ROAD_CLASS, "C", "ISO 8608 road class"),
                "speed_mps": Key(positive("m/s"), 20.0, "forward speed"),
                "level": Key(
                    Choice(("mean", "lower", "upper")), "mean", "which Gd(n0) of the class"
                ),
            }
        ),
        "design": MappingProxyType(
            {
                "minimize": Key(
                    _ByHand('a quantity name (e.g. "body_acc_w") or a table of quantity = weight'),
                    "body_acc_w",
                    "the objective",
                ),
                "over": Key(
                    _ByHand("a table of parameter = [lower, upper] (e.g. cs = [300.0, 6000.0])"),
                    REQUIRED,
                    "decision parameters and their bounds",
                ),
                "subject_to": Key(
                    _ByHand(
                        'a table of quantity = limit or ["<=", limit] / [">=", limit] '
                        "(e.g. susp_defl = 0.012)"
                    ),
                    None,
                    "constraints",
                ),
                "n_starts": Key(Integer(1), 4, "starting points"),
                "seed": Key(SEED, 0, "seed of the Latin hypercube of starts"),
                "method": Key(Choice(("auto", "covariance", "psd")), "auto", "RMS transcription"),
                "stop_after_same": Key(
                    Integer(0),
                    config_default(DesignConfig, "stop_after_same"),
                    "stop once this many starts reach the best design (0: solve every start)",
                ),
            }
        ),
        "pareto": MappingProxyType(
            {
                "objectives": Key(
                    _ByHand("a list of two different quantity names"),
                    ("body_acc_w", "tyre_force/static"),
                    "f1 (minimised) and f2 (bounded)",
                ),
                "n_points": Key(Integer(2), 11, "points on the front"),
            }
        ),
    }
)


@dataclass(frozen=True)
class _Names:
    """What a design file may name for its vehicle (:func:`design_catalogue`)."""

    quantities: tuple[str, ...]
    params: Mapping[str, Any]
    axles: Mapping[str, tuple[str, ...]]


def design_catalogue(model: Model | None = None) -> tuple[tuple[str, ...], Mapping[str, Any]]:
    """The quantities and the parameters (with their ``ParamInfo``) a design file may name.

    Parameters
    ----------
    model : Model, optional
        The file's vehicle; None: the default quarter car with a linear damper.

    Returns
    -------
    tuple
        The quantity names, and a mapping of parameter name to ``ParamInfo``.
    """
    if model is None:
        return _default_catalogue()
    from ...design import DEFAULT_WEIGHTING
    from ...design.problem import quantity_names

    weighting = {k: v for k, v in DEFAULT_WEIGHTING.items() if k in model.output_names}
    return quantity_names(model, weighting), MappingProxyType(dict(model.param_info))


@functools.lru_cache(maxsize=1)
def _default_catalogue() -> tuple[tuple[str, ...], Mapping[str, Any]]:
    from ...models import dampers

    return design_catalogue(VEHICLES["quarter_car"].model(dampers.Linear(c=DEFAULT_DAMPING)))


def _quantity(where: str, table: str, key: str, name: object, given: object, cat: _Names):
    """``(name, unit)`` of a known quantity, or the error naming ``[table] key = given``."""
    from ...design import quantity_unit

    names = cat.quantities
    if not isinstance(name, str) or name not in names:
        what = (
            f"{show(name)} is not a known quantity" if name is not given else ("unknown quantity")
        )
        allowed = ", ".join(names)
        if cat.axles:
            allowed += f" (and a corner's quantity of an axle: [{'], ['.join(cat.axles)}])"
        hint = did_you_mean(name, names)
        raise fail(where, table, key, given, f"{what}{hint}; allowed: {allowed}")
    return name, quantity_unit(name)


_CORNER = re.compile(r"^(?P<base>[^\[\]]+)\[(?P<at>[^\[\]]+)\](?P<rest>.*)$")


def _at_corners(name: str, cat: _Names) -> list[str]:
    """``name``, or for a quantity of an axle (``susp_defl[front]``) one per corner."""
    m = _CORNER.match(name)
    if m is None or m["at"] not in cat.axles:
        return [name]
    return [f"{m['base']}[{c}]{m['rest']}" for c in cat.axles[m["at"]]]


def _rule(table: str, key: str) -> str:
    return f"must be {DESIGN_KEYS[table][key].check.rule}"


def _objective(where: str, mini: object, cat: _Names) -> str | dict:
    """``[design] minimize``: a quantity, or a table of quantity = weight."""
    if isinstance(mini, str):
        return _quantity(where, "design", "minimize", mini, mini, cat)[0]
    if isinstance(mini, Mapping) and mini:
        minimize = {}
        for k, w in mini.items():
            _quantity(where, "design.minimize", k, k, w, cat)
            minimize[k] = check_key(where, "design.minimize", k, w, nonneg("-"))
        if not any(minimize.values()):
            raise fail(where, "design", "minimize", mini, "the weights must not all be 0")
        return minimize
    raise fail(where, "design", "minimize", mini, _rule("design", "minimize"))


def _bounds(where: str, over: object, cat: _Names) -> dict[str, tuple[float, float]]:
    """``[design.over]``: parameter = [lower, upper], admissible for the parameter."""
    if not isinstance(over, Mapping) or not over:
        raise fail(where, "design", "over", over, _rule("design", "over"))
    pinfo = cat.params
    bounds = {}
    for k, v in over.items():
        if k not in pinfo:
            raise fail(
                where,
                "design.over",
                k,
                v,
                f"unknown parameter{did_you_mean(k, tuple(pinfo))}; allowed: {', '.join(pinfo)}",
            )
        info = pinfo[k]
        rule = f"must be [lower, upper], two numbers with lower < upper [{info.unit}]"
        if not (isinstance(v, list) and len(v) == 2):
            raise fail(where, "design.over", k, v, rule)
        try:
            lo, hi = (Real()(x) for x in v)
        except Bad:
            raise fail(where, "design.over", k, v, rule) from None
        if not lo < hi:
            raise fail(where, "design.over", k, v, rule)
        if not (info.admits(lo) and info.admits(hi)):
            op = ">" if info.strict else ">="
            raise fail(
                where, "design.over", k, v, f"both bounds must be {op} {info.lower:g} [{info.unit}]"
            )
        bounds[k] = (lo, hi)
    return bounds


def _constraints(where: str, st: object, cat: _Names) -> dict | None:
    """``[design.subject_to]``: quantity = limit, or ["<=", limit] / [">=", limit]."""
    if st is None:
        return None
    if not isinstance(st, Mapping):
        raise fail(where, "design", "subject_to", st, _rule("design", "subject_to"))
    cons = {}
    for k, v in st.items():
        corners = _at_corners(k, cat)
        units = {_quantity(where, "design.subject_to", k, c, v, cat)[1] for c in corners}
        (unit,) = units
        rule = f'must be a limit > 0 [{unit}], or ["<=", limit] or [">=", limit]'
        if isinstance(v, list) and len(v) == 2 and v[0] in ("<=", ">="):
            op, lim = v
        elif isinstance(v, list):
            raise fail(where, "design.subject_to", k, v, rule)
        else:
            op, lim = "<=", v
        try:
            lim = positive(unit)(lim)
        except Bad:
            raise fail(where, "design.subject_to", k, v, rule) from None
        for c in corners:
            cons[c] = (op, lim) if isinstance(v, list) else lim
    return cons or None


def _front(where: str, given: Mapping, cat: _Names) -> dict:
    """``[pareto]``: two different objectives and the number of points."""
    p = read_table(where, "pareto", given, DESIGN_KEYS["pareto"])
    objs = p["objectives"]
    rule = _rule("pareto", "objectives")
    if "objectives" in given:
        if not (isinstance(objs, list) and len(objs) == 2):
            raise fail(where, "pareto", "objectives", objs, rule)
        for o in objs:
            _quantity(where, "pareto", "objectives", o, objs, cat)
        if objs[0] == objs[1]:
            raise fail(where, "pareto", "objectives", objs, rule)
    return {"objectives": tuple(objs), "n_points": p["n_points"]}


def _refuse_nonlinear(where: str, checked, model: Model) -> None:
    """The CLIError of a vehicle that is not linear: its first nonlinear damper, or else."""
    import casadi as ca

    xuw = ca.vertcat(model.x, model.u, model.w)
    for label, choice in checked.dampers.items():
        if not ca.is_linear(model.dampers[label].force, xuw):
            raise fail(
                where,
                choice.table,
                "type",
                choice.type,
                'must be a linear law ("linear", "maxwell") for design (the RMS objectives '
                "need a linear vehicle)",
            )
    raise CLIError(
        f"{where}: [vehicle]: the vehicle is not linear (tyre lift_off = true?); the RMS "
        "objectives of design need a linear vehicle"
    )


def design_spec(
    config: Mapping[str, Any], *, source: str = "config", base: Path | None = None
) -> dict:
    """Read a design file (:mod:`suspopt.cli`, ``suspopt design --help``): checked, built.

    The vehicle is checked and built first (cheap: no NLP), then every other key against
    the names of that vehicle (its quantities and parameters); then the road and the
    configuration are built.

    Parameters
    ----------
    config : mapping
        The parsed TOML document: ``[vehicle]`` (the vehicle-file keys), ``[road]``
        (``class``, ``speed_mps``, ``level``), ``[design]`` (``minimize``, ``over``,
        ``subject_to``, ``n_starts``, ``seed``, ``method``, ``stop_after_same``) and
        optionally ``[pareto]``
        (``objectives``, ``n_points``).
    source : str
        Where it came from, for messages.
    base : Path, optional
        The folder the vehicle's damper curves files are relative to (the design file's;
        None: the working folder).

    Returns
    -------
    dict
        ``model``, ``over``, ``minimize``, ``subject_to``, ``road``, ``config``,
        ``pareto`` (None or a dict).

    Raises
    ------
    CLIError
        Unknown tables or keys, values out of their ranges; the message names the key
        as written, in its table.

    Examples
    --------
    >>> spec = design_spec({"design": {"over": {"cs": [300.0, 6000.0]}}})
    >>> spec["over"], spec["road"].speed_mps
    ({'cs': (300.0, 6000.0)}, 20.0)
    """
    from ...design import Road

    where = source
    unknown_keys(where, None, config, _DESIGN_TABLES, what="table")
    tables = {k: table_of(where, None, k, v) for k, v in config.items()}
    checked = check_vehicle(tables.get("vehicle"), where, "vehicle", base=base)
    model = checked.build(f"{source} [vehicle]").model
    if not model.is_linear:
        _refuse_nonlinear(where, checked, model)
    names, pinfo = design_catalogue(model)
    cat = _Names(names, pinfo, checked.axles)
    road_t = read_table(where, "road", tables.get("road", {}), DESIGN_KEYS["road"])
    des = read_table(where, "design", tables.get("design", {}), DESIGN_KEYS["design"])
    minimize = _objective(where, des["minimize"], cat)
    bounds = _bounds(where, des["over"], cat)
    cons = _constraints(where, des["subject_to"], cat)
    par = _front(where, tables["pareto"], cat) if "pareto" in tables else None

    # memory: the records of every solve
    n_solves = des["n_starts"] * (3 if par else 1) + (par["n_points"] if par else 0)
    cause = f"[design] n_starts = {des['n_starts']}" + (
        f" with [pareto] n_points = {par['n_points']}" if par else ""
    )
    within_memory(where, n_solves * BYTES_PER_SOLVE, f"{cause} ({n_solves:.4g} solves)")

    try:
        road = Road(road_t["class"], road_t["speed_mps"], level=road_t["level"])
        cfg = DesignConfig(
            n_starts=des["n_starts"],
            seed=des["seed"],
            method=des["method"],
            stop_after_same=des["stop_after_same"],
        )
    except (TypeError, ValueError) as exc:  # pragma: no cover - checked above
        raise CLIError(f"{where}: {exc}") from None
    return {
        "model": model,
        "over": bounds,
        "minimize": minimize,
        "subject_to": cons,
        "road": road,
        "config": cfg,
        "pareto": par,
    }

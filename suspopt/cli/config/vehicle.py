"""The vehicle file (and the ``[vehicle]`` table of a design file): checked, then built.

Declarative tables say what a vehicle file may hold: :data:`VEHICLES` maps
``model = "<name>"`` to its builder and its variants (``mode = "pitch" | "roll"`` of
the half car, ``rear = "rigid" | "independent"`` of the full car), each with the
builder arguments a file sets and its damper positions; :data:`PRESETS` maps
``preset = "<name>"`` to a parameter set of :mod:`suspopt.models.presets` (the file's
keys override it); the damper tables are
:mod:`suspopt.cli.config.dampers`'s. The unit and admissible range of every key that is
a model parameter are read from a built model's :class:`~suspopt.models.ParamInfo` (a
default vehicle is built once per variant, for its names and units), never copied here.

:func:`check_vehicle` is a pass over the parsed TOML (and the damper curves files it
names) that builds nothing but the damper components and returns a
:class:`VehicleConfig`; :meth:`VehicleConfig.build` makes the :class:`VehicleSpec`.
:func:`json_schema` writes the same tables as a JSON Schema for editors. Adding a
vehicle is a new :class:`VehicleKind` row; a damper law a row of
:data:`~suspopt.cli.config.dampers.DAMPERS`.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ...models import Model, ParamInfo, dampers, full_car, half_car, presets, quarter_car
from ...models import single_dof as _single_dof_builder
from ...models.full_car import AXLES, CORNERS
from ...models.half_truck import half_truck
from .dampers import (
    DAMPER_KEYS,
    DAMPERS,
    DEFAULT_DAMPING,
    DamperChoice,
    DamperKind,
    DamperLayout,
    read_dampers,
)
from .files import read_toml
from .schema import (
    Choice,
    CLIError,
    Key,
    check_key,
    fail,
    param_check,
    read_table,
    show,
    table_of,
    unknown_keys,
)
from .spec import TYRE_KEYS, TyreConfig, VehicleSpec

__all__ = [
    "DAMPERS",
    "DAMPER_KEYS",
    "DEFAULT_DAMPING",
    "DEFAULT_VEHICLE",
    "DamperKind",
    "PRESETS",
    "Preset",
    "TYRE_KEYS",
    "TyreConfig",
    "VEHICLES",
    "VEHICLE_KEYS",
    "Variant",
    "VehicleConfig",
    "VehicleKind",
    "VehicleSpec",
    "check_vehicle",
    "load_vehicle",
    "read_vehicle_file",
    "vehicle_spec",
]


@dataclass(frozen=True)
class Preset:
    """A parameter set of :mod:`suspopt.models.presets` a file can start from.

    Attributes
    ----------
    model : str
        The vehicle model it describes (a key of :data:`VEHICLES`).
    layout : str
        Its variant (``"roll"``, ``"independent"``; ``""`` for a model without one).
    values : mapping of str to float
        The builder arguments it sets (SI units).
    """

    model: str
    layout: str
    values: Mapping[str, float]


#: The presets a file can name (``preset = "<name>"``): :mod:`suspopt.models.presets`.
PRESETS: Mapping[str, Preset] = MappingProxyType(
    {
        "single_dof": Preset("single_dof", "", presets.SINGLE_DOF),
        "quarter_car": Preset("quarter_car", "", presets.QUARTER_CAR),
        "half_car_pitch": Preset("half_car", "pitch", presets.HALF_CAR_PITCH),
        "half_car_roll": Preset("half_car", "roll", presets.HALF_CAR_ROLL),
        "midsize_car": Preset("full_car", "rigid", presets.MIDSIZE_CAR),
        "midsize_car_independent": Preset(
            "full_car", "independent", presets.MIDSIZE_CAR_INDEPENDENT
        ),
        "tractor_semitrailer": Preset("half_truck", "", presets.TRACTOR_SEMITRAILER),
    }
)


@dataclass(frozen=True, eq=False)
class Variant:
    """One layout of a vehicle model: its keys, its default preset, its dampers.

    Attributes
    ----------
    preset : str
        The key of :data:`PRESETS` its defaults come from.
    params : tuple of str
        The builder arguments a file sets (top-level keys), in order; those not in the
        preset default to the builder's own default.
    dampers : DamperLayout
        Its damper positions and the tables that cover them.
    tyres : bool
        Whether it has tyres (a ``[tyre]`` table); the 1DOF model has none.
    """

    preset: str
    params: tuple[str, ...]
    dampers: DamperLayout
    tyres: bool = True


@dataclass(frozen=True, eq=False)
class VehicleKind:
    """How ``model = "<name>"`` maps to a builder.

    Attributes
    ----------
    builder : callable
        The model builder (:func:`suspopt.models.quarter_car`...).
    variants : mapping of str to Variant
        Its layouts by the value of :attr:`layout` (``{"": ...}`` for a model with one);
        the first is the default.
    layout : str or None
        The builder keyword that chooses the variant (``"mode"``, ``"rear"``), or None.
    connect : callable
        ``connect(variant, components)``: the builder's damper arguments from one
        component per damper position.
    """

    builder: Callable[..., Model]
    variants: Mapping[str, Variant]
    layout: str | None
    connect: Callable[[Variant, Mapping], dict]

    @property
    def default(self) -> str:
        """The default variant's key."""
        return next(iter(self.variants))

    @property
    def params(self) -> tuple[str, ...]:
        """The default variant's builder arguments a file sets."""
        return self.variants[self.default].params

    @property
    def preset(self) -> Mapping[str, float]:
        """The default variant's preset values."""
        return PRESETS[self.variants[self.default].preset].values

    @property
    def defaults(self) -> Mapping[str, float]:
        """The value of each of :attr:`params` (default variant) when the file leaves it out."""
        return self.defaults_of(self.default, None)

    def defaults_of(self, layout: str, preset: str | None) -> Mapping[str, float]:
        """The value of each file key of a variant when the file leaves it out.

        Parameters
        ----------
        layout : str
            The variant (a key of :attr:`variants`).
        preset : str or None
            The preset the file names (None: the variant's own).

        Returns
        -------
        mapping of str to float
            The preset's value, else the builder's default (SI units).
        """
        v = self.variants[layout]
        values = PRESETS[preset or v.preset].values
        signature = inspect.signature(self.builder).parameters
        return MappingProxyType(
            {k: values[k] if k in values else signature[k].default for k in v.params}
        )

    def build(
        self,
        layout: str,
        params: Mapping[str, float],
        components: Mapping,
        *,
        lift_off: bool = False,
    ) -> Model:
        """The vehicle of a variant with ``params`` and a component per damper position.

        Parameters
        ----------
        layout : str
            The variant.
        params : mapping of str to float
            The builder's numeric arguments (SI units).
        components : mapping
            Damper position -> component; an extra position (the fifth wheel) may be
            missing (the builder's default).
        lift_off : bool, default False
            Tyres that cannot pull (ignored by a model without tyres).

        Returns
        -------
        Model
        """
        v = self.variants[layout]
        kw = dict(params)
        if self.layout:
            kw[self.layout] = layout
        if v.tyres:
            kw["lift_off"] = lift_off
        return self.builder(**kw, **self.connect(v, components))

    def model(self, damper) -> Model:
        """The default variant with its defaults and ``damper`` at every position.

        Parameters
        ----------
        damper : object
            The damper component (:mod:`suspopt.models.dampers`).

        Returns
        -------
        Model
        """
        v = self.variants[self.default]
        return self.build(self.default, self.defaults, dict.fromkeys(v.dampers.corners, damper))

    def param_info(self, damper) -> Mapping[str, ParamInfo]:
        """The ``param_info`` of the default variant with ``damper`` (built once per damper).

        Parameters
        ----------
        damper : object
            The damper component; it must be hashable, as the result is cached per
            ``(self, damper)``.

        Returns
        -------
        mapping of str to ParamInfo
            Unit, meaning and admissible range of every parameter of the model (read-only).
        """
        return _param_info(self, damper)

    def keys(self, layout: str | None = None, preset: str | None = None) -> Mapping[str, Key]:
        """The file keys of a variant's :attr:`Variant.params`: units, ranges, defaults.

        Parameters
        ----------
        layout : str, optional
            The variant (default: the first).
        preset : str, optional
            The preset the defaults come from (default: the variant's own).

        Returns
        -------
        mapping of str to Key
        """
        layout = self.default if layout is None else layout
        info = _variant_info(self, layout)
        return {
            k: Key(param_check(info[k]), d, info[k].doc)
            for k, d in self.defaults_of(layout, preset).items()
        }


@functools.cache
def _param_info(kind: VehicleKind, damper) -> Mapping[str, ParamInfo]:
    return MappingProxyType(dict(kind.model(damper).param_info))


@functools.cache
def _variant_info(kind: VehicleKind, layout: str) -> Mapping[str, ParamInfo]:
    v = kind.variants[layout]
    comps = dict.fromkeys(v.dampers.corners, dampers.Linear(c=DEFAULT_DAMPING))
    return MappingProxyType(
        dict(kind.build(layout, kind.defaults_of(layout, None), comps).param_info)
    )


def _one(v: Variant, comps: Mapping) -> dict:
    return {"damper": comps[None]}


def _two(v: Variant, comps: Mapping) -> dict:
    front, rear = v.dampers.corners
    return {"damper_front": comps[front], "damper_rear": comps[rear]}


def _four(v: Variant, comps: Mapping) -> dict:
    return {"dampers": {c: comps[c] for c in v.dampers.corners}}


def _truck(v: Variant, comps: Mapping) -> dict:
    out = {"dampers": {c: comps[c] for c in v.dampers.corners}}
    if comps.get("fifth_wheel") is not None:
        out["fifth_wheel_damper"] = comps["fifth_wheel"]
    return out


_HALF = ("m", "J", "m1", "m2", "a", "b", "k1", "k2", "k01", "k02", "c01", "c02")
_FULL = (
    "m", "m1", "m2", "J_alpha", "J_beta", "J_beta2", "a", "b", "d1", "d2", "E",
    "k1", "k2", "k01", "k02", "c01", "c02", "k_arb1", "k_arb2",
)  # fmt: skip
_TRUCK = (
    "mc", "Jc", "mt", "Jt", "mu1", "mu2", "mu3", "kf", "kr", "kt", "k5",
    "ktf", "ktr", "ktt", "l1", "l2", "l4", "l5", "l6", "ctf", "ctr", "ctt",
)  # fmt: skip
_TRUCK_DAMPING = {"front": 1.0e4, "rear": 2.0e4, "trailer": 2.0e4}

#: The vehicle models a file can name (``model = "<name>"``).
VEHICLES: Mapping[str, VehicleKind] = MappingProxyType(
    {
        "quarter_car": VehicleKind(
            quarter_car,
            {"": Variant("quarter_car", ("ms", "mu", "ks", "kt", "ct"), DamperLayout((None,)))},
            None,
            _one,
        ),
        "single_dof": VehicleKind(
            _single_dof_builder,
            {"": Variant("single_dof", ("m", "k"), DamperLayout((None,)), tyres=False)},
            None,
            _one,
        ),
        "half_car": VehicleKind(
            half_car,
            {
                "pitch": Variant("half_car_pitch", _HALF, DamperLayout(("front", "rear"))),
                "roll": Variant("half_car_roll", _HALF, DamperLayout(("left", "right"))),
            },
            "mode",
            _two,
        ),
        "full_car": VehicleKind(
            full_car,
            {
                "rigid": Variant("midsize_car", _FULL, DamperLayout(CORNERS, AXLES)),
                "independent": Variant(
                    "midsize_car_independent",
                    tuple(k for k in _FULL if k not in ("J_beta2", "E")),
                    DamperLayout(CORNERS, AXLES),
                ),
            },
            "rear",
            _four,
        ),
        "half_truck": VehicleKind(
            half_truck,
            {
                "": Variant(
                    "tractor_semitrailer",
                    _TRUCK,
                    DamperLayout(
                        ("front", "rear", "trailer"), extra=("fifth_wheel",), damping=_TRUCK_DAMPING
                    ),
                )
            },
            None,
            _truck,
        ),
    }
)
_QUARTER_CAR = VEHICLES["quarter_car"]
_MODEL = Choice(tuple(VEHICLES))
_PRESET = Choice(tuple(PRESETS))
_LAYOUT_DOCS = {"mode": "which rotation the half car describes", "rear": "rear suspension layout"}

#: Defaults of the quarter-car file keys (a mid-size passenger-car corner).
DEFAULT_VEHICLE: Mapping[str, float] = _QUARTER_CAR.defaults

#: The top-level keys of a quarter-car vehicle file (besides the ``[damper]`` and
#: ``[tyre]`` tables); other models: :meth:`VehicleKind.keys`.
VEHICLE_KEYS: Mapping[str, Key] = MappingProxyType(
    {
        "model": Key(_MODEL, "quarter_car", "vehicle model"),
        "preset": Key(_PRESET, None, "parameter set the file starts from"),
        **_QUARTER_CAR.keys(),
    }
)


@dataclass(frozen=True)
class VehicleConfig:
    """A vehicle file's values, checked (only the damper components built).

    Attributes
    ----------
    model : str
        The vehicle model's name (a key of :data:`VEHICLES`).
    params : mapping of str to float
        The builder's parameters, defaults filled in (SI units).
    dampers : mapping
        Damper position -> :class:`~suspopt.cli.config.dampers.DamperChoice`.
    source : str
        The file, for messages.
    layout : str
        The variant (``"pitch"``, ``"rigid"``...; ``""`` for a model with one).
    preset : str or None
        The preset the file starts from (None: the variant's own).
    tyre : TyreConfig
        The ``[tyre]`` table.
    """

    model: str
    params: Mapping[str, float]
    dampers: Mapping[str | None, DamperChoice]
    source: str
    layout: str = ""
    preset: str | None = None
    tyre: TyreConfig = field(default_factory=TyreConfig)

    @property
    def damper_type(self) -> str:
        """The type of the suspension dampers (``"mixed"`` when they differ)."""
        types = {d.type for k, d in self.dampers.items() if k != "fifth_wheel"}
        return types.pop() if len(types) == 1 else "mixed"

    @property
    def axles(self) -> Mapping[str, tuple[str, ...]]:
        """The vehicle's axles that group corners (``front``: ``FL, FR`` on a full car)."""
        return VEHICLES[self.model].variants[self.layout].dampers.axles

    @property
    def damper_args(self) -> Mapping[str, Any]:
        """The arguments of the first suspension damper (a quarter car's only one)."""
        return next(iter(self.dampers.values())).args

    def build(self, source: str | None = None) -> VehicleSpec:
        """The model of the checked file (``source``: how the spec names it).

        Parameters
        ----------
        source : str, optional
            The name the :class:`VehicleSpec` gives its origin (``VehicleSpec.source``,
            written to the JSON outputs); None keeps :attr:`source`.

        Returns
        -------
        VehicleSpec

        Raises
        ------
        CLIError
            ``[tyre] static_deflection_m`` (given, or a wheel's static load over its tyre
            stiffness) is not below half ``radius_m``.
        """
        kind = VEHICLES[self.model]
        comps = {k: d.component for k, d in self.dampers.items()}
        try:
            model = kind.build(self.layout, self.params, comps, lift_off=self.tyre.lift_off)
        except (TypeError, ValueError) as exc:  # pragma: no cover - the checks cover the rules
            raise CLIError(f"{self.source}: {exc}") from None
        t = self.tyre
        if t.envelopment != "none":
            for c, d0 in t.static_deflections(model).items():
                if not d0 < t.radius_m / 2:
                    what = "static_deflection_m" if t.static_deflection_m else "radius_m"
                    raise fail(
                        self.source,
                        "tyre",
                        what,
                        getattr(t, what),
                        f"the tyre's static deflection {d0:.4g} m at {c} must be below half "
                        f"the radius, {t.radius_m / 2:.4g} m",
                    )
        return VehicleSpec(model, self.source if source is None else source, self.tyre, self)


def _top_keys(kind: VehicleKind, layout: str, preset: str | None) -> dict[str, Key]:
    keys = {"model": VEHICLE_KEYS["model"], "preset": VEHICLE_KEYS["preset"]}
    if kind.layout:
        keys[kind.layout] = Key(
            Choice(tuple(kind.variants)), kind.default, _LAYOUT_DOCS[kind.layout]
        )
    return {**keys, **kind.keys(layout, preset)}


def check_vehicle(
    config: Mapping[str, Any] | None,
    where: str,
    table: str | None = None,
    *,
    base: Path | None = None,
    models: tuple[str, ...] | None = None,
    also: tuple[str, ...] = (),
) -> VehicleConfig:
    """Check a vehicle file's keys (a pure pass but for the curves files it reads).

    Parameters
    ----------
    config : mapping or None
        The parsed TOML document (or the ``[vehicle]`` table of a design file).
    where : str
        The file, for messages.
    table : str, optional
        The table holding the keys (``"vehicle"`` in a design file; None at the top).
    base : Path, optional
        The folder damper curves files are relative to (the vehicle file's; None: the
        working folder).
    models : tuple of str, optional
        The models allowed (default: every key of :data:`VEHICLES`).
    also : tuple of str
        Keys of the table the caller reads itself (the MPC file's shorthand damper band):
        not refused as unknown, offered in the suggestions for a misspelt key, not read.

    Returns
    -------
    VehicleConfig

    Raises
    ------
    CLIError
        Unknown keys, an unknown model, preset or damper type, a preset of another model
        or layout, a missing required damper argument or a value out of its range; the
        message names the key (in its table), the value and the rule with its unit.
    """
    config = dict(config or {})
    allowed = Choice(models) if models else _MODEL
    model = (
        check_key(where, table, "model", config["model"], allowed) if "model" in config else None
    )
    preset = (
        check_key(where, table, "preset", config["preset"], _PRESET) if "preset" in config else None
    )
    if preset is not None:
        p = PRESETS[preset]
        if (
            model is not None
            and p.model != model
            or model is None
            and models
            and p.model not in models
        ):
            mine = [n for n, q in PRESETS.items() if q.model == (model or models[0])]
            raise fail(
                where,
                table,
                "preset",
                preset,
                f'is a preset of model = "{p.model}"; must be {Choice(tuple(mine)).rule}',
            )
        model = p.model
    model = model or "quarter_car"
    kind = VEHICLES[model]
    layout = kind.default
    if kind.layout:
        lkey = kind.layout
        if lkey in config:
            layout = check_key(where, table, lkey, config[lkey], Choice(tuple(kind.variants)))
            if preset is not None and PRESETS[preset].layout != layout:
                raise fail(
                    where,
                    table,
                    lkey,
                    layout,
                    f'preset = "{preset}" is {lkey} = "{PRESETS[preset].layout}"; leave '
                    f"{lkey} out or name a preset of {lkey} = {show(layout)}",
                )
        elif preset is not None:
            layout = PRESETS[preset].layout
    variant = kind.variants[layout]
    keys = _top_keys(kind, layout, preset)
    subtables = ("damper", "tyre") if variant.tyres else ("damper",)
    for k, v in config.items():
        if k not in keys and k not in subtables and k not in also:
            other = [n for n, o in kind.variants.items() if k in o.params]
            if other:
                raise fail(
                    where,
                    table,
                    k,
                    v,
                    f'is a key of {kind.layout} = "{other[0]}"; leave it out for '
                    f'{kind.layout} = "{layout}"',
                )
            unknown_keys(where, table, {k: v}, (*keys, *subtables, *also))
    values = read_table(where, table, {k: config[k] for k in keys if k in config}, keys)
    params = {k: values[k] for k in variant.params}
    if model == "half_truck" and not -params["l1"] < params["l4"] <= params["l2"]:
        raise fail(
            where,
            table,
            "l4",
            params["l4"],
            f"must be > -l1 = {-params['l1']:g} and <= l2 = {params['l2']:g} [m] (the fifth "
            "wheel sits on the tractor between its axles)",
        )
    tyre = TyreConfig()
    if "tyre" in config:
        tname = f"{table}.tyre" if table else "tyre"
        t = read_table(where, tname, table_of(where, table, "tyre", config["tyre"]), TYRE_KEYS)
        if t["envelopment"] != "none" and t["radius_m"] is None:
            raise CLIError(
                f"{where}: [{tname}] radius_m is missing (envelopment = "
                f"{show(t['envelopment'])} needs it): it must be {TYRE_KEYS['radius_m'].check.rule}"
            )
        tyre = TyreConfig(**t)
    chosen = read_dampers(where, table, config.get("damper"), variant.dampers, base)
    return VehicleConfig(model, params, chosen, where, layout, preset, tyre)


def vehicle_spec(
    config: Mapping[str, Any] | None = None,
    *,
    source: str = "defaults",
    table: str | None = None,
) -> VehicleSpec:
    """Build the vehicle described by a parsed vehicle file (see :mod:`suspopt.cli`).

    Parameters
    ----------
    config : mapping, optional
        The parsed TOML document; missing keys keep their defaults (the quarter car of
        :data:`DEFAULT_VEHICLE` when ``model`` and ``preset`` are left out).
    source : str
        Where it came from, for messages.
    table : str, optional
        The table the keys are in (``"vehicle"`` in a design file), for messages.

    Returns
    -------
    VehicleSpec

    Raises
    ------
    CLIError
        As :func:`check_vehicle`.

    Examples
    --------
    >>> spec = vehicle_spec({"ks": 20e3, "damper": {"type": "linear", "c": 1200.0}})
    >>> spec.model.params["ks"], spec.model.params["cs"]
    (20000.0, 1200.0)
    >>> damper = {"type": "linear", "rear": {"c": 1800.0}}
    >>> car = vehicle_spec({"preset": "midsize_car", "damper": damper})
    >>> car.model.name, car.model.params["c1"], car.model.params["c2"]
    ('full_car', 1500.0, 1800.0)
    """
    return check_vehicle(config, source, table).build()


def read_vehicle_file(path: str | Path | None) -> VehicleConfig:
    """Read and check a TOML vehicle file (``None``: the defaults); nothing is built.

    Parameters
    ----------
    path : str or Path or None
        The vehicle file; damper curves files are relative to its folder.

    Returns
    -------
    VehicleConfig

    Raises
    ------
    CLIError
        The file is missing, not UTF-8 text or not valid TOML, or :func:`check_vehicle`
        rejects it.
    """
    if path is None:
        return check_vehicle(None, "defaults")
    path = Path(path)
    return check_vehicle(read_toml(path, "vehicle file"), str(path), base=path.parent)


def load_vehicle(path: str | Path | None) -> VehicleSpec:
    """Read a TOML vehicle file (``None``: the defaults) and build the vehicle.

    Parameters
    ----------
    path : str or Path or None
        The vehicle file (keys in the :mod:`suspopt.cli` docstring).

    Returns
    -------
    VehicleSpec

    Raises
    ------
    CLIError
        The file is missing, not UTF-8 text or not valid TOML, or :func:`check_vehicle`
        rejects it.

    Examples
    --------
    >>> spec = load_vehicle(None)
    >>> spec.damper_type, spec.damping_params
    ('linear', ('cs',))
    """
    return read_vehicle_file(path).build()

"""The vehicle file (and the ``[vehicle]`` table of a design file): checked, then built.

Two declarative tables say what a vehicle file may hold: :data:`VEHICLES` maps
``model = "<name>"`` to its builder, the preset its defaults come from and the builder
arguments the file sets; :data:`DAMPERS` maps ``[damper] type = "<name>"`` to its
component, the arguments that are model parameters and those that are settings. The
unit and admissible range of every key that is a model parameter are read from the
built model's :class:`~suspopt.models.ParamInfo` (a default vehicle is built once, for
its names and units), so they are never copied here; only settings that are not model
parameters (a regularisation velocity that may be 0) carry their own rule.

:func:`check_vehicle` is a pure pass over the parsed TOML and returns a
:class:`VehicleConfig`; :meth:`VehicleConfig.build` makes the :class:`VehicleSpec`
(the model). Adding a vehicle is a new :class:`VehicleKind` row; adding a damper law a
new :class:`DamperKind` row.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ...models import Model, ParamInfo, dampers, presets, quarter_car
from .files import read_toml
from .schema import (
    REQUIRED,
    Choice,
    CLIError,
    Key,
    check_key,
    nonneg,
    param_check,
    positive,
    read_table,
    show,
    table_of,
    unknown_keys,
)

__all__ = [
    "DAMPERS",
    "DAMPER_KEYS",
    "DEFAULT_DAMPING",
    "DEFAULT_VEHICLE",
    "DamperKind",
    "VEHICLES",
    "VEHICLE_KEYS",
    "VehicleConfig",
    "VehicleKind",
    "VehicleSpec",
    "check_vehicle",
    "load_vehicle",
    "read_vehicle_file",
    "vehicle_spec",
]

#: The damping coefficient of a vehicle file without a ``[damper]`` table [N s/m].
DEFAULT_DAMPING = 1500.0


@dataclass(frozen=True, eq=False)
class VehicleKind:
    """How ``model = "<name>"`` maps to a builder.

    Attributes
    ----------
    builder : callable
        The model builder (:func:`suspopt.models.quarter_car`); it takes the file's
        parameters as keywords and the damper as ``damper``.
    preset : mapping of str to float
        Defaults of the builder's required parameters (:mod:`suspopt.models.presets`).
    params : tuple of str
        The builder arguments a vehicle file sets (top-level keys), in order; those not
        in ``preset`` default to the builder's own default.
    """

    builder: Callable[..., Model]
    preset: Mapping[str, float]
    params: tuple[str, ...]

    @property
    def defaults(self) -> Mapping[str, float]:
        """The value of each of :attr:`params` when the file leaves it out."""
        signature = inspect.signature(self.builder).parameters
        return MappingProxyType(
            {k: self.preset[k] if k in self.preset else signature[k].default for k in self.params}
        )

    def model(self, damper) -> Model:
        """The vehicle with its defaults and ``damper``.

        Parameters
        ----------
        damper : object
            The damper component (:mod:`suspopt.models.dampers`), passed to
            :attr:`builder` as ``damper``.

        Returns
        -------
        Model
        """
        return self.builder(**self.defaults, damper=damper)

    def param_info(self, damper) -> Mapping[str, ParamInfo]:
        """The ``param_info`` of this vehicle with ``damper`` (built once per damper).

        Parameters
        ----------
        damper : object
            The damper component (:mod:`suspopt.models.dampers`); it must be hashable,
            as the result is cached per ``(self, damper)``.

        Returns
        -------
        mapping of str to ParamInfo
            Unit, meaning and admissible range of every parameter of the model (read-only).
        """
        return _param_info(self, damper)

    def keys(self) -> Mapping[str, Key]:
        """The file keys of :attr:`params`: the model's units and ranges, the defaults."""
        info = self.param_info(dampers.Linear(c=DEFAULT_DAMPING))
        return {k: Key(param_check(info[k]), v, info[k].doc) for k, v in self.defaults.items()}


#: The vehicle models a file can name (``model = "<name>"``).
VEHICLES: Mapping[str, VehicleKind] = MappingProxyType(
    {"quarter_car": VehicleKind(quarter_car, presets.QUARTER_CAR, ("ms", "mu", "ks", "kt", "ct"))}
)


@functools.cache
def _param_info(kind: VehicleKind, damper) -> Mapping[str, ParamInfo]:
    """The ``param_info`` of ``kind`` built with its defaults and ``damper`` (names, units)."""
    return MappingProxyType(dict(kind.model(damper).param_info))


@dataclass(frozen=True)
class DamperKind:
    """How a ``[damper]`` table maps to a component.

    Attributes
    ----------
    cls : type
        The component (:mod:`suspopt.models.dampers`).
    params : mapping of str to str
        Component arguments that are model parameters -> the parameter's name in the
        vehicle (``{"c": "cs"}``); their unit and range come from its ``ParamInfo``.
    settings : mapping of str to Key
        Component arguments that are not model parameters at every value, with their
        own rule.
    damping_params : tuple of str
        Model parameters that set the damping level (scaled by ``demo``).
    defaults : mapping of str to float
        Defaults that differ from the component's own (``REQUIRED`` or a number).
    """

    cls: type
    params: Mapping[str, str]
    settings: Mapping[str, Key]
    damping_params: tuple[str, ...]
    defaults: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def keys(self, vehicle: VehicleKind) -> Mapping[str, Key]:
        """The keys of the ``[damper]`` table in ``vehicle``, parameters first.

        Parameters
        ----------
        vehicle : VehicleKind
            The vehicle the damper goes in; the unit, range and meaning of each key in
            :attr:`params` come from the ``ParamInfo`` of its model.

        Returns
        -------
        mapping of str to Key
            The component's arguments (read-only): the model-parameter ones with the
            model's rule, then the :attr:`settings`; defaults from :attr:`defaults`, else
            the component's own (:data:`~suspopt.cli.config.schema.REQUIRED` for a
            parameter without one).
        """
        own = {f.name: f.default for f in dataclasses.fields(self.cls)}
        probe = self.cls(**{k: 1.0 for k in self.params})  # any admissible values: the names
        info = vehicle.param_info(probe)
        keys = {}
        for arg, name in self.params.items():
            default = self.defaults.get(arg, own[arg])
            default = REQUIRED if default is dataclasses.MISSING else default
            keys[arg] = Key(param_check(info[name]), default, info[name].doc)
        for arg, key in self.settings.items():
            keys[arg] = dataclasses.replace(key, default=self.defaults.get(arg, own[arg]))
        return MappingProxyType(keys)


_V_SMOOTH = Key(positive("m/s"), None, "regularisation of the sign for variable-step integrators")

#: The damper laws a ``[damper]`` table can name (``type = "<name>"``).
DAMPERS: Mapping[str, DamperKind] = MappingProxyType(
    {
        "linear": DamperKind(
            dampers.Linear, {"c": "cs"}, {}, ("cs",), defaults={"c": DEFAULT_DAMPING}
        ),
        "coulomb": DamperKind(
            dampers.Coulomb,
            {"F0": "F0"},
            {
                "v_eps": Key(nonneg("m/s"), None, "smooth-sign velocity (0: ideal sign)"),
                "v_smooth": _V_SMOOTH,
            },
            ("F0",),
        ),
        "asymmetric": DamperKind(
            dampers.Asymmetric,
            {"c_bump": "c_bump", "c_rebound": "c_rebound"},
            {"v_smooth": _V_SMOOTH},
            ("c_bump", "c_rebound"),
        ),
    }
)
_DAMPER_TYPE = Choice(tuple(DAMPERS))
_QUARTER_CAR = VEHICLES["quarter_car"]

#: Defaults of the vehicle file keys (a mid-size passenger-car corner).
DEFAULT_VEHICLE: Mapping[str, float] = _QUARTER_CAR.defaults

#: The top-level keys of a vehicle file (the ``[damper]`` table: :data:`DAMPER_KEYS`).
VEHICLE_KEYS: Mapping[str, Key] = MappingProxyType(
    {
        "model": Key(Choice(tuple(VEHICLES)), "quarter_car", "vehicle model"),
        **_QUARTER_CAR.keys(),
    }
)

#: The keys of the ``[damper]`` table by damper ``type``.
DAMPER_KEYS: Mapping[str, Mapping[str, Key]] = MappingProxyType(
    {name: kind.keys(_QUARTER_CAR) for name, kind in DAMPERS.items()}
)


@dataclass(frozen=True)
class VehicleSpec:
    """A vehicle as read from a file: the built model and how it was described.

    Attributes
    ----------
    model : Model
        The vehicle (:func:`suspopt.models.quarter_car`).
    damper_type : str
        ``"linear"``, ``"coulomb"`` or ``"asymmetric"``.
    damper_args : dict
        The damper component's arguments (SI units).
    damping_params : tuple of str
        Model parameters that set the damping level (``("cs",)`` for a linear damper).
    source : str
        The file it came from, or ``"defaults"``.
    """

    model: Model
    damper_type: str
    damper_args: Mapping[str, float]
    damping_params: tuple[str, ...]
    source: str

    def scaled_damping(self, factor: float) -> dict[str, float]:
        """Parameter overrides that multiply the damping level by ``factor``.

        Parameters
        ----------
        factor : float
            Multiplier of the default value of every parameter in ``damping_params``
            [-], >= 0 (1 keeps the vehicle as read).

        Returns
        -------
        dict of str to float
            ``{name: factor * default}`` for each damping parameter, in its unit (SI),
            ready for ``Model.param_values`` or ``Model.with_params``.
        """
        return {k: factor * self.model.params[k] for k in self.damping_params}

    def damper_summary(self) -> dict[str, Any]:
        """The damper as the JSON outputs write it: ``type`` and the arguments."""
        return {"type": self.damper_type, **self.damper_args}

    def linearised(self, params: Mapping[str, float] | None = None):
        """The linearisation about static equilibrium, or CLIError (a kinked damper law).

        Parameters
        ----------
        params : mapping of str to float, optional
            Parameter values overriding the model's (SI units), e.g. from
            :meth:`scaled_damping`; None keeps the vehicle as read.

        Returns
        -------
        StateSpace
            :meth:`Model.linearize <suspopt.models.core.Model.linearize>` of the model.

        Raises
        ------
        CLIError
            The damper law cannot be linearised (a Coulomb damper with ``v_eps = 0``);
            the message names :attr:`source` and the ``[damper]`` keys.
        """
        try:
            return self.model.linearize(params=params)
        except ValueError as exc:
            keys = [f'type = "{self.damper_type}"']
            if self.damper_type == "coulomb":
                keys.append(f"v_eps = {show(self.damper_args['v_eps'])}")
            raise CLIError(f"{self.source}: [damper] {', '.join(keys)}: {exc}") from None

    def modes(self, params: Mapping[str, float] | None = None) -> dict[str, list[float]]:
        """``natural_frequencies_hz`` and ``damping_ratios`` of :meth:`linearised`.

        Parameters
        ----------
        params : mapping of str to float, optional
            Parameter values overriding the model's (SI units); None keeps the vehicle
            as read.

        Returns
        -------
        dict of str to list of float
            ``natural_frequencies_hz`` [Hz] and ``damping_ratios`` [-] of the modes, as
            lists for JSON.

        Raises
        ------
        CLIError
            As :meth:`linearised`.
        """
        ss = self.linearised(params)
        return {
            "natural_frequencies_hz": ss.natural_frequencies().tolist(),
            "damping_ratios": ss.damping_ratios().tolist(),
        }


@dataclass(frozen=True)
class VehicleConfig:
    """A vehicle file's values, checked (nothing built yet).

    Attributes
    ----------
    model : str
        The vehicle model's name (a key of :data:`VEHICLES`).
    params : mapping of str to float
        The builder's parameters, defaults filled in (SI units).
    damper_type : str
        A key of :data:`DAMPERS`.
    damper_args : mapping of str to float
        The damper component's arguments, defaults filled in.
    source : str
        The file, for messages.
    """

    model: str
    params: Mapping[str, float]
    damper_type: str
    damper_args: Mapping[str, float]
    source: str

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
        """
        kind = DAMPERS[self.damper_type]
        try:
            damper = kind.cls(**self.damper_args)
            model = VEHICLES[self.model].builder(**self.params, damper=damper)
        except (TypeError, ValueError) as exc:  # pragma: no cover - the checks cover the rules
            raise CLIError(f"{self.source}: {exc}") from None
        return VehicleSpec(
            model,
            self.damper_type,
            dict(self.damper_args),
            kind.damping_params,
            self.source if source is None else source,
        )


def check_vehicle(
    config: Mapping[str, Any] | None, where: str, table: str | None = None
) -> VehicleConfig:
    """Check a vehicle file's keys (a pure pass: nothing is built).

    Parameters
    ----------
    config : mapping or None
        The parsed TOML document (or the ``[vehicle]`` table of a design file).
    where : str
        The file, for messages.
    table : str, optional
        The table holding the keys (``"vehicle"`` in a design file; None at the top).

    Returns
    -------
    VehicleConfig

    Raises
    ------
    CLIError
        Unknown keys, an unknown model or damper type, a missing required damper argument
        or a value out of its range; the message names the key and the value.
    """
    config = dict(config or {})
    unknown_keys(where, table, config, (*VEHICLE_KEYS, "damper"))
    dname = "damper" if table is None else f"{table}.damper"
    damper = config.pop("damper", None)
    values = read_table(where, table, config, VEHICLE_KEYS)
    model = values.pop("model")
    if damper is None:
        return VehicleConfig(model, values, "linear", {"c": DEFAULT_DAMPING}, where)
    d = table_of(where, table, "damper", damper)
    if "type" not in d:
        raise CLIError(f"{where}: [{dname}] type is missing: it must be {_DAMPER_TYPE.rule}.")
    dtype = check_key(where, dname, "type", d.pop("type"), _DAMPER_TYPE)
    args = read_table(where, dname, d, DAMPER_KEYS[dtype], needs=f'type = "{dtype}"')
    return VehicleConfig(model, values, dtype, args, where)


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
        The parsed TOML document; missing keys keep :data:`DEFAULT_VEHICLE`.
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
        Unknown keys, an unknown model or damper type, a missing required damper argument
        or a value out of its range; the message names the key and the value.

    Examples
    --------
    >>> spec = vehicle_spec({"ks": 20e3, "damper": {"type": "linear", "c": 1200.0}})
    >>> spec.model.params["ks"], spec.model.params["cs"]
    (20000.0, 1200.0)
    """
    return check_vehicle(config, source, table).build()


def read_vehicle_file(path: str | Path | None) -> VehicleConfig:
    """Read and check a TOML vehicle file (``None``: the defaults); nothing is built.

    Parameters
    ----------
    path : str or Path or None
        The vehicle file.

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
    return check_vehicle(read_toml(Path(path), "vehicle file"), str(path))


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

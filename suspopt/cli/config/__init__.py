"""The command line's config layer: every input file, checked, as plain values.

One module per file kind, each a declarative table of keys (:class:`schema.Key`: check,
default, meaning) and the pass that checks a parsed TOML document against it before
anything is built:

* :mod:`.schema`: the checks themselves (numbers in ranges with their units, names,
  lists), the one-line messages (``<file>: [table] key = <given>: <rule>``) and the
  memory budget of a request.
* :mod:`.vehicle`: the vehicle file (and a design file's ``[vehicle]``): which models
  and damper laws a file may name, defaults from :mod:`suspopt.models.presets`, units
  and ranges from the models' ``ParamInfo``.
* :mod:`.design`: the design file of ``suspopt design``.
* :mod:`.mpc`: the comparison file of ``suspopt mpc``.

Nothing here parses flags or writes files (:mod:`suspopt.cli.flags`,
:mod:`suspopt.cli.io`); a sub-command module reads its file through this layer.
"""

from .design import DESIGN_KEYS, design_spec
from .mpc import MPC_KEYS, mpc_spec
from .schema import CLIError
from .vehicle import (
    DAMPER_KEYS,
    DEFAULT_VEHICLE,
    VEHICLE_KEYS,
    VehicleConfig,
    VehicleSpec,
    load_vehicle,
    vehicle_spec,
)

__all__ = [
    "CLIError",
    "DAMPER_KEYS",
    "DEFAULT_VEHICLE",
    "DESIGN_KEYS",
    "MPC_KEYS",
    "VEHICLE_KEYS",
    "VehicleConfig",
    "VehicleSpec",
    "design_spec",
    "load_vehicle",
    "mpc_spec",
    "vehicle_spec",
]

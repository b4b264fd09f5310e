"""The ``suspopt`` command line: a thin front end to the library.

It parses the arguments, checks every flag and every key of the input file before any
work starts, builds the vehicle, calls the library, writes files and prints the path of
each file it writes. It does no numerics of its own and never imports matplotlib
directly (figures go through :mod:`suspopt.plotting`, which is imported only by the
subcommands that draw).

Subcommands
-----------
``suspopt demo [--out DIR] [--vehicle FILE.toml]``
    Overview of any vehicle into ``DIR`` (default ``out/demo``; default vehicle: the
    quarter car): ``bode.png`` (per road input ``zr[<wheel>]``, the magnitudes of
    ``body_acc``, and of ``susp_defl`` and ``tyre_force`` of the wheel's corner over
    0.1-100 Hz for 0.25, 0.5, 1, 2 and 4 times the vehicle's damping; the invariant
    points marked on a quarter car without tyre damping, the only vehicle that has
    them), ``bode.csv`` (the plotted magnitudes), ``step.png`` and ``bump.png`` (the
    response to a 10 mm road step and to a 50 mm x 0.5 m half-sine bump met by the first
    wheel at t = 1 s, by the others offset / 10 m/s later) and ``summary.json``
    (parameters, natural frequencies [Hz], damping ratios, the invariant points or why
    there are none, the wheel delays, the bump's peaks, suspopt version).
``suspopt check FILE.toml`` or ``suspopt check --schema``
    Checks a vehicle file (below) and prints the vehicle's parameters with units and
    meaning, its dampers, its modes (natural frequency [Hz], damping ratio, dominant
    co-ordinate) and its static tyre loads [N]; exit status 0 when the file is valid,
    2 with the one-line error otherwise. ``--schema`` prints the JSON Schema of the
    vehicle file (shipped as ``suspopt/cli/vehicle.schema.json``) for editors.
``suspopt linearize --vehicle FILE.toml [--json FILE]``
    Prints the modes of the vehicle linearised about static equilibrium (natural
    frequency [Hz], damping ratio, dominant co-ordinate: the co-ordinate, a position
    state with its rate or a first-order state, with the largest participation factor
    |φ_ik ψ_ki| in the mode, normalised over the states, :mod:`suspopt.cli.report`) and
    the static tyre load per wheel [N]; with ``--json`` also writes them (and the
    parameters and dampers) to a file.
``suspopt simulate --vehicle FILE.toml [--road step|bump|pothole|iso|FILE] [...]``
    Simulates the vehicle over ``--duration-s`` [s] (> 0, default 5), sampled every
    ``--dt-s`` [s] (> 0, shorter than the duration, default 1e-3), on a road
    (``--road``, default ``step``) driven at ``--speed-mps`` [m/s] (in (0, 200], default
    20): a wheel an offset behind the first meets the road offset / speed later.
    ``step``: ``--step-mm`` [mm] (within ±1000 mm, default 10) under the first wheel at
    ``--step-at-s`` [s] (in [0, --duration-s), default 1). ``bump``: a half-sine bump of
    ``--bump-mm`` [mm] (in (0, 1000], default 50) over ``--bump-length-m`` [m] (in (0,
    100], default 0.5) met at ``--bump-at-s`` [s]. ``pothole``: ``--pothole-mm`` deep
    [mm], ``--pothole-length-m`` long [m] (0.4), met at ``--pothole-at-s`` [s],
    ``--pothole-shape rectangular|half_sine``. A bump or pothole must last two samples
    at the speed. ``iso``: an ISO 8608 road of ``--class`` A-H (default C), ``--seed``
    (integer in [0, 2**32 - 1], default fresh entropy), spacing ``--dx-m`` [m] (in (0,
    0.25], default 0.05); on a vehicle with wheels on two tracks, two tracks the
    vehicle's track apart with ``--coherence isotropic`` (default) or ``none``
    (independent). ``FILE``: a measured road (:func:`suspopt.road.read_profile`: a CSV
    of a distance column [m] and one or two track columns [m], or an OpenCRG file
    sampled half the vehicle's track either side of its reference line), long enough for
    the run (the wheelbase included); a one-track file drives both tracks. A flag of
    another road kind is an error. The run starts at rest on the road's first level.
    Every signal (first column ``t`` [s], then every output, state and road input
    ``zr[<wheel>]`` [m], ``zr_dot[<wheel>]`` [m/s]; header = signal names, SI units)
    goes to the CSV (``--out FILE.csv``, default ``out/simulate.csv``); ``--plot
    FILE.png`` draws the road inputs, body accelerations, suspension travel and tyre
    forces. A long run is simulated and written in pieces of 100 000 samples, each
    starting from the state the previous one ended in (the same result, with bounded
    memory and a progress bar).
``suspopt identify DATA.csv [--linear] [--seed 0] [--json FILE]``
    Fits the Bouc-Wen law (eq. 2.6b) to a measured force-displacement record: the CSV
    (UTF-8) has a header row naming its columns ``q`` (displacement [m]), ``F`` (force
    applied to the device [N], positive in the direction of q) and optionally ``t``
    (time [s], required with ``--linear``, which also fits the parallel c0, k0); other
    column names are chosen with ``--q-column``, ``--F-column``, ``--t-column``; other
    columns are ignored. ``--seed`` is an integer in [0, 2**32 - 1]. Prints the
    parameters with standard errors and the fit's NRMSE; ``--json`` also writes them.
``suspopt design CONFIG.toml [--out DIR]``
    Optimal passive parameters from a design file (below): prints them with each
    constraint, writes ``DIR/design.json`` (default ``out/design``) and, with [pareto],
    ``pareto.csv`` and ``pareto.png``.
``suspopt road [--class C] [--length-m 1000] [--dx-m 0.05] [--seed N] [--tracks 1|2] [...]``
    Generates an ISO 8608 road profile (class A-H; length >= 20 m; spacing in (0, 0.25]
    m, the IRI's limit; two tracks with the isotropic coherence, ``--track-m`` apart
    (default 1.5 m), generated by the inverse FFT, so ``--method ifft|cosines`` is for
    one track and ``--track-m`` for two), prints each track's RMS, fitted Gd(n0) and
    class, and IRI, and writes ``x`` and the elevations [m] to CSV (``--out FILE.csv``,
    default ``out/road.csv``).
``suspopt road --from FILE [--dx-m M] [--units m|mm] [--track-m M] [...]``
    Rates a measured road instead: a CSV (a distance column, then one or two track
    columns, in ``--units``) or an OpenCRG ASCII file (the reference line, or two tracks
    ``--track-m`` apart; ``--nan edge`` fills missing border values), resampled to
    ``--dx-m`` (default the file's spacing), ``--detrend none|mean|linear``; prints each
    track's class and IRI and writes its PSD, ``n`` [cycle/m] and ``G[<track>]`` [m³],
    to CSV (``--out``, default ``out/road_psd.csv``).
``suspopt mpc [CONFIG.toml] [--vehicle FILE.toml] [--out DIR]``
    Runs semi-active controllers (passive, skyhook, groundhook, hybrid, ADD, clipped LQR,
    MPC) in closed loop on an ISO 8608 road (mpc file below) on any vehicle with at least
    one semi-active damper (two tracks the vehicle's track apart where its wheels run on
    two), prints the comparison table and writes it to ``DIR/comparison.csv`` (default
    ``out/mpc``). ``--vehicle`` names a vehicle file (``examples/full_car_semi_active.toml``)
    instead of the mpc file's ``[vehicle]`` table.
``suspopt export fmu FILE.toml --out FILE.fmu [--dt-s 1e-3] [--substeps 1]``
    Writes the vehicle as an FMI 2.0 FMU for co-simulation and model exchange
    (:func:`suspopt.export.fmu`): inputs the damper commands and road inputs, outputs
    every named output, every parameter tunable with its unit and range; in
    co-simulation the step ``--dt-s`` [s] (> 0) fixed, RK4 with ``--substeps`` (an
    integer in [1, 1000]) steps per step, as ``suspopt simulate`` takes them. Needs a C
    compiler; the FMU's ``sources/`` rebuild it elsewhere. With ``--controller NAME``,
    FILE.toml is an mpc file and the FMU is its vehicle with that controller in the loop
    (co-simulation only, stepping at the controller's sample time; the damper commands
    are outputs).
``suspopt export controller FILE.toml --out DIR [--controller NAME] [--prefix P]``
    Writes one controller of an mpc file (``--controller``, default the file's only one)
    for its vehicle as a self-contained C99 package (:func:`suspopt.export.controller`):
    the law, each damper's command map and the projection onto its admissible set; a
    header, the sources, a Makefile, CMake and a README with the signals, units, sample
    time and failure behaviour. Needs a C compiler (the package is compiled once with
    ``-std=c99 -Wall -Wextra -Werror`` before the folder is written, whole).

Global options
--------------
``--debug``, ``--quiet`` and ``--max-memory-gb GIB`` may be given before or after the
subcommand (``suspopt --quiet mpc`` or ``suspopt mpc --quiet``).

``--debug``
    Show the Python traceback of an unexpected error, a solver failure or Ctrl-C.
``--quiet``
    No progress bars. Without it, work that takes more than a second (closed-loop runs,
    multi-start design, Pareto fronts, identification, long simulations and roads, large
    CSV files) shows a bar on stderr, but only when stderr is a terminal.
``--max-memory-gb GIB``
    The memory budget [GiB], > 0 (:func:`suspopt.set_memory_limit`; default
    ``SUSPOPT_MAX_MEMORY_GB`` or half the machine's memory). Requests whose size the
    command can estimate up front (simulation samples, road length / spacing, the mpc
    run's duration and horizon, design starts x Pareto points) above it are refused
    with exit status 2, naming the key or flag and the estimate.

Exit status and messages
------------------------
``0``
    Success.
``1``
    A solver failed, an output could not be written once the checks had passed (a full
    disk), or an unexpected error: one line on stderr (for an unexpected error its type
    and message, and a hint to rerun with ``--debug``).
``2``
    Bad input, found before any work starts: one line on stderr,
    ``suspopt <cmd>: error: <file>: [table] key = <given>: <rule with unit>`` for an
    input file (the key as written, in the table it was written in), ``suspopt <cmd>:
    error: --flag = <given>: <rule with unit>`` for a flag; also an input file that is
    missing, not UTF-8 text or not valid TOML, and an output that cannot be written.
``130``
    Interrupted (Ctrl-C): one line, no traceback, no file of the run written. (Ctrl-C
    in the first seconds, while Python is still importing suspopt and its numerical
    libraries, comes before the command line runs and shows Python's own traceback.)
``141``
    stdout was closed by its reader (``suspopt road | head -1``): the printing stops
    but the run goes on, writes its files and ends with 141 (128 + SIGPIPE, what a
    shell reports for a program killed by a closed pipe), without a traceback.

Outputs
-------
Before the work starts every output is checked: its folder can be created and written
to; a file output (``--out FILE.csv``, ``--json FILE``) does not name an existing folder
or an input of the run; a folder output (``--out DIR``) does not name an existing file.
Each file (CSV, JSON, PNG) is written under a temporary name in its own folder and
renamed into place (``os.replace``) once the whole run is done, so an error, a full disk
or Ctrl-C never leaves a truncated file, and a run that fails writes nothing (the
earlier files stay as they were). A folder output belongs to its command through fixed
file names (``demo``: bode.png, bode.csv, step.png, bump.png, summary.json; ``design``:
design.json, pareto.csv, pareto.png; ``mpc``: comparison.csv): a run removes those of
them it does not write itself (an earlier run's pareto.csv beside a design.json written
without [pareto]) and prints what it removed; it never touches any other file. JSON
holds no NaN: a non-finite number (a failed start's objective) is written as null.

Vehicle file (TOML)
-------------------
One schema for every model (``examples/<model>.toml``, each commented). Every key is
optional; a missing key keeps its default, the model's preset (:mod:`suspopt.models.presets`)::

    model = "quarter_car"   # "quarter_car" | "single_dof" | "half_car" | "full_car" |
                            # "half_truck" (default: the preset's model, else quarter_car)
    preset = "quarter_car"  # start from a parameter set; the file's keys override it:
                            # "single_dof", "quarter_car", "half_car_pitch",
                            # "half_car_roll", "midsize_car" (full car, rigid rear),
                            # "midsize_car_independent", "tractor_semitrailer"
    ms = 250.0              # sprung (body) mass of the corner [kg], > 0
    mu = 35.0               # unsprung (wheel) mass [kg], > 0
    ks = 16e3               # suspension spring stiffness [N/m], > 0
    kt = 160e3              # tyre vertical stiffness [N/m], > 0
    ct = 0.0                # tyre damping [N s/m], >= 0 (invariant points need 0)

The other models take their builders' arguments as keys (units and ranges of their
``ParamInfo``): ``single_dof``: m, k; ``half_car``: ``mode = "pitch" | "roll"``, m, J,
m1, m2, a, b, k1, k2, k01, k02, c01, c02; ``full_car``: ``rear = "rigid" |
"independent"``, m, m1, m2, J_alpha, J_beta, J_beta2 and E (rigid rear only), a, b,
d1, d2, k1, k2, k01, k02, c01, c02, k_arb1, k_arb2 (anti-roll bars [N m/rad]);
``half_truck``: mc, Jc, mt, Jt, mu1, mu2, mu3, kf, kr, kt, k5, ktf, ktr, ktt, l1, l2,
l4 (-l1 < l4 <= l2), l5, l6, ctf, ctr, ctt. A preset of another model or layout than
the file names is an error.

Dampers, most specific table first: ``[damper.FL]`` (a corner: FL, FR, RL, RR of the
full car; front, rear or left, right of the half car; front, rear, trailer of the
truck) over ``[damper.front]`` / ``[damper.rear]`` (an axle of the full car) over
``[damper]`` (every suspension damper). A table that names ``type`` describes the
damper on its own; one without ``type`` takes the type and keys of the table above it
and overrides the keys it writes; one naming another type starts afresh from that
law's defaults. A damper no table covers is linear with ``c = 1500`` (the truck: 1e4
front, 2e4 rear and trailer). The truck's fifth-wheel damper has its own table only,
``[damper.fifth_wheel]``, with a passive law (without it, ``c5 = 0``)::

    [damper]                # default: type = "linear", c = 1500.0
    type = "linear"         # required in a table the table above does not type
    c = 1500.0              # linear: damping coefficient [N s/m], >= 0 (default 1500)
    # coulomb:    F0 [N] >= 0 (required), v_eps [m/s] >= 0 (default 0.01),
    #             v_smooth [m/s] > 0 (default 1e-3)
    # asymmetric: c_bump [N s/m] >= 0, c_rebound [N s/m] >= 0 (both required),
    #             v_smooth [m/s] > 0 (default 1e-3)
    # maxwell:    c [N s/m] > 0, k [N/m] > 0 (series mount; both required)
    # bouc_wen:   gamma, nu [N^(1-n)/m] (finite), A [N/m] >= 0, n [-] >= 1 (all four
    #             required), c0 [N s/m] >= 0, k0 [N/m] >= 0, alpha [-] >= 0
    # semi_active: c_min [N s/m] >= 0, c_max [N s/m] > c_min (both required), tau [s]
    #             >= 0 (valve lag, default 0), command = "coefficient" | "force",
    #             v_eps [m/s] > 0 (default 1e-3)
    # semi_active_curves: curves = "file.csv" (required; relative to the vehicle
    #             file; header v, soft, hard: velocity [m/s] strictly increasing, the
    #             soft and hard resisting force [N]), tau [s] >= 0,
    #             command = "level" | "force", v_eps [m/s] > 0
    # mr:         Spencer et al.'s MR damper, every key optional: c0a, c0b, k0, c1a,
    #             c1b, k1, x0, alpha_a, alpha_b, gamma, beta, A, n, eta, v_max,
    #             accumulator (units and defaults: suspopt.models.mr.MRDamper)
    [damper.rear]           # e.g. the full car's rear axle
    c = 1300.0              # still linear (inherited), softer

    [tyre]                  # optional
    lift_off = false        # true: tyres that cannot pull
    envelopment = "none"    # "none" | "radial_spring" | "moving_average" (the road a
                            # point-contact tyre sees; suspopt.road.envelopment): each
                            # wheel of `simulate` (not --road step) and the demo's bump
                            # runs on its tyre's effective road; `mpc` refuses it
    radius_m = 0.3          # free radius [m], > 0 (required with envelopment)
    static_deflection_m = 0.015  # [m], > 0, < radius_m / 2 (default: load / stiffness)
    n_springs = 360         # springs of the radial-spring tyre, integer >= 8

See ``examples/`` and :mod:`suspopt.models.dampers`. Unknown keys, an unknown model,
preset or damper type and out-of-range values are rejected; a number is an integer or
a float (``true`` is not a number, ``"250"`` is not either). ``suspopt check --schema``
prints the JSON Schema of the format (editors read it: the example files start with
``#:schema``).

Design file (TOML)
------------------
``examples/design.toml`` (a quarter car), ``examples/design_full_car.toml`` (a full car
per axle); tables and keys (all optional except ``[design] over``)::

    [vehicle]            # a vehicle file's keys and tables (default: the quarter car);
                         #   its dampers linear laws ("linear", "maxwell"), no lift-off
    [road]
    class = "C"          # ISO 8608 class, "A" ... "H"
    speed_mps = 20.0     # forward speed [m/s], > 0
    level = "mean"       # which Gd(n0) of the class: "mean" | "lower" | "upper"
    [design]
    minimize = "body_acc_w"   # a quantity, or a table of quantity = weight (>= 0, not
                              # all 0): minimize = {body_acc_w = 1.0, susp_defl = 100.0}
    n_starts = 4         # starting points, integer >= 1
    seed = 0             # seed of the Latin hypercube of starts, integer in [0, 2**32 - 1]
    method = "auto"      # "auto" | "covariance" | "psd"
    stop_after_same = 2  # stop the starts once this many reached the best design so far,
                         #   integer >= 0 (0: solve every start; DesignConfig)
    [design.over]        # required: parameter = [lower, upper], numbers, lower < upper,
    cs = [300.0, 6000.0] #   both admissible for the parameter (ms, mu, ks, kt > 0 ...);
                         #   any parameter of the vehicle (`suspopt check` lists them)
    [design.subject_to]  # quantity = limit (an upper limit > 0, in its unit), or
    susp_defl = 0.012    #   ["<=", limit] / [">=", limit]; a corner's quantity without
                         #   its corner holds at every corner, one of an axle
                         #   ("susp_defl[front]" on a full car) at each of its corners
    [pareto]             # optional: a Pareto front too
    objectives = ["body_acc_w", "tyre_force/static"]   # two different quantities
    n_points = 11        # points on the front, integer >= 2

Quantities (:mod:`suspopt.design.problem`): an output's RMS (``body_acc``,
``susp_defl``, ``tyre_force``...), ``body_acc_w`` (ISO 2631 Wk-weighted),
``tyre_force/static`` (dynamic load coefficient), ``road_damage``,
``static_deflection``, ``ride_frequency_hz``.

MPC file (TOML)
---------------
Every table and key is optional (:func:`mpc_spec`)::

    [vehicle]            # a vehicle file's keys and tables (default: the quarter car),
                         #   e.g. preset = "midsize_car" with [vehicle.damper] tables;
    ms = 250.0           # [kg] > 0;  mu = 35.0 [kg] > 0;  ks = 16e3 [N/m] > 0
    kt = 160e3           # [N/m] > 0;  ct = 0.0 [N s/m] >= 0
                         # without a [vehicle.damper] table, every corner's damper is
                         #   semi-active (SemiActive) with:
    c_min = 300.0        # soft damping [N s/m], >= 0
    c_max = 4000.0       # hard damping [N s/m], > c_min
    tau = 0.0            # valve lag [s], >= 0
    [road]
    class = "C"          # ISO 8608 class "A" ... "H"
    speed_mps = 20.0     # [m/s], > 0
    duration_s = 10.0    # length of each run [s], > 0, a whole number of every used
                         #   controller's sample time (1 ms; [mpc] and [nmpc] dt)
    seed = 1             # seed of the road, integer in [0, 2**32 - 1]
    [controllers]
    use = ["passive", "skyhook", "mpc"]   # a non-empty list of different names from
                         #   passive, skyhook, skyhook_on_off, groundhook, hybrid, add,
                         #   pdd (power-driven damper), lqr, mpc, nmpc
    passive_c = 1500.0   # [N s/m], in [c_min, c_max] of every coefficient-band damper
    c_sky = 4000.0       # [N s/m], >= 0
    c_ground = 2000.0    # [N s/m], >= 0
    alpha = 0.7          # hybrid's share of skyhook [-], in [0, 1]
    [mpc]                # the linear MPC (suspopt.mpc.MPCConfig)
    dt = 0.005           # sample time [s], > 0, a whole multiple of 1 ms
    horizon = 20         # prediction steps, integer >= 1 (its QP must fit the budget)
    travel_max = 0.05    # soft travel limit [m], > 0
    preview = true       # road ahead known over the horizon
    backend = "daqp"     # "daqp" (exact) | "osqp" | "cvxpy"
    formulation = "auto" # the QP's form: "auto" | "condensed" (the states eliminated) |
                         #   "sparse" (the states kept, solved by OSQP; MPCConfig)
    [nmpc]               # the nonlinear MPC (suspopt.mpc.NMPCConfig): dt, horizon,
    method = "rti"       #   travel_max, preview as [mpc], and "rti" | "ipopt"
    qp_solver = "auto"   # "auto" (daqp with RK4) | "daqp" | "osqp" | "qpoases" | "qrqp"

The vehicle needs at least one semi-active damper (``semi_active``,
``semi_active_curves`` or ``mr``). Its fastest mode (every damper at the top of its
command range, with the valve lags) must be resolvable by the closed loop's RK4 step of
1 ms with at most 1000 substeps (|λ| <= 1e6 1/s).

Where the code is
-----------------
One module per sub-command (:mod:`.demo`, :mod:`.check`, :mod:`.linearize`, :mod:`.simulate`,
:mod:`.identify`, :mod:`.design`, :mod:`.road`, :mod:`.mpc`, :mod:`.export`), each with
``add(sub)``
(its parser, flags and help) and ``run(args) -> int``. Input files are read and checked
by the config layer, :mod:`suspopt.cli.config` (one module per file kind, declarative
key tables, units and ranges from the models' ``ParamInfo``); flags by
:mod:`suspopt.cli.flags`; outputs and stdout by :mod:`suspopt.cli.io`. This module only
parses the command line, applies the global options and turns errors into exit
statuses and one-line messages.

Adding a subcommand
-------------------
Write ``suspopt/cli/<name>.py`` with ``add(sub)``, which registers the parser through
:func:`~suspopt.cli.flags.subparser` and calls ``set_defaults(run=run)``, and
``run(args) -> int``; append the module to ``_SUBCOMMANDS``. Describe the flags and
file keys by :class:`~suspopt.cli.config.schema.Key` tables (a file kind goes in
:mod:`suspopt.cli.config`), check everything before the work, raise :class:`CLIError`
for bad user input, and write files through :class:`~suspopt.cli.io.Outputs`.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence

from .. import __version__
from .._resources import memory_limit, memory_limit_kept, set_memory_limit
from ..errors import SuspoptError
from . import check, demo, design, export, identify, linearize, mpc, road, simulate
from .config import (
    DEFAULT_VEHICLE,
    DESIGN_KEYS,
    MPC_KEYS,
    VEHICLE_KEYS,
    CLIError,
    VehicleSpec,
    design_spec,
    load_vehicle,
    mpc_spec,
    vehicle_spec,
)
from .config.schema import flag_value
from .flags import GLOBAL_EPILOG, MEMORY_FLAG, Parser, add_global_options
from .io import WriteError, close_stdout, flush_stdout, reset_stdout_state, stdout_closed

__all__ = [
    "CLIError",
    "DEFAULT_VEHICLE",
    "DESIGN_KEYS",
    "MPC_KEYS",
    "VEHICLE_KEYS",
    "VehicleSpec",
    "design_spec",
    "load_vehicle",
    "main",
    "mpc_spec",
    "parser",
    "vehicle_spec",
]

CLIError.__module__ = __name__  # documented here: the public name is suspopt.cli.CLIError

#: The sub-commands, in the order ``suspopt --help`` lists them.
_SUBCOMMANDS = (demo, check, linearize, simulate, identify, design, road, mpc, export)


def parser() -> Parser:
    """The ``suspopt`` argument parser: the global options and every sub-command.

    Built fresh on each call from the sub-command modules, so the documentation's command
    reference is generated from the same parser the command line runs.

    Returns
    -------
    Parser
        The top-level parser (:class:`~suspopt.cli.flags.Parser`), its sub-commands
        registered in the order ``suspopt --help`` lists them.

    Examples
    --------
    >>> args = parser().parse_args(["road", "--class", "C"])
    >>> args.command, args.__dict__["class"]
    ('road', 'C')
    """
    top = Parser(
        prog="suspopt",
        description="Vehicle-suspension modelling and analysis on one symbolic CasADi model.",
        epilog=GLOBAL_EPILOG,
    )
    top.add_argument("--version", action="version", version=f"suspopt {__version__}")
    add_global_options(top, suppress=False)
    sub = top.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in _SUBCOMMANDS:
        command.add(sub)
    return top


def _err(text: str) -> None:
    try:
        print(" ".join(str(text).split()), file=sys.stderr, flush=True)
    except (BrokenPipeError, ValueError, OSError):  # pragma: no cover - stderr gone too
        pass


def _apply_globals(args: argparse.Namespace) -> None:
    try:
        memory_limit()
    except ValueError as exc:  # a bad SUSPOPT_MAX_MEMORY_GB
        raise CLIError(str(exc).rstrip(".")) from None
    if args.max_memory_gb is not None:
        set_memory_limit(flag_value("--max-memory-gb", args.max_memory_gb, MEMORY_FLAG))


class _OneLineWarnings:
    """Library warnings as ``suspopt <cmd>: warning: <message>`` lines on stderr."""

    def __init__(self, prog: str):
        self.prog = prog
        self._ctx = warnings.catch_warnings()

    def __enter__(self):
        self._ctx.__enter__()
        prog = self.prog

        def show_one(message, category, filename, lineno, file=None, line=None):
            _err(f"{prog}: warning: {message}")

        warnings.showwarning = show_one
        return self

    def __exit__(self, *exc):
        return self._ctx.__exit__(*exc)


def _interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` stems from a Ctrl-C: a KeyboardInterrupt in its cause or context.

    A SIGINT that arrives while C code runs a Python callback (a hash, a comparison) can
    surface as a ``SystemError`` ("returned a result with an exception set") chained to
    the KeyboardInterrupt.
    """
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments without the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status (module docstring): 0 success, 1 a solver failed, an output could
        not be written or an unexpected error, 2 bad input, 130 Ctrl-C, 141 stdout
        closed by its reader.

    Examples
    --------
    >>> main(["--version"])  # doctest: +ELLIPSIS
    suspopt ...
    0
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    reset_stdout_state()
    with memory_limit_kept():  # --max-memory-gb holds for this run only
        return _run(argv)


def _run(argv: list[str]) -> int:
    debug = "--debug" in argv
    prog = "suspopt"
    try:
        try:
            top = parser()
            args, extra = top.parse_known_args(argv)
            if extra:  # reported by the subcommand's parser: "suspopt road: error: ..."
                getattr(args, "parser", top).error(f"unrecognized arguments: {' '.join(extra)}")
        except SystemExit as exc:  # --help, --version, or a usage error already printed
            flush_stdout()
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
            return 141 if stdout_closed() else code
        prog = f"suspopt {args.command}"
        debug = bool(args.debug)
        with _OneLineWarnings(prog):
            _apply_globals(args)
            code = int(args.run(args))
        flush_stdout()
        return 141 if stdout_closed() else code
    except CLIError as exc:
        _err(f"{prog}: error: {exc}")
        return 2
    except (SuspoptError, WriteError) as exc:
        if debug:
            raise
        _err(f"{prog}: error: {exc}")
        return 1
    except KeyboardInterrupt:
        if debug:
            raise
        _err(f"{prog}: interrupted (Ctrl-C); no file of this run was written.")
        return 130
    except BrokenPipeError:  # stdout closed outside say(): nothing more to print
        close_stdout()
        return 141
    except MemoryError:
        if debug:
            raise
        _err(
            f"{prog}: error: out of memory; ask for less, or set --max-memory-gb below the "
            "free memory so that such requests are refused up front."
        )
        return 1
    except Exception as exc:
        if debug:
            raise
        if _interrupted(exc):  # a Ctrl-C that a C extension turned into another error
            _err(f"{prog}: interrupted (Ctrl-C); no file of this run was written.")
            return 130
        _err(
            f"{prog}: error: unexpected {type(exc).__name__}: {exc} (a bug: rerun with "
            "--debug for the traceback and please report it)"
        )
        return 1

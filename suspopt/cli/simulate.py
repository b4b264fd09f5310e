"""``suspopt simulate``: any vehicle on a road, every signal written to CSV in pieces.

The road (a step, a bump, a pothole, an ISO 8608 road or a measured road file, under
each wheel at its delay) comes from :mod:`suspopt.cli.roads`; the figure of ``--plot``
from :func:`suspopt.plotting.plot_response`. Also owns the responses the demo draws
(:func:`step_response`, :func:`road_response`) and the grid rule both use
(:func:`n_intervals`).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterator, Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..errors import SuspoptError
from ..models import Model
from ..simulate import simulate
from .config.schema import CLIError, Key, positive, within_memory
from .config.vehicle import VehicleSpec, read_vehicle_file
from .flags import FILE_EPILOG, add_flags, flag_values, subparser
from .io import Outputs, check_disk, progress
from .roads import ROAD_INPUT_FLAGS, ROAD_METAVARS, RoadChoice, WheelRoad, road_choice, wheel_suffix

__all__ = [
    "DEFAULT_SPEED_MPS",
    "SIMULATE_FLAGS",
    "SIM_CHUNK",
    "add",
    "n_intervals",
    "plot_rows",
    "road_chunks",
    "road_response",
    "rest_state",
    "run",
    "step_chunks",
    "step_response",
]


def n_intervals(duration_s: float, dt_s: float) -> int:
    """The whole sample intervals in ``duration_s`` (a run of ``dt_s`` steps).

    A relative tolerance of 1e-12 keeps a ratio that rounding puts just below a whole
    number (5 / 1e-3) at that number.

    Parameters
    ----------
    duration_s : float
        The simulated time [s], > 0.
    dt_s : float
        The sample interval [s], > 0.

    Returns
    -------
    int
        ``floor(duration_s / dt_s)`` (0 when ``dt_s > duration_s``), capped at 2**62
        (such a run is refused by the size checks).
    """
    q = duration_s / dt_s * (1 + 1e-12)
    return int(math.floor(q)) if q < 2.0**62 else 2**62  # beyond: refused by the size checks


#: Samples per piece of a long simulation (each piece starts from the last state).
SIM_CHUNK = 100_000
#: The speed at which the demo's vehicles meet its step and bump [m/s].
DEFAULT_SPEED_MPS = 20.0


def rest_state(model: Model, first: Mapping[str, np.ndarray]) -> np.ndarray:
    """The state at rest on the road's first level under each wheel (its rates zero).

    A measured or random road does not start at 0; starting at rest on it spares the
    run the jolt of a vehicle dropped onto the road at t = 0. On a road that starts
    level (a step, a bump, a pothole) this is the origin.

    Parameters
    ----------
    model : Model
        The vehicle.
    first : mapping of str to numpy.ndarray
        The road signals (:meth:`WheelRoad.signals`) at t = 0, their first element
        used; the velocities (``zr_dot...``) are taken as 0.

    Returns
    -------
    numpy.ndarray
        :meth:`Model.equilibrium <suspopt.models.Model.equilibrium>` for those road
        levels; the origin where it finds no rest state (a non-smooth law at rest).
    """
    w = {
        k: float(v[0])
        for k, v in first.items()
        if k in model.disturbance_names and not k.startswith("zr_dot")
    }
    try:
        return model.equilibrium(w=w)
    except SuspoptError:
        return np.zeros(model.nx)


def road_chunks(
    model: Model,
    road: WheelRoad,
    n: int,
    dt_s: float,
    bar=None,
    chunk: int | None = None,
) -> Iterator[dict[str, np.ndarray]]:
    """The response to ``road`` on t = 0, dt, ..., n dt, in pieces of ``chunk`` intervals.

    Fixed-step integration (``exact``, ``rk4``) treats each interval on its own, and the
    road of a piece is the whole run's road there (:meth:`WheelRoad.signals`), so the
    pieces, each started from the state the previous one ended in, give the one-piece
    result (to rounding).

    Parameters
    ----------
    model : Model
        The vehicle.
    road : WheelRoad
        The road under each of its wheels (:meth:`RoadChoice.under`).
    n : int
        Sample intervals of the run (:func:`n_intervals`); the grid has ``n + 1``
        samples.
    dt_s : float
        The sample interval [s], > 0 (also the RK4 step of a nonlinear vehicle).
    bar : tqdm.tqdm, optional
        A progress bar advanced by the samples of each piece; None: no bar.
    chunk : int, optional
        Sample intervals per piece, >= 1; None: :data:`SIM_CHUNK`.

    Yields
    ------
    dict of str to numpy.ndarray
        ``t`` and every signal of the trajectory (outputs, states, inputs and road
        inputs, SI units) for one piece; the first piece starts at t = 0, each later one
        at the sample after the previous end.

    Raises
    ------
    SuspoptError
        The integration failed or a signal became non-finite (``--dt-s`` too long for
        the damper law); the message names ``--dt-s``.
    """
    chunk = SIM_CHUNK if chunk is None else chunk
    x0 = rest_state(model, road.signals(0, 0, dt_s, n))
    i0 = 0
    while i0 < n:
        i1 = min(n, i0 + chunk)
        t = np.arange(i0, i1 + 1) * dt_s
        sig = road.signals(i0, i1, dt_s, n)
        w = {k: v for k, v in sig.items() if k in model.disturbance_names}
        try:
            traj = simulate(model, t, w=w, x0=x0)
        except ValueError as exc:  # pragma: no cover - the flags are checked first
            raise CLIError(str(exc)) from None
        except SuspoptError as exc:  # the RK4 step (--dt-s) too long for the damper law
            raise SuspoptError(
                f"{exc} (from the command line: the RK4 step is --dt-s = {dt_s:g} s; give "
                "a shorter one)"
            ) from None
        cols = traj.to_dict()
        if i0 > 0:
            cols = {k: v[1:] for k, v in cols.items()}
        bad = [k for k, v in cols.items() if not np.all(np.isfinite(v))]
        if bad:
            raise SuspoptError(
                f"simulate: {bad[0]} became non-finite (t <= {t[-1]:g} s); the road or the "
                "vehicle is beyond what the integrator resolves."
            )
        yield cols
        if bar is not None:
            bar.update(i1 - i0 + (1 if i0 == 0 else 0))
        x0 = traj.x[:, -1]
        i0 = i1


def step_chunks(
    spec: VehicleSpec,
    n: int,
    dt_s: float,
    height_m: float,
    at_s: float,
    bar=None,
    chunk: int | None = None,
    speed_mps: float = DEFAULT_SPEED_MPS,
) -> Iterator[dict[str, np.ndarray]]:
    """The step response on t = 0, dt, ..., n dt, in pieces of ``chunk`` intervals.

    :func:`road_chunks` of a road step that the first wheel meets at ``at_s`` and each
    other wheel ``offset / speed_mps`` later.

    Parameters
    ----------
    spec : VehicleSpec
        The vehicle.
    n : int
        Sample intervals of the run (:func:`n_intervals`); the grid has ``n + 1``
        samples.
    dt_s : float
        The sample interval [s], > 0 (also the RK4 step of a nonlinear vehicle).
    height_m : float
        The height of the road step [m] (``--step-mm`` / 1000).
    at_s : float
        The time of the step under the first wheel [s]: its road is ``height_m`` at
        the samples after it, 0 before and at it.
    bar : tqdm.tqdm, optional
        A progress bar advanced by the samples of each piece; None: no bar.
    chunk : int, optional
        Sample intervals per piece, >= 1; None: :data:`SIM_CHUNK`.
    speed_mps : float, default 20
        Forward speed [m/s], > 0, that delays the step under the wheels behind the
        first.

    Yields
    ------
    dict of str to numpy.ndarray
        As :func:`road_chunks`.

    Raises
    ------
    CLIError
        The vehicle declares no wheel layout.
    SuspoptError
        As :func:`road_chunks`.
    """
    road = RoadChoice("step", speed_mps, height_m=height_m, at_s=at_s).under(spec.model, 1.0, 1.0)
    yield from road_chunks(spec.model, road, n, dt_s, bar, chunk)


def road_response(model: Model, road: WheelRoad, t: np.ndarray):
    """The response of ``model`` to ``road`` on the uniform grid ``t = 0, dt, ..., n dt``.

    Parameters
    ----------
    model : Model
        The vehicle.
    road : WheelRoad
        The road under each of its wheels.
    t : numpy.ndarray
        The time grid [s], ``k dt`` for k = 0 ... n, n >= 1.

    Returns
    -------
    Trajectory
        :func:`suspopt.simulate.simulate` of the vehicle (default method).

    Raises
    ------
    CLIError
        The grid is refused by :func:`~suspopt.simulate.simulate`.
    """
    n = t.size - 1
    dt = float(t[1] - t[0])
    sig = road.signals(0, n, dt, n)
    x0 = rest_state(model, {k: v[:1] for k, v in sig.items()})
    try:
        w = {k: v for k, v in sig.items() if k in model.disturbance_names}
        return simulate(model, t, w=w, x0=x0)
    except ValueError as exc:  # pragma: no cover - defaults only
        raise CLIError(str(exc)) from None


def step_response(
    spec: VehicleSpec,
    t: np.ndarray,
    height_m: float,
    at_s: float,
    speed_mps: float = DEFAULT_SPEED_MPS,
):
    """The response to a road step of ``height_m`` [m] at ``at_s`` [s] on the grid ``t``.

    Parameters
    ----------
    spec : VehicleSpec
        The vehicle.
    t : numpy.ndarray
        The time grid [s], uniform from 0, shape (n_t,), n_t >= 2.
    height_m : float
        The height of the road step [m].
    at_s : float
        The time of the step under the first wheel [s]: its road is ``height_m`` at the
        samples after it, 0 before and at it.
    speed_mps : float, default 20
        Forward speed [m/s], > 0: each other wheel meets the step ``offset / speed_mps``
        later.

    Returns
    -------
    Trajectory
        :func:`suspopt.simulate.simulate` of the vehicle (default method).

    Raises
    ------
    CLIError
        The grid is refused by :func:`~suspopt.simulate.simulate`, or the vehicle
        declares no wheel layout.
    """
    road = RoadChoice("step", speed_mps, height_m=height_m, at_s=at_s).under(spec.model, 1.0, 1.0)
    return road_response(spec.model, road, t)


#: The flags of ``suspopt simulate``: the road (:data:`~suspopt.cli.roads.ROAD_INPUT_FLAGS`)
#: and the time grid.
SIMULATE_FLAGS: Mapping[str, Key] = MappingProxyType(
    {
        "--road": ROAD_INPUT_FLAGS["--road"],
        "--speed-mps": ROAD_INPUT_FLAGS["--speed-mps"],
        "--duration-s": Key(positive("s"), 5.0, "simulated time"),
        "--dt-s": Key(positive("s"), 1e-3, "sample interval, shorter than --duration-s"),
        **{k: v for k, v in ROAD_INPUT_FLAGS.items() if k not in ("--road", "--speed-mps")},
    }
)
#: The value names of the flags in --help.
_METAVARS = {**ROAD_METAVARS, "--duration-s": "S", "--dt-s": "S"}

_EPILOG = (
    "Roads: --road step (--step-mm at --step-at-s, the default), bump (--bump-mm, "
    "--bump-length-m, --bump-at-s), pothole (--pothole-mm, --pothole-length-m, "
    "--pothole-at-s, --pothole-shape), iso (--class, --seed, --dx-m, --coherence; two "
    "tracks, the vehicle's track apart, where its wheels run on two) or a road file "
    "(CSV: x and z, or z_left and z_right, in m or, with --units mm, in mm; OpenCRG; "
    "a one-track file drives both "
    "tracks, a one-track vehicle runs on the left track of a two-track file). The "
    "vehicle drives at --speed-mps; a wheel an offset behind the first meets the road "
    "offset / speed later. The CSV holds t [s], every output, state and road input "
    "(zr[<wheel>] [m], zr_dot[<wheel>] [m/s]) in SI units; --plot draws the road "
    "inputs, body accelerations, suspension travel and tyre forces. " + FILE_EPILOG
)


def add(sub) -> None:
    """Register ``suspopt simulate``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's sub-commands (``parser.add_subparsers()``); the new parser
        (``--vehicle``, the flags of :data:`SIMULATE_FLAGS`, ``--out``, ``--plot`` and
        the global options) gets ``run`` as its default, so ``args.run(args)`` runs it.
    """
    p = subparser(
        sub,
        "simulate",
        help="response to a road (step, bump, pothole, ISO, file), written to CSV",
        description="Simulate a vehicle on a road and write every signal to CSV (SI units).",
        epilog=_EPILOG,
    )
    p.add_argument("--vehicle", type=Path, required=True, metavar="FILE.toml", help="vehicle file")
    add_flags(p, SIMULATE_FLAGS, _METAVARS, {"--seed": "fresh entropy"})
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out/simulate.csv"),
        metavar="FILE.csv",
        help="CSV file to write (default: out/simulate.csv)",
    )
    p.add_argument(
        "--plot",
        type=Path,
        default=None,
        metavar="FILE.png",
        help="also draw the response into this PNG file",
    )
    p.set_defaults(run=run)


def plot_rows(model: Model, road: WheelRoad) -> list[list[str]]:
    """The signals ``--plot`` draws, one list per panel, read from the model's facts.

    The road inputs of the wheels; the body's linear, then angular accelerations (its
    outputs ending in ``_acc`` without a corner); the suspension travel of each corner
    (``susp_defl[<corner>]``); each corner's tyre force (its static-load key, the
    ``tyre_force`` output). Panels without a signal are left out.

    Parameters
    ----------
    model : Model
        The vehicle.
    road : WheelRoad
        Its road (for the names of the road inputs).

    Returns
    -------
    list of list of str
    """
    outs = model.output_names
    body = [n for n in outs if n.endswith("_acc") and "[" not in n and not n.startswith("wheel")]
    linear = [n for n in body if not _angular(model, n)]
    angular = [n for n in body if _angular(model, n)]
    corners = list(model.corner_table) if model.corner_table else list(model.dampers)[:1]
    travel = [f"susp_defl{wheel_suffix(c)}" for c in corners]
    tyres = [model.corner_table[c].static_load for c in model.corner_table or {}]
    rows = [list(road.names), linear, angular, [n for n in travel if n in outs]]
    rows.append([n for n in tyres if n in outs])
    return [r for r in rows if r]


def _angular(model: Model, name: str) -> bool:
    """Whether output ``name`` is an angular quantity (its unit has rad)."""
    from ..plotting import signal_unit  # only the subcommands that draw import plotting

    unit = signal_unit(name) or ""
    return "rad" in unit


def run(args: argparse.Namespace) -> int:
    """Simulate the vehicle on the road and write the CSV (and the figure); the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments: ``vehicle`` (Path of the vehicle file); the texts of the
        flags of :data:`SIMULATE_FLAGS` (``road``, ``speed_mps``, ``duration_s``,
        ``dt_s``, ``step_mm``, ...; None when not given); ``out`` (Path of the CSV file,
        default ``out/simulate.csv``); ``plot`` (Path of a PNG file, or None);
        ``quiet`` (bool, no progress bar).

    Returns
    -------
    int
        0: the trajectory written.

    Raises
    ------
    CLIError
        A bad flag value, a flag of another road kind, an event not before the end of
        the run, ``--dt-s`` not shorter than ``--duration-s``, a bad vehicle file or
        road file, a run above the memory budget or the free disk space, or an
        ``--out`` / ``--plot`` that cannot be written or names an input.
    SuspoptError
        The integration failed (``--dt-s`` too long for the damper law).
    WriteError
        The CSV or the figure could not be written once the checks had passed.
    """
    f = flag_values(args, SIMULATE_FLAGS)
    duration, dt = f["--duration-s"], f["--dt-s"]
    choice = road_choice(args, f, duration)
    if not dt < duration:
        raise CLIError(f"--dt-s = {dt:g}: must be shorter than --duration-s = {duration:g} [s].")
    n = n_intervals(duration, dt)
    checked = read_vehicle_file(args.vehicle)
    spec = checked.build()
    m = spec.model
    cause = f"--duration-s = {duration:g} s at --dt-s = {dt:g} s ({duration / dt + 1:.4g} samples)"
    n_cols = 1 + m.nx + m.ny + m.nu + m.nw
    within_memory(None, min(n + 1, SIM_CHUNK + 1) * n_cols * 8 * 6, cause)
    road = choice.under(m, duration, dt, tyre=spec.tyre)
    inputs = [args.vehicle, choice.path]
    rows = None
    if args.plot is not None:
        from .. import plotting  # matplotlib only for the subcommands that draw

        rows = plot_rows(m, road)
        n_plot = 1 + sum(len(r) for r in rows)
        within_memory(None, (n + 1) * n_plot * 8 * 2, f"--plot of {cause}")
    with Outputs() as out:
        path = out.file(args.out, "--out", inputs=inputs)
        figure = None if args.plot is None else out.file(args.plot, "--plot", inputs=inputs)
        if figure is not None and _same(figure, path):
            raise CLIError(f"--plot = {args.plot}: names the --out file; give another name.")
        check_disk(path.parent, (n + 1) * n_cols * 8.0, cause)
        kept: list[dict[str, np.ndarray]] = []
        wanted = ["t", *(name for row in rows or [] for name in row)]

        def pieces():
            if choice.kind == "step":  # the step response in pieces, as before
                h, at = choice.height_m, choice.at_s
                chunks = step_chunks(spec, n, dt, h, at, bar, speed_mps=choice.speed_mps)
            else:
                chunks = road_chunks(m, road, n, dt, bar)
            for cols in chunks:
                if rows is not None:
                    kept.append({k: cols[k] for k in wanted})
                yield cols

        with progress(args.quiet, "simulate", total=n + 1, unit="samples") as bar:
            out.csv(path, pieces())
        if figure is not None:
            data = {k: np.concatenate([p[k] for p in kept]) for k in wanted}
            title = f"{m.name}: {road.label}"
            fig = plotting.plot_response(data, rows, title=title)
            out.figure(figure, fig, dpi=120)
        out.commit()
    return 0


def _same(a: Path, b: Path) -> bool:
    """Whether two output paths name the same file."""
    return Path(a).resolve() == Path(b).resolve()

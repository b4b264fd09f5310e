"""``suspopt simulate``: the response to a road step, written to CSV in pieces.

Also owns the step response the demo draws (:func:`step_response`) and the grid rule
both use (:func:`n_intervals`).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterator, Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..errors import SuspoptError
from ..simulate import simulate
from .config.schema import CLIError, Key, Real, positive, within_memory
from .config.vehicle import VehicleSpec, read_vehicle_file
from .flags import FILE_EPILOG, add_flags, flag_values, subparser
from .io import Outputs, check_disk, progress

__all__ = [
    "SIMULATE_FLAGS",
    "SIM_CHUNK",
    "add",
    "n_intervals",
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


def step_chunks(
    spec: VehicleSpec,
    n: int,
    dt_s: float,
    height_m: float,
    at_s: float,
    bar=None,
    chunk: int | None = None,
) -> Iterator[dict[str, np.ndarray]]:
    """The step response on t = 0, dt, ..., n dt, in pieces of ``chunk`` intervals.

    Fixed-step integration (``exact``, ``rk4``) treats each interval on its own, so the
    pieces, each started from the state the previous one ended in, give the one-piece
    result (to rounding).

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
        The time of the step [s]: the road is ``height_m`` at the samples after it,
        0 before and at it.
    bar : tqdm.tqdm, optional
        A progress bar advanced by the samples of each piece; None: no bar.
    chunk : int, optional
        Sample intervals per piece, >= 1; None: :data:`SIM_CHUNK`.

    Yields
    ------
    dict of str to numpy.ndarray
        ``t`` and every signal of the trajectory (SI units) for one piece; the first
        piece starts at t = 0, each later one at the sample after the previous end.

    Raises
    ------
    SuspoptError
        The integration failed or a signal became non-finite (``--dt-s`` too long for
        the damper law); the message names ``--dt-s``.
    """
    chunk = SIM_CHUNK if chunk is None else chunk
    x0 = None
    i0 = 0
    while i0 < n:
        i1 = min(n, i0 + chunk)
        t = np.arange(i0, i1 + 1) * dt_s
        # the road velocity as numpy.gradient gives it on the whole grid: central
        # differences with the neighbours beyond the piece's ends, one-sided only at the
        # run's own ends, so a piece boundary changes nothing
        j0, j1 = max(i0 - 1, 0), min(i1 + 1, n)
        t_ext = np.arange(j0, j1 + 1) * dt_s
        zr_ext = height_m * (t_ext > at_s)
        zr_dot = np.gradient(zr_ext, t_ext)[i0 - j0 : i0 - j0 + t.size]
        w = {"zr": zr_ext[i0 - j0 : i0 - j0 + t.size]}
        if "zr_dot" in spec.model.disturbance_names:
            w["zr_dot"] = zr_dot
        try:
            traj = simulate(spec.model, t, w=w, x0=x0)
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
                f"simulate: {bad[0]} became non-finite (t <= {t[-1]:g} s); the step or the "
                "vehicle is beyond what the integrator resolves."
            )
        yield cols
        if bar is not None:
            bar.update(i1 - i0 + (1 if i0 == 0 else 0))
        x0 = traj.x[:, -1]
        i0 = i1


def step_response(spec: VehicleSpec, t: np.ndarray, height_m: float, at_s: float):
    """The response to a road step of ``height_m`` [m] at ``at_s`` [s] on the grid ``t``.

    Parameters
    ----------
    spec : VehicleSpec
        The vehicle.
    t : numpy.ndarray
        The time grid [s], strictly increasing, shape (n_t,).
    height_m : float
        The height of the road step [m].
    at_s : float
        The time of the step [s]: the road is ``height_m`` at the samples after it,
        0 before and at it.

    Returns
    -------
    Trajectory
        :func:`suspopt.simulate.simulate` of the vehicle (default method).

    Raises
    ------
    CLIError
        The grid is refused by :func:`~suspopt.simulate.simulate`.
    """
    try:
        return simulate(spec.model, t, w={"zr": height_m * (t > at_s)})
    except ValueError as exc:  # pragma: no cover - defaults only
        raise CLIError(str(exc)) from None


#: The flags of ``suspopt simulate``.
SIMULATE_FLAGS: Mapping[str, Key] = MappingProxyType(
    {
        "--step-mm": Key(Real(-1000.0, 1000.0, unit="mm"), 10.0, "road step height"),
        "--step-at-s": Key(Real(0.0, unit="s"), 1.0, "time of the step, before the end of the run"),
        "--duration-s": Key(positive("s"), 5.0, "simulated time"),
        "--dt-s": Key(positive("s"), 1e-3, "sample interval, shorter than --duration-s"),
    }
)
#: The value names of the flags in --help.
_METAVARS = {"--step-mm": "MM", "--step-at-s": "S", "--duration-s": "S", "--dt-s": "S"}


def add(sub) -> None:
    """Register ``suspopt simulate``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's sub-commands (``parser.add_subparsers()``); the new parser
        (``--vehicle``, the flags of :data:`SIMULATE_FLAGS`, ``--out`` and the global
        options) gets ``run`` as its default, so ``args.run(args)`` runs it.
    """
    p = subparser(
        sub,
        "simulate",
        help="response to a road step, written to CSV",
        description="Simulate a road step and write every signal to CSV (SI units).",
        epilog=FILE_EPILOG,
    )
    p.add_argument("--vehicle", type=Path, required=True, metavar="FILE.toml", help="vehicle file")
    add_flags(p, SIMULATE_FLAGS, _METAVARS)
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out/simulate.csv"),
        metavar="FILE.csv",
        help="CSV file to write (default: out/simulate.csv)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Simulate the step and write the CSV; the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments: ``vehicle`` (Path of the vehicle file); ``step_mm``,
        ``step_at_s``, ``duration_s`` and ``dt_s`` (the texts of the flags of
        :data:`SIMULATE_FLAGS`, None when not given); ``out`` (Path of the CSV file,
        default ``out/simulate.csv``); ``quiet`` (bool, no progress bar).

    Returns
    -------
    int
        0: the trajectory written.

    Raises
    ------
    CLIError
        A bad flag value, ``--step-at-s`` not before the end of the run, ``--dt-s`` not
        shorter than ``--duration-s``, a bad vehicle file, a run above the memory
        budget or the free disk space, or an ``--out`` that cannot be written or names
        the vehicle file.
    SuspoptError
        The integration failed (``--dt-s`` too long for the damper law).
    WriteError
        The CSV could not be written once the checks had passed.
    """
    f = flag_values(args, SIMULATE_FLAGS)
    duration, dt = f["--duration-s"], f["--dt-s"]
    if not f["--step-at-s"] < duration:
        raise CLIError(
            f"--step-at-s = {f['--step-at-s']:g}: must lie in [0, --duration-s) = "
            f"[0, {duration:g}) [s]."
        )
    if not dt < duration:
        raise CLIError(f"--dt-s = {dt:g}: must be shorter than --duration-s = {duration:g} [s].")
    n = n_intervals(duration, dt)
    checked = read_vehicle_file(args.vehicle)
    spec = checked.build()
    m = spec.model
    n_cols = 1 + m.nx + m.ny + m.nu + m.nw
    cause = f"--duration-s = {duration:g} s at --dt-s = {dt:g} s ({duration / dt + 1:.4g} samples)"
    within_memory(None, min(n + 1, SIM_CHUNK + 1) * n_cols * 8 * 6, cause)
    with Outputs() as out:
        path = out.file(args.out, "--out", inputs=[args.vehicle])
        check_disk(path.parent, (n + 1) * n_cols * 8.0, cause)
        with progress(args.quiet, "simulate", total=n + 1, unit="samples") as bar:
            out.csv(path, step_chunks(spec, n, dt, f["--step-mm"] * 1e-3, f["--step-at-s"], bar))
        out.commit()
    return 0

"""``suspopt road``: an ISO 8608 random road profile, rated and written to CSV."""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

from .config.schema import (
    ROAD_CLASS,
    SEED,
    Choice,
    CLIError,
    Integer,
    Key,
    Real,
    positive,
    within_memory,
)
from .flags import FILE_EPILOG, add_flags, flag_values, given, subparser
from .io import Outputs, check_disk, progress, say

__all__ = ["ROAD_FLAGS", "add", "road_bytes", "run"]


#: The flags of ``suspopt road``.
ROAD_FLAGS: Mapping[str, Key] = MappingProxyType(
    {
        "--class": Key(ROAD_CLASS, "C", "ISO 8608 class"),
        "--length-m": Key(
            Real(20.0, unit="m"), 1000.0, "length (the class fit and the IRI need 20 m)"
        ),
        "--dx-m": Key(
            Real(0.0, 0.25, lo_open=True, unit="m"), 0.05, "spacing (the IRI needs <= 0.25 m)"
        ),
        "--seed": Key(SEED, None, "seed of the random phases"),
        "--tracks": Key(
            Integer(1, 2), 1, "1 track, or 2 (left, right) with the isotropic coherence"
        ),
        "--track-m": Key(positive("m"), 1.5, "distance between the two tracks (--tracks 2)"),
        "--method": Key(Choice(("ifft", "cosines")), "ifft", "generation method (--tracks 1)"),
    }
)
#: The value names of the flags in --help.
_METAVARS = {
    "--class": "A-H",
    "--length-m": "M",
    "--dx-m": "M",
    "--seed": "N",
    "--tracks": "1|2",
    "--track-m": "M",
    "--method": "ifft|cosines",
}


def add(sub) -> None:
    """Register ``suspopt road``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's sub-commands (``parser.add_subparsers()``); the new parser
        (the flags of :data:`ROAD_FLAGS`, ``--out`` and the global options) gets ``run`` as
        its default, so ``args.run(args)`` runs it.
    """
    p = subparser(
        sub,
        "road",
        help="an ISO 8608 random road profile, written to CSV",
        description="Generate an ISO 8608 road (one or two tracks), check its class and IRI.",
        epilog=FILE_EPILOG,
    )
    add_flags(p, ROAD_FLAGS, _METAVARS, {"--seed": "fresh entropy"})
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out/road.csv"),
        metavar="FILE.csv",
        help="CSV with x [m] and one elevation column per track [m] (default out/road.csv)",
    )
    p.set_defaults(run=run)


def road_bytes(n: int, tracks: int, method: str) -> float:
    """Memory of generating, classifying and rating a road of n samples [bytes].

    A low estimate for :func:`~suspopt.cli.config.schema.within_memory`: 24 float64
    arrays per track and sample (phases, spectrum, profile, Welch, the IRI's states),
    and for the cosine method a block of 256 cosines at a time.

    Parameters
    ----------
    n : int
        Samples per track (``--length-m`` / ``--dx-m``).
    tracks : int
        1 or 2 (``--tracks``).
    method : str
        ``"ifft"`` or ``"cosines"`` (``--method``).

    Returns
    -------
    float
        The estimate [bytes].
    """
    per_sample = 8 * 24 * tracks  # phases, spectrum, profile, Welch, the IRI's states
    if method == "cosines":
        per_sample += 8 * 2 * 256  # 256 cosines at a time
    return float(n) * per_sample


def run(args: argparse.Namespace) -> int:
    """Generate, rate and write the road; the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments: ``class``, ``length_m``, ``dx_m``, ``seed``, ``tracks``,
        ``track_m`` and ``method`` (the texts of the flags of :data:`ROAD_FLAGS`, None
        when not given); ``out`` (Path of the CSV file, default ``out/road.csv``);
        ``quiet`` (bool, no progress bars).

    Returns
    -------
    int
        0: each track's RMS, fitted Gd(n0), class and IRI printed and the profile
        written.

    Raises
    ------
    CLIError
        A bad flag value, ``--method cosines`` with two tracks, ``--track-m`` with one,
        a road above the memory budget or the free disk space, or an ``--out`` that
        cannot be written.
    WriteError
        The CSV could not be written once the checks had passed.
    """
    from .. import road

    f = flag_values(args, ROAD_FLAGS)
    tracks, method = f["--tracks"], f["--method"]
    if tracks == 2 and given(args, "--method") and method != "ifft":
        raise CLIError(
            f'--method = {method}: must be "ifft" with --tracks 2 (two coherent tracks '
            "come from the inverse FFT)."
        )
    if tracks == 1 and given(args, "--track-m"):
        raise CLIError(
            f"--track-m = {args.track_m}: is the distance between two tracks; give it "
            "with --tracks 2."
        )
    length, dx = f["--length-m"], f["--dx-m"]
    n = int(round(length / dx))
    cause = f"--length-m = {length:g} m at --dx-m = {dx:g} m ({n:.4g} samples"
    cause += f", {tracks} tracks)" if tracks == 2 else ")"
    within_memory(None, road_bytes(n, tracks, method), cause)
    with Outputs() as out:
        path = out.file(args.out, "--out")
        check_disk(path.parent, n * (1 + tracks) * 8.0, cause)
        names = ["z"] if tracks == 1 else ["z_left", "z_right"]
        lines = []
        try:
            with progress(args.quiet, "road", total=1 + 3 * tracks, unit="steps") as bar:
                bar.set_postfix_str("generating")
                if tracks == 2:
                    prof = road.two_tracks(
                        f["--class"], length, dx, f["--track-m"], seed=f["--seed"]
                    )
                else:
                    prof = road.iso8608(f["--class"], length, dx, seed=f["--seed"], method=method)
                bar.update(1)
                for i, name in enumerate(names):
                    bar.set_postfix_str(f"classifying {name}")
                    lo = max(0.011, (1.0 + 1e-9) / prof.length_m)
                    cls = road.classify_iso8608(prof, track=i, band=(lo, 2.83))
                    bar.update(1)
                    bar.set_postfix_str(f"IRI of {name}")
                    rating = road.iri(prof, track=i)
                    bar.update(2)
                    lines.append(
                        f"{name}: RMS {1e3 * prof.track(i).std():.2f} mm, fitted Gd(n0) = "
                        f"{cls.Gd0:.3g} m³ (class {cls.road_class}), IRI {rating:.2f} m/km"
                    )
        except ValueError as exc:  # pragma: no cover - the flags are checked first
            raise CLIError(str(exc)) from None
        for line in lines:
            say(line)
        columns = {"x": prof.x, **{nm: prof.track(i) for i, nm in enumerate(names)}}
        with progress(args.quiet, f"writing {path.name}", total=prof.x.size, unit="rows") as bar:
            out.csv(path, [columns], bar=bar)
        out.commit()
    return 0

"""Flags of the command line: sub-command parsers, the global options, flag tables.

A sub-command declares its value flags as a table of :class:`~suspopt.cli.config.schema.Key`
(check, default, meaning); :func:`add_flags` registers them with their ``--help`` text
(meaning, rule with unit, default) and :func:`flag_values` checks what was given, with
the same one-line messages as the input files (``--flag = <given>: <rule>``).
:func:`subparser` registers a sub-command with the global options, which may so come
before or after it.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from typing import Any

from .config.schema import Key, flag_help, flag_value, positive

__all__ = [
    "FILE_EPILOG",
    "GLOBAL_EPILOG",
    "MEMORY_FLAG",
    "Parser",
    "add_flags",
    "add_global_options",
    "dest",
    "flag_values",
    "given",
    "subparser",
]

#: The epilog of a sub-command that writes one file.
FILE_EPILOG = (
    "The file is written under a temporary name beside it and renamed into place when "
    "the run is done: a failed or interrupted run leaves an existing file as it was."
)
#: ``--max-memory-gb``.
MEMORY_FLAG = Key(positive("GiB"), None, "memory budget")
#: The epilog of ``suspopt --help``.
GLOBAL_EPILOG = (
    "Global options --debug, --quiet, --max-memory-gb go before or after the subcommand. "
    "Every input is checked and every output's folder tried before the work starts; files "
    "are written whole (temporary name, renamed at the end) and a command removes only "
    "its own stale files from its output folder. Exit status: 0 done, 1 a solver failed "
    "/ an output could not be written / an unexpected error, 2 bad input (one line naming "
    "the key or flag), 130 Ctrl-C, 141 stdout closed by its reader."
)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``suspopt road: error: ... (see --help)``).

    The constructor is :class:`argparse.ArgumentParser`'s, unchanged; only
    :meth:`error` differs. The command line passes ``prog``, ``description`` and
    ``epilog`` (sub-command parsers get theirs through :func:`subparser`).

    Parameters
    ----------
    *args, **kwargs
        :class:`argparse.ArgumentParser`'s parameters, as that Python version has them
        (``prog``, ``usage``, ``description``, ``epilog``, ``formatter_class``, ...).
    """

    def error(self, message: str):
        """Print the usage error on one line and exit with status 2.

        Parameters
        ----------
        message : str
            argparse's message (``unrecognized arguments: --x``). A missing value
            (``expected one argument``) gets a hint: a value that starts with ``-``
            goes as ``--flag=-1e3``.

        Raises
        ------
        SystemExit
            Always, with code 2, after ``<prog>: error: <message> (see '<prog> --help')``
            on stderr.
        """
        if "expected one argument" in message:
            message += " (a value that starts with '-' goes as --flag=-1e3)"
        print(f"{self.prog}: error: {message} (see '{self.prog} --help')", file=sys.stderr)
        raise SystemExit(2)


def dest(flag: str) -> str:
    """The attribute of ``flag`` in the parsed arguments (``--dt-s`` -> ``dt_s``).

    Parameters
    ----------
    flag : str
        A long flag (``"--dt-s"``): leading dashes dropped, inner ones as ``_``.

    Returns
    -------
    str
    """
    return flag.lstrip("-").replace("-", "_")


def given(args: argparse.Namespace, flag: str) -> bool:
    """Whether the user gave ``flag`` (a value flag of :func:`add_flags`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments.
    flag : str
        The flag (``"--track-m"``); :func:`add_flags` registers it with default None,
        so a value, even the default one, means it was given.

    Returns
    -------
    bool
    """
    return getattr(args, dest(flag)) is not None


def flag_values(args: argparse.Namespace, table: Mapping[str, Key]) -> dict[str, Any]:
    """The checked values of the flags of ``table`` (keys: flag names), defaults filled in.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments (the flags' texts, None when not given).
    table : mapping of str to Key
        The flags (``"--dt-s"``) with their check and default, as registered by
        :func:`add_flags`.

    Returns
    -------
    dict
        Flag name -> the checked value (:func:`~suspopt.cli.config.schema.flag_value`),
        or the key's default for a flag not given.

    Raises
    ------
    CLIError
        The first flag whose value breaks its rule (``--flag = <given>: <rule>``).
    """
    return {flag: flag_value(flag, getattr(args, dest(flag)), key) for flag, key in table.items()}


def add_flags(
    p: argparse.ArgumentParser,
    table: Mapping[str, Key],
    metavars: Mapping[str, str],
    defaults_text: Mapping[str, str] | None = None,
) -> None:
    """Register the value flags of ``table``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The sub-command's parser.
    table : mapping of str to Key
        The flags (``"--dt-s"``) with their check, default and meaning.
    metavars : mapping of str to str
        The value's name in ``--help`` (its unit, ``S``, or its choices, ``1|2``);
        ``VALUE`` for a flag not listed.
    defaults_text : mapping of str to str, optional
        A default said in words (``"fresh entropy"``) instead of the key's default.
    """
    defaults_text = defaults_text or {}
    for flag, key in table.items():
        p.add_argument(
            flag,
            dest=dest(flag),
            default=None,
            metavar=metavars.get(flag, "VALUE"),
            help=flag_help(key, defaults_text.get(flag)),
        )


def add_global_options(p: argparse.ArgumentParser, suppress: bool) -> None:
    """``--debug``, ``--quiet``, ``--max-memory-gb`` (``suppress``: on a sub-command).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The parser to add them to: the top-level one or a sub-command's.
    suppress : bool
        True on a sub-command: the options default to :data:`argparse.SUPPRESS`, so a
        sub-command that does not see them keeps what the top-level parser read (the
        options may come before or after the sub-command). False on the top-level
        parser: the defaults False, False and None.
    """
    d = argparse.SUPPRESS
    p.add_argument(
        "--debug",
        action="store_true",
        default=d if suppress else False,
        help="show the traceback of an unexpected error, a solver failure or Ctrl-C",
    )
    p.add_argument(
        "--quiet",
        action="store_true",
        default=d if suppress else False,
        help="no progress bars (shown on stderr only when it is a terminal)",
    )
    p.add_argument(
        "--max-memory-gb",
        dest="max_memory_gb",
        default=d if suppress else None,
        metavar="GIB",
        help=f"memory budget, {MEMORY_FLAG.check.rule} (default SUSPOPT_MAX_MEMORY_GB or "
        "half the machine's memory): larger requests are refused up front",
    )


def subparser(sub, name: str, **kw) -> argparse.ArgumentParser:
    """Register sub-command ``name`` (``kw``: help, description, epilog) with the globals.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's sub-commands (``parser.add_subparsers()``).
    name : str
        The sub-command (``"road"``).
    **kw
        Passed to ``sub.add_parser``: ``help`` (the line in ``suspopt --help``),
        ``description``, ``epilog``.

    Returns
    -------
    argparse.ArgumentParser
        The sub-command's parser (a :class:`Parser`, the class of the top-level one),
        with the global options and ``parser`` set to itself in the parsed arguments
        (for its one-line errors).
    """
    p = sub.add_parser(name, **kw)
    add_global_options(p, suppress=True)
    p.set_defaults(parser=p)
    return p

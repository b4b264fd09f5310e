"""Declarative checks of what the command line reads: input-file keys and flag values.

The bottom of the command line's config layer (:mod:`suspopt.cli.config`). Every key
of every input file (vehicle file, design file, mpc file) and every flag value is
described once by a :class:`Key`: its check (type and range, with the unit), its
default and its meaning. :func:`read_table` checks
a parsed TOML table against such a description and returns the values with the defaults
filled in; :func:`flag_value` does the same for one flag. Nothing here builds a model,
a solver or an array: the checks are a pure pass over the text the user wrote, so a
mistake is reported before any work starts.

Every message has the form ``<file>: [table] key = <given>: <rule with unit>`` (or
``--flag = <given>: <rule>``): the key as the user wrote it, in the table they wrote it,
the value as TOML shows it, and what is allowed.

A key that is a model parameter takes its unit and admissible range from the model's
:class:`~suspopt.models.ParamInfo` (:func:`param_check`), not from a copy here.
:func:`within_memory` refuses a request above the memory budget in the same one-line
form, naming the key or flag that sets its size.
"""

from __future__ import annotations

import abc
import datetime as _dt
import difflib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

from ... import _resources
from ...road import ISO8608_CLASSES

if TYPE_CHECKING:
    from ...models import ParamInfo

__all__ = [
    "Bool",
    "CLIError",
    "Choice",
    "Integer",
    "Key",
    "NameList",
    "REQUIRED",
    "ROAD_CLASS",
    "Real",
    "SEED",
    "Text",
    "check_key",
    "config_default",
    "default_note",
    "did_you_mean",
    "fail",
    "flag_help",
    "flag_value",
    "nonneg",
    "param_check",
    "positive",
    "read_table",
    "show",
    "show_key",
    "table_of",
    "unknown_keys",
    "within_memory",
]


class CLIError(Exception):
    """Bad user input at the command line (a flag value, an input file): exit code 2."""


class Bad(Exception):
    """A value broke its rule; ``str(exc)`` is the rule (``must be a number > 0 [kg]``)."""


# ------------------------------------------------------------------------ display
def show(value: object, limit: int = 60) -> str:
    """``value`` as TOML writes it (strings in double quotes, ``true``, ``[1, 2]``...).

    Parameters
    ----------
    value : object
        A value as parsed from TOML or given to a flag: bool, str, int, float (``nan``,
        ``inf`` as TOML writes them), mapping, list or tuple, date or time; anything
        else is shown by its ``repr``.
    limit : int, default 60
        Longest text returned [characters]; a longer one is cut to ``limit - 3``
        characters followed by ``...``.

    Returns
    -------
    str
        The value as it would appear in the user's TOML file, for a message.
    """
    text = _toml(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _toml(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        out = v.replace("\\", "\\\\").replace('"', '\\"')
        out = "".join(c if c.isprintable() else repr(c)[1:-1] for c in out)
        return f'"{out}"'
    if isinstance(v, int):
        return str(v) if abs(v) < 10**30 else f"{float(v):g}"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{show_key(k)} = {_toml(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, (_dt.datetime, _dt.date, _dt.time)):
        return v.isoformat()
    return repr(v)


def show_key(k: object) -> str:
    """A key as TOML writes it: bare (``ms``) or quoted (``"tyre_force/static"``).

    Parameters
    ----------
    k : object
        The key (converted with ``str``); bare when it is non-empty ASCII of letters,
        digits, ``_`` and ``-``, else in double quotes with escapes.

    Returns
    -------
    str
    """
    k = str(k)
    bare = k and all(c.isalnum() or c in "_-" for c in k) and k.isascii()
    return k if bare else _toml(k)


def _unit(unit: str) -> str:
    return f" [{unit}]" if unit else ""


def _num(x: float) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


# ------------------------------------------------------------------------- checks
class Check(abc.ABC):
    """A rule for one value: ``check(value)`` returns it normalised or raises ``Bad``."""

    rule: str = ""

    @abc.abstractmethod
    def __call__(self, value: object) -> object:
        """The value, normalised, or ``Bad``."""

    def parse(self, text: str) -> object:
        """The value of a flag's text (``"20"``), checked.

        The base rule checks the text itself (a name); number rules convert it first.

        Parameters
        ----------
        text : str
            The flag's value as given on the command line.

        Returns
        -------
        object
            The value, normalised.

        Raises
        ------
        Bad
            The text breaks the rule; ``str(exc)`` is the rule.
        """
        return self(text)

    def bad(self) -> Bad:
        """The ``Bad`` of a value that breaks the rule."""
        return Bad(f"must be {self.rule}")


@dataclass(frozen=True)
class Real(Check):
    """A finite number (an int or a float, not a bool) in a range, with its unit.

    Parameters
    ----------
    lo : float or None, default None
        Lower bound, in ``unit``; None: no lower bound.
    hi : float or None, default None
        Upper bound, in ``unit``; None: no upper bound.
    lo_open : bool, default False
        True when ``lo`` itself is excluded (``> lo``), False when allowed (``>= lo``).
    hi_open : bool, default False
        True when ``hi`` itself is excluded (``< hi``), False when allowed (``<= hi``).
    unit : str, default ""
        The unit the value is in (``"m/s"``), shown in the rule (``[m/s]``); ``""``
        for none.
    """

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""

    @property
    def rule(self) -> str:  # type: ignore[override]
        """The rule in words, with the unit."""
        return "a " + _range("number", self.lo, self.hi, self.lo_open, self.hi_open, self.unit)

    def __call__(self, value: object) -> float:
        """The value, normalised, or ``Bad``."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.bad()
        try:
            v = float(value)
        except OverflowError:  # an int beyond the float range
            raise self.bad() from None
        if not math.isfinite(v) or not _inside(v, self.lo, self.hi, self.lo_open, self.hi_open):
            raise self.bad()
        return v

    def parse(self, text: str) -> float:
        """The value of a flag's text, checked.

        Parameters
        ----------
        text : str
            The flag's value as given on the command line (``"1e-3"``), read with
            ``float``.

        Returns
        -------
        float
            The number, in :attr:`unit`.

        Raises
        ------
        Bad
            Not a number, not finite or outside the range.
        """
        try:
            v = float(text)
        except ValueError:
            raise self.bad() from None
        return self(v)


@dataclass(frozen=True)
class Integer(Check):
    """An integer (not a bool, not a float such as 4.0) in a range.

    Parameters
    ----------
    lo : int or None, default None
        Smallest value allowed (included); None: no lower bound.
    hi : int or None, default None
        Largest value allowed (included); None: no upper bound.
    unit : str, default ""
        The unit the value counts (``"steps"``), shown in the rule; ``""`` for none.
    """

    lo: int | None = None
    hi: int | None = None
    unit: str = ""

    @property
    def rule(self) -> str:  # type: ignore[override]
        """The rule in words, with the unit."""
        return "an " + _range("integer", self.lo, self.hi, False, False, self.unit)

    def __call__(self, value: object) -> int:
        """The value, normalised, or ``Bad``."""
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.bad()
        if not _inside(value, self.lo, self.hi, False, False):
            raise self.bad()
        return int(value)

    def parse(self, text: str) -> int:
        """The value of a flag's text, checked.

        Parameters
        ----------
        text : str
            The flag's value as given on the command line, a base-10 integer
            (surrounding blanks ignored; ``"4.0"`` and ``"1e3"`` are refused).

        Returns
        -------
        int

        Raises
        ------
        Bad
            Not an integer or outside the range.
        """
        try:
            v = int(text.strip(), 10)
        except ValueError:
            raise self.bad() from None
        return self(v)


def positive(unit: str) -> Real:
    """A number > 0 in ``unit``.

    Parameters
    ----------
    unit : str
        The unit of the value (``"s"``, ``"N s/m"``), shown in the rule; ``""`` for none.

    Returns
    -------
    Real
        ``Real(0.0, lo_open=True, unit=unit)``.
    """
    return Real(0.0, lo_open=True, unit=unit)


def nonneg(unit: str) -> Real:
    """A number >= 0 in ``unit``.

    Parameters
    ----------
    unit : str
        The unit of the value (``"m/s"``), shown in the rule; ``""`` for none.

    Returns
    -------
    Real
        ``Real(0.0, unit=unit)``.
    """
    return Real(0.0, unit=unit)


def param_check(info: ParamInfo) -> Real:
    """The check of a key that is a model parameter: the unit and range of its ``ParamInfo``.

    Parameters
    ----------
    info : ParamInfo
        The parameter's unit, meaning and admissible range
        (:class:`~suspopt.models.ParamInfo`, from the model's ``param_info``).

    Returns
    -------
    Real
        A finite number in ``info.unit``, above ``info.lower`` (excluded when
        ``info.strict``); no lower bound when ``info.lower`` is ``-inf``.
    """
    lo = None if info.lower == -math.inf else float(info.lower)
    return Real(lo, lo_open=info.strict and lo is not None, unit=info.unit)


#: Seeds of numpy's random generators as the command line takes them.
SEED = Integer(0, 2**32 - 1)


@dataclass(frozen=True)
class Choice(Check):
    """One name from a fixed set (``fold``: in either case, returned as listed).

    Parameters
    ----------
    names : tuple of str
        The names allowed, in the order the rule lists them.
    fold : bool, default False
        True: a name in any case is accepted (``"c"`` for ``"C"``) and returned as
        listed in ``names``; False: the case must match.
    """

    names: tuple[str, ...]
    fold: bool = False

    @property
    def rule(self) -> str:  # type: ignore[override]
        """The rule in words, with the unit."""
        if len(self.names) == 1:
            return f'"{self.names[0]}"'
        return "one of " + ", ".join(f'"{n}"' for n in self.names)

    def __call__(self, value: object) -> str:
        """The value, normalised, or ``Bad``."""
        if isinstance(value, str):
            if value in self.names:
                return value
            if self.fold:
                for n in self.names:
                    if n.lower() == value.lower():
                        return n
        raise Bad(f"must be {self.rule}{did_you_mean(value, self.names)}")


@dataclass(frozen=True)
class Bool(Check):
    """``true`` or ``false``.

    Parameters
    ----------
    rule : str, default "true or false"
        The rule in words, for messages.
    """

    rule: str = "true or false"

    def __call__(self, value: object) -> bool:
        """The value, normalised, or ``Bad``."""
        if not isinstance(value, bool):
            raise self.bad()
        return value


@dataclass(frozen=True)
class Text(Check):
    """A non-empty string (a column name).

    Parameters
    ----------
    rule : str, default "a non-empty name"
        The rule in words, for messages; a string of blanks only breaks it too.
    """

    rule: str = "a non-empty name"

    def __call__(self, value: object) -> str:
        """The value, normalised, or ``Bad``."""
        if not isinstance(value, str) or not value.strip():
            raise self.bad()
        return value


@dataclass(frozen=True)
class NameList(Check):
    """A list of names from a fixed set, without repeats, of a given length range.

    Parameters
    ----------
    names : tuple of str
        The names allowed in the list (case-sensitive), in the order the rule lists them.
    min_len : int, default 1
        Fewest names the list may hold.
    max_len : int or None, default None
        Most names the list may hold; None: no limit (at most ``len(names)``, as a
        name may not repeat).
    """

    names: tuple[str, ...]
    min_len: int = 1
    max_len: int | None = None

    @property
    def rule(self) -> str:  # type: ignore[override]
        """The rule in words, with the unit."""
        if self.max_len is not None and self.max_len == self.min_len:
            size = f"a list of {self.min_len} different names"
        else:
            size = (
                "a non-empty list of different names"
                if self.min_len <= 1
                else (f"a list of at least {self.min_len} different names")
            )
        return f"{size} from {', '.join(self.names)}"

    def __call__(self, value: object) -> tuple[str, ...]:
        """The value, normalised, or ``Bad``."""
        if not isinstance(value, list):
            hint = (
                f' (a list: ["{value}"])' if isinstance(value, str) and value in self.names else ""
            )
            raise Bad(f"must be {self.rule}{hint}")
        if len(value) < self.min_len or (self.max_len is not None and len(value) > self.max_len):
            raise self.bad()
        for v in value:
            if not isinstance(v, str) or v not in self.names:
                raise Bad(
                    f"{show(v)} is not allowed{did_you_mean(v, self.names)}: must be {self.rule}"
                )
        dup = sorted({v for v in value if value.count(v) > 1})
        if dup:
            raise Bad(f"{', '.join(map(show, dup))} appears twice: must be {self.rule}")
        return tuple(value)


def _inside(v, lo, hi, lo_open, hi_open) -> bool:
    if lo is not None and (v <= lo if lo_open else v < lo):
        return False
    if hi is not None and (v >= hi if hi_open else v > hi):
        return False
    return True


def _range(noun, lo, hi, lo_open, hi_open, unit) -> str:
    if lo is not None and hi is not None:
        a, b = ("(" if lo_open else "["), (")" if hi_open else "]")
        text = f"{noun} in {a}{_num(lo)}, {_num(hi)}{b}"
    elif lo is not None:
        text = f"{noun} {'>' if lo_open else '>='} {_num(lo)}"
    elif hi is not None:
        text = f"{noun} {'<' if hi_open else '<='} {_num(hi)}"
    else:
        text = f"finite {noun}" if noun == "number" else noun
    return text + _unit(unit)


def did_you_mean(value: object, names: Sequence[str]) -> str:
    """`` (did you mean "ks"?)`` for a near miss of ``names``, else ``""``.

    Parameters
    ----------
    value : object
        What the user wrote; only a string can be a near miss.
    names : sequence of str
        The names allowed. A name that differs from ``value`` only in case is
        suggested first, else the closest by :func:`difflib.get_close_matches`
        (similarity >= 0.7).

    Returns
    -------
    str
        The suggestion with a leading blank, for the end of a message, or ``""``.
    """
    if not isinstance(value, str):
        return ""
    same = [n for n in names if n.lower() == value.lower()]
    close = same or difflib.get_close_matches(value, list(names), n=1, cutoff=0.7)
    return f" (did you mean {show(close[0])}?)" if close else ""


#: An ISO 8608 road class, "A" ... "H" in either case (:data:`suspopt.road.ISO8608_CLASSES`).
ROAD_CLASS = Choice(tuple(ISO8608_CLASSES), fold=True)


# ---------------------------------------------------------------------------- keys
class _Required:
    def __repr__(self) -> str:
        return "required"


#: The default of a key that must be given.
REQUIRED: Any = _Required()


@dataclass(frozen=True)
class Key:
    """One key of an input file (or one flag): its check, default and meaning.

    Parameters
    ----------
    check : Check
        The rule of the value (type and range, with the unit).
    default : object
        The value when the key is left out: :data:`REQUIRED` when it must be given; for
        a flag, None may stand for "decided later" (``--seed``: fresh entropy).
    doc : str, default ""
        The key's meaning in a few words, for ``--help`` (:func:`flag_help`).
    """

    check: Check
    default: Any
    doc: str = ""


Schema = Mapping[str, Key]


def config_default(config: type, name: str) -> Any:
    """The default of the field ``name`` of the library's dataclass ``config``.

    A key that sets a library setting takes its default from the library's own
    configuration (:class:`suspopt.mpc.MPCConfig`, :class:`suspopt.design.DesignConfig`,
    a component), not from a copy here.

    Parameters
    ----------
    config : type
        A dataclass of the library.
    name : str
        One of its fields, with a plain default.

    Returns
    -------
    object
        The field's default.
    """
    return {f.name: f for f in fields(config)}[name].default


def where_key(where: str, table: str | None, key: str) -> str:
    """``<file>: [table] key`` (``<file>: key`` at the top level)."""
    return f"{where}: {f'[{table}] ' if table else ''}{show_key(key)}"


def fail(where: str, table: str | None, key: str, value: object, rule: str) -> CLIError:
    """The error for ``key = value`` in ``[table]`` of file ``where``.

    Parameters
    ----------
    where : str
        The file, for the message.
    table : str or None
        The table as the user writes it (``"design.over"``); None at the top level.
    key : str
        The key as the user wrote it.
    value : object
        The value given, shown as TOML writes it (:func:`show`).
    rule : str
        What is wrong or allowed (``must be a number > 0 [kg]``).

    Returns
    -------
    CLIError
        ``<where>: [table] key = <value>: <rule>``, for the caller to raise.
    """
    return CLIError(f"{where_key(where, table, key)} = {show(value)}: {rule}")


def table_of(where: str, parent: str | None, name: str, value: object) -> dict:
    """``value`` as a table, or the error naming it.

    Parameters
    ----------
    where : str
        The file, for the message.
    parent : str or None
        The table that holds ``name`` (``"vehicle"`` for ``[vehicle.damper]``); None at
        the top level.
    name : str
        The key of the table in ``parent`` (``"damper"``).
    value : object
        What the parsed document holds under ``name``.

    Returns
    -------
    dict
        A copy of ``value``.

    Raises
    ------
    CLIError
        ``value`` is not a mapping (``damper = 3`` instead of a ``[damper]`` table).
    """
    if isinstance(value, Mapping):
        return dict(value)
    full = f"{parent}.{name}" if parent else name
    raise fail(
        where, parent, name, value, f"must be a table ([{full}] with its keys, or {name} = {{...}})"
    )


def unknown_keys(
    where: str, table: str | None, given: Mapping, allowed: Sequence[str], what: str = "key"
) -> None:
    """The error for the first key of ``given`` not in ``allowed``.

    Parameters
    ----------
    where : str
        The file, for the message.
    table : str or None
        The table as the user writes it; None at the top level.
    given : mapping
        The parsed table, keys as the user wrote them.
    allowed : sequence of str
        The keys allowed, in the order the message lists them.
    what : str, default "key"
        What a key is, for the message (``"table"`` at the top level of a design or
        mpc file: ``unknown table``).

    Raises
    ------
    CLIError
        ``given`` has a key not in ``allowed``; the message suggests a near miss and
        lists ``allowed``.
    """
    for k, v in given.items():
        if k not in allowed:
            raise fail(
                where,
                table,
                k,
                v,
                f"unknown {what}{did_you_mean(k, allowed)}; allowed: {', '.join(allowed)}",
            )


def read_table(
    where: str, table: str | None, given: Mapping, schema: Schema, *, needs: str = ""
) -> dict:
    """Check ``given`` against ``schema``; the values with the defaults filled in.

    Parameters
    ----------
    where : str
        The file, for messages.
    table : str or None
        The table's name as the user writes it (``"road"``, ``"design.over"``), None at
        the top level.
    given : mapping
        The parsed table.
    schema : mapping of str to Key
        The allowed keys (default :data:`REQUIRED`: the key must be given).
    needs : str
        Who needs the required keys, for the message (``'type = "coulomb"'``).

    Returns
    -------
    dict
        Every key of ``schema``: the given value (normalised) or the default.

    Raises
    ------
    CLIError
        An unknown key or a value that breaks its rule.
    """
    unknown_keys(where, table, given, tuple(schema))
    out = {k: key.default for k, key in schema.items()}
    for k, v in given.items():
        out[k] = check_key(where, table, k, v, schema[k].check)
    for k, v in out.items():
        if v is REQUIRED:
            note = f" ({needs} needs it)" if needs else ""
            raise CLIError(
                f"{where_key(where, table, k)} is missing{note}: it must be {schema[k].check.rule}"
            )
    return out


def check_key(where: str, table: str | None, key: str, value: object, check: Check) -> Any:
    """``check(value)``, or the error naming the key.

    Parameters
    ----------
    where : str
        The file, for the message.
    table : str or None
        The table as the user writes it; None at the top level.
    key : str
        The key as the user wrote it.
    value : object
        The value given.
    check : Check
        The key's rule.

    Returns
    -------
    object
        The value, normalised by ``check``.

    Raises
    ------
    CLIError
        The value breaks the rule (``<where>: [table] key = <value>: <rule>``).
    """
    try:
        return check(value)
    except Bad as exc:
        raise fail(where, table, key, value, str(exc)) from None


def flag_value(flag: str, text: str | None, key: Key) -> Any:
    """The value of a flag (``None``: not given, the default), or the error naming it.

    Parameters
    ----------
    flag : str
        The flag as the user writes it (``"--dt-s"``), for the message.
    text : str or None
        The flag's value as argparse gives it; None when the flag was not given. A
        value that is not a string (argparse gives ``[]`` for ``--flag=--``) is read
        as ``"--"``.
    key : Key
        The flag's check and default.

    Returns
    -------
    object
        ``key.default`` when ``text`` is None, else the value parsed by
        ``Check.parse``.

    Raises
    ------
    CLIError
        ``--flag = <given>: <rule>`` (the text quoted when it has blanks).
    """
    if text is None:
        return key.default
    if not isinstance(text, str):  # argparse drops a value "--" (--flag=--) and gives []
        text = "--"
    try:
        return key.check.parse(text)
    except Bad as exc:
        shown = text if text.strip() and text == text.strip() and " " not in text else repr(text)
        raise CLIError(f"{flag} = {shown}: {exc}") from None


def flag_help(key: Key, default_text: str | None = None) -> str:
    """The ``--help`` text of a flag: its meaning, its rule and its default.

    Parameters
    ----------
    key : Key
        The flag's check, default and meaning.
    default_text : str or None, optional
        The default said in words (``"fresh entropy"``); None says ``key.default``
        (and no default at all when that is None too).

    Returns
    -------
    str
        ``<meaning> (<rule>; default <default>)``.
    """
    d = key.default if default_text is None else default_text
    rule = key.check.rule
    tail = f"; default {d}" if d is not None else ""
    return f"{key.doc} ({rule}{tail})"


def first_given(given: Mapping, *names: str) -> str:
    """The first of ``names`` the user wrote (else the last): the one a message names."""
    for n in names:
        if n in given:
            return n
    return names[-1]


def default_note(given: Mapping, name: str) -> str:
    """``" (the default)"`` when ``name`` was not written by the user.

    Parameters
    ----------
    given : mapping
        The table as the user wrote it (before the defaults are filled in).
    name : str
        The key a message quotes the value of.

    Returns
    -------
    str
        ``""`` when ``name`` is in ``given``, else ``" (the default)"``.
    """
    return "" if name in given else " (the default)"


# -------------------------------------------------------------------------- budget
def within_memory(where: str | None, nbytes: float, cause: str) -> None:
    """Refuse a request above the memory budget, naming the key or flag that sets it.

    Parameters
    ----------
    where : str or None
        The input file, for the message (None for a flag).
    nbytes : float
        The estimate of what the request needs [bytes].
    cause : str
        The key or flag as the user wrote it, with the size it sets.

    Raises
    ------
    CLIError
        ``<file>: <cause> needs about <size> of memory, more than the budget ...``.
    """
    try:
        _resources.check_memory(where or "suspopt", nbytes, cause)
    except ValueError:
        fmt = _resources.format_bytes
        source = {
            "set_memory_limit": "set by --max-memory-gb",
            "SUSPOPT_MAX_MEMORY_GB": "set by SUSPOPT_MAX_MEMORY_GB",
        }.get(
            _resources.limit_source(), "half of this machine's memory; --max-memory-gb sets another"
        )
        raise CLIError(
            f"{where + ': ' if where else ''}{cause} needs about {fmt(nbytes)} of memory, more "
            f"than the budget of {fmt(_resources.memory_limit())} ({source}); ask for less."
        ) from None

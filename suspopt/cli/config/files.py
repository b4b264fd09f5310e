"""Reading an input file of the command line: readable, not too large, UTF-8, TOML.

Every refusal is one line naming the file (:class:`~suspopt.cli.config.schema.CLIError`).
"""

from __future__ import annotations

from pathlib import Path

from .schema import CLIError

__all__ = ["TOML_MAX_BYTES", "decode", "read_bytes", "read_text", "read_toml"]

#: Largest TOML input file read [bytes]: a vehicle, design or mpc file is a few hundred.
TOML_MAX_BYTES = 1 << 20


def read_bytes(path: Path, what: str, limit: int) -> bytes:
    """The bytes of an input file, or CLIError naming it (missing, a folder, too large).

    Parameters
    ----------
    path : Path
        The input file.
    what : str
        What the file is, for the message (``"vehicle file"``, ``"data file"``).
    limit : int
        Largest size accepted [bytes]; at most ``limit + 1`` bytes are read.

    Returns
    -------
    bytes
        The whole content of the file.

    Raises
    ------
    CLIError
        The file cannot be read (missing, a folder, no permission) or is larger than
        ``limit``.
    """
    try:
        with Path(path).open("rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise CLIError(f"{path}: cannot read the {what} ({exc.strerror or exc}).") from None
    if len(data) > limit:
        raise CLIError(
            f"{path}: the {what} is larger than {limit / 2**20:.3g} MiB; is it the right file?"
        )
    return data


def decode(path: Path, what: str, data: bytes) -> str:
    """UTF-8 text (a leading byte-order mark dropped), or CLIError naming the file.

    Parameters
    ----------
    path : Path
        The file the bytes came from, for the message.
    what : str
        What the file is, for the message (``"vehicle file"``).
    data : bytes
        The content of the file.

    Returns
    -------
    str
        The decoded text.

    Raises
    ------
    CLIError
        ``data`` holds a NUL byte (a binary file) or is not UTF-8; the message gives
        the first bad byte and its line.
    """
    if b"\x00" in data:
        raise CLIError(f"{path}: the {what} is a binary file, not UTF-8 text.")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise CLIError(
            f"{path}: the {what} is not UTF-8 text (byte 0x{data[exc.start]:02x} on line "
            f"{line}); save it as UTF-8."
        ) from None


def read_text(path: Path, what: str, limit: int) -> str:
    """An input text file, checked: readable, at most ``limit`` bytes, UTF-8.

    Parameters
    ----------
    path : Path
        The input file.
    what : str
        What the file is, for the message (``"data file"``).
    limit : int
        Largest size accepted [bytes].

    Returns
    -------
    str
        The text, a leading byte-order mark dropped.

    Raises
    ------
    CLIError
        As :func:`read_bytes` and :func:`decode`.
    """
    return decode(path, what, read_bytes(path, what, limit))


def read_toml(path: Path, what: str) -> dict:
    """A TOML document, or CLIError naming the file and the problem.

    Parameters
    ----------
    path : Path
        The input file, at most :data:`TOML_MAX_BYTES` bytes of UTF-8 text.
    what : str
        What the file is, for the message (``"vehicle file"``, ``"design file"``,
        ``"mpc file"``).

    Returns
    -------
    dict
        The parsed document (:func:`tomllib.loads`).

    Raises
    ------
    CLIError
        The file cannot be read, is too large, is not UTF-8 text or is not valid TOML.
    """
    import tomllib

    text = read_text(path, what, TOML_MAX_BYTES)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CLIError(f"{path}: the {what} is not valid TOML ({exc}).") from None

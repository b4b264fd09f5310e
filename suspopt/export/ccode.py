"""C text and compilation shared by the exports: literals, CasADi's generated C, the compiler.

:func:`generated` writes CasADi Functions as one C file and its header, with the one
warning CasADi's code trips (unused parameters) off for that file only; :func:`compile`
runs the system compiler with the exports' strict flags (:data:`CFLAGS`) and turns a
failure into one :class:`~suspopt.errors.SuspoptError` line.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

import casadi as ca

from ..errors import SuspoptError

__all__ = [
    "CFLAGS",
    "COMPILE_TIMEOUT_S",
    "GENERATED_PRAGMA",
    "c_double",
    "c_string",
    "compile",
    "compiler",
    "generated",
    "work_members",
]

#: The compiler flags of the exported C (the sources build cleanly with them).
CFLAGS = (
    "-std=c99",
    "-O2",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-fPIC",
    "-fvisibility=hidden",
    "-fno-math-errno",
)
#: Longest a compile of an export may take [s].
COMPILE_TIMEOUT_S = 300.0
#: Put at the top of CasADi's generated C: CasADi gives each generated function the full
#: (arg, res, iw, w, mem) signature whether it reads them or not, so that one warning is
#: off for that file (the hand-written layers build with every warning of CFLAGS).
GENERATED_PRAGMA = (
    "/* CasADi's generated functions take (arg, res, iw, w, mem) whether they use them or not */\n"
    '#pragma GCC diagnostic ignored "-Wunused-parameter"\n'
)


def c_string(text: str) -> str:
    r"""A C string literal of ``text`` (UTF-8; every byte outside printable ASCII escaped).

    Parameters
    ----------
    text : str
        Any text.

    Returns
    -------
    str
        The literal, quotes included.

    Examples
    --------
    >>> print(c_string('a "b" µ'))
    "a \"b\" \302\265"
    """
    out = []
    for byte in text.encode("utf-8"):
        ch = chr(byte)
        if ch in '"\\':
            out.append("\\" + ch)
        elif 32 <= byte < 127:
            out.append(ch)
        else:
            out.append(f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


def c_double(v: float) -> str:
    """A C literal of the double ``v`` that reads back exactly (±inf as ``±HUGE_VAL``).

    Parameters
    ----------
    v : float
        The value (not NaN).

    Returns
    -------
    str

    Examples
    --------
    >>> c_double(0.1), c_double(-math.inf)
    ('0.1', '-HUGE_VAL')
    """
    if v == -math.inf:
        return "-HUGE_VAL"
    if v == math.inf:
        return "HUGE_VAL"
    return repr(float(v))


def generated(
    name: str, functions: Sequence[ca.Function], options: dict | None = None
) -> tuple[str, str]:
    """(``name``.c, ``name``.h): CasADi's C of ``functions``, the pragma on top of the C.

    Parameters
    ----------
    name : str
        The files' stem (a C identifier).
    functions : sequence of casadi.Function
        SX Functions; each becomes a C function of its own name.
    options : dict, optional
        More options of ``casadi.CodeGenerator`` (``{"casadi_int": "int"}``).

    Returns
    -------
    tuple of str
        The C file's and the header's text.

    Examples
    --------
    >>> x = ca.SX.sym("x")
    >>> src, header = generated("demo", [ca.Function("twice", [x], [2 * x])])
    >>> "int twice(" in header, src.startswith(GENERATED_PRAGMA)
    (True, True)
    """
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": True, **(options or {})})
        for f in functions:
            cg.add(f)
        cg.generate(tmp + os.sep)
        src = Path(tmp, f"{name}.c").read_text()
        header = Path(tmp, f"{name}.h").read_text()
    return GENERATED_PRAGMA + src, header


def compiler(where: str, why: str) -> str:
    """The system C compiler (``$CC``, else gcc, else cc).

    Parameters
    ----------
    where : str
        Who asks, for the message (``"export.fmu"``).
    why : str
        What needs it, for the message (``"the FMU's binary is compiled at export"``).

    Returns
    -------
    str
        The compiler's path.

    Raises
    ------
    SuspoptError
        No compiler found.

    Examples
    --------
    >>> os.path.isabs(compiler("demo", "the demo compiles C"))
    True
    """
    cc = shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")
    if cc is None:
        raise SuspoptError(f"{where}: no C compiler found ($CC, gcc or cc); {why}.")
    return cc


def compile(where: str, what: str, cmd: Sequence[str]) -> None:  # noqa: A001 - the verb
    """Run the compiler command ``cmd``; a failure is one line naming ``what``.

    Parameters
    ----------
    where : str
        Who asks, for the message.
    what : str
        What is compiled (``"the FMU's binary"``).
    cmd : sequence of str
        The command line, the compiler first.

    Raises
    ------
    SuspoptError
        The compiler failed (its first error line quoted) or ran past
        :data:`COMPILE_TIMEOUT_S`.

    Examples
    --------
    >>> cc = compiler("demo", "the demo compiles C")
    >>> compile("demo", "an empty unit", [cc, "-fsyntax-only", "-x", "c", os.devnull])
    >>> bad = [cc, "--no-such-flag", "-x", "c", os.devnull]
    >>> compile("demo", "a bad flag", bad)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    suspopt.errors.SuspoptError: demo: compiling a bad flag failed (...).
    """
    try:
        subprocess.run(list(cmd), check=True, capture_output=True, timeout=COMPILE_TIMEOUT_S)
    except subprocess.CalledProcessError as e:
        lines = (e.stderr or b"").decode(errors="replace").strip().splitlines()
        err = [ln for ln in lines if "error" in ln] or lines
        raise SuspoptError(
            f"{where}: compiling {what} failed ({cmd[0]} exited with status "
            f"{e.returncode}" + (f": {err[0]}" if err else "") + ")."
        ) from None
    except subprocess.TimeoutExpired:
        raise SuspoptError(
            f"{where}: compiling {what} took longer than {COMPILE_TIMEOUT_S:.0f} s."
        ) from None


def work_members(functions: Sequence[ca.Function], int_type: str, indent: str = "  ") -> str:
    """C struct members ``arg``, ``res``, ``iw``, ``w``: the work arrays of ``functions``.

    Each array holds the largest size any of the functions needs (at least 1), so a
    struct with them calls the generated code without allocating.

    Parameters
    ----------
    functions : sequence of casadi.Function
        The generated functions the struct's calls use.
    int_type : str
        The C type of the generated code's ``casadi_int`` (``"int"``, ``"long long int"``).
    indent : str
        Put before each member.

    Returns
    -------
    str

    Examples
    --------
    >>> x = ca.SX.sym("x", 3)
    >>> text = work_members([ca.Function("f", [x], [ca.sumsqr(x)])], "int")
    >>> [line.split()[-1].split("[")[0].lstrip("*") for line in text.splitlines()]
    ['arg', 'res', 'iw', 'w']
    >>> text.splitlines()[2]
    '  int iw[1];'
    """
    sz = {
        k: max([1, *(int(getattr(f, f"sz_{k}")()) for f in functions)])
        for k in ("arg", "res", "iw", "w")
    }
    return (
        f"{indent}const double *arg[{sz['arg']}];\n{indent}double *res[{sz['res']}];\n"
        f"{indent}{int_type} iw[{sz['iw']}];\n{indent}double w[{sz['w']}];\n"
    )

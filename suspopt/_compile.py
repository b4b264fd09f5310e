"""Compiled simulation loops and Functions: CasADi C code generation, gcc, an on-disk cache.

A simulation loop is two CasADi Functions, ``step(x, u, w0, w1, h, theta) -> x_next`` and
``out(x, u, w, p) -> y``, generated to C together with a small driver that runs the
whole grid. The shared library is named by the SHA-256 of its source (the cache key) and
kept in the cache folder (``$SUSPOPT_CACHE``, else ``$XDG_CACHE_HOME/suspopt``, else
``~/.cache/suspopt``), so a model structure is compiled once per machine, not per call.
Where no C compiler is found (or ``SUSPOPT_JIT=0``), :func:`compiled_loop` returns
``None`` and the caller evaluates the same Functions in CasADi's virtual machine.
:func:`compiled_library` compiles any C source (optionally after CasADi Functions, and
linked with given archives, whose contents enter the key) into the same cache under the
same rules; the QP MPC's daqp step (:mod:`suspopt.mpc.backends`) is one.

Any other CasADi Functions with dense inputs and outputs (the nonlinear MPC's condensed
QP data, say) go the same way through :func:`compiled_functions`: one library
``fn_<key>.so`` for them all, called through ctypes into preallocated buffers
(:class:`CompiledFunction`), or :class:`VMFunction` on CasADi's virtual machine without
a compiler; everything below holds for them as for the loops.

The cache is verified, not trusted. Beside each ``loop_<key>.so`` lies
``loop_<key>.sha256`` (``sha256sum`` format), written after the library is complete and
renamed into place; the library also embeds its full key (``so_key()``). Before a cached
library is run, its digest is checked, then it is loaded and its embedded key compared
with the expected one. A library that is missing its digest, does not match it, fails to
load or carries another key (a library of another model saved under this name) is
compiled afresh and replaced, with one :class:`~suspopt.errors.SuspoptWarning` naming the
file and what was wrong; if that compile fails too, ``None`` is returned.

The cache folder is created private to the user (mode 0o700). A library or digest that
is writable by group or others, or owned by another user (other than root), is never
loaded: it is recompiled and replaced, with one warning. A cache folder that is itself
writable by group or others, owned by another user, cannot be created or is not
writable is not written to: a library already in it is still used when it verifies
(except in an unsafe folder, which is not read either), and what must be compiled goes
to a private temporary folder of this process (removed at exit), with one warning per
process. Libraries are compiled in ``tmp-compile-*`` folders inside the cache folder;
those left behind by a killed process (and the compile folders of earlier versions) are
removed by a later compile once older than ten minutes (a live compile times out after
five). Installing a library and its digest, and checking and loading them, hold a lock
on ``.lock`` in the cache folder (waiting at most 30 s for it), so that processes
compiling the same model at once all succeed and leave one library and its digest.
"""

from __future__ import annotations

import atexit
import ctypes
import hashlib
import os
import re
import shutil
import stat
import subprocess
import tempfile
import time
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import casadi as ca
import numpy as np

from .errors import SuspoptWarning

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no locking
    fcntl = None

_DRIVER = r"""
#include <stdlib.h>
#include <math.h>

/* Run the grid: X, U, W, Y are time-major (sample k at offset k*n). Returns -1 on
   success, the first sample index whose state is not finite, or -2 if out of memory. */
CASADI_SYMBOL_EXPORT long long so_run(long long N, const double* U, const double* W,
    const double* H, const double* theta, const double* p, double* X, double* Y) {
  casadi_int a1, r1, i1, w1, a2, r2, i2, w2;
  so_step_work(&a1, &r1, &i1, &w1);
  so_out_work(&a2, &r2, &i2, &w2);
  casadi_int na = a1 > a2 ? a1 : a2, nr = r1 > r2 ? r1 : r2;
  casadi_int ni = i1 > i2 ? i1 : i2, nw = w1 > w2 ? w1 : w2;
  const casadi_real** arg = (const casadi_real**) malloc((na + 1) * sizeof(casadi_real*));
  casadi_real** res = (casadi_real**) malloc((nr + 1) * sizeof(casadi_real*));
  casadi_int* iw = (casadi_int*) malloc((ni + 1) * sizeof(casadi_int));
  casadi_real* w = (casadi_real*) malloc((nw + 1) * sizeof(casadi_real));
  if (!arg || !res || !iw || !w) { free(arg); free(res); free(iw); free(w); return -2; }
  long long bad = -1;
  for (long long k = 0; k <= N; ++k) {
    const double* xk = X + k * NX;
    for (int i = 0; i < NX; ++i) if (!isfinite(xk[i])) { bad = k; break; }
    if (bad >= 0) break;
    arg[0] = xk; arg[1] = U + k * NU; arg[2] = W + k * NW; arg[3] = p;
    res[0] = Y + k * NY;
    so_out(arg, res, iw, w, 0);
    if (k == N) break;
    arg[0] = xk; arg[1] = U + k * NU; arg[2] = W + k * NW; arg[3] = W + (k + 1) * NW;
    arg[4] = H + k; arg[5] = theta;
    res[0] = X + (k + 1) * NX;
    so_step(arg, res, iw, w, 0);
  }
  free(arg); free(res); free(iw); free(w);
  return bad;
}

/* Run the grid for S parameter sets (rows of theta, p and X0) with one input record;
   Y is candidate-major (S blocks of (N+1)*NY), bad[s] as so_run returns it. */
CASADI_SYMBOL_EXPORT long long so_batch(long long S, long long N, const double* U,
    const double* W, const double* H, const double* theta, long long ntheta,
    const double* p, long long np_, const double* X0, double* Y, long long* bad) {
  double* X = (double*) malloc(((N + 1) * NX + 1) * sizeof(double));
  if (!X) return -2;
  for (long long s = 0; s < S; ++s) {
    for (int i = 0; i < NX; ++i) X[i] = X0[s * NX + i];
    bad[s] = so_run(N, U, W, H, theta + s * ntheta, p + s * np_, X, Y + s * (N + 1) * NY);
  }
  free(X);
  return -1;
}
"""

# Appended to the source; the key is the hash of the source with this template, then
# replaces @KEY@.
_KEY_C = r"""
/* The cache key of this library, compared with the expected one after loading. */
CASADI_SYMBOL_EXPORT const char* so_key(void) { return "@KEY@"; }
"""

#: Prefix of the folders, inside the cache folder, in which libraries are compiled.
_TMP_PREFIX = "tmp-compile-"
#: Age [s] beyond which such a folder is left over from a killed compile (a compile
#: times out after _COMPILE_TIMEOUT) and is removed by the next compile.
_STALE_AFTER = 600.0
_COMPILE_TIMEOUT = 300.0
#: Longest wait [s] for the lock, which is held only to install or load a library; past
#: it (a holder stopped, say) the cache is used without it.
_LOCK_WAIT = 30.0
# Compile folders of earlier versions (tempfile's default prefix) hold only these files.
_LEGACY_TMP = re.compile(r"tmp[a-z0-9_]{8}")
_LEGACY_FILES = {"loop.c", "loop.so"}


def cache_dir() -> Path:
    """Folder of the compiled simulation loops."""
    env = os.environ.get("SUSPOPT_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "suspopt"


def _compiler() -> str | None:
    if os.environ.get("SUSPOPT_JIT", "1") == "0":
        return None
    return shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")


class CompiledLoop:
    """A loaded shared library running ``step``/``out`` over a whole time grid."""

    def __init__(self, lib: ctypes.CDLL, path: Path, nx: int, nu: int, nw: int, ny: int) -> None:
        self._lib = lib
        dp = ctypes.POINTER(ctypes.c_double)
        self._run = self._lib.so_run
        self._run.restype = ctypes.c_longlong
        self._run.argtypes = [ctypes.c_longlong] + [dp] * 7
        self._batch = self._lib.so_batch
        self._batch.restype = ctypes.c_longlong
        ll = ctypes.c_longlong
        self._batch.argtypes = [ll, ll, dp, dp, dp, dp, ll, dp, ll, dp, dp, ctypes.POINTER(ll)]
        self.sizes = (nx, nu, nw, ny)
        self.path = path

    def __call__(self, x0, U, W, H, theta, p):
        """Run the loop; arrays are time-major. Returns (X, Y, first_bad_index_or_-1)."""
        nx, nu, nw, ny = self.sizes
        N = H.size
        X = np.empty((N + 1, nx))
        X[0] = x0
        Y = np.empty((N + 1, ny))
        arrs = [np.ascontiguousarray(a, dtype=float) for a in (U, W, H, theta, p)]
        ptrs = [a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for a in (*arrs, X, Y)]
        bad = self._run(N, *ptrs)
        if bad == -2:
            raise MemoryError("suspopt: the compiled simulation loop ran out of memory.")
        return X, Y, int(bad)

    def batch(self, X0, U, W, H, Theta, P):
        """Run the loop for each row of ``Theta``, ``P`` and ``X0`` on one input record.

        Returns (Y, bad): outputs of shape (S, N + 1, ny) and, per row, the first
        sample index whose state is not finite or -1.
        """
        nx, nu, nw, ny = self.sizes
        N = H.size
        S = Theta.shape[0]
        Y = np.empty((S, N + 1, ny))
        bad = np.empty(S, dtype=np.int64)
        arrs = [np.ascontiguousarray(a, dtype=float) for a in (U, W, H, Theta, P, X0)]
        dp = ctypes.POINTER(ctypes.c_double)
        ptr = [a.ctypes.data_as(dp) for a in arrs]
        status = self._batch(
            S,
            N,
            ptr[0],
            ptr[1],
            ptr[2],
            ptr[3],
            Theta.shape[1],
            ptr[4],
            P.shape[1],
            ptr[5],
            Y.ctypes.data_as(dp),
            bad.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong)),
        )
        if status == -2:
            raise MemoryError("suspopt: the compiled simulation loop ran out of memory.")
        return Y, bad


_LOADED: dict[str, CompiledLoop] = {}
# The private temporary folder of this process, once made, and the cache folders whose
# problem has been warned about (once per process).
_PRIVATE: list[Path] = []
_WARNED_FOLDERS: set[str] = set()


class _Rejected(Exception):
    """A cached library that must not be run; the message names it and what is wrong."""


def _uid() -> int | None:
    return os.getuid() if hasattr(os, "getuid") else None


def _unsafe(st: os.stat_result) -> str | None:
    """What makes a file or folder with status ``st`` untrustworthy, or ``None``."""
    uid = _uid()
    if uid is not None and st.st_uid not in (uid, 0):
        return f"is owned by another user (uid {st.st_uid})"
    if st.st_mode & 0o022:
        return f"is writable by group or others (mode {stat.S_IMODE(st.st_mode):#o})"
    return None


def _check_file(path: Path) -> None:
    """Raise :class:`_Rejected` unless ``path`` is a regular file only we can write.

    Raises ``FileNotFoundError`` if there is no such file.
    """
    st = os.lstat(path)
    if not stat.S_ISREG(st.st_mode):
        raise _Rejected(f"{path} is not a regular file")
    bad = _unsafe(st)
    if bad:
        raise _Rejected(f"{path} {bad}")


def _folder_state(folder: Path) -> tuple[bool, bool, str | None]:
    """(libraries in it may be read, it may be written to, what is wrong with it).

    Creates the folder, private to the user, if it does not exist.
    """
    try:
        folder.mkdir(mode=0o700, parents=True)
    except FileExistsError:
        pass
    except OSError as e:
        return False, False, f"could not be created ({e.strerror or e})"
    else:
        try:
            os.chmod(folder, 0o700)
        except OSError:
            pass
    try:
        st = os.stat(folder)
    except OSError as e:
        return False, False, f"cannot be read ({e.strerror or e})"
    if not stat.S_ISDIR(st.st_mode):
        return False, False, "is not a folder"
    bad = _unsafe(st)
    if bad:
        return False, False, bad
    if not os.access(folder, os.W_OK | os.X_OK):
        return True, False, "is not writable"
    return True, True, None


def _private_folder() -> Path | None:
    """A temporary folder private to this process (removed at exit), or ``None``."""
    if not _PRIVATE:
        try:
            folder = Path(tempfile.mkdtemp(prefix="suspopt-loops-"))
        except OSError:
            return None
        atexit.register(shutil.rmtree, folder, True)
        _PRIVATE.append(folder)
    return _PRIVATE[0]


@contextmanager
def _locked(folder: Path, exclusive: bool) -> Iterator[None]:
    """Hold the cache folder's lock (best effort: no lock where none can be taken)."""
    fd = None
    if fcntl is not None:
        flags = os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0)
        for mode in (os.O_RDWR | os.O_CREAT, os.O_RDONLY):
            try:
                fd = os.open(folder / ".lock", mode | flags, 0o600)
                break
            except OSError:
                pass
    try:
        if fd is not None:
            op = (fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH) | fcntl.LOCK_NB
            deadline = time.monotonic() + _LOCK_WAIT
            while True:
                try:
                    fcntl.flock(fd, op)
                    break
                except BlockingIOError:  # held by another process: wait, not forever
                    if time.monotonic() > deadline:
                        break
                    time.sleep(0.01)
                except OSError:
                    break
        yield
    finally:
        if fd is not None:
            os.close(fd)


def _unload(lib: ctypes.CDLL) -> None:
    """Unload a library that must not be run (so that a new file at its path loads)."""
    import _ctypes

    close = getattr(_ctypes, "dlclose", None)
    if close is not None:
        try:
            close(lib._handle)
        except OSError:
            pass


def _load_verified(lib: Path, key: str, make):
    """Load ``lib`` if its digest, permissions and embedded key are right.

    ``make(handle, path)`` wraps the loaded library (raising ``AttributeError`` for a
    missing function).

    Raises ``FileNotFoundError`` if there is no library, :class:`_Rejected` naming what is
    wrong otherwise.
    """
    digest = lib.with_suffix(".sha256")
    _check_file(lib)
    try:
        _check_file(digest)
    except FileNotFoundError:
        raise _Rejected(f"{lib} has no digest file {digest.name}") from None
    try:
        expected = digest.read_text(encoding="ascii").split()[0].lower()
    except (OSError, UnicodeDecodeError, IndexError):
        raise _Rejected(f"the digest file {digest} is unreadable or empty") from None
    data = lib.read_bytes()
    if hashlib.sha256(data).hexdigest() != expected:
        raise _Rejected(
            f"{lib} ({len(data)} bytes) does not match the SHA-256 in {digest.name} "
            "(truncated or corrupted)"
        )
    try:
        handle = ctypes.CDLL(str(lib))
    except OSError as e:
        raise _Rejected(f"{lib} could not be loaded ({e})") from None
    try:
        try:
            so_key = handle.so_key
        except AttributeError:
            raise _Rejected(f"{lib} embeds no cache key (no so_key function)") from None
        so_key.restype = ctypes.c_char_p
        so_key.argtypes = []
        found = (so_key() or b"").decode("ascii", "replace")
        if found != key:
            raise _Rejected(
                f"{lib} embeds the key {found[:16]}..., not {key[:16]}... "
                "(a library of another model)"
            )
        try:
            return make(handle, lib)
        except AttributeError as e:
            raise _Rejected(f"{lib} lacks a driver function ({e})") from None
    except BaseException:
        _unload(handle)
        raise


def _remove_stale(folder: Path) -> None:
    """Remove compile folders left behind in ``folder`` by killed processes."""
    now = time.time()
    uid = _uid()
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return
    for entry in entries:
        ours = entry.name.startswith(_TMP_PREFIX)
        if not ours and not _LEGACY_TMP.fullmatch(entry.name):
            continue
        try:
            st = entry.stat(follow_symlinks=False)
            if not stat.S_ISDIR(st.st_mode) or (uid is not None and st.st_uid != uid):
                continue
            if now - st.st_mtime <= _STALE_AFTER:
                continue
            if not ours and not set(os.listdir(entry.path)) <= _LEGACY_FILES:
                continue
        except OSError:
            continue
        shutil.rmtree(entry.path, ignore_errors=True)


def _write_digest(lib: Path, tmp: Path) -> None:
    """Write ``lib``'s digest beside it atomically (through a file in ``tmp``)."""
    line = f"{hashlib.sha256(lib.read_bytes()).hexdigest()}  {lib.name}\n"
    tmp_digest = tmp / "loop.sha256"
    fd = os.open(tmp_digest, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w", encoding="ascii") as f:
        f.write(line)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp_digest, lib.with_suffix(".sha256"))


def _compile_units(cc: str, flags: list[str], units: list[Path]) -> list[Path]:
    """Compile the C files ``units`` to objects side by side, one compiler each.

    Raises ``subprocess.CalledProcessError`` (the first that failed) or
    ``subprocess.TimeoutExpired``; every compiler started is waited for.
    """
    procs = [
        (
            subprocess.Popen(
                [cc, *flags, "-c", "-o", str(u.with_suffix(".o")), str(u)],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
            ),
            u,
        )
        for u in units
    ]
    failed: subprocess.SubprocessError | None = None
    deadline = time.monotonic() + _COMPILE_TIMEOUT
    for proc, u in procs:
        try:
            _, err = proc.communicate(timeout=max(deadline - time.monotonic(), 0.0))
        except subprocess.TimeoutExpired as e:
            proc.kill()
            proc.communicate()
            failed = failed or e
            continue
        if proc.returncode and failed is None:
            failed = subprocess.CalledProcessError(proc.returncode, [cc, str(u)], stderr=err)
    if failed is not None:
        raise failed
    return [u.with_suffix(".o") for u in units]


def _build(folder: Path, lib: Path, src, key: str, cc: str, flags: list[str], make, libs=()):
    """Compile ``src`` into ``lib`` in ``folder``, write its digest and load it.

    ``src`` is the C source, or a tuple of translation units compiled side by side
    (:func:`_compile_units`) and then linked. Raises ``OSError``,
    ``subprocess.SubprocessError`` or :class:`_Rejected`.
    """
    _remove_stale(folder)
    tmp = Path(tempfile.mkdtemp(prefix=_TMP_PREFIX, dir=folder))
    try:
        tmp_lib = tmp / "loop.so"
        if isinstance(src, str):
            c_file = tmp / "loop.c"
            c_file.write_text(src)
            inputs = [c_file]
        else:
            units = []
            for i, text in enumerate(src):
                units.append(tmp / f"unit{i}.c")
                units[-1].write_text(text)
            inputs = _compile_units(cc, flags, units)
        subprocess.run(
            [cc, *flags, "-o", str(tmp_lib), *map(str, inputs), *map(str, libs), "-lm"],
            check=True,
            capture_output=True,
            timeout=_COMPILE_TIMEOUT,
        )
        os.chmod(tmp_lib, 0o700)  # not group-writable whatever the umask
        fd = os.open(tmp_lib, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        with _locked(folder, exclusive=True):
            os.replace(tmp_lib, lib)
            _write_digest(lib, tmp)
            return _load_verified(lib, key, make)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _failure(e: BaseException, cc: str) -> str:
    if isinstance(e, subprocess.CalledProcessError):
        err = (e.stderr or b"").decode(errors="replace").strip().splitlines()
        return f"{cc} exited with status {e.returncode}" + (f": {err[-1]}" if err else "")
    if isinstance(e, subprocess.TimeoutExpired):
        return f"{cc} took longer than {_COMPILE_TIMEOUT:.0f} s"
    return str(e)


def _source(step: ca.Function, out: ca.Function, sizes: tuple[int, int, int, int]):
    """(C source with the key embedded, compiler flags, cache key)."""
    nx, nu, nw, ny = sizes
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator("so_loop.c", {"with_header": False})
        cg.add(step)
        cg.add(out)
        cg.generate(tmp + os.sep)
        src = Path(tmp, "so_loop.c").read_text()
    defs = f"#define NX {nx}\n#define NU {nu}\n#define NW {nw}\n#define NY {ny}\n"
    src = src + defs + _DRIVER + _KEY_C
    flags = ["-O2", "-shared", "-fPIC", "-fno-math-errno"]
    key = hashlib.sha256((src + " ".join(flags) + ca.CasadiMeta.version()).encode()).hexdigest()
    return src.replace("@KEY@", key), flags, key


def compiled_loop(step: ca.Function, out: ca.Function, sizes: tuple[int, int, int, int]):
    """Compile (or load from the cache, verified) the driver for ``step`` and ``out``.

    Returns ``None`` when no C compiler is available; raises nothing for a compiler
    failure or a damaged cache either (the caller then uses CasADi's virtual machine).
    A cached library found damaged, foreign or unsafe is recompiled with one
    :class:`~suspopt.errors.SuspoptWarning` (see the module docstring).
    """
    if _compiler() is None:
        return None
    src, flags, key = _source(step, out, sizes)
    return _cached(
        src,
        flags,
        key,
        "loop",
        lambda handle, path: CompiledLoop(handle, path, *sizes),
        "CasADi's virtual machine runs the loop instead",
    )


def compiled_library(
    source: str,
    *,
    name: str,
    functions: tuple[ca.Function, ...] = (),
    flags: tuple[str, ...] = (),
    libs: tuple[Path, ...] = (),
    instead: str = "the caller's slower path is used instead",
    separate: bool = False,
):
    """Compile C ``source`` into a shared library (or load it from the cache, verified).

    The same cache, digests, lock and safety rules as the simulation loops (module
    docstring). ``functions`` are CasADi Functions generated to C ahead of ``source``;
    ``flags`` are extra compiler flags (include folders, say); ``libs`` are archives or
    objects linked in, whose contents enter the cache key with the source, so a changed
    library is recompiled. Exported functions in ``source`` are marked
    ``CASADI_SYMBOL_EXPORT`` (defined here when no Function is generated). With
    ``separate``, the generated Functions and ``source`` are two translation units
    compiled at once (two compilers: the wall time of the larger), ``source`` after the
    Functions' declarations; otherwise one file, ``source`` after their code.

    Returns a :class:`CompiledLibrary`, or ``None`` when no C compiler is available or
    compiling fails (a damaged or unsafe cache costs one
    :class:`~suspopt.errors.SuspoptWarning` ending with ``instead``, as for the loops).
    """
    if _compiler() is None:
        return None
    export = (
        "#ifndef CASADI_SYMBOL_EXPORT\n"
        '#define CASADI_SYMBOL_EXPORT __attribute__((visibility("default")))\n'
        "#endif\n"
    )
    generated = header = ""
    if functions:
        with tempfile.TemporaryDirectory() as tmp:
            cg = ca.CodeGenerator("so_lib.c", {"with_header": bool(separate)})
            for f in functions:
                cg.add(f)
            cg.generate(tmp + os.sep)
            generated = Path(tmp, "so_lib.c").read_text()
            if separate:
                header = Path(tmp, "so_lib.h").read_text()
    if separate and functions:
        # the generated code and ``source`` (after the Functions' declarations) are
        # compiled side by side
        units = (generated, export + header + source + _KEY_C)
    else:
        units = ((generated or export) + source + _KEY_C,)
    all_flags = ["-O2", "-shared", "-fPIC", "-fno-math-errno", *flags]
    text = "\f".join(units)
    h = hashlib.sha256((text + " ".join(all_flags) + ca.CasadiMeta.version()).encode())
    for lib in libs:
        h.update(Path(lib).read_bytes())
    key = h.hexdigest()
    make = lambda handle, path: CompiledLibrary(handle, path, functions)  # noqa: E731
    src = tuple(u.replace("@KEY@", key) for u in units)
    return _cached(src if separate else src[0], all_flags, key, name, make, instead, libs)


def _cached(src, flags, key, prefix, make, instead, libs=()):
    """The library of ``src`` from the cache (verified) or compiled into it (see above)."""
    if key in _LOADED:
        return _LOADED[key]
    cc = _compiler()
    folder = cache_dir()
    name = f"{prefix}_{key[:32]}.so"
    notes: list[str] = []  # what was wrong, for one warning
    readable, writable, wrong = _folder_state(folder)
    loop = None
    if readable:
        lib = folder / name
        try:
            with _locked(folder, exclusive=False):
                loop = _load_verified(lib, key, make)
        except FileNotFoundError:
            pass
        except _Rejected as e:
            notes.append(str(e))
        except OSError as e:
            notes.append(f"{lib} cannot be read ({e})")
    if loop is None:
        target: Path | None = folder
        outcome = "not loaded; recompiled it"
        if not writable:
            target = _private_folder()
            if str(folder) not in _WARNED_FOLDERS:  # once per process
                _WARNED_FOLDERS.add(str(folder))
                notes.append(f"the cache folder {folder} {wrong}, so nothing is written to it")
            outcome = (
                f"compiled the {prefix} into the private temporary folder {target} for this process"
                if target is not None
                else "no private temporary folder could be made either"
            )
        if target is not None:
            try:
                loop = _build(target, target / name, src, key, cc, flags, make, libs)
            except (OSError, subprocess.SubprocessError, _Rejected) as e:
                outcome = f"compiling failed ({_failure(e, cc)})"
        if loop is None:
            outcome += f"; {instead}"
        if notes:
            warnings.warn(f"suspopt: {'; '.join(notes)}; {outcome}.", SuspoptWarning, stacklevel=3)
    if loop is not None:
        _LOADED[key] = loop
    return loop


class CompiledFunction:
    """A CasADi Function compiled to a shared library, called through ctypes.

    Inputs and outputs are dense (the Function's inputs and outputs must be dense);
    each call copies the inputs into buffers of the wrapper and returns its output
    buffers, reshaped to the outputs' shapes (column-major, as CasADi stores them):
    they are overwritten by the next call, so copy what must be kept.
    """

    def __init__(self, lib: ctypes.CDLL, path: Path, fn: ca.Function) -> None:
        name = fn.name()
        self._lib = lib
        self.name = name
        self.path = path
        self._fn = getattr(lib, name)
        self._fn.restype = ctypes.c_int
        work = getattr(lib, name + "_work")
        work.restype = ctypes.c_int
        ll = ctypes.c_longlong
        sz = [ll() for _ in range(4)]
        work(*[ctypes.byref(v) for v in sz])
        n_arg, n_res, n_iw, n_w = (max(int(v.value), 1) for v in sz)
        self._ins = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self._outs = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        self._shapes = [(fn.size1_out(i), fn.size2_out(i)) for i in range(fn.n_out())]
        dp = ctypes.POINTER(ctypes.c_double)
        self._arg = (dp * n_arg)(*[a.ctypes.data_as(dp) for a in self._ins])
        self._res = (dp * n_res)(*[a.ctypes.data_as(dp) for a in self._outs])
        self._iw = (ll * n_iw)()
        self._w = (ctypes.c_double * n_w)()
        self._views = [
            o.reshape(s, order="F") if s[1] > 1 else o
            for o, s in zip(self._outs, self._shapes, strict=True)
        ]

    def __call__(self, *args):
        for buf, a in zip(self._ins, args, strict=True):
            buf[:] = np.ravel(a, order="F")
        if self._fn(self._arg, self._res, self._iw, self._w, 0):
            raise RuntimeError(f"suspopt: the compiled function {self.path.name} failed.")
        return self._views


class VMFunction:
    """The same interface as :class:`CompiledFunction` on CasADi's virtual machine."""

    path = None

    def __init__(self, fn: ca.Function) -> None:
        self._fn = fn

    def __call__(self, *args):
        out = self._fn(*args)
        out = out if isinstance(out, (list, tuple)) else [out]
        return [np.array(o) if o.size2() > 1 else np.array(o).ravel() for o in out]


class CompiledLibrary:
    """A loaded, verified shared library of :func:`compiled_library`.

    ``lib`` (the ``ctypes.CDLL``) and ``path``; every CasADi Function generated into it
    is checked to be there (a missing symbol rejects the library), and
    :meth:`functions` wraps them.
    """

    def __init__(self, lib: ctypes.CDLL, path: Path, fns=()) -> None:
        self.lib = lib
        self.path = path
        for fn in fns:
            getattr(lib, fn.name())

    def functions(self, fns) -> list:
        """New :class:`CompiledFunction` wrappers (each with its own buffers) of ``fns``."""
        return [CompiledFunction(self.lib, self.path, fn) for fn in fns]


def compiled_functions(fns, flags: tuple[str, ...] = ("-O2",)) -> list:
    """The CasADi Functions ``fns`` compiled into one library (or loaded from the cache).

    The same cache and guarantees as :func:`compiled_loop` (libraries named
    ``fn_<key>.so``); returns one :class:`CompiledFunction` per Function, or
    :class:`VMFunction` objects running them in CasADi's virtual machine when no C
    compiler is available (``SUSPOPT_JIT=0``) or compiling failed. Their inputs and
    outputs must be dense (``ValueError`` otherwise) and their names distinct.
    """
    fns = list(fns)
    for fn in fns:
        for kind, n, sp, name in (
            ("input", fn.n_in(), fn.sparsity_in, fn.name_in),
            ("output", fn.n_out(), fn.sparsity_out, fn.name_out),
        ):
            for i in range(n):
                if not sp(i).is_dense():
                    raise ValueError(
                        f"compiled_functions: {kind} {name(i)!r} of {fn.name()} is sparse; "
                        "only dense inputs and outputs are allowed."
                    )
    if len({fn.name() for fn in fns}) != len(fns):
        raise ValueError(f"compiled_functions: the names {[f.name() for f in fns]} repeat.")
    lib = compiled_library(
        "",
        name="fn",
        functions=tuple(fns),
        flags=tuple(flags),
        instead="CasADi's virtual machine runs the functions instead",
    )
    return lib.functions(fns) if lib is not None else [VMFunction(fn) for fn in fns]


def compiled_function(fn: ca.Function, flags: tuple[str, ...] = ("-O2",)):
    """One Function through :func:`compiled_functions`."""
    return compiled_functions([fn], flags)[0]

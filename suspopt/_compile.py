"""Compiled fixed-step simulation loops: CasADi C code generation, gcc, an on-disk cache.

A simulation loop is two CasADi Functions, ``step(x, u, w0, w1, h, theta) -> x_next`` and
``out(x, u, w, p) -> y``, generated to C together with a small driver that runs the
whole grid. The shared library is named by the SHA-256 of its source and kept in the
cache folder (``$SUSPOPT_CACHE``, else ``$XDG_CACHE_HOME/suspopt``, else
``~/.cache/suspopt``), so a model structure is compiled once per machine, not per call.
Where no C compiler is found (or ``SUSPOPT_JIT=0``), :func:`compiled_loop` returns
``None`` and the caller evaluates the same Functions in CasADi's virtual machine.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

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

    def __init__(self, path: Path, nx: int, nu: int, nw: int, ny: int) -> None:
        self._lib = ctypes.CDLL(str(path))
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
            S, N, ptr[0], ptr[1], ptr[2], ptr[3], Theta.shape[1], ptr[4], P.shape[1], ptr[5],
            Y.ctypes.data_as(dp), bad.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong)),
        )
        if status == -2:
            raise MemoryError("suspopt: the compiled simulation loop ran out of memory.")
        return Y, bad


_LOADED: dict[str, CompiledLoop] = {}


def compiled_loop(step: ca.Function, out: ca.Function, sizes: tuple[int, int, int, int]):
    """Compile (or load from the cache) the driver for ``step`` and ``out``.

    Returns ``None`` when no C compiler is available; raises nothing for a compiler
    failure either (the caller then uses CasADi's virtual machine).
    """
    cc = _compiler()
    if cc is None:
        return None
    nx, nu, nw, ny = sizes
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator("so_loop.c", {"with_header": False})
        cg.add(step)
        cg.add(out)
        cg.generate(tmp + os.sep)
        src = Path(tmp, "so_loop.c").read_text()
    defs = f"#define NX {nx}\n#define NU {nu}\n#define NW {nw}\n#define NY {ny}\n"
    src = src + defs + _DRIVER
    flags = ["-O2", "-shared", "-fPIC", "-fno-math-errno"]
    key = hashlib.sha256((src + " ".join(flags) + ca.CasadiMeta.version()).encode()).hexdigest()
    if key in _LOADED:
        return _LOADED[key]
    folder = cache_dir()
    lib = folder / f"loop_{key[:32]}.so"
    if not lib.exists():
        try:
            folder.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=folder) as tmp:
                c_file = Path(tmp, "loop.c")
                c_file.write_text(src)
                tmp_lib = Path(tmp, "loop.so")
                subprocess.run(
                    [cc, *flags, "-o", str(tmp_lib), str(c_file), "-lm"],
                    check=True,
                    capture_output=True,
                    timeout=300,
                )
                os.replace(tmp_lib, lib)
        except (OSError, subprocess.SubprocessError):
            return None
    loop = CompiledLoop(lib, nx, nu, nw, ny)
    _LOADED[key] = loop
    return loop

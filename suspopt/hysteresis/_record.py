"""Simulated outputs of a Model over a sampled record, as compiled functions of its parameters.

Identification evaluates one model output over a whole measured record for many
parameter vectors (a population of the global search) and, in the refinement, together
with its exact derivatives with respect to the free parameters and initial states. Both
are fixed-step RK4 loops over the record (the integration kernel's
:func:`~suspopt._integrators.rk4_advance` on the model's own ``ode``; disturbances
linear between samples), generated to C and compiled once per model structure by
:func:`suspopt._compile.compiled_loop` (CasADi's virtual machine without a compiler).

The derivatives are the exact sensitivities of the discrete RK4 map: the augmented
state carries S = dx/dtheta, propagated by S+ = (d step/d x) S + d step/d theta, so the
Jacobian of the simulated output is exact for the simulation actually run, which is what
a Gauss-Newton method needs.

A velocity disturbance listed in ``rate_from`` is taken over each interval as the
difference quotient of its displacement, (q[k+1] - q[k]) / h: the motion is linear
between samples, consistently for q and q'. At the samples (for the outputs) it keeps
its sampled value.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor

import casadi as ca
import numpy as np

from .._compile import compiled_loop
from .._integrators import rk4_advance
from ..models.core import Model

_WORKERS = max(
    1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
)
_POOL: ThreadPoolExecutor | None = None


def _pool() -> ThreadPoolExecutor:
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max_workers=_WORKERS)
    return _POOL


class RecordSimulator:
    """One output of ``model`` over a record, for parameter vectors given at call time.

    Parameters
    ----------
    model : Model
        The model simulated.
    output : str
        The output returned.
    free : sequence of str
        Parameters whose sensitivities :meth:`sensitivities` returns.
    free_x0 : sequence of str
        Initial states whose sensitivities it returns after those.
    substeps : int
        RK4 steps per sample interval.
    rate_from : mapping of str to str
        Velocity disturbance -> displacement disturbance (see the module docstring).
    """

    def __init__(
        self,
        model: Model,
        output: str,
        free: Sequence[str],
        *,
        free_x0: Sequence[str] = (),
        substeps: int = 1,
        rate_from: Mapping[str, str] | None = None,
    ) -> None:
        self.model = model
        self.iy = model.output_names.index(output)
        self.ifree = [model.param_names.index(n) for n in free]
        self.ix0 = [model.state_names.index(n) for n in free_x0]
        self.ns = len(self.ifree) + len(self.ix0)
        rate = [
            (model.disturbance_names.index(v), model.disturbance_names.index(q))
            for v, q in (rate_from or {}).items()
        ]
        self._plain = self._build(int(substeps), rate, sens=False)
        self._sens = self._build(int(substeps), rate, sens=True)

    # ------------------------------------------------------------------- build
    def _build(self, substeps: int, rate, *, sens: bool):
        m = self.model
        nx, ns = m.nx, self.ns
        w0, w1, h = ca.SX.sym("w0", m.nw), ca.SX.sym("w1", m.nw), ca.SX.sym("h")
        x = ca.SX.sym("x", nx)
        xk = rk4_advance(m.ode, x, m.u, w0, w1, h, m.p, substeps, rate)
        y = m.y[self.iy]
        if not sens:
            step = ca.Function("so_step", [x, m.u, w0, w1, h, m.p], [ca.densify(xk)])
            out = ca.Function("so_out", [m.x, m.u, m.w, m.p], [ca.densify(y)])
            sizes = (nx, m.nu, m.nw, 1)
            return step, out, compiled_loop(step, out, sizes), sizes
        xa = ca.SX.sym("xa", nx * (1 + ns))
        xs, S = xa[:nx], ca.reshape(xa[nx:], nx, ns)
        xk = ca.substitute(xk, x, xs)
        pad = ca.SX.zeros(nx, len(self.ix0))
        jp = ca.jacobian(xk, m.p)[:, self.ifree] if self.ifree else ca.SX.zeros(nx, 0)
        S_next = ca.jacobian(xk, xs) @ S + ca.horzcat(jp, pad)
        step = ca.Function(
            "so_step",
            [xa, m.u, w0, w1, h, m.p],
            [ca.densify(ca.vertcat(xk, ca.reshape(S_next, -1, 1)))],
        )
        ys = ca.substitute(y, m.x, xs)
        jyp = ca.jacobian(ys, m.p)[:, self.ifree] if self.ifree else ca.SX.zeros(1, 0)
        dy = ca.jacobian(ys, xs) @ S + ca.horzcat(jyp, ca.SX.zeros(1, len(self.ix0)))
        out = ca.Function("so_out", [xa, m.u, m.w, m.p], [ca.densify(ca.vertcat(ys, dy.T))])
        sizes = (nx * (1 + ns), m.nu, m.nw, 1 + ns)
        return step, out, compiled_loop(step, out, sizes), sizes

    # --------------------------------------------------------------------- run
    @staticmethod
    def _run(built, x0, W, H, p):
        step, out, loop, (nx, nu, nw, ny) = built
        N = H.size
        U = np.zeros((N + 1, nu))
        if loop is not None:
            X, Y, bad = loop(x0, U, W, H, p, p)
            return Y, bad
        sim = step.mapaccum("sim", N)
        Xs = np.array(sim(x0, U[:-1].T, W[:-1].T, W[1:].T, H[None, :], ca.repmat(ca.DM(p), 1, N)))
        X = np.hstack([np.asarray(x0, dtype=float)[:, None], Xs.reshape(nx, N)])
        finite = np.all(np.isfinite(X), axis=0)
        bad = -1 if finite.all() else int(np.argmin(finite))
        Y = np.array(out.map(N + 1)(X, U.T, W.T, ca.repmat(ca.DM(p), 1, N + 1)))
        return Y.reshape(ny, N + 1).T, bad

    def output(self, p: np.ndarray, x0: np.ndarray, W: np.ndarray, H: np.ndarray) -> np.ndarray:
        """The output over the record, shape (n,); NaN from the first non-finite state on.

        ``p``: full parameter vector; ``x0``: initial state; ``W``: disturbances,
        shape (n, n_dist); ``H``: sample intervals [s], shape (n - 1,).
        """
        Y, bad = self._run(self._plain, np.asarray(x0, float), W, H, np.asarray(p, float))
        y = Y[:, 0].copy()
        if bad >= 0:
            y[bad:] = np.nan
        return y

    def outputs(self, P: np.ndarray, X0: np.ndarray, W: np.ndarray, H: np.ndarray) -> np.ndarray:
        """:meth:`output` for many parameter vectors (rows of ``P``), shape (S, n).

        One call into the compiled batch loop per chunk, the chunks on all cores.
        """
        P = np.asarray(P, dtype=float)
        X0 = np.asarray(X0, dtype=float)
        lib = self._plain[2]
        if lib is None:
            return np.stack([self.output(P[i], X0[i], W, H) for i in range(P.shape[0])])
        U = np.zeros((H.size + 1, self.model.nu))
        chunks = np.array_split(np.arange(P.shape[0]), min(P.shape[0], _WORKERS))

        def run(idx):
            Y, bad = lib.batch(X0[idx], U, W, H, P[idx], P[idx])
            Y = Y[:, :, 0]
            for j, b in enumerate(bad):
                if b >= 0:
                    Y[j, b:] = np.nan
            return Y

        if len(chunks) == 1:
            return run(chunks[0])
        return np.vstack(list(_pool().map(run, chunks)))

    def sensitivities(self, p: np.ndarray, x0: np.ndarray, W: np.ndarray, H: np.ndarray):
        """The output, shape (n,), and its exact Jacobian, shape (n, n_free + n_free_x0)."""
        nx = self.model.nx
        xa0 = np.zeros(nx * (1 + self.ns))
        xa0[:nx] = x0
        for j, i in enumerate(self.ix0):  # d x0 / d x0[i] = e_i
            xa0[nx + (len(self.ifree) + j) * nx + i] = 1.0
        Y, bad = self._run(self._sens, xa0, W, H, np.asarray(p, float))
        if bad >= 0:
            Y = Y.copy()
            Y[bad:] = np.nan
        return Y[:, 0], Y[:, 1:]

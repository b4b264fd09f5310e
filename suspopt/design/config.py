"""Settings of the design NLPs: :class:`DesignConfig` and suspopt's IPOPT options.

:class:`DesignConfig` sets the starts, the transcription and IPOPT of
:func:`suspopt.design.optimize` (and :class:`~suspopt.design.DesignProblem`,
:func:`~suspopt.design.pareto`, :func:`~suspopt.design.sweep`);
:func:`suspopt.design.optimize_time_domain` takes IPOPT options only, checked by the
same ``check_ipopt_options`` and merged over the same ``IPOPT_DEFAULTS``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .._validation import one_of
from .._validation import seed as checked_seed
from .results import frozen_map

# check_ipopt_options and IPOPT_DEFAULTS serve both design front doors, not users.
__all__ = ["DesignConfig"]

#: IPOPT defaults of suspopt (overridden by DesignConfig.solver_options and by the
#: solver_options of optimize_time_domain).
IPOPT_DEFAULTS = {"print_level": 0, "sb": "yes", "tol": 1e-10, "max_iter": 300}
#: The options of ``solver_options`` the SLSQP solver reads.
_SLSQP_KEYS = ("max_iter", "tol")


@dataclass(frozen=True, kw_only=True)
class DesignConfig:
    """Settings of the design NLP.

    Parameters
    ----------
    n_starts : int
        Starting points, >= 1 (default 4): the model's values clipped into the box (or
        ``x0``), then a Latin hypercube of the box drawn with ``seed``. The best
        converged solution is reported.
    seed : int
        Seed of the Latin hypercube (default 0), for reproducible starts.
    method : {"auto", "covariance", "psd"}
        RMS transcription: ``"covariance"`` (one road input; Lyapunov equation in the
        NLP), ``"psd"`` (PSD integral on ``n_freq`` frequencies; any vehicle) or
        ``"auto"`` (covariance where it applies).
    n_freq : int
        Frequencies of the PSD objective, >= 100 (default 400; log-spaced over the road
        band at the speed).
    derivatives : {"modal", "symbolic"}
        How the quantities and their derivatives are evaluated (default ``"modal"``).
        ``"modal"``: numerically at each iterate, with exact gradients from the model's
        symbolic dA/dp, dB/dp, dC/dp, dD/dp and one eigendecomposition of A per evaluation
        (:mod:`suspopt.design.modal`; direct solves where A is defective), and IPOPT with a
        limited-memory Hessian. ``"symbolic"``: the whole analysis as one CasADi graph,
        IPOPT with its exact Hessian (slower to build and per iteration; the same optimum).
    solver : {"auto", "slsqp", "ipopt"}
        The NLP solver (default ``"auto"``: SLSQP with ``derivatives="modal"``, IPOPT
        with ``"symbolic"``). ``"slsqp"``: scipy's SLSQP with the exact gradients (a
        quasi-Newton SQP; few iterations and little overhead on these small problems);
        its exit is reported in IPOPT's words where it means the same (``Solve_Succeeded``,
        ``Maximum_Iterations_Exceeded``), else as ``"SLSQP: <message>"``, and the
        multipliers are fitted to the KKT conditions at the optimum with the exact
        gradients. ``"ipopt"``: IPOPT through CasADi.
    stop_after_same : int
        Stop the multi-start early, >= 0 (default 2): once this many converged feasible
        starts have reached the best design found so far (every variable within 1e-6 of
        its box span, the objective within 1e-8 relative), the remaining starts are not
        solved (their :class:`~suspopt.design.StartRecord` says ``"Skipped: the same
        optimum was reached by N starts"``, ``success=False``, ``iterations=0``, ``x``
        its start). The starts run in order (the model's values first), so the reported
        optimum is the best of the starts solved. ``0``: solve every start.
    verify : bool
        Re-evaluate the optimum with :func:`suspopt.linear.rms` (scipy) and the model's
        static loads and raise :class:`~suspopt.SolverError` if any quantity differs by
        more than 1e-6 relative or the vehicle is not stable (default True).
    solver_options : dict
        IPOPT options by IPOPT's own names (``{"tol": 1e-8, "max_iter": 100}``); unknown
        names raise ``ValueError``. Defaults: print_level 0, tol 1e-10, max_iter 300.
        SLSQP takes ``max_iter`` and ``tol`` (its ``ftol`` on the scaled objective is
        ``tol / 100``); another IPOPT option needs ``solver="ipopt"``.
        With ``derivatives="modal"`` IPOPT takes a limited-memory Hessian (an exact one
        needs ``derivatives="symbolic"``).

    Examples
    --------
    >>> DesignConfig(n_starts=2, solver_options={"max_iter": 50}).n_starts
    2
    """

    n_starts: int = 4
    seed: int = 0
    method: str = "auto"
    n_freq: int = 400
    derivatives: str = "modal"
    solver: str = "auto"
    stop_after_same: int = 2
    verify: bool = True
    solver_options: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        w = "DesignConfig"
        for name, lo in (("n_starts", 1), ("n_freq", 100), ("stop_after_same", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                raise ValueError(f"{w}: {name} must be an integer >= {lo}; got {v!r}.")
            object.__setattr__(self, name, int(v))
        object.__setattr__(self, "seed", checked_seed(w, self.seed, allow_none=False))
        one_of(w, "method", self.method, ("auto", "covariance", "psd"))
        one_of(w, "derivatives", self.derivatives, ("modal", "symbolic"))
        one_of(w, "solver", self.solver, ("auto", "slsqp", "ipopt"))
        if not isinstance(self.verify, bool):
            raise TypeError(f"{w}: verify must be True or False; got {self.verify!r}.")
        if not isinstance(self.solver_options, Mapping):
            raise TypeError(
                f"{w}: solver_options must be a dict of IPOPT options; got "
                f"{type(self.solver_options).__name__}."
            )
        opts = dict(self.solver_options)
        for k in opts:
            if not isinstance(k, str):
                raise TypeError(f"{w}: solver_options keys must be IPOPT option names; got {k!r}.")
        check_ipopt_options(w, opts)
        if self.derivatives == "modal" and opts.get("hessian_approximation", "") == "exact":
            raise ValueError(
                f"{w}: solver_options hessian_approximation='exact' needs "
                "derivatives='symbolic' (the modal evaluator gives exact first derivatives "
                "and IPOPT a limited-memory Hessian); got derivatives='modal'."
            )
        if self.resolved_solver() == "slsqp":
            other = [k for k in opts if k not in _SLSQP_KEYS]
            if other:
                raise ValueError(
                    f"{w}: solver_options {', '.join(map(repr, other))} apply to IPOPT only; "
                    f"the SLSQP solver takes {', '.join(_SLSQP_KEYS)}: use solver='ipopt' "
                    "for other IPOPT options."
                )
        object.__setattr__(self, "solver_options", frozen_map(opts))

    def resolved_solver(self) -> str:
        """The solver used: ``solver``, or for ``"auto"`` SLSQP (modal) / IPOPT (symbolic)."""
        if self.solver != "auto":
            return self.solver
        return "slsqp" if self.derivatives == "modal" else "ipopt"

    def slsqp_options(self) -> dict:
        """The SLSQP options (scipy names) from ``max_iter`` and ``tol`` (IPOPT's defaults)."""
        merged = {**IPOPT_DEFAULTS, **dict(self.solver_options)}
        return {"maxiter": int(merged["max_iter"]), "ftol": float(merged["tol"]) / 100.0}

    def ipopt_options(self, **extra) -> dict:
        """The ``nlpsol`` options: suspopt's IPOPT defaults, ``solver_options``, ``extra``."""
        merged = {**IPOPT_DEFAULTS, **dict(self.solver_options), **extra}
        return {"print_time": False, **{f"ipopt.{k}": v for k, v in merged.items()}}


def check_ipopt_options(where: str, opts: Mapping[str, object]) -> None:
    """Let IPOPT itself judge the option names (CasADi refuses unknown ones at build).

    Parameters
    ----------
    where : str
        The entry point, first word of the message.
    opts : dict
        IPOPT options by IPOPT's names.

    Raises
    ------
    ValueError
        An option IPOPT does not know or whose value has the wrong type.
    """
    if not opts:
        return
    x = ca.MX.sym("x")
    try:
        ca.nlpsol("check", "ipopt", {"x": x, "f": x**2}, {f"ipopt.{k}": v for k, v in opts.items()})
    except RuntimeError as exc:
        text = str(exc)
        bad = [k for k in opts if f"option: {k}" in text or f"option {k}" in text]
        which = f" {', '.join(map(repr, bad))}" if bad else ""
        raise ValueError(
            f"{where}: solver_options has an unknown or ill-typed IPOPT option{which} "
            f"(names as in the IPOPT documentation, e.g. 'tol', 'max_iter'); got "
            f"{dict(opts)!r}. IPOPT says: {text.splitlines()[-1][:160]}"
        ) from None

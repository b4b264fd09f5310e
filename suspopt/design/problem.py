"""Passive-suspension design as a smooth NLP, built once and solved from several starts.

A :class:`DesignProblem` turns a :class:`~suspopt.models.Model`, a box of decision
parameters, an objective and constraints on random-road RMS quantities (the grammar of
:mod:`suspopt.design.quantities`, read by its :func:`~suspopt.design.quantities.parse_spec`)
into one NLP, built once and solved from several starts; :func:`optimize` is the one-call
front end; its settings are :mod:`suspopt.design.config`, its results
:mod:`suspopt.design.results`.

By default (``DesignConfig(derivatives="modal")``) the quantities and their exact
gradients are evaluated numerically at each iterate by :mod:`suspopt.design.modal` and
the NLP is solved by scipy's SLSQP; the multipliers are fitted to the KKT conditions at
the optimum with the exact gradients. ``derivatives="symbolic"`` writes the whole
analysis as one CasADi graph (``suspopt.design._analysis``) and solves it with IPOPT and
its exact Hessian; ``solver="ipopt"`` puts IPOPT (limited-memory Hessian) on the modal
evaluator through a CasADi callback. Every path reports the same quantities, the same
optimum and the same independent check of it (:meth:`DesignProblem.reference_quantities`).
"""

from __future__ import annotations

import contextlib
import math
import time
import warnings
from collections.abc import Mapping, Sequence

import casadi as ca
import numpy as np

from .._validation import real_scalar
from ..errors import SolverError
from ..linear.spectra import layout_parameters, wheel_layout
from ..linear.spectra import rms as numeric_rms
from ..models.core import Model
from ._analysis import Channel, Road, covariance_variances, psd_variances, white_feedthrough
from ._statics import corner_table, static_expressions
from .config import DesignConfig
from .modal import DenseCall, ModalVariances
from .quantities import RmsQuantities, parse_spec, quantity_names
from .results import ConstraintValue, DesignResult, InfeasibleDesign, StartRecord, frozen_map

__all__ = [
    "ConstraintValue",
    "DesignConfig",
    "DesignProblem",
    "DesignResult",
    "InfeasibleDesign",
    "StartRecord",
    "optimize",
    "quantity_names",
]


# ---------------------------------------------------------------------- problem
class DesignProblem:
    """A passive-design NLP, built once: decision box, quantities, objective, constraints.

    Parameters
    ----------
    model : Model
        A linear vehicle (``model.is_linear``) from :mod:`suspopt.models`; parameters not
        in ``over`` keep the model's values.
    over : dict
        Decision parameters: name -> (lower, upper) [SI units], both admissible values of
        the parameter (``model.param_info``), lower < upper. Geometry that sets the
        wheelbase delays cannot be a decision variable on the PSD path.
    minimize : str or dict
        The objective: a quantity name (module docstring), or a dict quantity -> weight
        for a weighted sum (default ``"body_acc_w"``).
    subject_to : dict, optional
        Constraints: quantity -> limit (an upper limit, > 0), or -> ("<=", limit) /
        (">=", limit) [the quantity's unit]. ``over``, ``minimize`` and ``subject_to``
        follow the rules of :func:`suspopt.design.quantities.parse_spec`.
    road : Road or (str, float), optional
        The road and speed (default ``Road("C", 20.0)``).
    weighting : dict, optional
        ISO 2631-1 weighting per output for ``<output>_w`` (default
        :data:`suspopt.design.DEFAULT_WEIGHTING`).
    config : DesignConfig, optional
        Starts, transcription, derivatives, solver and its options.
    report : sequence of str
        More quantities to evaluate and report (names as in ``subject_to``).

    Examples
    --------
    >>> from suspopt.models import quarter_car, dampers
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    >>> prob = DesignProblem(car, {"cs": (300.0, 6000.0)}, "body_acc_w")
    >>> round(prob.evaluate({"cs": 1500.0})["body_acc_w"], 3)
    1.33
    """

    def __init__(
        self,
        model: Model,
        over: Mapping[str, tuple[float, float]],
        minimize: str | Mapping[str, float] = "body_acc_w",
        subject_to: Mapping[str, object] | None = None,
        road: Road | tuple | None = None,
        *,
        weighting: Mapping[str, str] | None = None,
        config: DesignConfig | None = None,
        report: Sequence[str] = (),
        _evaluation_only: bool = False,
    ) -> None:
        where = "design"
        t0 = time.perf_counter()
        if not isinstance(model, Model):
            raise TypeError(f"{where}: model must be a suspopt Model; got {type(model).__name__}.")
        self.config = config if config is not None else DesignConfig()
        if not isinstance(self.config, DesignConfig):
            raise TypeError(f"{where}: config must be a DesignConfig; got {self.config!r}.")
        self.road = Road.of(road, where)
        self.model = model
        if not model.is_linear:
            raise ValueError(
                f"{where}: model {model.name!r} is not linear in its states (a nonlinear "
                "damper law); the RMS objectives need a linear model: replace the damper by "
                "its statistical linearisation (suspopt.linear.equivalent_linearisation)."
            )
        self._vocabulary = RmsQuantities.of(where, model, weighting)
        self.weighting = self._vocabulary.weighting
        spec = parse_spec(
            where, self._vocabulary, over, minimize, subject_to, allow_empty_over=_evaluation_only
        )
        self.names = spec.names
        self.lower = spec.lower
        self.upper = spec.upper
        if spec.objective is not None:
            self.objective_name = spec.objective
        else:
            self.objective_name = " + ".join(f"{v:g}*{k}" for k, v in spec.weights.items())
        self.objective = frozen_map(spec.weights)
        self.constraints = spec.constraints
        # --- quantities: objective terms, constraints, then every RMS channel they need
        if isinstance(report, str):
            raise TypeError(
                f"{where}: report must be a sequence of quantity names; got {report!r}."
            )
        extra = [n for key in report for n in self._vocabulary.resolve(where, "report", key)]
        qnames = list(dict.fromkeys([*spec.weights, *(c[0] for c in spec.constraints), *extra]))
        self.quantities = tuple(qnames)
        self.units = {q: self._vocabulary.unit(q) for q in qnames}
        # --- transcription
        lay = wheel_layout(model) if model.layout is not None else None
        single = lay is not None and len(lay.labels) == 1
        method = self.config.method
        if method == "auto":
            method = "covariance" if single else "psd"
        if method == "covariance" and not single:
            raise ValueError(
                f"{where}: method='covariance' needs one road input; model {model.name!r} has "
                f"{len(lay.labels) if lay else 0} wheels with wheelbase delays: use method='psd'."
            )
        if lay is None:
            raise ValueError(
                f"{where}: model {model.name!r} declares no wheel layout (declare it with "
                "ModelBuilder.wheels when building the model)."
            )
        if method == "psd":
            # the parameters that set the wheelbase delays and the track: fixed on the PSD path
            geo = [k for k in layout_parameters(model) if k in self.names]
            if geo:
                raise ValueError(
                    f"{where}: {', '.join(geo)} set the wheelbase delays of the road input and "
                    "cannot be decision parameters of the PSD objective; fix them in the model."
                )
        self.method = method
        self.solver = self.config.resolved_solver()
        self._layout = lay
        self._layout_fixed = not any(k in self.names for k in layout_parameters(model))
        self._build(model)
        self.build_time_s = time.perf_counter() - t0

    # ------------------------------------------------------------------ build
    def _build(self, model: Model) -> None:
        kinds = {q: self._vocabulary.kind(q) for q in self.quantities}
        self._kinds = kinds
        channels: dict[str, Channel] = {}
        for k in kinds.values():
            if k[0] in ("rms", "rel"):
                channels[k[1].name] = k[1]
            elif k[0] == "damage":
                for key in k[1]:
                    channels[key] = Channel(key, key, None)
        chans = list(channels.values())
        self._chans = chans
        self._channels = tuple(c.name for c in chans)
        self._feed = None
        if chans and self.method == "covariance":
            feed = white_feedthrough(model, chans)
            self._feed = DenseCall(ca.Function("feed", [model.p], [ca.densify(feed(model.p))]))
        # the quantities as expressions of the channels' variances and the parameters: one
        # assembly for the numeric (modal) and the symbolic evaluation
        ch_index = {c.name: i for i, c in enumerate(chans)}
        var = ca.SX.sym("var", len(chans))
        rms_ch = {c.name: ca.sqrt(var[i]) for i, c in enumerate(chans)}
        stat_sx = static_expressions(model) if corner_table(model) else {}
        stat_keys = list(model.static) + list(stat_sx)
        stat_vec = ca.vertcat(*model.static.values(), *stat_sx.values(), 0)
        stat = {k: stat_vec[i] for i, k in enumerate(stat_keys)}
        exprs = []
        for q in self.quantities:
            k = kinds[q]
            if k[0] == "rms":
                exprs.append(rms_ch[k[1].name])
            elif k[0] == "rel":
                exprs.append(rms_ch[k[1].name] / stat[k[2]])
            elif k[0] == "damage":
                num, den = 0, 0
                for key in k[1]:
                    P4 = stat[key] ** 4
                    dlc2 = var[ch_index[key]] / stat[key] ** 2
                    num += P4 * (1 + 6 * dlc2 + 3 * dlc2**2)
                    den += P4
                exprs.append(num / den)
            else:
                exprs.append(stat[k[1]])
        self._assemble = ca.Function("assemble", [var, model.p], [ca.vertcat(*exprs)])
        # physical decision vector -> full parameter vector
        self._p_default = model.param_values()
        idx = [model.param_names.index(n) for n in self.names]
        self._idx = idx
        sel = np.zeros((model.p.numel(), len(idx)))
        base = self._p_default.copy()
        for j, i in enumerate(idx):
            sel[i, j] = 1.0
            base[i] = 0.0
        self._base, self._sel = base, sel
        self._w_obj = np.array([self.objective.get(q, 0.0) for q in self.quantities])
        self._solvers: dict[bool, ca.Function] = {}
        self._latin: tuple | None = None  # (seed, count), the starts after the first
        self._symbolic: dict | None = None
        # the last evaluations by the bytes of x: a solver asks for the value and the
        # gradient at one point separately, the checks after a solve revisit its optimum
        self._cache: dict[bytes, tuple] = {}
        if self.config.derivatives == "modal":
            x = ca.SX.sym("x", len(idx))
            q_x = self._assemble(var, ca.DM(base) + ca.DM(sel) @ x)
            self._q_parts = DenseCall(
                ca.Function(
                    "q_parts",
                    [x, var],
                    [ca.densify(e) for e in (q_x, ca.jacobian(q_x, x), ca.jacobian(q_x, var))],
                )
            )
            self._modal = (
                ModalVariances(model, chans, self.road, idx, self.method, self.n_freq, self._layout)
                if chans
                else None
            )
        else:
            self._build_symbolic()

    @property
    def n_freq(self) -> int:
        """Frequencies across the band of the PSD integral (``config.n_freq``)."""
        return self.config.n_freq

    def _build_symbolic(self) -> dict:
        """The CasADi graph of the quantities (exact Hessians; sweeps map it over designs)."""
        if self._symbolic is not None:
            return self._symbolic
        model, chans = self.model, self._chans
        p = ca.MX.sym("p", model.p.numel())
        if chans:
            if self.method == "covariance":
                var_fn, _ = covariance_variances(model, chans, self.road)
            else:
                var_fn = psd_variances(model, chans, self.road, self.n_freq, self._layout)
            var = var_fn(p)
        else:
            var = ca.MX(0, 1)
        q_of_p = ca.Function("quantities", [p], [self._assemble(var, p)])
        x = ca.MX.sym("x", len(self._idx))
        q_x = q_of_p(ca.DM(self._base) + ca.DM(self._sel) @ x)
        self._symbolic = {
            "q_of_p": q_of_p,
            "q": ca.Function("q", [x], [q_x]),
            "jac": ca.Function("jac_q", [x], [ca.jacobian(q_x, x)]),
        }
        return self._symbolic

    @property
    def _q_of_p(self) -> ca.Function:
        """``quantities(p)``: the symbolic graph of every quantity of the full parameters."""
        return self._build_symbolic()["q_of_p"]

    def _evaluate(self, x: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """Quantities (nq,) and, if asked, their Jacobian (nq, n_decision) at ``x``."""
        x = np.asarray(x, dtype=float).ravel()
        key = x.tobytes()
        c = self._cache.get(key)
        if c is not None and (c[1] is not None or not jacobian):
            return c
        if self._symbolic is not None and self.config.derivatives == "symbolic":
            s = self._symbolic
            q = np.asarray(s["q"](x), dtype=float).ravel()
            J = np.asarray(s["jac"](x), dtype=float) if jacobian else None
        else:
            p = self._p_default.copy()
            p[self._idx] = x
            if self._modal is None:
                var, dvar = np.zeros(0), np.zeros((0, x.size))
            else:
                var, dvar = self._modal(p, jacobian)
            q, qx, qv = self._q_parts(x, var)
            q = q.ravel()
            J = qx + qv @ dvar if jacobian else None
        if len(self._cache) >= _CACHE_SIZE:
            del self._cache[next(iter(self._cache))]  # the oldest
        self._cache[key] = (q, J)
        return q, J

    def _q(self, x) -> np.ndarray:
        # the modal evaluator's gradient costs a fraction of its value, and a solver asks
        # for it at nearly every point it evaluates: compute both at once
        return self._evaluate(x, self.config.derivatives == "modal")[0]

    def _jac(self, x) -> np.ndarray:
        return self._evaluate(x, True)[1]

    def _nlp(self) -> dict:
        """The scaled NLP: z in [0, 1]; parameters: objective weights, f_ref, constraint scales."""
        nq = len(self.quantities)
        z = ca.MX.sym("z", len(self._idx))
        wobj = ca.MX.sym("wobj", nq)
        fref = ca.MX.sym("fref")
        gscale = ca.MX.sym("gscale", nq)
        xz = ca.DM(self.lower) + ca.DM(self.upper - self.lower) * z
        if self.config.derivatives == "modal":
            self._callback = _QuantityCallback(self, len(self._idx), nq)
            qz = self._callback(xz)
        else:
            s = self._build_symbolic()
            qz = s["q_of_p"](ca.DM(self._base) + ca.DM(self._sel) @ xz)
        return {
            "x": z,
            "p": ca.vertcat(wobj, fref, gscale),
            "f": ca.dot(wobj, qz) / fref,
            "g": qz / gscale,
        }

    def _solver(self, warm: bool) -> ca.Function:
        if warm not in self._solvers:
            extra = (
                {
                    "warm_start_init_point": "yes",
                    "warm_start_bound_push": 1e-9,
                    "warm_start_mult_bound_push": 1e-9,
                    "mu_init": 1e-6,
                }
                if warm
                else {}
            )
            if self.config.derivatives == "modal":
                extra["hessian_approximation"] = "limited-memory"
            self._solvers[warm] = ca.nlpsol(
                "design", "ipopt", self._nlp(), self.config.ipopt_options(**extra)
            )
        return self._solvers[warm]

    def __getstate__(self):
        raise TypeError(
            "DesignProblem holds CasADi solvers and a Model and is not pickled; send the "
            "model and the arguments to the worker and build the problem there."
        )

    # ------------------------------------------------------------ evaluation
    def _x(self, params: Mapping[str, float] | None, where: str) -> np.ndarray:
        x = self._p_default[self._idx].copy()
        if params:
            for k, v in params.items():
                if k not in self.names:
                    raise ValueError(
                        f"{where}: {k!r} is not a decision parameter; decision parameters: "
                        f"{', '.join(self.names)}."
                    )
                x[self.names.index(k)] = real_scalar(where, k, v)
        return x

    def _check_feed(self, x: np.ndarray, where: str) -> None:
        if self._feed is None:
            return
        p = self._p_default.copy()
        p[self._idx] = x
        d = self._feed(p)[0].ravel()
        bad = [c for c, v in zip(self._channels, d, strict=True) if abs(v) > 0]
        if bad:
            raise ValueError(
                f"{where}: {', '.join(bad)} has a direct white road-velocity term (tyre "
                "damping ct > 0): its RMS is infinite on the white-velocity road of the "
                "covariance objective; set ct = 0 or use DesignConfig(method='psd')."
            )

    def evaluate(self, params: Mapping[str, float] | None = None) -> dict[str, float]:
        """Every quantity of the problem at a design.

        Parameters
        ----------
        params : dict, optional
            Values of decision parameters [SI units]; the others keep the model's values.

        Returns
        -------
        dict
            Quantity name -> value [SI units].
        """
        x = self._x(params, "DesignProblem.evaluate")
        self._check_feed(x, "DesignProblem.evaluate")
        q = np.asarray(self._q(x), dtype=float).ravel()
        return dict(zip(self.quantities, q.tolist(), strict=True))

    def gradient(
        self, params: Mapping[str, float] | None = None, quantity: str | None = None
    ) -> dict[str, float]:
        """Exact derivative of the objective (or of one quantity) by each decision parameter.

        Parameters
        ----------
        params : dict, optional
            Decision parameter values [SI units] (default: the model's).
        quantity : str, optional
            A quantity of the problem (default: the objective).

        Returns
        -------
        dict
            Parameter name -> derivative [quantity unit per parameter unit].
        """
        x = self._x(params, "DesignProblem.gradient")
        J = np.asarray(self._jac(x), dtype=float)
        if quantity is None:
            row = self._w_obj @ J
        else:
            if quantity not in self.quantities:
                raise ValueError(
                    f"DesignProblem.gradient: unknown quantity {quantity!r}; available: "
                    f"{', '.join(self.quantities)}."
                )
            row = J[self.quantities.index(quantity)]
        return dict(zip(self.names, row.tolist(), strict=True))

    def objective_value(self, q: Mapping[str, float]) -> float:
        """The objective from quantity values: the weighted sum Σ_k w_k q_k.

        Parameters
        ----------
        q : Mapping[str, float]
            Quantity name -> value [SI units], with at least the quantities of the
            objective (the problem's ``objective``: name -> weight).

        Returns
        -------
        float
            The objective's value, in the quantities' units times their weights.
        """
        return float(sum(w * q[k] for k, w in self.objective.items()))

    def reference_quantities(self, params: Mapping[str, float] | None = None) -> dict:
        """The problem's quantities computed independently of the NLP's graph.

        RMS values from :func:`suspopt.linear.rms` (scipy Lyapunov or the numpy PSD
        integral on the same grid), static loads from :meth:`Model.static_loads`.

        Parameters
        ----------
        params : dict, optional
            Decision parameter values [SI units].

        Returns
        -------
        dict
            Quantity name -> value [SI units].
        """
        x = self._x(params, "DesignProblem.reference_quantities")
        model = self.model
        full = dict(zip(model.param_names, self._p_default.tolist(), strict=True))
        full.update(zip(self.names, x.tolist(), strict=True))
        return self._reference(full, model.linearize(params=full))

    def _reference(self, full: dict, ss) -> dict:
        """reference_quantities at the full parameters ``full``, linearised as ``ss``."""
        model, r = self.model, self.road
        kw = dict(level=r.level, Gd0=r.Gd0, band=r.band)
        if self.method == "psd":
            kw.update(method="psd", n_freq=self.config.n_freq)
        else:
            kw.update(method="covariance")
        outs = []  # only the outputs the quantities need: rms of a smaller system
        for q in self.quantities:
            k = self._kinds[q]
            if k[0] in ("rms", "rel"):
                outs.append(k[1].output)
            elif k[0] == "damage":
                outs.extend(k[1])
        outs = list(dict.fromkeys(outs))
        R = {}
        if outs:
            sub = ss.subsystem(outputs=outs)
            wts = {o: w for o, w in self.weighting.items() if o in outs}
            # the layout at the defaults unless a decision parameter moves the wheels
            lay = self._layout if self._layout_fixed else wheel_layout(model, full)
            R = numeric_rms(sub, r.road_class, r.speed_mps, weighting=wts, layout=lay, **kw)
        needs_loads = any(self._kinds[q][0] != "rms" for q in self.quantities)
        loads = model.static_loads(full) if needs_loads else {}
        out = {}
        for q in self.quantities:
            k = self._kinds[q]
            if k[0] == "rms":
                out[q] = R[k[1].name]
            elif k[0] == "rel":
                out[q] = R[k[1].name] / loads[k[2]]
            elif k[0] == "damage":
                P4 = np.array([loads[key] ** 4 for key in k[1]])
                dlc = np.array([R[key] / loads[key] for key in k[1]])
                out[q] = float(np.sum(P4 * (1 + 6 * dlc**2 + 3 * dlc**4)) / np.sum(P4))
            else:
                corner = k[1].partition("[")[2].rstrip("]") or None
                spring, _, tyre, key = corner_table(model)[corner]
                Fs = loads[key] - _unsprung_weight(model, corner, full)
                if k[1].startswith("static_deflection"):
                    out[q] = Fs / full[spring]
                else:
                    K = full[spring] * full[tyre] / (full[spring] + full[tyre])
                    out[q] = math.sqrt(K * full["g"] / Fs) / (2 * math.pi)
        return out

    # ---------------------------------------------------------------- solving
    def _scaled(self, x: np.ndarray) -> np.ndarray:
        return (np.asarray(x, dtype=float) - self.lower) / (self.upper - self.lower)

    def _physical(self, z) -> np.ndarray:
        x = self.lower + (self.upper - self.lower) * np.asarray(z, dtype=float).ravel()
        return np.clip(x, self.lower, self.upper)  # IPOPT relaxes bounds by ~1e-8

    def _bounds(self, cons: Sequence[tuple[str, str, float]]):
        nq = len(self.quantities)
        lbg, ubg = np.full(nq, -np.inf), np.full(nq, np.inf)
        for name, op, v in cons:
            i = self.quantities.index(name)
            if op == "<=":
                ubg[i] = min(ubg[i], v)
            else:
                lbg[i] = max(lbg[i], v)
        return lbg, ubg

    def _solve_once(
        self,
        x0: np.ndarray,
        wobj: np.ndarray,
        cons: Sequence[tuple[str, str, float]],
        *,
        warm: tuple[np.ndarray, np.ndarray] | None = None,
        fref: float | None = None,
    ) -> dict:
        """One solve (SLSQP or IPOPT); returns raw numbers in physical units."""
        modal = getattr(self, "_modal", None)
        with modal.single_thread() if modal is not None else contextlib.nullcontext():
            return self._solve_in_thread(x0, wobj, cons, warm=warm, fref=fref)

    def _solve_in_thread(self, x0, wobj, cons, *, warm, fref) -> dict:
        x0 = np.clip(np.asarray(x0, dtype=float), self.lower, self.upper)
        q0 = np.asarray(self._q(x0), dtype=float).ravel()
        if not np.all(np.isfinite(q0)):
            raise SolverError(
                "design: the quantities are not finite at the start "
                f"{dict(zip(self.names, x0.tolist(), strict=True))} (is the vehicle stable "
                "there? keep damping bounds > 0)."
            )
        if fref is None:
            fref = abs(float(wobj @ q0)) or 1.0
        gscale = np.where(np.abs(q0) > 0, np.abs(q0), 1.0)
        for name, _, v in cons:
            i = self.quantities.index(name)
            if v != 0:
                gscale[i] = abs(v)
        if self.solver == "slsqp":
            return self._slsqp(x0, wobj, cons, fref, gscale)
        lbg, ubg = self._bounds(cons)
        args = dict(
            x0=self._scaled(x0),
            p=np.concatenate([wobj, [fref], gscale]),
            lbx=0.0,
            ubx=1.0,
            lbg=lbg / gscale,
            ubg=ubg / gscale,
        )
        if warm is not None:
            args["lam_x0"], args["lam_g0"] = warm
        solver = self._solver(warm is not None)
        t = time.perf_counter()
        try:
            sol = solver(**args)
        except RuntimeError as exc:  # an evaluation error inside IPOPT
            return {
                "success": False,
                "status": f"error: {str(exc).splitlines()[-1][:120]}",
                "x": x0,
                "x0": x0,
                "iterations": 0,
                "time_s": time.perf_counter() - t,
                "f": math.nan,
            }
        dt = time.perf_counter() - t
        st = solver.stats()
        x = self._physical(sol["x"])
        f_x = float(wobj @ np.asarray(self._q(x), dtype=float).ravel())
        span = self.upper - self.lower
        lam_g = np.asarray(sol["lam_g"], dtype=float).ravel() * fref / gscale
        lam_x = np.asarray(sol["lam_x"], dtype=float).ravel() * fref / span
        return {
            "success": bool(st["success"]),
            "status": str(st["return_status"]),
            "iterations": int(st["iter_count"]),
            "time_s": dt,
            "x0": x0,
            "x": x,
            "f": f_x,
            "lam_g": lam_g,
            "lam_x": lam_x,
            "lam_g_raw": np.asarray(sol["lam_g"], dtype=float).ravel(),
            "lam_x_raw": np.asarray(sol["lam_x"], dtype=float).ravel(),
            "fref": fref,
        }

    def _slsqp(self, x0, wobj, cons, fref, gscale) -> dict:
        """One SLSQP solve with exact gradients, on the same scaled problem as IPOPT's.

        Minimises w·q / f_ref over z in [0, 1]; each constraint is s (v - q) / g_scale >= 0
        (s = +1 for '<=', -1 for '>='). The multipliers are those of the KKT conditions at
        the solution, ∇f + Σ λ ∇q + λ_x = 0 in physical units, fitted by least squares on
        the active constraints and bounds with the exact gradients.
        """
        lo, span = self.lower, self.upper - self.lower
        ci = np.array([self.quantities.index(c[0]) for c in cons], dtype=int)
        lim = np.array([c[2] for c in cons], dtype=float)
        sgn = np.array([1.0 if c[1] == "<=" else -1.0 for c in cons])
        gs = gscale[ci] if len(cons) else np.zeros(0)
        opts = self.config.slsqp_options()

        gfac = -(sgn / gs)[:, None]
        last: dict[bytes, tuple] = {}

        def at(z) -> tuple:
            """(f, df, g, dg) at z, from one evaluation: SLSQP asks for each separately."""
            z = np.asarray(z, dtype=float)
            key = z.tobytes()
            r = last.get(key)
            if r is None:
                qz, Jz = self._evaluate(lo + span * z, True)
                fz = float(wobj @ qz) / fref
                gz = sgn * (lim - qz[ci]) / gs
                r = (
                    fz if math.isfinite(fz) else 1e300,
                    (wobj @ Jz) * span / fref,
                    gz if np.isfinite(gz).all() else np.full(len(ci), -1e300),
                    gfac * Jz[ci] * span[None, :],
                )
                last.clear()
                last[key] = r
            return r

        def f(z):
            return at(z)[0]

        def df(z):
            return at(z)[1]

        def g(z):
            return at(z)[2]

        def dg(z):
            return at(z)[3]

        import scipy.optimize  # lazy: only this solver needs it

        constraints = [{"type": "ineq", "fun": g, "jac": dg}] if len(cons) else []
        t = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            sol = scipy.optimize.minimize(
                f,
                self._scaled(x0),
                jac=df,
                method="SLSQP",
                bounds=[(0.0, 1.0)] * len(lo),
                constraints=constraints,
                options=opts,
            )
        dt = time.perf_counter() - t
        z = np.asarray(sol.x, dtype=float)
        z = np.where(z < 1e-10, 0.0, np.where(z > 1.0 - 1e-10, 1.0, z))  # on a bound: on it
        x = self._physical(z)
        qx, Jx = self._evaluate(x, True)
        f_x = float(wobj @ qx)
        lam_g, lam_x, kkt = self._kkt_multipliers(x, qx, Jx, wobj, cons)
        mode = int(sol.status)
        if mode == 8 and kkt:
            # "positive directional derivative in the line search": no descent left within
            # rounding; a KKT point by the exact gradients (checked) is the solution
            mode = 0
        status = _SLSQP_STATUS.get(mode, f"SLSQP: {sol.message}")
        success = mode == 0 and math.isfinite(f_x)
        return {
            "success": success,
            "status": status,
            "iterations": int(sol.nit),
            "time_s": dt,
            "x0": x0,
            "x": x,
            "f": f_x,
            "lam_g": lam_g,
            "lam_x": lam_x,
            "lam_g_raw": lam_g * gscale / fref,
            "lam_x_raw": lam_x * span / fref,
            "fref": fref,
        }

    def _kkt_multipliers(self, x, q, J, wobj, cons) -> tuple[np.ndarray, np.ndarray, bool]:
        """Multipliers of the active constraints and bounds: ∇f + Jᵀλ + λ_x = 0 (lstsq).

        Also whether x is a KKT point: the residual on the free parameters within 1e-6 of
        the gradients' size, every multiplier of the right sign, the constraints met.
        """
        nq = len(self.quantities)
        lam_g, lam_x = np.zeros(nq), np.zeros(len(x))
        if not (np.all(np.isfinite(J)) and np.all(np.isfinite(q))):
            return lam_g, lam_x, False
        span = self.upper - self.lower
        at_bound = (x - self.lower <= 1e-7 * span) | (self.upper - x <= 1e-7 * span)
        grad = wobj @ J
        active = [
            self.quantities.index(name)
            for name, _, v in cons
            if abs(q[self.quantities.index(name)] - v) <= 1e-6 * max(abs(v), 1e-300)
        ]
        active = list(dict.fromkeys(active))
        free = ~at_bound
        if active and free.any():
            A = J[active][:, free].T  # (n_free, n_active)
            lam, *_ = np.linalg.lstsq(A, -grad[free], rcond=None)
            lam_g[active] = lam
        full = grad + lam_g @ J
        lam_x = np.where(at_bound, -full, 0.0)
        scale = np.abs(grad).max() + np.abs(lam_g @ J).max() + 1e-300
        ok = bool(np.all(np.abs(full[free]) <= 1e-6 * scale))
        for name, op, _ in cons:
            lam = lam_g[self.quantities.index(name)]
            ok &= (lam >= -1e-9 * scale) if op == "<=" else (lam <= 1e-9 * scale)
        at_lo = x - self.lower <= 1e-7 * span
        ok &= bool(np.all(lam_x[at_lo] <= 1e-9 * scale) and np.all(lam_x[~at_lo] >= -1e-9 * scale))
        ok &= self._violation(x, cons) <= 1e-6
        return lam_g, lam_x, ok

    def _violation(self, x: np.ndarray, cons) -> float:
        q = dict(zip(self.quantities, np.asarray(self._q(x), dtype=float).ravel(), strict=True))
        worst = 0.0
        for name, op, v in cons:
            d = (q[name] - v) if op == "<=" else (v - q[name])
            worst = max(worst, d / max(abs(v), 1e-300))
        return worst

    def starts(self, x0: Mapping[str, float] | None = None) -> np.ndarray:
        """The starting points of :meth:`optimize`, shape (n_starts, n_decision) [SI units].

        Parameters
        ----------
        x0 : dict, optional
            The first start (default: the model's values clipped into the box).

        Returns
        -------
        ndarray
        """
        first = np.clip(self._x(x0, "design: x0"), self.lower, self.upper)
        n = self.config.n_starts - 1
        if n == 0:
            return first[None, :]
        key = (self.config.seed, n)
        if self._latin is None or self._latin[0] != key:  # drawn once per seed and count
            rng = np.random.default_rng(self.config.seed)
            d = len(self.names)
            u = (rng.permuted(np.tile(np.arange(n), (d, 1)), axis=1).T + rng.random((n, d))) / n
            self._latin = (key, self.lower + (self.upper - self.lower) * u)
        return np.vstack([first, self._latin[1]])

    def optimize(self, x0: Mapping[str, float] | None = None, *, progress=None) -> DesignResult:
        """Solve from every start and return the best converged design.

        Parameters
        ----------
        x0 : dict, optional
            First starting point [SI units] (default: the model's values in the box).
        progress : callable or tqdm-like, optional
            Called as ``progress(1)`` (or ``progress.update(1)``, e.g. a ``tqdm`` bar)
            after each start is solved (``config.n_starts`` in all). Default: none.

        Returns
        -------
        DesignResult

        Raises
        ------
        InfeasibleDesign
            No design in the box meets the constraints (names each constraint that
            cannot be met and its best achievable value).
        SolverError
            The solver failed from every start, or the optimum fails the independent check.
        """
        starts = self.starts(x0)
        for s in starts:
            self._check_feed(s, "design")
        # every solve evaluates afresh (its cost does not depend on what was solved before);
        # the cache serves the points revisited within it
        self._cache.clear()
        t0 = time.perf_counter()
        tick = getattr(progress, "update", progress)
        runs = []
        for s in starts:
            same = self._same_as_best(runs)
            if same and same >= self.config.stop_after_same > 0:
                runs.append(
                    {
                        "success": False,
                        "status": f"Skipped: the same optimum was reached by {same} starts",
                        "iterations": 0,
                        "time_s": 0.0,
                        "x0": s,
                        "x": s,
                        "f": math.nan,
                    }
                )
            else:
                runs.append(self._solve_once(s, self._w_obj, self.constraints))
            if tick is not None:
                tick(1)
        solve_time = time.perf_counter() - t0
        good = [
            r for r in runs if r["success"] and self._violation(r["x"], self.constraints) <= 1e-6
        ]
        if not good:
            self._raise_failure(runs)
        best = min(good, key=lambda r: r["f"])
        return self._result(best, runs, solve_time)

    def _same_as_best(self, runs: Sequence[dict]) -> int:
        """How many converged feasible runs reached the best design of ``runs`` so far.

        The same design: every variable within 1e-6 of its box span and the objective
        within 1e-8 relative of the best's (``DesignConfig.stop_after_same``).
        """
        good = [
            r for r in runs if r["success"] and self._violation(r["x"], self.constraints) <= 1e-6
        ]
        if not good:
            return 0
        best = min(good, key=lambda r: r["f"])
        span = self.upper - self.lower
        return sum(
            1
            for r in good
            if np.all(np.abs(r["x"] - best["x"]) <= 1e-6 * span)
            and abs(r["f"] - best["f"]) <= 1e-8 * max(abs(best["f"]), 1e-300)
        )

    def _result(
        self,
        best: dict,
        runs: Sequence[dict],
        solve_time: float,
        cons: Sequence[tuple[str, str, float]] | None = None,
    ) -> DesignResult:
        cons = self.constraints if cons is None else cons
        x = best["x"]
        q = dict(
            zip(self.quantities, np.asarray(self._q(x), dtype=float).ravel().tolist(), strict=True)
        )
        if self.config.verify:
            self._verify(x, q)
        cvals = []
        for name, op, v in cons:
            lam = float(best["lam_g"][self.quantities.index(name)])
            if (op == "<=" and lam < 0) or (op == ">=" and lam > 0):
                lam = 0.0  # multiplier of the other side of a two-sided slot
            close = abs(q[name] - v) <= 1e-6 * max(abs(v), 1e-300)
            if not close:
                lam = 0.0  # interior-point multipliers of inactive constraints are ~1e-10
            cvals.append(
                ConstraintValue(
                    name, op, v, q[name], lam, bool(close and lam != 0.0), self.units[name]
                )
            )
        records = tuple(
            StartRecord(
                x0=frozen_map(zip(self.names, r["x0"].tolist(), strict=True)),
                x=frozen_map(zip(self.names, r["x"].tolist(), strict=True)),
                objective=float(r["f"]),
                status=r["status"],
                success=r["success"],
                iterations=r["iterations"],
                time_s=r["time_s"],
            )
            for r in runs
        )
        params = dict(zip(self.names, x.tolist(), strict=True))
        span = self.upper - self.lower
        at_bound = (x - self.lower <= 1e-7 * span) | (self.upper - x <= 1e-7 * span)
        lam_x = np.where(at_bound, best["lam_x"], 0.0)
        return DesignResult(
            params=frozen_map(params),
            objective=self.objective_value(q),
            objective_name=self.objective_name,
            quantities=frozen_map(q),
            constraints=tuple(cvals),
            gradient=frozen_map(self.gradient(params)),
            bound_multipliers=frozen_map(zip(self.names, lam_x.tolist(), strict=True)),
            converged=True,
            status=best["status"],
            iterations=best["iterations"],
            starts=records,
            solve_time_s=solve_time,
            build_time_s=self.build_time_s,
            method=self.method,
            road=self.road,
            units=frozen_map(
                {**{n: self.model.param_info[n].unit for n in self.names}, **self.units}
            ),
        )

    def _verify(self, x: np.ndarray, q: Mapping[str, float]) -> None:
        params = dict(zip(self.names, x.tolist(), strict=True))
        full = dict(self.model.params)
        full.update(params)
        # the model is linear (checked when the problem was built: affine in x, u, w at
        # random points, a constant Jacobian), so it has no kink for linearize to look for
        ss = self.model.linearize(params=full, allow_kinks=True)
        if not ss.is_stable():
            raise SolverError(
                f"design: the optimum {params} is not asymptotically stable; raise the lower "
                "bounds of the damping.",
                status="unstable",
            )
        try:
            ref = self._reference(full, ss)
        except ValueError as exc:
            raise SolverError(f"design: the independent check failed ({exc}).") from None
        for name, v in q.items():
            r = ref[name]
            if not (math.isfinite(v) and abs(v - r) <= 1e-6 * max(abs(r), 1e-12)):
                raise SolverError(
                    f"design: {name} of the NLP ({v!r}) differs from the independent "
                    f"evaluation ({r!r}) at {params}; please report this.",
                    status="verification_failed",
                )

    def best_achievable(self, name: str, op: str = "<=") -> tuple[float, dict[str, float]]:
        """The best value of one quantity over the box, alone (min for '<=', max for '>=').

        Parameters
        ----------
        name : str
            A quantity of the problem.
        op : {"<=", ">="}
            Minimise (``"<="``) or maximise (``">="``) it.

        Returns
        -------
        (float, dict)
            The value [its unit] and where it is reached [SI units].
        """
        i = self.quantities.index(name)
        w = np.zeros(len(self.quantities))
        w[i] = 1.0 if op == "<=" else -1.0
        best = None
        for s in self.starts():
            r = self._solve_once(s, w, ())
            if best is None or (r["success"] and (not best["success"] or r["f"] < best["f"])):
                best = r
        q = np.asarray(self._q(best["x"]), dtype=float).ravel()[i]
        return float(q), dict(zip(self.names, best["x"].tolist(), strict=True))

    def _raise_failure(self, runs: Sequence[dict]) -> None:
        statuses = sorted({r["status"] for r in runs})
        infeasible = any("nfeasib" in s or "Restoration" in s for s in statuses) or any(
            r["success"] for r in runs
        )
        if self.constraints and (
            infeasible or all(self._violation(r["x"], self.constraints) > 1e-6 for r in runs)
        ):
            best, msgs = {}, []
            for name, op, v in self.constraints:
                val, where = self.best_achievable(name, op)
                best[name] = val
                tol = 1e-6 * max(abs(v), 1e-300)
                if (op == "<=" and val > v + tol) or (op == ">=" and val < v - tol):
                    unit = self.units[name]
                    pretty = ", ".join(f"{k}={w:.6g}" for k, w in where.items())
                    msgs.append(
                        f"{name} {op} {v:g} [{unit}] cannot be met: its best achievable value "
                        f"over the box is {val:.6g} [{unit}] (at {pretty})"
                    )
            if not msgs:
                msgs.append(
                    "each constraint can be met on its own, but not all together: relax "
                    "one of " + ", ".join(f"{n} {o} {v:g}" for n, o, v in self.constraints)
                )
            raise InfeasibleDesign(
                "design: no design in the box meets the constraints; " + "; ".join(msgs) + ".",
                status=", ".join(statuses),
                best_achievable=best,
            )
        raise SolverError(
            f"design: {self.solver.upper()} did not converge from any of {len(runs)} starts; "
            "try more starts "
            "(DesignConfig(n_starts=...)), a smaller box or solver_options={'max_iter': ...}.",
            status=", ".join(statuses),
        )


#: Evaluations kept by DesignProblem (the newest; see ``_evaluate``).
_CACHE_SIZE = 16
#: SLSQP's exit modes reported in IPOPT's words where they mean the same thing.
_SLSQP_STATUS = {0: "Solve_Succeeded", 9: "Maximum_Iterations_Exceeded"}


# ---------------------------------------------------------------------- callbacks
class _QuantityCallback(ca.Callback):
    """The problem's quantities q(x) as a CasADi function, evaluated by the modal evaluator.

    Its Jacobian is :class:`_JacobianCallback` (exact, the same evaluation); IPOPT takes a
    limited-memory Hessian. Values and Jacobian are cached at the last point, so IPOPT's
    f, g, grad f and jac g at one iterate cost one evaluation.
    """

    def __init__(self, prob: DesignProblem, nx: int, nq: int) -> None:
        ca.Callback.__init__(self)
        self._prob, self._nx, self._nq = prob, nx, nq
        self.construct("quantities", {"enable_fd": False})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self._nx, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self._nq, 1)

    def eval(self, arg):
        return [self._prob._q(np.asarray(arg[0], dtype=float).ravel())]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jac_cb = _JacobianCallback(name, self._prob, self._nx, self._nq, opts)
        return self._jac_cb


class _JacobianCallback(ca.Callback):
    """dq/dx of :class:`_QuantityCallback` (inputs x and the nominal q; output (nq, nx))."""

    def __init__(self, name, prob: DesignProblem, nx: int, nq: int, opts) -> None:
        ca.Callback.__init__(self)
        self._prob, self._nx, self._nq = prob, nx, nq
        self.construct(name, opts)

    def get_n_in(self):
        return 2

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self._nx if i == 0 else self._nq, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self._nq, self._nx)

    def eval(self, arg):
        return [self._prob._jac(np.asarray(arg[0], dtype=float).ravel())]


def _unsprung_weight(model: Model, corner, full: Mapping[str, float]) -> float:
    _, m_u, _, _ = corner_table(model)[corner]
    f = ca.Function("mu", [model.p], [m_u])
    p = np.array([full[n] for n in model.param_names])
    return float(f(p)) * full["g"]


def optimize(
    model: Model,
    over: Mapping[str, tuple[float, float]],
    minimize: str | Mapping[str, float] = "body_acc_w",
    subject_to: Mapping[str, object] | None = None,
    road: Road | tuple | None = None,
    *,
    weighting: Mapping[str, str] | None = None,
    x0: Mapping[str, float] | None = None,
    config: DesignConfig | None = None,
    report: Sequence[str] = (),
    progress=None,
) -> DesignResult:
    """Optimal passive suspension parameters on a random road (multi-start).

    Minimises an RMS objective of the linear vehicle over a box of its parameters,
    subject to RMS and static constraints, with exact derivatives of the covariance
    (Lyapunov) or PSD analysis (no finite differences): by default exact gradients by
    modal sensitivities and SLSQP (:class:`DesignConfig` ``derivatives``, ``solver``).
    The optimum is checked against an independent scipy evaluation before it is
    returned.

    Parameters
    ----------
    model : Model
        A linear vehicle from :mod:`suspopt.models` (quarter car, half car, full car,
        half truck); parameters not in ``over`` keep the model's values.
    over : dict
        Decision parameters: name -> (lower, upper) [SI units], e.g.
        ``{"ks": (10e3, 40e3), "cs": (300.0, 6000.0)}``.
    minimize : str or dict
        A quantity (``"body_acc_w"``, ``"tyre_force/static"``, ``"road_damage"``...,
        see :mod:`suspopt.design.quantities`) or a dict quantity -> weight >= 0 (weighted
        sum).
    subject_to : dict, optional
        quantity -> upper limit > 0, or -> ("<=", limit) / (">=", limit) [its unit], e.g.
        ``{"susp_defl": 0.02, "tyre_force/static": 1/3, "static_deflection": ("<=", 0.2)}``.
    road : Road or (str, float), optional
        Road class and speed [m/s] (default ``Road("C", 20.0)``).
    weighting : dict, optional
        ISO 2631-1 weighting per output for ``<output>_w`` (default Wk heave, We rotation).
    x0 : dict, optional
        First starting point [SI units] (default: the model's values clipped into the box).
    config : DesignConfig, optional
        Starts, transcription, derivatives, solver and its options.
    report : sequence of str
        More quantities to evaluate at the optimum (in ``DesignResult.quantities``).
    progress : callable or tqdm-like, optional
        Called as ``progress(1)`` (or ``progress.update(1)``, e.g. a ``tqdm`` bar) after
        each start is solved (``config.n_starts`` in all). Default: none.

    Returns
    -------
    DesignResult
        Optimal parameters, objective, every quantity, each constraint's value and
        multiplier, the gradient, solver status, iterations and timings.

    Raises
    ------
    ValueError
        An unknown parameter or quantity, bad bounds, a nonlinear model.
    InfeasibleDesign
        The constraints cannot be met in the box (a SolverError naming each constraint
        and its best achievable value).
    SolverError
        The solver failed from every start, or the optimum fails the independent check.

    Examples
    --------
    >>> from suspopt.models import quarter_car, dampers
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    >>> res = optimize(car, {"cs": (300.0, 6000.0)}, "body_acc_w", road=("C", 20.0),
    ...                config=DesignConfig(n_starts=1))
    >>> res.status, round(res.params["cs"])
    ('Solve_Succeeded', 405)
    """
    prob = DesignProblem(
        model,
        over,
        minimize,
        subject_to,
        road,
        weighting=weighting,
        config=config,
        report=report,
    )
    return prob.optimize(x0=x0, progress=progress)

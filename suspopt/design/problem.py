"""Passive-suspension design as a smooth NLP: quantities, configuration, multi-start IPOPT.

A :class:`DesignProblem` turns a :class:`~suspopt.models.Model`, a box of decision
parameters, an objective and constraints on random-road RMS quantities into one CasADi
NLP with exact first and second derivatives (see :mod:`suspopt.design._analysis`), built
once and solved from several starts; :func:`optimize` is the one-call front end.

Quantities
----------
Objectives and constraints name *quantities* of the model on the road:

``<output>``
    RMS of an output (``body_acc``, ``susp_defl[FL]``, ``tyre_force``...) [its unit].
``<output>_w``
    RMS of the output through its ISO 2631-1 weighting (``weighting=``, default Wk for
    heave accelerations and We for pitch and roll).
``<tyre_force...>/static``
    RMS dynamic tyre load over the static load: the dynamic load coefficient (DLC) [-].
``road_damage``
    Fourth-power road-damage factor of the vehicle, Σ P_i⁴ (1 + 6 DLC_i² + 3 DLC_i⁴) /
    Σ P_i⁴ over its tyres with static loads P_i (Cebon 1999; 1 for a vehicle without
    dynamic load) [-].
``static_deflection[<corner>]``, ``ride_frequency_hz[<corner>]``
    Static suspension deflection [m] and ride frequency [Hz] of a corner, closed forms in
    the parameters (:mod:`suspopt.design._statics`).

In ``subject_to`` a name without its corner (``susp_defl``, ``tyre_force/static``)
applies to every corner of a multi-corner model, one constraint each.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import casadi as ca
import numpy as np

from .._validation import one_of, real_scalar
from .._validation import seed as checked_seed
from ..errors import SolverError
from ..linear.spectra import layout_parameters, wheel_layout
from ..linear.spectra import rms as numeric_rms
from ..models.core import Model
from ._analysis import (
    DEFAULT_WEIGHTING,
    Road,
    _Channel,
    covariance_variances,
    psd_variances,
    quantity_unit,
)
from ._statics import corner_table, static_expressions

__all__ = [
    "ConstraintValue",
    "DesignConfig",
    "DesignProblem",
    "DesignResult",
    "InfeasibleDesign",
    "StartRecord",
    "optimize",
]

# IPOPT defaults of suspopt (overridden by DesignConfig.solver_options).
_IPOPT_DEFAULTS = {"print_level": 0, "sb": "yes", "tol": 1e-10, "max_iter": 300}


class InfeasibleDesign(SolverError):
    """No design in the box meets the constraints.

    Attributes
    ----------
    best_achievable : dict
        Constraint name -> the best value of its quantity over the box on its own (SI
        units); a constraint whose limit is beyond it cannot be met by any design.
    """

    def __init__(self, message: str, status: str, best_achievable: Mapping[str, float]):
        super().__init__(message, status)
        self.best_achievable = dict(best_achievable)


def _frozen_map(d: Mapping) -> Mapping:
    return MappingProxyType(dict(d))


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
    verify : bool
        Re-evaluate the optimum with :func:`suspopt.linear.rms` (scipy) and the model's
        static loads and raise :class:`~suspopt.SolverError` if any quantity differs by
        more than 1e-6 relative or the vehicle is not stable (default True).
    solver_options : dict
        IPOPT options by IPOPT's own names (``{"tol": 1e-8, "max_iter": 100}``); unknown
        names raise ``ValueError``. Defaults: print_level 0, tol 1e-10, max_iter 300.
        IPOPT gets the exact Hessian; on the PSD objective of a whole vehicle
        ``{"hessian_approximation": "limited-memory"}`` (exact gradients, quasi-Newton
        Hessian) is about 3 times faster per solve (full car, 4 variables: 0.9 s vs 2.6 s).

    Examples
    --------
    >>> DesignConfig(n_starts=2, solver_options={"max_iter": 50}).n_starts
    2
    """

    n_starts: int = 4
    seed: int = 0
    method: str = "auto"
    n_freq: int = 400
    verify: bool = True
    solver_options: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        w = "DesignConfig"
        for name, lo in (("n_starts", 1), ("n_freq", 100)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                raise ValueError(f"{w}: {name} must be an integer >= {lo}; got {v!r}.")
            object.__setattr__(self, name, int(v))
        object.__setattr__(self, "seed", checked_seed(w, self.seed, allow_none=False))
        one_of(w, "method", self.method, ("auto", "covariance", "psd"))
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
        _check_ipopt_options(w, opts)
        object.__setattr__(self, "solver_options", _frozen_map(opts))

    def ipopt_options(self, **extra) -> dict:
        """The ``nlpsol`` options: suspopt's IPOPT defaults, ``solver_options``, ``extra``."""
        merged = {**_IPOPT_DEFAULTS, **dict(self.solver_options), **extra}
        return {"print_time": False, **{f"ipopt.{k}": v for k, v in merged.items()}}


def _check_ipopt_options(where: str, opts: Mapping[str, object]) -> None:
    """Let IPOPT itself judge the option names (CasADi refuses unknown ones at build)."""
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


@dataclass(frozen=True)
class ConstraintValue:
    """One constraint at the optimum.

    Attributes
    ----------
    name : str
        The constrained quantity (``"susp_defl"``, ``"tyre_force[FL]/static"``).
    op : {"<=", ">="}
        Upper or lower limit.
    limit : float
        The limit [the quantity's unit].
    value : float
        The quantity at the optimum [same unit].
    multiplier : float
        Lagrange multiplier λ in objective units per quantity unit:
        ∂(optimal objective)/∂(limit) = -λ; λ > 0 for an active upper limit, < 0 for an
        active lower limit, 0 when inactive.
    active : bool
        Whether the constraint binds (|value - limit| <= 1e-6 |limit| and λ != 0).
    unit : str
        SI unit of the quantity.
    """

    name: str
    op: str
    limit: float
    value: float
    multiplier: float
    active: bool
    unit: str

    @property
    def satisfied(self) -> bool:
        """Whether the value meets the limit (to 1e-6 relative)."""
        tol = 1e-6 * max(abs(self.limit), 1e-300)
        return self.value <= self.limit + tol if self.op == "<=" else self.value >= self.limit - tol


@dataclass(frozen=True)
class StartRecord:
    """One start of the multi-start solve.

    Attributes
    ----------
    x0 : dict
        Starting values of the decision parameters [SI units].
    x : dict
        Where IPOPT stopped [SI units].
    objective : float
        Objective there.
    status : str
        IPOPT's return status.
    success : bool
        Whether IPOPT reported success.
    iterations : int
        IPOPT iterations.
    time_s : float
        Wall time of this solve [s].
    """

    x0: Mapping[str, float]
    x: Mapping[str, float]
    objective: float
    status: str
    success: bool
    iterations: int
    time_s: float


@dataclass(frozen=True)
class DesignResult:
    """An optimal passive design.

    Attributes
    ----------
    params : dict
        Optimal decision parameters by name [SI units].
    objective : float
        Objective at the optimum [its unit].
    objective_name : str
        What was minimised (``"body_acc_w"``, or a weighted sum written out).
    quantities : dict
        Every quantity of the problem at the optimum [SI units].
    constraints : tuple of ConstraintValue
        Each constraint's limit, value and multiplier.
    gradient : dict
        ∂objective/∂parameter at the optimum [objective unit per parameter unit].
    bound_multipliers : dict
        Multiplier of each decision parameter's bound (> 0 at an upper bound, < 0 at a
        lower bound, 0 inside) [objective unit per parameter unit].
    converged : bool
        True: IPOPT converged from at least one start (otherwise a SolverError is raised).
    status : str
        IPOPT's status of the best start.
    iterations : int
        IPOPT iterations of the best start.
    starts : tuple of StartRecord
        Every start.
    solve_time_s : float
        Wall time of all starts, without building the NLP [s].
    build_time_s : float
        Wall time of building the NLP and the solver [s].
    method : str
        ``"covariance"`` or ``"psd"``.
    road : Road
        The road.
    """

    params: Mapping[str, float]
    objective: float
    objective_name: str
    quantities: Mapping[str, float]
    constraints: tuple[ConstraintValue, ...]
    gradient: Mapping[str, float]
    bound_multipliers: Mapping[str, float]
    converged: bool
    status: str
    iterations: int
    starts: tuple[StartRecord, ...]
    solve_time_s: float
    build_time_s: float
    method: str
    road: Road

    def apply(self, model: Model) -> Model:
        """The model with the optimal parameters (``model.with_params(**params)``)."""
        return model.with_params(**self.params)

    def as_dict(self) -> dict:
        """Plain values (for JSON)."""
        return {
            "params": dict(self.params),
            "objective": self.objective,
            "objective_name": self.objective_name,
            "quantities": dict(self.quantities),
            "constraints": [
                {
                    "name": c.name,
                    "op": c.op,
                    "limit": c.limit,
                    "value": c.value,
                    "multiplier": c.multiplier,
                    "active": c.active,
                    "unit": c.unit,
                }
                for c in self.constraints
            ],
            "gradient": dict(self.gradient),
            "bound_multipliers": dict(self.bound_multipliers),
            "converged": self.converged,
            "status": self.status,
            "iterations": self.iterations,
            "starts": [
                {
                    "x0": dict(s.x0),
                    "x": dict(s.x),
                    "objective": s.objective,
                    "status": s.status,
                    "iterations": s.iterations,
                    "time_s": s.time_s,
                }
                for s in self.starts
            ],
            "solve_time_s": self.solve_time_s,
            "build_time_s": self.build_time_s,
            "method": self.method,
            "road": self.road.as_dict(),
        }


# ---------------------------------------------------------------------- parsing
def _resolvable(model: Model, name: str, weighting: Mapping[str, str]) -> bool:
    try:
        _kind(model, name, weighting)
    except ValueError:
        return False
    return True


def _kind(model: Model, name: str, weighting: Mapping[str, str]):
    """What a quantity name means: ('rms', channel) | ('rel', channel, key) | ..."""
    if not isinstance(name, str):
        raise TypeError(f"design: quantity names must be str; got {name!r}.")
    outs = model.output_names
    if name == "road_damage":
        keys = [k for k in model.static if k in outs]
        if not keys:
            raise ValueError(f"design: model {model.name!r} has no tyre loads for road_damage.")
        return ("damage", keys)
    if name.endswith("/static"):
        base = name[: -len("/static")]
        if base in outs and base in model.static:
            return ("rel", _Channel(base, base, None), base)
        raise ValueError(
            f"design: {name!r}: '/static' needs an output with a static load "
            f"({', '.join(model.static) or 'none in this model'})."
        )
    statics = static_expressions(model) if corner_table(model) else {}
    if name in statics:
        return ("static", name)
    if name in outs:
        return ("rms", _Channel(name, name, None))
    if name.endswith("_w") and name[:-2] in outs:
        base = name[:-2]
        if base not in weighting:
            raise ValueError(
                f"design: {name!r} needs a weighting for {base!r}: pass weighting="
                f"{{{base!r}: 'Wk'}} (ISO 2631-1 names Wk, Wd, Wc, We, Wj, Wf)."
            )
        return ("rms", _Channel(name, base, weighting[base]))
    kinds = "an output, <output>_w, <tyre_force>/static, road_damage"
    if statics:
        kinds += ", " + ", ".join(sorted(statics))
    raise ValueError(f"design: unknown quantity {name!r}; use {kinds}. Outputs: {', '.join(outs)}.")


def quantity_names(model: Model, weighting: Mapping[str, str]) -> tuple[str, ...]:
    """Every quantity name ``optimize`` takes for ``model`` (module docstring), in order.

    ``weighting``: the ISO 2631-1 weighting per output that makes ``<output>_w`` known.
    """
    outs = model.output_names
    statics = list(static_expressions(model)) if corner_table(model) else []
    cands = [
        *outs,
        *(o + "_w" for o in outs),
        *(o + "/static" for o in outs),
        "road_damage",
        *statics,
    ]
    return tuple(dict.fromkeys(n for n in cands if _resolvable(model, n, weighting)))


def _expand(model: Model, name: str, weighting) -> list[str]:
    """A name without its corner -> one name per corner (``susp_defl`` -> ``susp_defl[FL]``...)."""
    if _resolvable(model, name, weighting) or not model.corners:
        return [name]
    tail = ""
    base = name
    if base.endswith("/static"):
        base, tail = base[: -len("/static")], "/static"
    if base.endswith("_w"):
        base, tail = base[:-2], "_w" + tail
    names = [f"{base}[{c}]{tail}" for c in model.corners]
    names = [n for n in names if _resolvable(model, n, weighting)]
    return names or [name]


def _parse_limit(where: str, name: str, spec) -> tuple[str, float]:
    if isinstance(spec, tuple) and len(spec) == 2 and isinstance(spec[0], str):
        op, value = spec
        if op not in ("<=", ">="):
            raise ValueError(
                f"{where}: constraint {name!r}: operator must be '<=' or '>='; got {op!r}."
            )
    else:
        op, value = "<=", spec
    v = real_scalar(where, f"subject_to[{name!r}]", value, unit=quantity_unit(name))
    if op == "<=" and v < 0:
        raise ValueError(
            f"{where}: subject_to[{name!r}] = {v!r}: an upper limit below 0 cannot be met "
            "(every design quantity, an RMS, a load ratio, a static deflection or a ride "
            "frequency, is >= 0)."
        )
    return op, v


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
        Constraints: quantity -> limit (an upper limit), or -> ("<=", limit) /
        (">=", limit) [the quantity's unit].
    road : Road or (str, float), optional
        The road and speed (default ``Road("C", 20.0)``).
    weighting : dict, optional
        ISO 2631-1 weighting per output for ``<output>_w`` (default
        :data:`suspopt.design.DEFAULT_WEIGHTING`).
    config : DesignConfig, optional
        Starts, transcription, IPOPT options.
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
        wt = dict(DEFAULT_WEIGHTING if weighting is None else weighting)
        self.weighting = {k: v for k, v in wt.items() if k in model.output_names}
        if weighting is not None:
            bad = [k for k in weighting if k not in model.output_names]
            if bad:
                raise ValueError(
                    f"{where}: weighting names unknown output(s) {', '.join(map(repr, bad))}; "
                    f"available: {', '.join(model.output_names)}."
                )
        # --- decision box
        if not isinstance(over, Mapping) or (not over and not _evaluation_only):
            raise ValueError(f"{where}: over must be a non-empty dict name -> (lower, upper).")
        names, lo, hi = [], [], []
        for k, bounds in over.items():
            if k not in model.param_names:
                raise ValueError(
                    f"{where}: unknown parameter {k!r} in over; available: "
                    f"{', '.join(model.param_names)}."
                )
            info = model.param_info[k]
            try:
                a, b = bounds
            except (TypeError, ValueError):
                raise ValueError(
                    f"{where}: over[{k!r}] must be (lower, upper) [{info.unit}]; got {bounds!r}."
                ) from None
            a = real_scalar(where, f"over[{k!r}][0]", a, unit=info.unit)
            b = real_scalar(where, f"over[{k!r}][1]", b, unit=info.unit)
            if not (a < b):
                raise ValueError(
                    f"{where}: over[{k!r}] must have lower < upper [{info.unit}]; got {bounds!r}."
                )
            for v in (a, b):
                if not info.admits(v):
                    raise ValueError(
                        f"{where}: over[{k!r}] bounds must be {info.rule()}; got {bounds!r}."
                    )
            names.append(k)
            lo.append(a)
            hi.append(b)
        self.names = tuple(names)
        self.lower = np.array(lo)
        self.upper = np.array(hi)
        # --- objective
        if isinstance(minimize, str):
            obj = {minimize: 1.0}
            self.objective_name = minimize
        elif isinstance(minimize, Mapping) and minimize:
            obj = {k: real_scalar(where, f"minimize[{k!r}]", v) for k, v in minimize.items()}
            if not any(obj.values()):
                raise ValueError(f"{where}: minimize weights must not all be zero; got {obj!r}.")
            neg = {k: v for k, v in obj.items() if v < 0}
            if neg:
                raise ValueError(
                    f"{where}: minimize weights must be >= 0 (a negative weight would "
                    f"maximise that quantity); got {neg!r}."
                )
            self.objective_name = " + ".join(f"{v:g}*{k}" for k, v in obj.items())
        else:
            raise TypeError(
                f"{where}: minimize must be a quantity name or a dict quantity -> weight; "
                f"got {minimize!r}."
            )
        for k in obj:
            _kind(model, k, self.weighting)
        self.objective = _frozen_map(obj)
        # --- constraints
        cons = []
        if subject_to is not None:
            if not isinstance(subject_to, Mapping):
                raise TypeError(f"{where}: subject_to must be a dict quantity -> limit.")
            for key, spec in subject_to.items():
                op, v = _parse_limit(where, key, spec)
                for name in _expand(model, key, self.weighting):
                    _kind(model, name, self.weighting)
                    cons.append((name, op, v))
        self.constraints = tuple(cons)
        # --- quantities: objective terms, constraints, then every RMS channel they need
        extra = []
        for key in report:
            extra += _expand(model, key, self.weighting)
        for name in extra:
            _kind(model, name, self.weighting)
        qnames = list(dict.fromkeys([*obj, *(c[0] for c in cons), *extra]))
        self.quantities = tuple(qnames)
        self.units = {q: quantity_unit(q) for q in qnames}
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
        self._layout = lay
        self._build(model)
        self.build_time_s = time.perf_counter() - t0

    # ------------------------------------------------------------------ build
    def _build(self, model: Model) -> None:
        kinds = {q: _kind(model, q, self.weighting) for q in self.quantities}
        channels: dict[str, _Channel] = {}
        for k in kinds.values():
            if k[0] in ("rms", "rel"):
                channels[k[1].name] = k[1]
            elif k[0] == "damage":
                for key in k[1]:
                    channels[key] = _Channel(key, key, None)
        chans = list(channels.values())
        p = ca.MX.sym("p", model.p.numel())
        if chans:
            if self.method == "covariance":
                var_fn, feed = covariance_variances(model, chans, self.road)
            else:
                var_fn = psd_variances(model, chans, self.road, self.config.n_freq, self._layout)
                feed = None
            var = var_fn(p)
        else:
            var, feed = ca.MX(0, 1), None
        self._feed = feed
        self._channels = tuple(c.name for c in chans)
        ch_index = {c.name: i for i, c in enumerate(chans)}
        rms_ch = {c.name: ca.sqrt(var[i]) for i, c in enumerate(chans)}
        stat_sx = static_expressions(model) if corner_table(model) else {}
        stat_fn = ca.Function(
            "statics", [model.p], [ca.vertcat(*model.static.values(), *stat_sx.values(), 0)]
        )
        stat_vals = stat_fn(p)
        stat_keys = list(model.static) + list(stat_sx)
        stat = {k: stat_vals[i] for i, k in enumerate(stat_keys)}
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
        q_of_p = ca.Function("quantities", [p], [ca.vertcat(*exprs)])
        self._q_of_p = q_of_p
        # physical decision vector -> full parameter vector
        self._p_default = model.param_values()
        idx = [model.param_names.index(n) for n in self.names]
        self._idx = idx
        sel = np.zeros((model.p.numel(), len(idx)))
        base = self._p_default.copy()
        for j, i in enumerate(idx):
            sel[i, j] = 1.0
            base[i] = 0.0
        x = ca.MX.sym("x", len(idx))
        p_of_x = ca.DM(base) + ca.DM(sel) @ x
        q_x = q_of_p(p_of_x)
        self._q = ca.Function("q", [x], [q_x])
        self._jac = ca.Function("jac_q", [x], [ca.jacobian(q_x, x)])
        # scaled NLP: z in [0, 1]; parameters: objective weights, f_ref, constraint scales
        nq = len(self.quantities)
        z = ca.MX.sym("z", len(idx))
        wobj = ca.MX.sym("wobj", nq)
        fref = ca.MX.sym("fref")
        gscale = ca.MX.sym("gscale", nq)
        xz = ca.DM(self.lower) + ca.DM(self.upper - self.lower) * z
        qz = q_of_p(ca.DM(base) + ca.DM(sel) @ xz)
        self._nlp = {
            "x": z,
            "p": ca.vertcat(wobj, fref, gscale),
            "f": ca.dot(wobj, qz) / fref,
            "g": qz / gscale,
        }
        self._solvers: dict[bool, ca.Function] = {}
        self._w_obj = np.array([self.objective.get(q, 0.0) for q in self.quantities])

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
            self._solvers[warm] = ca.nlpsol(
                "design", "ipopt", self._nlp, self.config.ipopt_options(**extra)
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
        d = np.asarray(self._feed(p), dtype=float).ravel()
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
        """The objective from quantity values."""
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
        r = self.road
        kw = dict(level=r.level, Gd0=r.Gd0, band=r.band, params=full)
        if self.method == "psd":
            kw.update(method="psd", n_freq=self.config.n_freq)
        else:
            kw.update(method="covariance")
        R = numeric_rms(model, r.road_class, r.speed_mps, weighting=self.weighting, **kw)
        loads = model.static_loads(full)
        out = {}
        for q in self.quantities:
            k = _kind(model, q, self.weighting)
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
        """One IPOPT solve; returns raw numbers in physical units."""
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
        lbg, ubg = self._bounds(cons)
        for name, _, v in cons:
            i = self.quantities.index(name)
            if v != 0:
                gscale[i] = abs(v)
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
        rng = np.random.default_rng(self.config.seed)
        d = len(self.names)
        u = (rng.permuted(np.tile(np.arange(n), (d, 1)), axis=1).T + rng.random((n, d))) / n
        return np.vstack([first, self.lower + (self.upper - self.lower) * u])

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
            IPOPT failed from every start, or the optimum fails the independent check.
        """
        starts = self.starts(x0)
        for s in starts:
            self._check_feed(s, "design")
        t0 = time.perf_counter()
        tick = getattr(progress, "update", progress)
        runs = []
        for s in starts:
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
                x0=_frozen_map(zip(self.names, r["x0"].tolist(), strict=True)),
                x=_frozen_map(zip(self.names, r["x"].tolist(), strict=True)),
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
            params=_frozen_map(params),
            objective=self.objective_value(q),
            objective_name=self.objective_name,
            quantities=_frozen_map(q),
            constraints=tuple(cvals),
            gradient=_frozen_map(self.gradient(params)),
            bound_multipliers=_frozen_map(zip(self.names, lam_x.tolist(), strict=True)),
            converged=True,
            status=best["status"],
            iterations=best["iterations"],
            starts=records,
            solve_time_s=solve_time,
            build_time_s=self.build_time_s,
            method=self.method,
            road=self.road,
        )

    def _verify(self, x: np.ndarray, q: Mapping[str, float]) -> None:
        params = dict(zip(self.names, x.tolist(), strict=True))
        full = dict(self.model.params)
        full.update(params)
        if not self.model.linearize(params=full).is_stable():
            raise SolverError(
                f"design: the optimum {params} is not asymptotically stable; raise the lower "
                "bounds of the damping.",
                status="unstable",
            )
        try:
            ref = self.reference_quantities(params)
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
            f"design: IPOPT did not converge from any of {len(runs)} starts; try more starts "
            "(DesignConfig(n_starts=...)), a smaller box or solver_options={'max_iter': ...}.",
            status=", ".join(statuses),
        )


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
    """Optimal passive suspension parameters on a random road (multi-start IPOPT).

    Minimises an RMS objective of the linear vehicle over a box of its parameters,
    subject to RMS and static constraints, with exact first and second derivatives of
    the covariance (Lyapunov) or PSD analysis (no finite differences). The optimum is
    checked against an independent scipy evaluation before it is returned.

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
        see :mod:`suspopt.design.problem`) or a dict quantity -> weight (weighted sum).
    subject_to : dict, optional
        quantity -> upper limit, or -> ("<=", limit) / (">=", limit) [its unit], e.g.
        ``{"susp_defl": 0.02, "tyre_force/static": 1/3, "static_deflection": ("<=", 0.2)}``.
    road : Road or (str, float), optional
        Road class and speed [m/s] (default ``Road("C", 20.0)``).
    weighting : dict, optional
        ISO 2631-1 weighting per output for ``<output>_w`` (default Wk heave, We rotation).
    x0 : dict, optional
        First starting point [SI units] (default: the model's values clipped into the box).
    config : DesignConfig, optional
        Starts, transcription, IPOPT options.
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
        IPOPT failed from every start, or the optimum fails the independent check.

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

"""Invariant points of the quarter car (Hedrick and Butsuen, 1988).

Adding the two equations of motion of the quarter car (eq. 2.7, ct = 0) eliminates the
suspension force: ms zs'' + mu zu'' = kt (zr - zu). Whatever the suspension (any ks, any
damping), two transfer functions therefore pass through fixed points:

- at the wheel-hop frequency f = sqrt(kt/mu)/2π, mu s² = -kt, so |body_acc/zr| = kt/ms;
- at the rattle-space frequency f = sqrt(kt/(ms+mu))/2π, |susp_defl/zr| = (ms+mu)/ms.

:func:`invariant_points` locates both for a given car and checks them numerically on
the linearised model for a spread of suspension stiffness and damping values.

References
----------
Hedrick J K, Butsuen T (1988) Invariant properties of automotive suspensions. Proc. Int.
Conf. Advanced Suspensions, IMechE, London; reference chapter §2.5.1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..models.core import Model

__all__ = ["InvariantPoint", "invariant_points"]


@dataclass(frozen=True)
class InvariantPoint:
    """One invariant point and its numerical check.

    Attributes
    ----------
    name : str
        ``"wheel_hop"`` or ``"rattle_space"``.
    output, input : str
        The transfer function's output and input names.
    f_hz : float
        Frequency of the point [Hz].
    magnitude : float
        Predicted |output/input| there (``body_acc/zr`` in 1/s², ``susp_defl/zr`` in m/m).
    max_deviation : float
        Worst relative deviation of the linearised model's |H(f)| from ``magnitude`` over
        the checked suspension variants.
    n_checked : int
        How many (stiffness, damping) variants were checked.
    """

    name: str
    output: str
    input: str
    f_hz: float
    magnitude: float
    max_deviation: float
    n_checked: int


_REQUIRED = ("ms", "mu", "ks", "kt")


def invariant_points(model: Model, *, spread: float = 4.0, n: int = 7) -> list[InvariantPoint]:
    """The Hedrick-Butsuen invariant points of a quarter car, found and verified.

    Parameters
    ----------
    model : Model
        A quarter car (:func:`suspopt.models.quarter_car`) with any damper, ``ct = 0``.
    spread : float
        The check varies every suspension parameter (all but ``ms, mu, kt, ct, g``: the
        spring and the damper's) over [1/spread, spread] times the model's value, and
        also 0 where a parameter admits it; > 1.
    n : int
        Values per varied parameter (the check covers the full grid), >= 2.

    Returns
    -------
    list of InvariantPoint
        The wheel-hop point of ``body_acc/zr`` and the rattle-space point of
        ``susp_defl/zr``, each with the worst relative deviation found.

    Examples
    --------
    >>> from suspopt.models import quarter_car, dampers
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    >>> [round(pt.f_hz, 3) for pt in invariant_points(car)]
    [10.761, 3.771]
    """
    missing = [k for k in _REQUIRED if k not in model.params]
    outs = [o for o in ("body_acc", "susp_defl") if o not in model.output_names]
    if missing or outs or "zr" not in model.disturbance_names:
        raise ValueError(
            "invariant_points: needs a quarter car (parameters ms, mu, ks, kt; outputs body_acc, "
            f"susp_defl; disturbance zr); model {model.name!r} lacks "
            f"{', '.join(missing + outs) or 'zr'}."
        )
    if model.params.get("ct", 0.0) != 0.0:
        raise ValueError(
            "invariant_points: the points exist only without tyre damping; "
            f"got ct={model.params['ct']!r} N s/m (use model.with_params(ct=0.0))."
        )
    if not (isinstance(spread, (int, float)) and math.isfinite(spread) and spread > 1.0):
        raise ValueError(f"invariant_points: spread must be finite and > 1; got {spread!r}.")
    if not (isinstance(n, int) and n >= 2):
        raise ValueError(f"invariant_points: n must be an integer >= 2; got {n!r}.")
    ms, mu, kt = (model.params[k] for k in ("ms", "mu", "kt"))
    points = [
        ("wheel_hop", "body_acc", math.sqrt(kt / mu) / (2 * math.pi), kt / ms),
        ("rattle_space", "susp_defl", math.sqrt(kt / (ms + mu)) / (2 * math.pi), (ms + mu) / ms),
    ]
    varied = [k for k in model.param_names if k not in ("ms", "mu", "kt", "ct", "g")]
    factors = np.geomspace(1.0 / spread, spread, n)
    grids = []
    for k in varied:
        value, info = model.params[k], model.param_info[k]
        values = value * factors if value > 0 else np.geomspace(1.0, 1e4, n)
        if info.admits(0.0):  # an element switched off: the point still holds
            values = np.concatenate([[0.0], values])
        grids.append(values)
    mesh = np.meshgrid(*grids, indexing="ij")
    variants = np.stack([m.ravel() for m in mesh], axis=1)
    worst = np.zeros(len(points))
    for row in variants:
        ss = model.linearize(params=dict(zip(varied, row.tolist(), strict=True)))
        for i, (_, output, f_hz, mag) in enumerate(points):
            H = ss.freqresp([f_hz], input="zr", output=output)
            worst[i] = max(worst[i], abs(abs(H[0]) - mag) / mag)
    return [
        InvariantPoint(name, output, "zr", f_hz, mag, float(worst[i]), len(variants))
        for i, (name, output, f_hz, mag) in enumerate(points)
    ]

"""What ``suspopt check`` and ``suspopt linearize`` report about a vehicle, written once.

* :func:`parameter_rows`: every parameter of the model with its value, unit and meaning.
* :func:`mode_table`: the modes of the linearised vehicle, each with its natural
  frequency, damping ratio and **dominant co-ordinate**.
* :func:`static_loads`: the static tyre load of each wheel (or axle) [N].

The dominant co-ordinate and the participation factors are
:meth:`StateSpace.modes <suspopt.linear.StateSpace.modes>`'s
(:func:`suspopt.linear.statespace.participation`: independent of the states' units).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .io import say

if TYPE_CHECKING:  # pragma: no cover
    from ..linear import StateSpace
    from ..models import Model

__all__ = [
    "mode_table",
    "parameter_rows",
    "print_modes",
    "print_parameters",
    "print_static_loads",
    "static_loads",
]


def mode_table(ss: StateSpace) -> list[dict[str, Any]]:
    """The modes of a linear model: frequency, damping ratio, dominant co-ordinate.

    One row per conjugate pair or real pole, in the order of
    :meth:`StateSpace.modes <suspopt.linear.StateSpace.modes>` (by natural frequency, a
    real pole counting as a first-order mode with damping ratio 1).

    Parameters
    ----------
    ss : StateSpace
        The linearised vehicle (``Model.linearize``).

    Returns
    -------
    list of dict
        ``f_hz`` [Hz], ``damping_ratio`` [-], ``dominant`` (the co-ordinate, module
        docstring) and ``participation`` (co-ordinate -> share [-], largest first,
        those of at least 1 %).

    Examples
    --------
    >>> from suspopt.models import quarter_car, dampers
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Linear(c=1500.0))
    >>> [m["dominant"] for m in mode_table(car.linearize())]
    ['zs', 'zu']
    """
    return [
        {
            "f_hz": m.f_hz,
            "damping_ratio": m.damping_ratio,
            "dominant": m.dominant,
            "participation": dict(m.participation),
        }
        for m in ss.modes()
    ]


def static_loads(model: Model) -> dict[str, float]:
    """The static tyre load of each wheel (axle, for the half truck) [N].

    Parameters
    ----------
    model : Model
        The vehicle.

    Returns
    -------
    dict of str to float
        Corner (``"FL"``; ``"wheel"`` for a single corner) -> load [N], from
        :meth:`Model.static_loads`; empty for a model without tyres.
    """
    loads = model.static_loads()
    return {
        (c if c is not None else "wheel"): float(loads[corner.static_load])
        for c, corner in model.corner_table.items()
    }


def parameter_rows(model: Model) -> list[dict[str, Any]]:
    """Every parameter of the model: name, value, unit and meaning.

    Parameters
    ----------
    model : Model
        The vehicle.

    Returns
    -------
    list of dict
        ``name``, ``value`` (SI), ``unit`` and ``meaning``, in the model's order.
    """
    return [
        {
            "name": n,
            "value": float(model.params[n]),
            "unit": model.param_info[n].unit,
            "meaning": model.param_info[n].doc,
        }
        for n in model.param_names
    ]


def print_parameters(model: Model) -> None:
    """Print :func:`parameter_rows` as a table.

    Parameters
    ----------
    model : Model
        The vehicle.
    """
    rows = parameter_rows(model)
    w = max(len(r["name"]) for r in rows)
    u = max(len(r["unit"]) for r in rows)
    say("parameters:")
    for r in rows:
        say(f"  {r['name']:<{w}}  {r['value']:>12.6g}  {r['unit']:<{u}}  {r['meaning']}")


def print_modes(rows: list[dict[str, Any]]) -> None:
    """Print :func:`mode_table` rows as a table.

    Parameters
    ----------
    rows : list of dict
        The modes.
    """
    w = max([len(r["dominant"]) for r in rows] + [8])
    say(f"  {'mode':>4}  {'f_n [Hz]':>10}  {'damping ratio':>13}  {'dominant':<{w}}  share")
    for i, r in enumerate(rows, start=1):
        share = r["participation"][r["dominant"]]
        say(
            f"  {i:>4}  {r['f_hz']:>10.4f}  {r['damping_ratio']:>13.4f}  "
            f"{r['dominant']:<{w}}  {100 * share:5.1f} %"
        )


def print_static_loads(loads: dict[str, float]) -> None:
    """Print :func:`static_loads` with their total.

    Parameters
    ----------
    loads : dict of str to float
        Corner -> static tyre load [N].
    """
    if not loads:
        return
    say("static tyre loads [N]:")
    w = max(len(c) for c in [*loads, "total"])
    for c, f in loads.items():
        say(f"  {c:<{w}}  {f:>12.1f}")
    say(f"  {'total':<{w}}  {sum(loads.values()):>12.1f}")

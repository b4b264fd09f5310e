"""Static design quantities per corner: static suspension deflection and ride frequency.

For a corner whose spring of stiffness k carries the static force Fs (its tyre's static
load minus the weight of its unsprung mass), the static deflection is Fs / k and the
ride frequency is sqrt(K / ms) / 2π with the ride rate K = k kt / (k + kt) (spring and
tyre in series) and the corner's sprung mass ms = Fs / g (Gillespie, Fundamentals of
Vehicle Dynamics, 1992, §5 "ride rate"). Both are closed forms in the model's parameters,
so they are smooth constraints of the NLP.
"""

from __future__ import annotations

import math

import casadi as ca

from ..models.core import Model

__all__ = ["corner_table", "static_expressions"]


def corner_table(model: Model) -> dict[str | None, tuple[str, ca.SX, str, str]]:
    """Corner -> (spring parameter, unsprung mass expression, tyre parameter, static key).

    Read from the corners the vehicle declares (:attr:`Model.corner_table`); empty for a
    model that declares none (no static quantities then).
    """
    return {
        label: (c.spring, c.unsprung_mass, c.tyre, c.static_load)
        for label, c in model.corner_table.items()
    }


def static_expressions(model: Model) -> dict[str, ca.SX]:
    """``static_deflection[c]`` [m] and ``ride_frequency_hz[c]`` [Hz] as SX of ``p``."""
    s = {n: model.p[i] for i, n in enumerate(model.param_names)}
    out = {}
    for corner, (k, m_u, kt, key) in corner_table(model).items():
        sfx = "" if corner is None else f"[{corner}]"
        Fs = model.static[key] - m_u * s["g"]
        K = s[k] * s[kt] / (s[k] + s[kt])
        out[f"static_deflection{sfx}"] = Fs / s[k]
        out[f"ride_frequency_hz{sfx}"] = ca.sqrt(K * s["g"] / Fs) / (2 * math.pi)
    return out

"""Equivalent (statistical) linearisation of a nonlinear damper on a random road.

A memoryless damper law F(v) (Coulomb, asymmetric, any smooth law of the relative
velocity) is replaced by the viscous coefficient that minimises the mean square error
E[(F(v) + c v)²] for the Gaussian relative velocity it actually sees:

    c_eq = -E[F(v) v] / σ_v²       (= -E[F'(v)] for Gaussian v, Stein's lemma),

and σ_v comes from the linear model with that c_eq, so the two are iterated to a fixed
point (Roberts and Spanos, Random Vibration and Statistical Linearization, 1990). The
expectation is a Gauss-Hermite quadrature of the component's own law (no re-derivation).
A constant mean force (for an asymmetric law) shifts the static position only and is not
part of the RMS.

References
----------
Roberts J B, Spanos P D (1990) Random Vibration and Statistical Linearization. Wiley.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..models import dampers
from ..models.core import Model
from ..models.quarter_car import quarter_car
from .spectra import rms

__all__ = ["EquivalentLinearisation", "equivalent_damping", "equivalent_linearisation"]


@dataclass(frozen=True)
class EquivalentLinearisation:
    """Result of :func:`equivalent_linearisation`.

    Attributes
    ----------
    c_eq : float
        Equivalent viscous damping [N s/m].
    sigma_v : float
        RMS relative velocity of the damper at the fixed point [m/s].
    rms : dict
        RMS of every output of the equivalent linear model (SI units).
    model : Model
        The equivalent linear quarter car.
    iterations : int
        Fixed-point iterations used.
    """

    c_eq: float
    sigma_v: float
    rms: Mapping[str, float]
    model: Model
    iterations: int


def _law(model: Model):
    """Damper force as a function of the relative velocity, vectorised (CasADi map)."""
    v = ca.SX.sym("v")
    x = ca.vertcat(0, v, 0, 0, *([0] * (model.nx - 4)))
    y = model.out(x, ca.DM.zeros(model.nu), ca.DM.zeros(model.nw), model.param_values())
    f = ca.Function("law", [v], [y[model.output_names.index("damper_force")]])
    return lambda vs: np.asarray(f.map(len(vs))(np.asarray(vs)[None, :])).ravel()


def equivalent_damping(model: Model, sigma_v: float, *, n_nodes: int = 80) -> float:
    """Statistically linearised damping -E[F(v) v] / σ_v² of a quarter car's damper.

    Parameters
    ----------
    model : Model
        A quarter car whose damper law depends on the relative velocity only.
    sigma_v : float
        RMS relative velocity [m/s], > 0.
    n_nodes : int
        Gauss-Hermite nodes, >= 10.

    Returns
    -------
    float
        c_eq [N s/m].

    Examples
    --------
    >>> from suspopt.models import quarter_car, dampers
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3,
    ...                   damper=dampers.Asymmetric(c_bump=1000.0, c_rebound=3000.0))
    >>> round(equivalent_damping(car, 0.2), 6)
    2000.0
    """
    s = float(sigma_v)
    if not (math.isfinite(s) and s > 0):
        raise ValueError(
            f"equivalent_damping: sigma_v must be finite and > 0 [m/s]; got {sigma_v!r}."
        )
    x, w = np.polynomial.hermite_e.hermegauss(int(n_nodes))
    F = _law(model)(s * x)
    return float(-np.sum(w * F * s * x) / math.sqrt(2 * math.pi) / s**2)


def equivalent_linearisation(
    model: Model,
    road_class: str | None = "C",
    speed_mps: float = 20.0,
    *,
    weighting: Mapping[str, str] | None = None,
    tol: float = 1e-8,
    max_iter: int = 100,
    **road,
) -> EquivalentLinearisation:
    """Statistical linearisation of a quarter car's nonlinear damper on an ISO 8608 road.

    Parameters
    ----------
    model : Model
        A quarter car (:func:`suspopt.models.quarter_car`) with a damper law of the relative
        velocity (``Coulomb``, ``Asymmetric``, a smooth custom law).
    road_class : str, optional
        ISO 8608 class (or give ``Gd0=``).
    speed_mps : float
        Forward speed [m/s], > 0.
    weighting : dict, optional
        ISO 2631-1 weightings for the RMS, e.g. ``{"body_acc": "Wk"}``.
    tol : float
        Relative change of c_eq that ends the iteration, > 0.
    max_iter : int
        Most iterations, >= 1.
    **road
        Further road arguments of :func:`suspopt.linear.rms` (``level``, ``Gd0``...).

    Returns
    -------
    EquivalentLinearisation

    Raises
    ------
    SolverError
        The fixed-point iteration did not converge.

    Examples
    --------
    >>> from suspopt.models import quarter_car, dampers
    >>> car = quarter_car(ms=250.0, mu=35.0, ks=16e3, kt=160e3, damper=dampers.Coulomb(F0=200.0))
    >>> eq = equivalent_linearisation(car, "C", 20.0)
    >>> round(eq.c_eq * eq.sigma_v / 200.0, 2)  # ~ sqrt(2/pi) for a sharp Coulomb law
    0.8
    """
    from ..errors import SolverError

    if model.name != "quarter_car":
        raise ValueError(
            f"equivalent_linearisation: needs a quarter car (one damper); got {model.name!r}."
        )
    base = {k: model.params[k] for k in ("ms", "mu", "ks", "kt", "ct", "g")}

    def linear(c: float) -> Model:
        return quarter_car(
            base["ms"],
            base["mu"],
            base["ks"],
            base["kt"],
            dampers.Linear(c=c),
            ct=base["ct"],
            g=base["g"],
        )

    A0 = np.array(
        model.jacobians(
            np.zeros(model.nx), np.zeros(model.nu), np.zeros(model.nw), model.param_values()
        )[0]
    )
    c = max(float(-A0[1, 1] * base["ms"]), 1.0)  # the slope at rest, as a start
    for it in range(1, max_iter + 1):
        r = rms(linear(c), road_class, speed_mps, outputs=["damper_vel"], **road)
        sigma = r["damper_vel"]
        c_new = equivalent_damping(model, sigma)
        if abs(c_new - c) <= tol * max(c, 1.0):
            lin = linear(c_new)
            full = rms(lin, road_class, speed_mps, weighting=weighting, **road)
            return EquivalentLinearisation(c_new, full["damper_vel"], full, lin, it)
        c = 0.5 * (c + c_new)  # damped update: the map can overshoot for dry friction
    raise SolverError(
        f"equivalent_linearisation: no fixed point after {max_iter} iterations "
        f"(last c_eq = {c:g} N s/m)."
    )

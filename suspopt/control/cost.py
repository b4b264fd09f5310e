"""The quadratic ride cost shared by clipped-optimal control, the MPC and the evaluation."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .._validation import nonnegative

__all__ = ["Weights"]

#: Default weights, comfort-oriented: body acceleration 1 (m/s²)⁻² against suspension
#: travel 3e3 m⁻², so that for a passenger-car corner on an ISO class C road (about
#: 1 m/s² and 10 mm RMS) travel costs about a third of comfort; tyre load unweighted.
#: An engineering choice (not from a standard), kept by issue 8's acceptance case.
DEFAULT_OUTPUTS = {"body_acc": 1.0, "susp_defl": 3e3, "tyre_force": 0.0}


@dataclass(frozen=True, kw_only=True)
class Weights:
    """Stage cost l = Σ_o w_o y_o² + force Σ_k F_k² per sample.

    Parameters
    ----------
    outputs : dict of str to float
        Weight of each output [1/unit²], >= 0, by output name (``"susp_defl[FL]"``) or by
        its name without the corner (``"susp_defl"``: every corner). Default: body
        acceleration 1 (m/s²)⁻², suspension travel 3e3 m⁻², tyre force 0.
    force : float
        Weight of each damper force [1/N²], >= 0 (default 0).

    Examples
    --------
    >>> w = Weights(outputs={"body_acc": 1.0, "susp_defl": 1e4})
    >>> w.vector(("body_acc", "susp_defl[FL]", "susp_defl[FR]", "pitch_acc")).tolist()
    [1.0, 10000.0, 10000.0, 0.0]
    """

    outputs: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_OUTPUTS))
    force: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.outputs, Mapping):
            raise TypeError(
                f"Weights: outputs must be a dict of output name to weight; got "
                f"{type(self.outputs).__name__}."
            )
        clean = {}
        for k, v in self.outputs.items():
            clean[str(k)] = nonnegative("Weights", f"outputs[{k!r}]", v, unit="1/unit²")
        object.__setattr__(self, "outputs", MappingProxyType(clean))
        object.__setattr__(self, "force", nonnegative("Weights", "force", self.force, unit="1/N²"))

    def vector(self, output_names, *, where: str = "Weights") -> np.ndarray:
        """The weight of each of ``output_names`` (0 for those not weighted).

        Parameters
        ----------
        output_names : sequence of str
            The outputs to weight, in order (a model's ``output_names``). A weight given
            by a name without the corner applies to every corner of that output; a weight
            given by the full name overrides it.
        where : str
            Who is asking, for error messages (default ``"Weights"``).

        Returns
        -------
        ndarray
            Shape (len(output_names),) [1/unit²].

        Raises
        ------
        ValueError
            A weighted name matches no output.
        """
        names = tuple(output_names)
        w = np.zeros(len(names))
        for key, val in self.outputs.items():
            hits = [i for i, n in enumerate(names) if n == key or n.partition("[")[0] == key]
            if not hits:
                raise ValueError(
                    f"{where}: weighted output {key!r} is not an output of the model; "
                    f"available: {', '.join(names)}."
                )
            for i in hits:
                if names[i] == key or names[i] not in self.outputs:
                    w[i] = val
        return w

    def stage_cost(self, y: np.ndarray, forces: np.ndarray, output_names) -> np.ndarray:
        """Stage cost of each sample, ``l = Σ_o w_o y_o² + force Σ_k F_k²`` [-].

        Parameters
        ----------
        y : array_like
            Outputs, shape (n_out, n_t), in the order of ``output_names`` [SI units].
        forces : array_like
            Damper forces, shape (n_ch, n_t) [N].
        output_names : sequence of str
            The names of the rows of ``y`` (see :meth:`vector`).

        Returns
        -------
        ndarray
            Shape (n_t,): the cost of each sample.
        """
        w = self.vector(output_names)
        y = np.asarray(y, dtype=float)
        F = np.asarray(forces, dtype=float)
        return w @ (y**2) + self.force * np.sum(F**2, axis=0)

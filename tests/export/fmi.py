"""Drive an FMU with FMPy by hand: the helpers of the export tests."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

from fmpy import extract, read_model_description  # noqa: E402
from fmpy import fmi2 as F  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

__all__ = ["FMICallException", "Slave", "road", "zoh_commands"]


@dataclass
class Slave:
    """One FMU2Slave instance with its log (status, message) and value references."""

    path: Path
    log: list[tuple[int, str]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.md = read_model_description(str(self.path))
        self.folder = extract(str(self.path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.causality = {v.name: v.causality for v in self.md.modelVariables}
        self.slave = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.folder,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName="test",
        )
        cb = F.fmi2CallbackFunctions()
        self._logger = F.fmi2CallbackLoggerTYPE(self._log)
        cb.logger = self._logger
        cb.allocateMemory = F.fmi2CallbackAllocateMemoryTYPE(F.calloc)
        cb.freeMemory = F.fmi2CallbackFreeMemoryTYPE(F.free)
        self._callbacks = cb  # no logger proxy: the FMU formats its messages itself
        self.slave.instantiate(callbacks=cb)

    def _log(self, env, name, status, category, message) -> None:
        self.log.append((int(status), message.decode()))

    def names(self, causality: str) -> list[str]:
        return [n for n, c in self.causality.items() if c == causality]

    def set(self, values: dict[str, float]) -> None:
        self.slave.setReal([self.vr[n] for n in values], [float(v) for v in values.values()])

    def get(self, names) -> np.ndarray:
        return np.array(self.slave.getReal([self.vr[n] for n in names]))

    def start(self, params: dict[str, float] | None = None, x0: dict[str, float] | None = None):
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        if params:
            self.set(params)
        if x0:
            self.set(x0)
        self.slave.exitInitializationMode()

    def run(self, t, W, U, w_names, u_names, y_names, stride: int = 1) -> np.ndarray:
        """Outputs at t[0], t[stride], ...: inputs set at each point, the road inputs'
        derivatives the slope to the next point, one doStep to it."""
        idx = np.arange(0, t.size, stride)
        Y = np.empty((len(y_names), idx.size))
        w_vr = [self.vr[n] for n in w_names]
        for j, k in enumerate(idx):
            self.set(
                {
                    **dict(zip(u_names, U[:, k], strict=True)),
                    **dict(zip(w_names, W[:, k], strict=True)),
                }
            )
            if j + 1 < idx.size:
                h = t[idx[j + 1]] - t[k]
                slope = (W[:, idx[j + 1]] - W[:, k]) / h
                if w_vr:
                    self.slave.setRealInputDerivatives(w_vr, [1] * len(w_vr), list(slope))
            Y[:, j] = self.get(y_names)
            if j + 1 < idx.size:
                self.slave.doStep(t[k], t[idx[j + 1]] - t[k])
        return Y

    def close(self) -> None:
        self.slave.freeInstance()


def road(names, t) -> dict[str, np.ndarray]:
    """Road inputs per wheel: two sines and a bump, and their exact rates (``zr_dot``)."""
    out = {}
    wheels = [n for n in names if n.partition("[")[0] == "zr"]
    for i, n in enumerate(wheels):
        f1, f2, phase = 1.1 + 0.6 * i, 7.3 + 1.9 * i, 0.7 * i
        s = 2 * np.pi
        bump_at = 0.15 + 0.05 * i
        b = np.exp(-(((t - bump_at) / 0.02) ** 2))
        out[n] = 0.01 * np.sin(s * f1 * t + phase) + 0.003 * np.sin(s * f2 * t) + 0.02 * b
        out[n.replace("zr", "zr_dot", 1)] = (
            0.01 * s * f1 * np.cos(s * f1 * t + phase)
            + 0.003 * s * f2 * np.cos(s * f2 * t)
            + 0.02 * b * (-2 * (t - bump_at) / 0.02**2)
        )
    return out


def zoh_commands(names, t, lo: float, hi: float) -> dict[str, np.ndarray]:
    """A command per input sweeping [lo, hi] (held over each sample in both runs)."""
    return {
        n: lo + (hi - lo) * (0.5 + 0.5 * np.sin(2 * np.pi * (3.0 + i) * t + i))
        for i, n in enumerate(names)
    }

"""Shared by the export tests: the C compiler, a sanitizer probe, an exported package
through ctypes."""

from __future__ import annotations

import ctypes
import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

from suspopt.export.package import MANIFEST


def cc() -> str | None:
    """The compiler the exports use ($CC, gcc or cc), or None."""
    return shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")


def sanitizers_work(tmp_path: Path) -> bool:
    """Whether the compiler builds and runs a program with address/undefined sanitizers."""
    probe = tmp_path / "probe.c"
    probe.write_text("int main(void) { return 0; }\n")
    done = subprocess.run(
        [cc(), "-fsanitize=address,undefined", str(probe), "-o", str(tmp_path / "probe")],
        capture_output=True,
    )
    return done.returncode == 0 and subprocess.run([str(tmp_path / "probe")]).returncode == 0


class Package:
    """An exported package's shared library through ctypes: its memory, init, step, reset
    and the manifest's signals."""

    def __init__(self, folder: Path, lib: Path) -> None:
        self.meta = json.loads((folder / MANIFEST).read_text())
        p = self.meta["prefix"]
        self.lib = ctypes.CDLL(str(lib))
        vp = ctypes.c_void_p
        size = getattr(self.lib, f"{p}_memory_size")
        size.restype = ctypes.c_ulong
        self._step = getattr(self.lib, f"{p}_step")
        self._step.restype, self._step.argtypes = ctypes.c_int, [vp] * 4
        self._reset = getattr(self.lib, f"{p}_reset")
        self._reset.argtypes = [vp]
        self.mem = ctypes.create_string_buffer(int(size()))
        assert getattr(self.lib, f"{p}_init")(self.mem) == 0
        self.names = [s["name"] for s in self.meta["inputs"]]
        self.sources = [(s["source"], s["index"]) for s in self.meta["inputs"]]
        self.preview_rows = [s["name"] for s in self.meta["preview"]]
        self.preview_samples = int(self.meta["preview_samples"])
        self.out = np.zeros(len(self.meta["commands"]))

    def reset(self) -> None:
        self._reset(self.mem)

    def step(self, meas, preview=None) -> tuple[int, np.ndarray]:
        """(status, commands) for the inputs ``meas`` and the ``preview`` (None: none)."""
        m = np.ascontiguousarray(meas, dtype=float)
        p = None if preview is None else np.ascontiguousarray(preview, dtype=float)
        status = self._step(
            self.mem, m.ctypes.data, None if p is None else p.ctypes.data, self.out.ctypes.data
        )
        return status, self.out.copy()

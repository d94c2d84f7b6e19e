"""Talk to the compiled generated-C test driver (tests/c/vi_driver.c) over pipes."""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np


class VIDriverError(RuntimeError):
    pass


class VIDriver:
    """One long-lived driver process for one model."""

    def __init__(self, build: Path, model: str):
        exe = build / "bin" / f"vi_driver_{model}"
        self.proc = subprocess.Popen([str(exe)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     text=True, bufsize=1)

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=10)

    def request(self, cmd: str, *arrays) -> list[str]:
        parts = [cmd] + [" ".join(repr(float(v)) for v in np.ravel(a)) for a in arrays]
        self.proc.stdin.write(" ".join(parts) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise VIDriverError(f"driver exited on request {cmd!r}")
        return line.split()

    def numbers(self, cmd: str, *arrays) -> np.ndarray:
        return np.array([float(t) for t in self.request(cmd, *arrays)])

    def step(self, x, u, prm) -> np.ndarray:
        tokens = self.request("step", x, u, prm)
        if tokens[0] != "ok":
            raise VIDriverError(" ".join(tokens))
        return np.array([float(t) for t in tokens[2:]])

    def rollout(self, x0, prm, us, nx: int) -> np.ndarray:
        tokens = self.request(f"rollout {len(us)}", x0, prm, np.asarray(us))
        if "error" in tokens:
            i = tokens.index("error")
            raise VIDriverError(" ".join(tokens[i:]))
        return np.array([float(t) for t in tokens]).reshape(len(us), nx)

"""``python -m virhc codegen bench``: microseconds per call of the compiled generated C.

Runs the C test driver (built by CMake) so the timing loop itself is in C and
nothing of Python's call overhead is measured.
"""
from __future__ import annotations

import os
import shutil
import platform
import subprocess
from pathlib import Path

import numpy as np

from ..paths import SOURCE_ROOT as ROOT, WORK_ROOT


def _build_dir() -> Path:
    out = Path(os.environ.get("VIRHC_BUILD_DIR", WORK_ROOT / "build"))
    if not (out / "CMakeCache.txt").is_file():
        subprocess.run(["cmake", "-S", str(ROOT), "-B", str(out), "-G", "Ninja" if shutil.which("ninja") else "Unix Makefiles",
                        "-DCMAKE_BUILD_TYPE=Release"], check=True, stdout=subprocess.DEVNULL)
    subprocess.run(["cmake", "--build", str(out)], check=True, stdout=subprocess.DEVNULL)
    return out


def _operating_point(mdl) -> tuple[np.ndarray, np.ndarray]:
    """A swinging, moving state: the configuration and velocities of a mid-run crane."""
    nd = mdl.model.nd
    q = np.zeros(mdl.nq)
    if mdl.model.name == "crane":
        th, r, xr = 0.2, 0.9, 0.1
        q = np.array([xr + r * np.sin(th), mdl.params["h0"] - r * np.cos(th), xr, r])
    else:
        q[:nd] = 0.3
    qdot = np.full(mdl.nq, 0.3)
    x = mdl.state_from_continuous(q, qdot)
    return x, q[nd:] + mdl.dt * qdot[nd:]


def run_bench(models, calls: int) -> int:
    from .api import load_model

    build = _build_dir()
    print(f"machine: {platform.machine()} {platform.processor() or ''} {os.cpu_count()} cores, "
          f"build {build}")
    print(f"{'model':10s} {'step [us]':>10s} {'newton it':>10s} {'linearize [us]':>15s} {'hessian_z [us]':>15s}")
    for model in models:
        mdl = load_model(model.name, dt=0.1)
        x, u = _operating_point(mdl)
        exe = build / "bin" / f"vi_driver_{model.name}"
        request = " ".join(["bench", str(calls)] + [repr(float(v)) for v in np.r_[x, u, mdl.prm]])
        out = subprocess.run([str(exe)], input=request + "\n", capture_output=True, text=True, check=True)
        rows = {line.split()[0]: line.split()[1:] for line in out.stdout.splitlines()}
        print(f"{model.name:10s} {float(rows['step'][0]):10.3f} {rows['step'][1]:>10s} "
              f"{float(rows['linearize'][0]):15.3f} {float(rows['hessian_z'][0]):15.3f}")
    return 0

"""``python -m virhc codegen bench``: microseconds per call of the compiled generated C.

Times in the build's binding of the generated C (virhc/host/core_binding.py, virhc_vi_<model>): the
timing loop itself is in C, so nothing of Python's call overhead is measured.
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
    # Kinematic inputs: where the configurations go next; force inputs (the cart-pole's): zero.
    u = np.zeros(mdl.nu)
    u[:mdl.nq - nd] = q[nd:] + mdl.dt * qdot[nd:]
    return x, u


def _model_build_dir(model, spec: str, shipped_build) -> Path:
    """Where ``model``'s VI module is: every host build compiles the shipped models' (``make
    build``'s tree, built here as needed); a model file's is in its own tree ``build-<name>/``,
    generated, configured and built as `virhc build --model FILE.py` does."""
    from ..models import MODELS, is_model_path

    if not is_model_path(spec) and model.name in MODELS:
        return shipped_build()
    from virhc.host.model_run import ensure_vi_module

    return ensure_vi_module(model, spec)


def run_bench(models, calls: int, specs=None) -> int:
    """Time each of ``models`` (``specs``: the names or files they were given by, default their
    names) in its build's VI module."""
    from functools import lru_cache

    from .api import load_model

    shipped_build = lru_cache(maxsize=None)(_build_dir)
    print(f"machine: {platform.machine()} {platform.processor() or ''} {os.cpu_count()} cores")
    print(f"{'model':10s} {'step [us]':>10s} {'newton it':>10s} {'linearize [us]':>15s} {'hessian_z [us]':>15s}"
          f"  build")
    for model, spec in zip(models, specs or [m.name for m in models]):
        build = _model_build_dir(model, spec, shipped_build)
        mdl = load_model(model.name, dt=0.1)
        x, u = _operating_point(mdl)
        from virhc.host.core_binding import load_vi

        f = lambda a: np.ascontiguousarray(a, dtype=float)
        r = load_vi(model.name, build).bench(calls, f(x), f(u), f(mdl.prm))
        print(f"{model.name:10s} {r['step_us']:10.3f} {r['newton_iterations']:>10d} "
              f"{r['linearize_us']:15.3f} {r['hessian_z_us']:15.3f}  {build}")
    return 0

"""Shared fixtures: the CMake build every test drives, and per-model cases."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))


def build_dir() -> Path:
    return Path(os.environ.get("VIRHC_BUILD_DIR", ROOT / "build"))


@pytest.fixture(scope="session")
def built() -> Path:
    """Configure (once) and build the host tree; returns the build directory."""
    out = build_dir()
    if not (out / "CMakeCache.txt").is_file():
        subprocess.run(["cmake", "-S", str(ROOT), "-B", str(out), "-G", "Ninja" if shutil.which("ninja") else "Unix Makefiles",
                        "-DCMAKE_BUILD_TYPE=Release", f"-DPython_EXECUTABLE={sys.executable}"],  # nanobind's
                       check=True, capture_output=True)
    # VIRHC_BUILD_TARGETS="crane_fw ..." builds only those (e.g. while another target is broken).
    targets = os.environ.get("VIRHC_BUILD_TARGETS", "").split()
    proc = subprocess.run(["cmake", "--build", str(out), *(["--target", *targets] if targets else [])],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.fail(f"build failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    return out

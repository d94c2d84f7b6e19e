"""`pip install .` from a fresh clone into a fresh venv gives a working toolchain, away from the checkout.

As a user's first install does: the sources are what a clone has (the tracked files and new ones
not ignored, so no `.venv/` or build tree of the checkout's), the venv is new (so no cmeel-eigen
until pip brings it), and pip builds the wheel in its isolated build environment (scikit-build-core;
cmake/python_package.cmake says what goes in), with the system's Eigen kept out of the search so
the cmeel-eigen build requirement is what must be found. Then, from a folder outside the
repository and with none of the checkout's VIRHC_* variables: ``virhc --version``, a closed loop on
the wheel's own host firmware, the notebook API in process (the wheel's own core module) against
the same on the host firmware, the generator's ``--check`` of the wheel's sources, and ``virhc
build`` of a model file.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
MODEL_FILE = ROOT / "tests" / "models" / "double_pendulum_cart.py"


def _run(cmd, cwd, env, timeout=900):
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def _clone_without_build_state(dest: Path) -> Path:
    """The checkout's files as a fresh clone has them, with this checkout's uncommitted edits."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                            capture_output=True, check=True).stdout.decode().split("\0")
    for rel in filter(None, listed):
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)
    return dest


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A fresh venv with this checkout installed by `pip install <clone>`; its bin/, a work folder, its env."""
    tmp = tmp_path_factory.mktemp("wheel")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("VIRHC_", "PYTHON", "VIRTUAL_ENV", "CMAKE"))}
    clone = _clone_without_build_state(tmp / "clone")
    assert not (clone / ".venv").exists() and not (clone / "build").exists()
    _run([sys.executable, "-m", "venv", tmp / "venv"], tmp, env)
    python = tmp / "venv" / "bin" / "python"
    has_eigen_wheel = "import os, sys; sys.exit(any(os.path.isdir(os.path.join(p, 'cmeel.prefix')) for p in sys.path))"
    bare = subprocess.run([python, "-c", has_eigen_wheel], capture_output=True, cwd=tmp, env=env)
    assert bare.returncode == 0, "the fresh venv must not have cmeel-eigen before the install"
    # A machine with libeigen3-dev would find Eigen under /usr whatever the build requirement
    # does: keep it out, so this tests the path of a machine without it.
    build_env = dict(env, CMAKE_ARGS="-DCMAKE_IGNORE_PREFIX_PATH=/usr;/usr/local")
    _run([python, "-m", "pip", "install", "-q", clone], tmp, build_env)
    work = tmp / "work"
    work.mkdir()
    env["VIRHC_HOME"] = str(tmp / "home")  # where an installed virhc builds; must not be the checkout
    return tmp / "venv" / "bin", work, env


def test_version_from_the_installed_package(installed):
    bin_dir, work, env = installed
    out = _run([bin_dir / "virhc", "--version"], work, env).stdout.strip()
    assert out.startswith("virhc 0.") and "(protocol v" in out, out
    assert _run([bin_dir / "python", "-m", "virhc", "--version"], work, env).stdout.strip() == out


def test_a_closed_loop_on_the_wheels_own_firmware(installed):
    bin_dir, work, env = installed
    _run([bin_dir / "virhc", "run", "--controller", "rhc", "--duration", "3", "--out", work / "run", "--no-progress"],
         work, env)
    summary = json.loads((work / "run" / "summary.json").read_text())
    assert summary["controller"] == "rhc" and summary["solver_status"]["converged"] == 30
    assert summary["rms_error_m"] < 0.03
    assert not (Path(env["VIRHC_HOME"]) / "build").exists()  # nothing was built: the wheel ships crane_fw


def test_the_notebook_api_outside_the_checkout(installed):
    bin_dir, work, env = installed
    script = textwrap.dedent("""
        import virhc, virhc.paths
        assert not virhc.paths.IS_CHECKOUT, virhc.paths.PACKAGE
        run = virhc.simulate(model="crane", controller="lqr", target="inproc", duration_s=2.0, out="api-run")
        assert run.summary["target"] == "inproc"
        host = virhc.simulate(model="crane", controller="lqr", target="host", duration_s=2.0)
        assert abs(host.rms_error - run.rms_error) < 1e-9 * run.rms_error
        again = virhc.load_run("api-run")
        assert again.trace.equals(run.trace)
        run.plot("api-run/plot.png")
        print(run.rms_error, len(run.trace))
    """)
    out = _run([bin_dir / "python", "-c", script], work, env).stdout.split()
    assert float(out[0]) < 0.05 and int(out[1]) == 21


def test_the_wheels_sources_are_what_the_generator_writes(installed):
    bin_dir, work, env = installed
    out = _run([bin_dir / "virhc", "codegen", "--check"], work, env).stdout
    assert "up to date" in out and "/_source/generated_c" in out, out


def test_virhc_build_makes_a_users_model_from_the_installed_sources(installed):
    bin_dir, work, env = installed
    out = _run([bin_dir / "virhc", "build", "--model", MODEL_FILE], work, env).stdout.strip().splitlines()[-1]
    exe = Path(out)
    assert exe.is_file() and exe.name == "double_pendcart_fw" and Path(env["VIRHC_HOME"]) in exe.parents
    _run([bin_dir / "virhc", "run", "--model", MODEL_FILE, "--controller", "lqr", "--duration", "1",
          "--out", work / "own", "--no-progress"], work, env)
    assert json.loads((work / "own" / "summary.json").read_text())["model"] == "double_pendcart"

"""`pip install .` (not editable) into a fresh venv gives a working toolchain, away from the checkout.

The wheel is built by scikit-build-core from this checkout (cmake/python_package.cmake says what
goes in); the venv gets it and its dependencies from the package index, as a user's would. Then,
from a folder outside the repository and with none of the checkout's VIRHC_* variables:
``virhc --version``, a closed loop on the wheel's own host firmware, the notebook API in process
(the wheel's own core module) against the same on the host firmware, the
generator's ``--check`` of the wheel's sources, and ``virhc build`` of a model file.
"""
from __future__ import annotations

import json
import os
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


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A fresh venv with the wheel of this checkout installed; its bin/, a work folder, its env."""
    tmp = tmp_path_factory.mktemp("wheel")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("VIRHC_", "PYTHON", "VIRTUAL_ENV"))}
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", tmp / "dist", ROOT], tmp, env)
    wheels = list((tmp / "dist").glob("virhc-*.whl"))
    assert len(wheels) == 1, wheels
    _run([sys.executable, "-m", "venv", tmp / "venv"], tmp, env)
    _run([tmp / "venv" / "bin" / "python", "-m", "pip", "install", "-q", wheels[0]], tmp, env)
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

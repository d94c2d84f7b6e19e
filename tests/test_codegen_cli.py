"""Regeneration is byte-identical and --check catches stale or hand-edited files."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from virhc import codegen

ROOT = Path(__file__).resolve().parent.parent
GEN = ROOT / "generated_c"


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "virhc", "codegen", *args], capture_output=True, text=True, cwd=ROOT)


def test_regenerating_into_a_fresh_directory_is_byte_identical(tmp_path):
    out = tmp_path / "gen"
    proc = _cli("--out", str(out))
    assert proc.returncode == 0, proc.stderr
    fresh = sorted(p.name for p in out.iterdir())
    assert fresh == sorted(p.name for p in GEN.iterdir())
    for name in fresh:
        assert (out / name).read_bytes() == (GEN / name).read_bytes(), f"{name} differs"


def test_check_passes_on_the_checked_in_code():
    proc = _cli("--check")
    assert proc.returncode == 0, proc.stderr
    assert "up to date" in proc.stdout


def test_check_names_a_hand_edited_file(tmp_path):
    out = tmp_path / "gen"
    shutil.copytree(GEN, out)
    target = out / "crane_vi.c"
    target.write_text(target.read_text().replace("a0=", "a0 =", 1))
    proc = _cli("--check", "--out", str(out))
    assert proc.returncode == 1
    assert "crane_vi.c" in proc.stderr and "pendcart_vi.c" not in proc.stderr


def test_check_names_missing_and_leftover_files(tmp_path):
    out = tmp_path / "gen"
    shutil.copytree(GEN, out)
    (out / "crane_dims.h").unlink()
    (out / "old_model_vi.c").write_text("/* left over */\n")
    proc = _cli("--check", "--out", str(out))
    assert proc.returncode == 1
    assert "crane_dims.h" in proc.stderr and "old_model_vi.c" in proc.stderr


def test_help_explains_the_commands():
    proc = _cli("--help")
    assert proc.returncode == 0
    for word in ("--check", "bench", "generated_c"):
        assert word in proc.stdout


def test_unknown_model_is_a_clear_error():
    proc = _cli("--model", "trebuchet", "--check")
    assert proc.returncode == 2 and "unknown model 'trebuchet'" in proc.stderr


def test_python_api_shapes_names_and_errors():
    crane = codegen.load_model("crane", dt=0.1)
    assert (crane.nx, crane.nu, crane.dt) == (8, 2, 0.1)
    assert crane.config_names == ["xm", "ym", "xr", "r"]
    assert crane.state_names == ["xm", "ym", "xr", "r", "p_xm", "p_ym", "v_xr", "v_r"]
    # Hanging at rest is a fixed point; its discrete momentum is not zero but
    # -dt m g / 2 (p = D2 Ld excludes the string's impulse at the node).
    x = np.array([0.0, 0.0, 0.0, 1.0, 0, -0.1 * 0.1244 * 9.81 / 2, 0, 0])
    assert np.allclose(crane.step(x, [0.0, 1.0]), x, atol=1e-14)
    assert np.allclose(crane.rest_state([0.0, 0.0, 0.0, 1.0]), x, atol=1e-15)
    with pytest.raises(ValueError, match="x must have 8 entries"):
        crane.step(x[:3], [0.0, 1.0])
    with pytest.raises(ValueError, match="dt must be a positive"):
        codegen.load_model("crane", dt=-0.1)
    with pytest.raises(ValueError, match="unknown parameter"):
        codegen.load_model("crane", mass=1.0)
    with pytest.raises(KeyError, match="known models"):
        codegen.load_model("trebuchet")


def test_bench_times_a_model_file_in_its_own_build_tree():
    # A model file's VI module is in no tree but its own (build-<name>/, as `virhc build` makes):
    # bench generates, configures and builds what it needs there.
    model_file = ROOT / "tests" / "models" / "double_pendulum_cart.py"
    proc = _cli("bench", "--model", str(model_file), "--calls", "100")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    row = next(line for line in proc.stdout.splitlines() if line.startswith("double_pendcart"))
    step_us, newton_it = float(row.split()[1]), int(row.split()[2])
    assert step_us > 0 and newton_it >= 1
    assert row.split()[-1] == str(ROOT / "build-double_pendcart")

"""The benchmark runs in its short mode and its report has every field (no timing assertion)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ROW_KEYS = {"solver", "rate_hz", "horizon", "solve_us_median", "solve_us_p99", "solve_us_max",
            "instructions_median", "iterations_median", "cost"}


def test_bench_smoke_run_writes_a_complete_report(built, tmp_path):
    env = dict(os.environ, VIRHC_FIRMWARE=str(built / "bin" / "crane_fw"))
    out = subprocess.run([sys.executable, "-m", "virhc", "bench", "--quick", "--no-progress", "--out", str(tmp_path)],
                         capture_output=True, text=True, cwd=ROOT, env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    report = json.loads((tmp_path / "bench.json").read_text())
    assert {"cpu", "cores"} <= set(report["machine"])
    rows = report["rows"]
    solvers = {r["solver"] for r in rows}
    assert {"host", "host-firmware", "python", "ipopt"} <= solvers
    for r in rows:
        assert ROW_KEYS <= set(r), r["solver"]
        assert r["solve_us_median"] > 0 and r["solve_us_max"] >= r["solve_us_median"]
    board = [r for r in rows if r["solver"] in ("board", "board-m4f")]
    for r in board:
        assert r["instructions_median"] > 0
        # Each board row says which board, in which precision, and its footprint.
        assert r["board"] in ("m7", "m4f") and r["precision"] in ("double", "float")
        assert r["ram_bytes"] > 0 and r["text_bytes"] > 0
    # Everyone solved the same windows to the same optimum.
    for n in {r["horizon"] for r in rows}:
        costs = [r["cost"] for r in rows if r["horizon"] == n and r["solver"] in ("host", "python", "ipopt")]
        assert max(costs) - min(costs) <= 1e-6 * max(costs)
    for name in ("bench.md", "bench_time.png", "bench_scaling.png"):
        assert (tmp_path / name).stat().st_size > 100

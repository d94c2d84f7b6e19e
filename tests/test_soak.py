"""A short soak: 10^4 ticks of RHC at 30 Hz (lockstep) with one streamed reference point per
tick, through ``python -m virhc soak`` as people run it (``make soak`` runs 10^5).

Measured here: 10^4 ticks in 14 s (870 ticks/s); crane_fw RSS 2.2 MiB, flat (0 KiB growth
after warm-up); host RSS 95 MiB, +36 KiB after warm-up (it was +225 MB per hour of 30 Hz
when the whole trace was kept as Python objects: about 2 KiB per tick).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TICKS = 10_000


def test_soak_memory_is_flat_and_the_run_is_clean(built, tmp_path):
    env = {**os.environ, "VIRHC_FIRMWARE": str(built / "bin" / "crane_fw")}
    out = subprocess.run([sys.executable, "-m", "virhc", "soak", "--ticks", str(TICKS), "--sample-every", "250",
                          "--out", str(tmp_path), "--no-progress"], capture_output=True, text=True, cwd=ROOT,
                         env=env, timeout=600)
    assert out.returncode == 0, out.stderr
    r = json.loads((tmp_path / "soak.json").read_text())
    assert r["ticks"] == TICKS and len(r["samples"]) == TICKS // 250
    assert r["reference_points"] >= TICKS  # streamed all the way: the 1024-point ring was reused ~10 times
    fw, host = r["firmware_rss"], r["host_rss"]
    assert fw["first_kb"] and all(s["firmware_kb"] for s in r["samples"])
    assert fw["growth_after_warmup_kb"] <= 64, fw  # no heap after init: measured 0
    assert host["growth_after_warmup_kb"] <= 2048, host  # measured 36 KiB; 10^4 ticks kept as objects: ~20 MiB
    assert r["deadline_misses"] == 0 and r["lost_ticks"] == 0
    assert r["unexpected_faults"] == {}, r["faults"]
    assert r["faults"]["stop_reason"] == 1  # the host's STOP ended it
    assert r["solver_status"]["converged"] == TICKS
    assert (tmp_path / "soak.png").stat().st_size > 10_000
    assert len((tmp_path / "run" / "trace.csv").read_text().splitlines()) == 1 + TICKS + 1
    assert "ticks/s" in out.stdout

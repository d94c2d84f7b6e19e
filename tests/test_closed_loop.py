"""Host-in-the-loop: the real firmware binary, the real link, the simulated plant.

Bounds were chosen from measured runs (nominal plant, seed 0) and leave room:
RMS payload error measured at 10 Hz: IK 5.33 cm, LQR 2.19 cm, full FB 0.98 cm,
RHC(15) 1.00 cm; normed cost IK 0.145 > LQR 0.033 > RHC 0.011, full FB 0.011.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from virhc.host.experiment import run_one
from virhc.host.settings import CONTROLLERS, RunSettings

ROOT = Path(__file__).resolve().parent.parent
SUMMARY_KEYS = {"controller", "rate_hz", "horizon", "steps", "normed_cost", "rms_error_m", "max_error_m",
                "deadline_misses", "solve_us", "iterations", "faults", "target"}


@pytest.fixture(scope="module")
def runs(built, tmp_path_factory):
    """Every controller at 6 and 10 Hz, nominal, run once for the whole module."""
    os.environ["VIRHC_FIRMWARE"] = str(built / "bin" / "crane_fw")
    base = tmp_path_factory.mktemp("runs")
    out = {}
    for rate in (6.0, 10.0):
        for controller in CONTROLLERS:
            s = RunSettings(controller=controller, rate_hz=rate)
            d = base / f"{controller}_{rate:g}"
            res, paths = run_one(s, "host", d, progress=False)
            out[(controller, rate)] = (res["summary"], d)
    return out


@pytest.mark.parametrize("controller", list(CONTROLLERS))
def test_each_controller_completes_at_10hz_without_faults(runs, controller):
    s, d = runs[(controller, 10.0)]
    assert SUMMARY_KEYS <= set(s)
    assert s["steps"] == 100 and s["target"] == "host"
    assert {"median", "p99", "max"} <= set(s["solve_us"]) and {"median", "max"} <= set(s["iterations"])
    f = s["faults"]
    for name in ("cobs_errors", "crc_errors", "short_frames", "oversize_frames", "version_errors", "unknown_type",
                 "bad_length", "bad_value", "bad_mode", "rejected_measurements", "missing_measurements",
                 "watchdog_trips", "vi_failures", "solver_failures", "deadline_misses"):
        assert f[name] == 0, (name, f[name])
    assert json.loads((d / "summary.json").read_text())["controller"] == controller
    header = (d / "trace.csv").read_text().splitlines()[0].split(",")
    assert {"t", "ref_xm", "xm", "est_xm", "cmd_v_xr", "solver_status", "iterations"} <= set(header)
    assert len((d / "trace.csv").read_text().splitlines()) == 1 + 101
    assert (d / "tracking.png").stat().st_size > 10_000


def test_rhc_and_full_feedback_track_far_better_than_ik(runs):
    ik = runs[("ik", 10.0)][0]["rms_error_m"]
    rhc = runs[("rhc", 10.0)][0]
    fb = runs[("full-fb", 10.0)][0]
    assert rhc["rms_error_m"] < 0.015 and rhc["rms_error_m"] < 0.35 * ik
    assert fb["rms_error_m"] < 0.015 and fb["rms_error_m"] < 0.35 * ik
    assert rhc["solver_status"]["converged"] == 100  # every window converged to |dcost| < 1e-6


@pytest.mark.parametrize("rate", [6.0, 10.0])
def test_normed_cost_ordering_ik_lqr_optimal(runs, rate):
    cost = {c: runs[(c, rate)][0]["normed_cost"] for c in CONTROLLERS}
    assert cost["ik"] > cost["lqr"] > max(cost["rhc"], cost["full-fb"]), cost


# Regression guard on the optimizer's work, true on any machine: warm-started Newton
# needed (measured) median 3 / max 3 iterations per converged N=15 step at 10 Hz and
# median 2 / max 6 at 30 Hz; a change that needs more is a change of behaviour.
ITERATIONS_MEDIAN_BOUND, ITERATIONS_MAX_BOUND = 4, 8


def test_rhc_iterations_per_converged_step_stay_bounded_at_10hz(runs):
    s = runs[("rhc", 10.0)][0]
    assert s["solver_status"]["converged"] == s["steps"]
    assert s["iterations"]["median"] <= ITERATIONS_MEDIAN_BOUND and s["iterations"]["max"] <= ITERATIONS_MAX_BOUND


def test_rhc_at_30hz_meets_every_deadline_on_the_host(built, tmp_path):
    os.environ["VIRHC_FIRMWARE"] = str(built / "bin" / "crane_fw")
    res, _ = run_one(RunSettings(controller="rhc", rate_hz=30.0, horizon=15), "host", tmp_path, progress=False)
    s = res["summary"]
    assert s["steps"] == 300
    assert s["deadline_misses"] == 0 and s["faults"]["deadline_misses"] == 0
    assert s["tick_us"]["max"] < 1e6 / 30
    assert s["rms_error_m"] < 0.015
    assert s["solver_status"]["converged"] == 300
    assert s["iterations"]["median"] <= ITERATIONS_MEDIAN_BOUND and s["iterations"]["max"] <= ITERATIONS_MAX_BOUND


def test_streamed_reference_from_a_file(built, tmp_path):
    os.environ["VIRHC_FIRMWARE"] = str(built / "bin" / "crane_fw")
    t = np.linspace(0.0, 6.0, 241)
    xm = 0.3 * np.sin(2 * np.pi * t / 6.0)
    ym = -0.1 * (1 - np.cos(2 * np.pi * t / 6.0)) / 2
    csv = tmp_path / "path.csv"
    csv.write_text("t,xm,ym\n" + "\n".join(f"{a:.4f},{b:.6f},{c:.6f}" for a, b, c in zip(t, xm, ym)) + "\n")
    s = RunSettings(controller="rhc", rate_hz=10.0, duration_s=6.0, reference=str(csv))
    res, _ = run_one(s, "host", tmp_path / "out", progress=False)
    sm = res["summary"]
    assert sm["steps"] == 60 and sm["faults"]["bad_value"] == 0 and sm["faults"]["reference_overflow"] == 0
    # The reference the metrics use is the streamed one, and the payload follows it.
    assert np.allclose(res["q_ref"][:, 0], np.interp(res["t"], t, xm), atol=2e-6)  # the CSV has 6 decimals
    assert sm["rms_error_m"] < 0.01


def test_link_faults_are_survived_and_counted(built, tmp_path):
    os.environ["VIRHC_FIRMWARE"] = str(built / "bin" / "crane_fw")
    s = RunSettings(controller="rhc", rate_hz=10.0, duration_s=5.0)
    # Per MEASUREMENT frame: a corrupted frame is one CRC error at the firmware, a lost
    # tick keeps the previous command in force (seed 1: 1 corrupted, 2 dropped).
    res, _ = run_one(s, "host", tmp_path, progress=False, corrupt_prob=0.05, drop_prob=0.05)
    sm = res["summary"]
    f = sm["faults"]
    inj = sm["host_link"]["injected"]
    assert sm["steps"] == 50 and inj["corrupted_frames"] > 0 and inj["dropped_frames"] > 0
    assert f["crc_errors"] == inj["corrupted_frames"]
    assert sm["host_link"]["lost_ticks"] == inj["corrupted_frames"] + inj["dropped_frames"]
    assert sm["rms_error_m"] < 0.03


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "virhc", *args], capture_output=True, text=True, cwd=ROOT,
                          env={**os.environ})


@pytest.mark.parametrize("args,needle", [
    (["run", "--controller", "pid"], "invalid choice: 'pid'"),
    (["run", "--rate", "-10"], "must be > 0, got -10"),
    (["run", "--rate", "500"], "rate must be in [1, 200] Hz"),
    (["run", "--horizon", "0"], "must be >= 1, got 0"),
])
def test_bad_cli_input_is_a_clear_error(args, needle):
    out = _cli(*args, "--out", "/tmp/never")
    assert out.returncode == 2
    assert needle in out.stderr


def test_horizon_over_capacity_is_a_clear_error(built, tmp_path):
    os.environ["VIRHC_FIRMWARE"] = str(built / "bin" / "crane_fw")
    out = _cli("run", "--horizon", "5000", "--out", str(tmp_path), "--no-progress")
    assert out.returncode == 2
    assert "horizon 5000 is over the target's capacity of 320 steps" in out.stderr
    assert not (tmp_path / "summary.json").exists()


def test_run_help_lists_every_option():
    out = _cli("run", "--help")
    for opt in ("--controller", "--rate", "--horizon", "--duration", "--scenario", "--target", "--seed", "--out",
                "--realtime", "--reference"):
        assert opt in out.stdout

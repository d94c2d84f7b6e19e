"""The notebook API: virhc.simulate, the Run it returns, and virhc.load_run."""
from __future__ import annotations

import json

import numpy as np
import pytest

import virhc
from virhc.host.run_config import ConfigError


@pytest.fixture(scope="module")
def rhc_run(tmp_path_factory):
    return virhc.simulate("crane", "rhc", target="host", rate_hz=10.0, horizon=15, duration_s=3.0,
                          out=tmp_path_factory.mktemp("api") / "rhc")


def test_simulate_returns_the_run_with_its_trace_as_a_table(rhc_run):
    run = rhc_run
    assert run.summary["controller"] == "rhc" and run.summary["target"] == "host"
    assert len(run.trace) == 31  # 3 s at 10 Hz, and where the plant ended
    assert run.outputs == ["xm", "ym"]
    # The RMS the summary reports is the trace's: output against reference, tick by tick.
    err = np.hypot(run.trace["xm"] - run.trace["ref_xm"], run.trace["ym"] - run.trace["ref_ym"])
    assert run.rms_error == pytest.approx(float(np.sqrt(np.mean(err**2))), rel=1e-9)
    assert run.rms_error < 0.05
    assert run.config["controller"] == "rhc" and run.config["horizon"] == 15


def test_load_run_reads_the_same_run_back(rhc_run):
    again = virhc.load_run(rhc_run.directory)
    assert again.summary == rhc_run.summary
    assert again.trace.equals(rhc_run.trace)
    assert "rhc at 10 Hz" in repr(again)


def test_plot_draws_outputs_and_commands(rhc_run, tmp_path):
    fig = rhc_run.plot(tmp_path / "run.png")
    assert len(fig.axes) == 3  # xm, ym, the commands
    assert (tmp_path / "run.png").stat().st_size > 10_000


def test_a_bad_setting_is_refused_by_name_before_anything_runs(tmp_path):
    with pytest.raises(ConfigError, match=r"q_diag = \[1, 2\]: expected 8 values"):
        virhc.simulate("crane", "rhc", target="host", q_diag=[1, 2], out=tmp_path / "bad")
    with pytest.raises(ConfigError, match="unknown key 'horizn'"):
        virhc.simulate("crane", "rhc", target="host", horizn=15, out=tmp_path / "bad")
    assert not (tmp_path / "bad").exists()


def test_the_cranes_own_scenarios_run_on_its_loop(tmp_path):
    run = virhc.simulate("crane", "lqr", target="host", scenario="limited", duration_s=1.0, out=tmp_path / "lim")
    assert run.summary["scenario"] == "limited" and len(run.trace) == 11
    assert run.rms_error == run.summary["rms_error_m"]
    with pytest.raises(ValueError, match="'horizn' is not a setting"):
        virhc.simulate("crane", "rhc", target="host", scenario="limited", horizn=3)


def test_load_run_names_what_is_missing(tmp_path):
    (tmp_path / "summary.json").write_text(json.dumps({}))
    with pytest.raises(FileNotFoundError, match="trace.csv is missing"):
        virhc.load_run(tmp_path)


def test_a_crane_loop_run_repeats_from_its_summary(tmp_path):
    """The crane's own loop records its whole configuration too: `virhc run --config
    DIR/summary.json` runs the same run (lockstep, the same seeds: the same trajectory)."""
    import subprocess
    import sys

    first = virhc.simulate("crane", "rhc", target="host", scenario="sensing", duration_s=1.5, seed=4,
                           out=tmp_path / "first")
    assert first.config["loop"] == "crane" and first.config["scenario"] == "sensing" and first.config["seed"] == 4
    proc = subprocess.run([sys.executable, "-m", "virhc", "run", "--config", str(tmp_path / "first" / "summary.json"),
                           "--out", str(tmp_path / "again"), "--no-progress"], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    again = virhc.load_run(tmp_path / "again")
    assert again.config == first.config
    assert again.rms_error == first.rms_error
    for col in ("xm", "ym", "cmd_xr", "cmd_r"):
        assert again.trace[col].equals(first.trace[col]), col


def test_simulate_in_process_is_the_same_controller_as_the_host_firmware(rhc_run, tmp_path):
    """target="inproc" (the default) runs the firmware's own code through the core's binding, no
    binary and no pty: in lockstep it commands what the host firmware commanded."""
    run = virhc.simulate("crane", "rhc", rate_hz=10.0, horizon=15, duration_s=3.0, out=tmp_path / "inproc")
    assert run.summary["target"] == "inproc"
    for col in ("cmd_xr", "cmd_r", "iterations"):
        assert np.allclose(run.trace[col].dropna(), rhc_run.trace[col].dropna(), rtol=0, atol=1e-12), col
    assert run.rms_error == pytest.approx(rhc_run.rms_error, rel=1e-9)


def test_simulate_in_process_builds_another_models_core(tmp_path):
    run = virhc.simulate("pendcart", "lqr", duration_s=2.0, out=tmp_path / "pendcart")
    assert run.summary["model"] == "pendcart" and run.summary["target"] == "inproc"
    assert run.summary["faults"]["bad_value"] == 0 and run.rms_error < 0.1

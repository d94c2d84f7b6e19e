"""Run files (virhc/host/run_config.py): ``python -m virhc run --config FILE`` and its checks.

A run file is read, flags given explicitly override it (argparse's defaults do not), every key
and value is checked before anything starts, and summary.json's ``config`` key repeats the run.
The pendcart's firmware is built into build-pendcart/ when missing.
"""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import ROOT
from virhc.host import cli, run_config


def host(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "virhc", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)


FIGURES = ("rms_error", "max_error", "iterations_median", "iterations_max", "solver_status", "lost_ticks",
           "late_commands")


def _counters(summary: dict) -> dict:
    """The fault counters, without the one that is a time (the longest input gap, in us)."""
    return {k: v for k, v in summary["faults"].items() if k != "input_gap_max_us"}


def test_a_run_file_round_trips_through_its_summary_json(tmp_path):
    """Lockstep on the nominal plant a run is deterministic: repeating it from its summary.json
    gives the same figures exactly (solve times aside), and the same configuration."""
    run_file = tmp_path / "run.toml"
    run_file.write_text('model = "pendcart"\ncontroller = "rhc"\nduration_s = 3.0\nseed = 4\n'
                        'tolerance = 1e-7\nreference = { a = 0.25 }\nq_diag = [20.0, 100.0, 0.01, 0.01]\n')
    first = host("run", "--config", str(run_file), "--no-progress", "--out", str(tmp_path / "a"))
    assert first.returncode == 0, first.stderr[-3000:]
    a = json.loads((tmp_path / "a" / "summary.json").read_text())
    # The file's settings are the run's; what it left out is the model's default, written out.
    cfg = a["config"]
    assert (cfg["model"], cfg["controller"], cfg["duration_s"], cfg["seed"]) == ("pendcart", "rhc", 3.0, 4)
    assert cfg["reference"] == {"a": 0.25, "T": 4.0} and cfg["q_diag"] == [20.0, 100.0, 0.01, 0.01]
    assert cfg["tolerance"] == 1e-7 and cfg["rate_hz"] == 10.0 and cfg["horizon"] == 15
    second = host("run", "--config", str(tmp_path / "a" / "summary.json"), "--no-progress",
                  "--out", str(tmp_path / "b"))
    assert second.returncode == 0, second.stderr[-3000:]
    b = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert b["config"] == a["config"]
    assert {k: b[k] for k in FIGURES} == {k: a[k] for k in FIGURES}
    assert _counters(b) == _counters(a)
    assert a["solver_status"]["converged"] == 30  # it did run: 3 s at 10 Hz, every window converged


def _merged(tmp_path, file_text: str, *flags: str) -> dict:
    path = tmp_path / "run.toml"
    path.write_text(file_text)
    args = cli.parser().parse_args(["run", "--config", str(path), *flags])
    given = run_config.explicit_flags(args)
    return run_config.merge(run_config.load(path), run_config.config_from_flags(args, given))


def test_only_flags_given_explicitly_override_the_file(tmp_path):
    text = 'model = "pendcart"\nseed = 5\nduration_s = 3.0\ntolerance = 1e-8\nparams = { m = 0.31 }\n'
    # argparse's defaults (--seed 0, --duration 10, --tolerance 1e-6) leave the file's values alone
    assert _merged(tmp_path, text) == {"model": "pendcart", "seed": 5, "duration_s": 3.0, "tolerance": 1e-8,
                                       "params": {"m": 0.31}}
    # a flag typed on the command line wins, even when it spells argparse's default
    merged = _merged(tmp_path, text, "--seed", "0", "--duration", "10", "--param", "c=0.02")
    assert merged["seed"] == 0 and merged["duration_s"] == 10.0
    assert merged["params"] == {"m": 0.31, "c": 0.02}  # tables merge by name


@pytest.mark.parametrize("text, message", [
    ('q_diagx = [1.0]', "unknown key 'q_diagx'"),
    ('controler = "rhc"', "unknown key 'controler'"),
    ('q_diag = [1.0, 2.0, -3.0, 4.0]', "q_diag[2] = -3.0: out of its range [0, 1e6]"),
    ('r_diag = [0.1, 0.2]', "r_diag = [0.1, 0.2]: expected 1 values, got 2"),
    ('rate_hz = 500', "rate_hz = 500.0: out of its range [1, 200] Hz"),
    ('horizon = 2.5', "horizon = 2.5: expected an integer"),
    ('budget_us = 200000', "budget_us = 200000: at most 1e6 / rate_hz = 100000 us"),
    ('tolerance = 0.0', "tolerance = 0.0: out of its range [1e-12, 1000] cost"),
    ('meas_std = [0.002, "x"]', "meas_std[1] = 'x': expected a number"),
    ('limits = [1.0, -1.0, 2.0]', "limits[0:2] = [1.0, -1.0]: min must be below max"),
    ('limits = [-1.0, 1.0, 99.0]', "limits[2] = 99.0: over the model's speed limit"),
    ('params = { h0 = 2.0 }', "params.h0 = 2.0: unknown parameter"),
    ('plant_params = { mass = 0.3 }', "plant_params.mass = 0.3: unknown parameter"),
    ('reference = { a = 9.0 }', "reference.a = 9.0: out of its range"),
    ('controller = "pid"', "controller = 'pid': choose one of ik, lqr, rhc, full-ff, full-fb"),
    ('scenario = "servo"', "scenario = 'servo': choose one of nominal, realistic"),
    ('cold_start = 1', "cold_start = 1: expected true or false"),
    ('faults = { drop = 0.1 }', "faults.drop = 0.1: unknown"),
    ('watchdog_s = 0.05', "watchdog_s = 0.05: must be more than 1 / rate_hz"),
])
def test_bad_keys_and_values_are_refused_naming_them(text, message):
    config = {"model": "pendcart", **run_config._toml_loads(text)}
    with pytest.raises(run_config.ConfigError) as err:
        run_config.request_from_config(config, "run.toml")
    assert str(err.value).startswith("run.toml: ") and message in str(err.value), str(err.value)


def test_the_command_line_refuses_a_bad_run_file_before_starting_anything(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text('model = "pendcart"\nproc_std = [0.001, 0.001, 0.001, 99.0]\n')
    out = host("run", "--config", str(path), "--out", str(tmp_path / "out"))
    assert out.returncode == 2
    assert f"error: {path}: proc_std[3] = 99.0: out of its range [0, 10]" in out.stderr
    assert not (tmp_path / "out").exists()
    out = host("run", "--config", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "out"))
    assert out.returncode == 2 and "does not exist" in out.stderr


@pytest.mark.parametrize("model, text, message", [
    ("cartpole", "r_diag = [0.0]", "r_diag[0] = 0.0: out of its range [1e-9, 1e6] 1/N^2"),  # a force input
    ("pendcart", "r_diag = [0.0]", "r_diag[0] = 0.0: out of its range [1e-9, 1e6] 1/m^2"),
    ("pendcart", "q_diag = [-1.0, 1.0, 1.0, 1.0]", "q_diag[0] = -1.0: out of its range [0, 1e6] 1/rad^2"),
    ("pendcart", "q_diag = [1.0, 1.0, 1.0, -1.0]", "q_diag[3] = -1.0: out of its range [0, 1e6] 1/(m/s)^2"),
    ("pendcart", "meas_std = [2.0, 0.001]", "meas_std[0] = 2.0: out of its range [1e-9, 1] rad"),
])
def test_a_weight_out_of_range_is_given_in_the_units_of_its_input_or_state(model, text, message):
    config = {"model": model, **run_config._toml_loads(text)}
    with pytest.raises(run_config.ConfigError) as err:
        run_config.request_from_config(config, "run.toml")
    assert message in str(err.value)

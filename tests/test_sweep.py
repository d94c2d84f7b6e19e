"""Sweeps on Dask (virhc/host/sweep.py): expansion, a small sweep on a LocalCluster, resuming.

The small sweep is 2 controllers x 2 plant masses x 1 seed of 3 s pendcart runs on 2 worker
processes (13 s here, cluster start included). Resuming is checked on counts: a sweep started
again runs only the runs whose saved row is missing.
"""
from __future__ import annotations

import json
import subprocess
import sys

import pandas as pd
import pytest

from conftest import ROOT
from virhc.host import sweep

SMALL = {"name": "small", "base": {"model": "pendcart", "duration_s": 3.0},
         "grid": {"controller": ["rhc", "lqr"], "plant_params": {"m": {"scale": [0.8, 1.2]}}}}


@pytest.fixture(scope="module")
def client():
    c = sweep.open_client(workers=2)
    yield c
    cluster = c.cluster
    c.close()
    cluster.close()


def test_a_grid_expands_to_every_combination_with_stable_keys():
    s = sweep.expand(SMALL)
    assert len(s.runs) == 4 and s.swept == ["controller", "plant_params.m"]
    combos = {(r.config["controller"], r.columns["plant_params.m scale"]) for r in s.runs}
    assert combos == {("rhc", 0.8), ("rhc", 1.2), ("lqr", 0.8), ("lqr", 1.2)}
    # scale multiplies the base's value: here the model's mass 0.3 kg
    assert sorted({r.config["plant_params"]["m"] for r in s.runs}) == [0.3 * 0.8, 0.3 * 1.2]
    assert [r.key for r in sweep.expand(SMALL).runs] == [r.key for r in s.runs]  # the same file, the same keys
    assert len({r.key for r in s.runs}) == 4
    # a run written another way (the model's own default spelled out) is the same run: one key
    twice = {"base": {"model": "pendcart", "duration_s": 3.0}, "grid": {"horizon": [15, 15, 20]}}
    assert len(sweep.expand(twice).runs) == 2


def test_cases_go_together_and_cross_the_grid():
    """[[cases]] gives settings that belong together (a horizon and its rate's budget), each case
    merged over the base and crossed with the grid: how fig1 pairs rates with horizons."""
    data = {"name": "paired", "base": {"model": "pendcart", "controller": "rhc"},
            "cases": [{"rate_hz": 10.0, "horizon": 5, "budget_us": 100000},
                      {"rate_hz": 30.0, "horizon": 15, "budget_us": 33333}],
            "grid": {"seed": [0, 1]}}
    s = sweep.expand(data)
    assert s.swept == ["rate_hz", "horizon", "budget_us", "seed"] and not s.keep_runs
    got = sorted((r.config["rate_hz"], r.config["horizon"], r.config["budget_us"], r.config["seed"]) for r in s.runs)
    assert got == [(10.0, 5, 100000, 0), (10.0, 5, 100000, 1), (30.0, 15, 33333, 0), (30.0, 15, 33333, 1)]
    assert sweep.expand({**data, "keep_runs": True}).keep_runs


def test_monte_carlo_draws_are_seeded_bounded_and_get_their_own_noise_seeds():
    data = {"base": {"model": "pendcart", "duration_s": 3.0, "seed": 10},
            "grid": {"controller": ["rhc", "lqr"]},
            "monte_carlo": {"draws": 5, "seed": 3,
                            "vary": {"plant_params": {"m": {"normal": [0.3, 0.1], "within": [0.25, 0.35]},
                                                      "c": {"uniform": [0.0, 0.02]}}}}}
    s = sweep.expand(data)
    assert len(s.runs) == 10
    masses = [r.config["plant_params"]["m"] for r in s.runs]
    assert all(0.25 <= m <= 0.35 for m in masses) and len(set(masses)) == 5  # the same 5 draws per controller
    assert all(0.0 <= r.config["plant_params"]["c"] <= 0.02 for r in s.runs)
    assert sorted({r.config["seed"] for r in s.runs}) == [10, 11, 12, 13, 14]
    assert [r.key for r in sweep.expand(data).runs] == [r.key for r in s.runs]
    data["monte_carlo"]["seed"] = 4
    assert [r.config["plant_params"]["m"] for r in sweep.expand(data).runs] != masses


@pytest.mark.parametrize("data, message", [
    ({"base": {}, "gird": {}}, "unknown key 'gird'"),
    ({"grid": {"seed": {"range": [0.5, 3]}}}, "grid.seed.range = [0.5, 3]"),
    ({"grid": {"horizon": []}}, "grid.horizon = []"),
    ({"grid": {"controller": {"scale": [1.0]}}}, "grid.controller: scale needs a number"),
    ({"monte_carlo": {"draws": 0}}, "monte_carlo.draws = 0"),
    ({"monte_carlo": {"draws": 2, "vary": {"tolerance": {"gauss": [1, 2]}}}}, "monte_carlo.vary.tolerance"),
    ({"base": {"model": "pendcart"}, "grid": {"q_diag": [[1.0, 1.0, 1.0, -1.0]]}}, "q_diag[3] = -1.0"),
    ({"cases": []}, "cases = []: expected a non-empty list of tables"),
    ({"cases": [{"horizon": 0}]}, "horizon"),
    ({"keep_runs": "yes"}, "keep_runs = 'yes'"),
])
def test_a_bad_sweep_file_is_refused_naming_the_key(data, message):
    with pytest.raises(ValueError) as err:
        sweep.expand(data)
    assert message in str(err.value), str(err.value)


def test_a_failed_run_is_a_row_with_its_error(tmp_path):
    # a horizon the schema allows (u16) but over the firmware's capacity: only the firmware knows
    s = sweep.expand({"base": {"model": "pendcart", "duration_s": 1.0, "horizon": 5000}})
    firmware = sweep.prepare_firmware(s, tmp_path)[("pendcart", "vi", "host")]
    out = sweep.execute(s.runs[0].config, firmware)
    assert "error" in out and "horizon" in out["error"], out
    row = sweep.row_of(s.runs[0], out)
    assert row["rms_error"] is None and row["error"] == out["error"]


def test_a_small_sweep_on_two_workers_writes_its_table_and_resumes(tmp_path, client):
    s = sweep.expand(SMALL)
    first = sweep.run_sweep(s, tmp_path, client=client, progress=False)
    assert (first.executed, first.skipped) == (4, 0)
    assert first.wall_s < 120
    table = pd.read_parquet(tmp_path / "sweep.parquet")
    assert len(table) == 4 and table["error"].isna().all()
    assert set(zip(table["controller"], table["plant_params.m scale"])) == \
        {("rhc", 0.8), ("rhc", 1.2), ("lqr", 0.8), ("lqr", 1.2)}
    assert (table["status_converged"][table["controller"] == "rhc"] == 30).all()  # 3 s at 10 Hz
    assert ((0 < table["rms_error"]) & (table["rms_error"] < 0.1)).all()
    assert len(pd.read_csv(tmp_path / "sweep.csv")) == 4
    assert (tmp_path / "sweep.png").stat().st_size > 10_000 and "| 0.8 |" in (tmp_path / "sweep.md").read_text()

    # Lose one saved run: started again, the sweep runs that one only, and gets the same figures
    # (lockstep on the nominal plant is deterministic).
    lost = s.runs[2]
    saved = json.loads((tmp_path / "runs" / f"{lost.key}.json").read_text())
    assert saved["config"] == lost.config  # a saved row repeats with `python -m virhc run --config`
    (tmp_path / "runs" / f"{lost.key}.json").unlink()
    again = sweep.run_sweep(s, tmp_path, client=client, progress=False)
    assert (again.executed, again.skipped) == (1, 3)
    redone = json.loads((tmp_path / "runs" / f"{lost.key}.json").read_text())["row"]
    assert redone["rms_error"] == saved["row"]["rms_error"]
    assert len(pd.read_parquet(tmp_path / "sweep.parquet")) == 4

    # Nothing missing: nothing runs.
    assert sweep.run_sweep(s, tmp_path, client=client, progress=False).executed == 0


def test_an_interrupted_sweep_loses_at_most_the_runs_in_flight(tmp_path, client):
    s = sweep.expand(SMALL)
    cut = sweep.run_sweep(s, tmp_path, client=client, progress=False, stop_after=1)
    assert cut.stopped and cut.executed == 1
    assert len(list((tmp_path / "runs").glob("*.json"))) == 1
    assert not (tmp_path / "sweep.parquet").exists()  # no table of a sweep stopped half-way
    rest = sweep.run_sweep(s, tmp_path, client=client, progress=False)
    assert (rest.executed, rest.skipped) == (3, 1)
    assert len(pd.read_parquet(tmp_path / "sweep.parquet")) == 4


def test_the_shipped_robustness_study_expands_to_its_420_runs(tmp_path):
    s = sweep.load_sweep(ROOT / "examples" / "robustness.toml")
    assert len(s.runs) == 3 * 7 * 20 and s.name == "robustness"
    assert {r.config["scenario"] for r in s.runs} == {"realistic"}
    assert sorted({round(r.columns["plant_params.m scale"], 2) for r in s.runs}) == [0.7, 0.8, 0.9, 1.0, 1.1, 1.2,
                                                                                       1.3]
    listed = subprocess.run([sys.executable, "-m", "virhc", "sweep", str(ROOT / "examples" / "robustness.toml"),
                             "--out", str(tmp_path), "--dry-run"], cwd=ROOT, capture_output=True, text=True,
                            timeout=300)
    assert listed.returncode == 0, listed.stderr[-3000:]
    assert len(listed.stdout.splitlines()) == 420 and all(" to run " in line for line in listed.stdout.splitlines())

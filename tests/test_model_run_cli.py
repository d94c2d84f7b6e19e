"""``python -m virhc run --model`` and ``python -m virhc models``: any model from the command line.

The firmware of a shipped model is built into build-<name>/ when missing (tests/conftest.py
builds the crane's; test_model_firmware.py may have built pendcart's already).
"""
from __future__ import annotations

import json
import subprocess
import sys

from conftest import ROOT


def host(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "virhc", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)


def test_run_model_writes_summary_trace_and_plot(tmp_path):
    out = host("run", "--model", "pendcart", "--controller", "lqr", "--duration", "4", "--no-progress",
               "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr[-3000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["model"] == "pendcart" and summary["controller"] == "lqr" and summary["target"] == "host"
    # LQR follows the moving target (0.3 m amplitude) to within a few cm (measured 4.9 cm RMS
    # over 8 s; over the first 4 s the start transient weighs more).
    assert 0.0 < summary["rms_error"] < 0.08
    assert summary["faults"]["bad_value"] == 0 and summary["faults"]["solver_failures"] == 0
    header = (tmp_path / "trace.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["t", "ref_x_tip", "x_tip"] and "cmd_xc" in header
    rows = (tmp_path / "trace.csv").read_text().splitlines()[1:]
    assert len(rows) == 41 and all(float(v) == float(v) for v in rows[-1].split(",")[:3])
    assert (tmp_path / "tracking.png").stat().st_size > 10_000
    assert "lqr on pendcart at 10 Hz on host" in out.stdout
    # The printed summary has the crane's lines: the error in the output's unit (x_tip in m),
    # the time per tick against the budget, and no NIS verdict on exact measurements.
    lines = {line.split()[0]: line for line in out.stdout.splitlines() if line.startswith("  ")}
    assert summary["output_unit"] == "m"
    assert f"RMS {summary['rms_error']:.4g} m   max {summary['max_error']:.4g} m" in lines["tracking"]
    assert lines["per"].startswith("  per tick     median ") and "budget 80.00 ms" in lines["per"]
    assert summary["budget_us"] == 80_000 and 0 < summary["tick_us_median"] <= summary["tick_us_max"]
    assert "not judged: the plant measures exactly" in lines["estimator"]


def test_run_model_follows_a_streamed_reference_from_csv(tmp_path):
    """A step of the target from CSV (t, x_tip): streamed to the firmware ahead of the window;
    LQR settles the bob at the new position (measured: 3.4 cm RMS over the 6 s, 9.8 cm at most
    while the target moves, 1 mm off at the end)."""
    csv_path = tmp_path / "step.csv"
    csv_path.write_text("t, x_tip\n0, 0\n1, 0\n1.5, 0.2\n6, 0.2\n")
    out = host("run", "--model", "pendcart", "--controller", "lqr", "--duration", "6", "--reference", str(csv_path),
               "--no-progress", "--out", str(tmp_path / "run"))
    assert out.returncode == 0, out.stderr[-3000:]
    rows = [line.split(",") for line in (tmp_path / "run" / "trace.csv").read_text().splitlines()[1:]]
    ref = [float(r[1]) for r in rows]
    tip = [float(r[2]) for r in rows]
    assert ref[0] == 0.0 and ref[15] == 0.2 and ref[-1] == 0.2  # the points, interpolated (t = 1.5 s)
    assert abs(tip[-1] - 0.2) < 0.02, tip[-1]  # the bob has followed the step
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["faults"]["bad_value"] == 0 and summary["faults"]["reference_overflow"] == 0


def test_unknown_model_is_refused_listing_the_known_ones(tmp_path):
    out = host("run", "--model", "crane9", "--out", str(tmp_path))
    assert out.returncode == 2
    assert "unknown model 'crane9'" in out.stderr and "pendcart" in out.stderr and "crane3d" in out.stderr


def test_crane_only_options_and_unknown_parameters_are_refused_by_name(tmp_path):
    out = host("run", "--model", "pendcart", "--scenario", "servo", "--out", str(tmp_path))
    assert out.returncode == 2 and "--scenario servo" in out.stderr and "nominal, realistic" in out.stderr
    bad = tmp_path / "bad.csv"
    bad.write_text("t, x_tip\n0, 0\n1\n")
    out = host("run", "--model", "pendcart", "--reference", str(bad), "--out", str(tmp_path))
    assert out.returncode == 2 and "bad.csv:3" in out.stderr and "t, x_tip" in out.stderr
    out = host("run", "--model", "pendcart", "--param", "h0=2", "--out", str(tmp_path))
    assert out.returncode == 2 and "--param h0" in out.stderr and "m, l, g, c" in out.stderr
    out = host("run", "--model", "pendcart", "--scenario", "mismatch", "--out", str(tmp_path))
    assert out.returncode == 2 and "nominal, realistic" in out.stderr


def test_models_table_for_one_model(tmp_path):
    out = host("models", "--models", "pendcart", "--no-board", "--no-progress", "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr[-3000:]
    rows = json.loads((tmp_path / "models.json").read_text())
    assert [(r["model"], r["controller"]) for r in rows] == [("pendcart", c) for c in ("ik", "lqr", "rhc")]
    by = {r["controller"]: r["rms_error"] for r in rows}
    assert by["rhc"] < by["lqr"] < by["ik"]  # measured 3.1, 4.9, 6.7 cm over 12 s
    table = (tmp_path / "models.md").read_text()
    assert table.startswith("| model |") and "| pendcart | 2 / 4 / 1 / 1 | 10 Hz, 15 |" in table
    assert (tmp_path / "models.png").stat().st_size > 10_000


def test_plant_parameters_differ_from_the_controllers(tmp_path):
    """--plant-param changes the simulated system only: the controller keeps the model's pole
    length (0.5 m) while the plant's is 0.6 m, so LQR tracks worse than with a matched plant
    (measured over 3 s: 7.3 cm RMS against 5.9 cm), and summary.json records the plant's."""
    runs = {}
    for name, extra in (("matched", []), ("longer", ["--plant-param", "l=0.6"])):
        out = host("run", "--model", "pendcart", "--controller", "lqr", "--duration", "3", *extra, "--no-progress",
                   "--out", str(tmp_path / name))
        assert out.returncode == 0, out.stderr[-3000:]
        runs[name] = json.loads((tmp_path / name / "summary.json").read_text())
    assert runs["longer"]["plant_params"]["l"] == 0.6 and runs["matched"]["plant_params"]["l"] == 0.5
    assert runs["longer"]["rms_error"] > 1.1 * runs["matched"]["rms_error"], runs


def test_the_tracking_unit_is_the_outputs_when_they_share_one():
    import dataclasses

    from virhc.host.model_run import output_unit
    from virhc.models import MODELS

    crane = MODELS["crane"]
    assert output_unit(crane) == "m"
    assert output_unit(dataclasses.replace(crane, units={**crane.units, "ym": "rad"})) == \
        "mixed units: xm m, ym rad"
    assert output_unit(dataclasses.replace(crane, units={})) == "output units (the model gives none)"

"""The generic loop's robustness and live features, for any model: injected frame faults and lost
ticks, wall-clock pacing, a live (mouse) reference, and the crane's studies (table1, fig1,
soak, bench) run with ``--model`` on another system.

Pendcart (the fastest shipped model) and crane3d (three outputs, of which the mouse drags
two) stand in for every model: nothing here is written per model.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from virhc.codegen.api import DiscreteModel
from virhc.models import get_model
from virhc.host import protocol as proto
from virhc.host.link import FaultInjection
from virhc.host.model_loop import ModelLoopSettings, run_model_loop, start_model_firmware
from virhc.host.mouse import MouseReference
from model_firmware_support import ROOT, assert_commands_within_limits, shipped_model_firmware

PENDCART = get_model("pendcart")
CRANE3D = get_model("crane3d")


@pytest.fixture(scope="module")
def pendcart_fw():
    return shipped_model_firmware(PENDCART)


def host(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "virhc", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)


def test_lost_ticks_are_counted_and_the_loop_goes_on(pendcart_fw):
    """Every damaged or dropped MEASUREMENT is a lost tick the host counts (the firmware drops
    a damaged frame on its CRC and counts it); the previous command stays in force, every
    command stays within the limits, and RHC still tracks."""
    faults = FaultInjection(corrupt_prob=0.05, drop_prob=0.1, seed=3)
    with start_model_firmware(PENDCART, pendcart_fw, faults=faults) as target:
        r = run_model_loop(PENDCART, target.link, ModelLoopSettings(controller="rhc", duration_s=6.0),
                           info=target.info)
    rep = faults.report()
    damaged, dropped = rep["corrupted"].get("MEASUREMENT", 0), rep["dropped"].get("MEASUREMENT", 0)
    assert damaged > 0 and dropped > 0, rep
    assert r.lost_ticks == damaged + dropped == int(np.sum(~r.answered)), (r.lost_ticks, rep)
    assert r.faults.crc_errors == damaged and r.faults.stop_reason == proto.StopReason.STOP
    assert_commands_within_limits(PENDCART, r)
    for k in np.flatnonzero(~r.answered[1:]) + 1:  # a lost tick keeps the previous command
        assert np.array_equal(r.target[k], r.target[k - 1])
    assert r.rms_error() < 0.08  # measured 3.5 cm over 6 s with 7 lost ticks (no faults: 3.6 cm)


def test_realtime_pacing_follows_the_wall_clock(pendcart_fw):
    with start_model_firmware(PENDCART, pendcart_fw) as target:
        t0 = time.monotonic()
        r = run_model_loop(PENDCART, target.link, ModelLoopSettings(controller="lqr", duration_s=2.0, realtime=True),
                           info=target.info)
        elapsed = time.monotonic() - t0
    assert elapsed >= 1.9  # 20 ticks of 100 ms cannot go faster than the clock
    assert r.lost_ticks <= 2 and r.late_commands <= 2  # sub-ms replies; room for a loaded machine


class _Events:
    @staticmethod
    def at(ax, x, y):
        return SimpleNamespace(inaxes=ax, xdata=x, ydata=y)


def test_a_live_reference_moves_the_target_and_the_payload_follows():
    """A live source (what the mouse does each tick) steps crane3d's payload target by 0.2 m in
    x and 0.1 m in z after 1 s; the firmware plans towards the newest point, the host records
    it as the reference, and RHC brings the payload there (measured 8e-6 m off after 6 s)."""
    fw = shipped_model_firmware(CRANE3D)
    rest = DiscreteModel(CRANE3D, 0.1).rest_output()
    goal = rest + np.array([0.2, 0.0, 0.1])

    def live(stream, t):
        stream.push_live(t, *(rest if t < 1.0 else goal))

    with start_model_firmware(CRANE3D, fw) as target:
        r = run_model_loop(CRANE3D, target.link, ModelLoopSettings(controller="rhc", duration_s=6.0),
                           info=target.info, live_reference=live)
    assert r.configure.flags & proto.CFG_STREAMED_REFERENCE
    assert np.allclose(r.y_ref[r.t < 1.0], rest) and np.allclose(r.y_ref[r.t >= 1.0], goal)
    assert np.linalg.norm(r.y_true[-1] - goal) < 0.005
    assert r.faults.bad_value == 0 and r.faults.reference_overflow == 0


@pytest.mark.parametrize("name, dragged", [("crane3d", 2), ("pendcart", 1)])
def test_mouse_drags_the_first_outputs_within_the_model_box(name, dragged):
    model = get_model(name)
    rest = DiscreteModel(model, 0.1).rest_output()
    mouse = MouseReference(model, start=rest, backend="Agg", show=False)
    pushed = []
    stream = SimpleNamespace(push_live=lambda t, *y: pushed.append((t, *y)))
    mouse(stream, 0.0)
    mouse.on_press(_Events.at(mouse.ax, 0.3, 0.2))
    mouse(stream, 0.1)
    mouse.on_motion(_Events.at(mouse.ax, 50.0, 50.0))  # far outside: held at the box's edge
    mouse.on_release(None)
    mouse.on_motion(_Events.at(mouse.ax, -0.5, -0.5))  # released: ignored
    mouse(stream, 0.2)
    pts = np.array(pushed)
    assert pts.shape == (3, 1 + model.ny)
    assert np.allclose(pts[0, 1:], rest)
    box = np.array(model.output_box(rest))
    assert np.allclose(pts[1, 1:1 + dragged], [0.3, 0.2][:dragged])
    assert np.allclose(pts[2, 1:1 + dragged], box[:dragged, 1])
    assert np.allclose(pts[:, 1 + dragged:], rest[dragged:])  # the rest stay where they started


def test_table1_and_fig1_run_for_another_model(pendcart_fw, tmp_path):
    out = host("table1", "--model", "pendcart", "--rates", "10", "--no-progress", "--out", str(tmp_path / "t1"))
    assert out.returncode == 0, out.stderr[-3000:]
    rows = json.loads((tmp_path / "t1" / "table1.json").read_text())["rows"]
    assert [r["controller"] for r in rows] == ["ik", "lqr", "full-ff", "full-fb", "rhc"]
    assert all("error" not in r for r in rows), rows
    rms = {r["controller"]: r["rms_error"] for r in rows}
    # Feedback beats the open-loop reference map (measured 7.0 / 5.0 / 3.2 cm: ik, lqr, rhc).
    assert rms["rhc"] < rms["lqr"] < rms["ik"], rms
    assert "| RHC (N = 15) |" in (tmp_path / "t1" / "table1.md").read_text()
    assert (tmp_path / "t1" / "table1.png").stat().st_size > 10_000
    # A sweep: every run's folder is kept, and the study started again runs nothing.
    assert all((Path(r["run_dir"]) / "trace.csv").is_file() for r in rows)
    again = host("table1", "--model", "pendcart", "--rates", "10", "--no-progress", "--out", str(tmp_path / "t1"))
    assert again.returncode == 0 and "5 runs (0 run now, 5 saved before)" in again.stderr, again.stderr[-2000:]
    assert json.loads((tmp_path / "t1" / "table1.json").read_text())["rows"] == rows
    out = host("fig1", "--model", "pendcart", "--rates", "10", "--horizons", "0.5", "1.5", "--jobs", "2",
               "--no-progress", "--out", str(tmp_path / "f1"))
    assert out.returncode == 0, out.stderr[-3000:]
    rows = json.loads((tmp_path / "f1" / "fig1.json").read_text())["rows"]
    assert [r["horizon"] for r in rows] == [5, 15] and all(r["status_converged"] == 100 for r in rows), rows
    assert (tmp_path / "f1" / "fig1.png").stat().st_size > 10_000


def test_soak_and_bench_run_for_another_model(pendcart_fw, tmp_path):
    out = host("soak", "--model", "pendcart", "--ticks", "1500", "--rate", "30", "--sample-every", "100",
               "--no-progress", "--out", str(tmp_path / "soak"))
    assert out.returncode == 0, out.stderr[-3000:]
    r = json.loads((tmp_path / "soak" / "soak.json").read_text())
    assert r["model"] == "pendcart" and r["ticks"] == 1500 and r["lost_ticks"] == 0
    assert r["reference_points"] >= 1500 and r["unexpected_faults"] == {}, r["faults"]
    assert r["firmware_rss"]["growth_after_warmup_kb"] <= 64
    out = host("bench", "--model", "pendcart", "--quick", "--no-board", "--no-progress", "--out",
               str(tmp_path / "bench"))
    assert out.returncode == 0, out.stderr[-3000:]
    b = json.loads((tmp_path / "bench" / "bench.json").read_text())
    assert b["model"] == "pendcart" and [r["solver"] for r in b["rows"]] == ["host-firmware"]
    assert b["rows"][0]["windows"] == 20 and b["rows"][0]["iterations_max"] <= 10

"""Wall-clock pacing (--realtime) and the mouse reference's plumbing (headless)."""
from __future__ import annotations

import os
import time
from types import SimpleNamespace

import numpy as np

from virhc.host.experiment import run_one
from virhc.models import CRANE, get_model
from virhc.host.mouse import MouseReference
from virhc.host.reference import Superellipse
from virhc.host.settings import RunSettings


def test_realtime_run_is_paced_by_the_wall_clock(built, tmp_path):
    os.environ["VIRHC_FIRMWARE"] = str(built / "bin" / "crane_fw")
    s = RunSettings(controller="rhc", rate_hz=10.0, duration_s=2.0, realtime=True)
    t0 = time.monotonic()
    res, _ = run_one(s, "host", tmp_path, progress=False)
    elapsed = time.monotonic() - t0
    sm = res["summary"]
    assert sm["mode"] == "realtime" and sm["steps"] == 20
    assert elapsed >= 1.9  # 20 ticks of 100 ms cannot go faster than the clock
    # A late command counts as a miss; with 100 ms ticks and sub-ms solves there is
    # room for a loaded machine, so allow a few rather than assert the timing.
    assert sm["deadline_misses_host"] <= 2
    assert sm["rms_error_m"] < 0.03  # 2 s: the start transient dominates (lockstep: 2.1 cm too)


class _Streamer:
    def __init__(self):
        self.points = []

    def push_live(self, t, xm, ym):
        self.points.append((t, xm, ym))


def _event(ax, x, y):
    return SimpleNamespace(inaxes=ax, xdata=x, ydata=y)


def test_mouse_drag_streams_the_target_every_tick():
    mouse = MouseReference(CRANE, start=Superellipse().output(0.0), backend="Agg", show=False)
    streamer = _Streamer()
    mouse(streamer, 0.0)  # before any drag: where the payload hangs
    mouse.on_motion(_event(mouse.ax, 0.5, 0.1))  # moving without a button does nothing
    mouse(streamer, 0.1)
    mouse.on_press(_event(mouse.ax, 0.2, -0.1))
    mouse.on_motion(_event(mouse.ax, 0.3, -0.2))
    mouse(streamer, 0.2)
    mouse.on_motion(_event(mouse.ax, 5.0, 5.0))  # clipped to where the string can reach
    mouse.on_release(_event(mouse.ax, 5.0, 5.0))
    mouse.on_motion(_event(mouse.ax, -0.5, 0.0))  # released: ignored
    mouse(streamer, 0.3)
    pts = np.array(streamer.points)
    assert np.allclose(pts[:, 0], [0.0, 0.1, 0.2, 0.3])
    assert np.allclose(pts[0, 1:], [0.0, 0.0]) and np.allclose(pts[1, 1:], [0.0, 0.0])
    assert np.allclose(pts[2, 1:], [0.3, -0.2])
    assert np.allclose(pts[3, 1:], [0.95, 0.65])

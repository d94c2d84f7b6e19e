"""Wall-clock pacing (--realtime) and the mouse reference's plumbing (headless)."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from types import SimpleNamespace

import numpy as np
import pytest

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


@pytest.mark.parametrize("model", ["crane", "pendcart"])
def test_mouse_without_a_display_is_refused_before_anything_runs(model, tmp_path):
    # Headless, matplotlib opens no window: the target could never move, and drawing the figure
    # every tick only made commands late. Refused by name, before a firmware is started.
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MPLBACKEND")}
    proc = subprocess.run([sys.executable, "-m", "virhc", "run", "--model", model, "--reference", "mouse",
                           "--duration", "1", "--out", str(tmp_path / "run"), "--no-progress"],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    assert ("error: --reference mouse needs a window to drag the target in, but matplotlib's backend here is "
            "'agg', which opens none (neither DISPLAY nor WAYLAND_DISPLAY is set)") in proc.stderr
    assert not (tmp_path / "run" / "summary.json").exists()


def test_mouse_window_is_refused_on_a_backend_without_windows(monkeypatch):
    import matplotlib.pyplot as plt

    from virhc.host.mouse import require_display

    monkeypatch.setattr(plt, "get_backend", lambda: "agg")
    monkeypatch.setenv("MPLBACKEND", "agg")
    with pytest.raises(ValueError, match="MPLBACKEND=agg asks for it"):
        require_display()
    with pytest.raises(ValueError, match="needs a window"):
        MouseReference(CRANE, start=Superellipse().output(0.0))  # show=True: a window is wanted
    monkeypatch.setattr(plt, "get_backend", lambda: "tkagg")
    require_display()  # a toolkit with windows: accepted

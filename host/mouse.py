"""``--reference mouse``: drag the payload target with the mouse while the controller runs.

A matplotlib window shows the workspace; pressing and dragging moves the target.
Every tick the current target is streamed to the firmware as a REFERENCE_POINT
stamped with the current time, so the receding horizon plans towards where the
user points now (the paper's real-time reference demo). Needs a display.
"""
from __future__ import annotations

import numpy as np

from codegen.models import CRANE


class MouseReference:
    """Callable the runner invokes once per tick: ``live(streamer, t)``."""

    def __init__(self, settings, backend: str | None = None, show: bool = True):
        import matplotlib

        if backend:
            matplotlib.use(backend)
        import matplotlib.pyplot as plt

        self.plt = plt
        rx, ry, _, _, r0 = settings.superellipse
        self.target = np.array([0.0, 1.0 - r0])  # the payload starts hanging still there
        self.dragging = False
        self.fig, self.ax = plt.subplots(figsize=(7, 4))
        self.ax.set_xlim(-1.0, 1.0)
        self.ax.set_ylim(-0.6, 0.9)
        self.ax.set_aspect("equal")
        h0 = CRANE.params["h0"]
        self.ax.axhline(h0, color="gray", lw=3, alpha=0.5)
        self.ax.set_title(f"drag the payload target (robot rail at y = {h0:g} m)")
        (self.marker,) = self.ax.plot(*self.target, "o", ms=14, mfc="none", mec="tab:red", mew=2)
        self.fig.canvas.mpl_connect("button_press_event", self.on_press)
        self.fig.canvas.mpl_connect("motion_notify_event", self.on_motion)
        self.fig.canvas.mpl_connect("button_release_event", self.on_release)
        if show:
            plt.show(block=False)

    def on_press(self, event) -> None:
        if event.inaxes is self.ax and event.xdata is not None:
            self.dragging = True
            self.on_motion(event)

    def on_motion(self, event) -> None:
        if self.dragging and event.inaxes is self.ax and event.xdata is not None:
            # Keep the target where the string can reach (below the rail, within the limits).
            self.target = np.array([np.clip(event.xdata, -0.95, 0.95), np.clip(event.ydata, -0.45, 0.65)])
            self.marker.set_data([self.target[0]], [self.target[1]])

    def on_release(self, event) -> None:
        self.dragging = False

    def __call__(self, streamer, t: float) -> None:
        streamer.push_live(t, float(self.target[0]), float(self.target[1]))
        self.fig.canvas.draw_idle()
        self.fig.canvas.flush_events()

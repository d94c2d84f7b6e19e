"""``--reference mouse``: drag the tracked output's target with the mouse while the controller runs.

A matplotlib window shows the model's first two tracked outputs (one, as a horizontal line, for
a model with a single output); pressing and dragging moves the target. Every tick the current
target is streamed to the firmware as a REFERENCE_POINT stamped with the current time, so the
receding horizon plans towards where the user points now (the paper's real-time reference
demo). Outputs beyond the first two stay where the reference starts. The target is kept in the
model's ``output_box`` (for the crane: where the string can take the payload). Needs a display:
without one matplotlib falls back to a backend that opens no window, where nothing can be
dragged and drawing the figure every tick only makes commands late, so the run is refused
(:func:`require_display`).
"""
from __future__ import annotations

import os

import numpy as np

from virhc.codegen.model import MechanicalModel

#: matplotlib's backends that open no window (its registry's list where it has one).
_NO_WINDOW = frozenset({"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"})


def _non_interactive_backends() -> frozenset[str]:
    try:
        from matplotlib.backends import BackendFilter, backend_registry

        return frozenset(backend_registry.list_builtin(BackendFilter.NON_INTERACTIVE))
    except ImportError:  # matplotlib before 3.9
        return _NO_WINDOW


def require_display() -> None:
    """Raise ValueError unless matplotlib can open a window to drag the target in."""
    import matplotlib.pyplot as plt

    backend = plt.get_backend().lower()
    if backend in _non_interactive_backends():
        seen = [v for v in ("DISPLAY", "WAYLAND_DISPLAY") if os.environ.get(v)]
        why = (f"{' and '.join(seen)} is set, but no GUI toolkit matplotlib can use is installed" if seen
               else "neither DISPLAY nor WAYLAND_DISPLAY is set")
        if os.environ.get("MPLBACKEND"):
            why = f"MPLBACKEND={os.environ['MPLBACKEND']} asks for it"
        raise ValueError(f"--reference mouse needs a window to drag the target in, but matplotlib's backend "
                         f"here is {backend!r}, which opens none ({why}); run on a desktop, or stream the points "
                         f"from a file with --reference FILE.csv")


class MouseReference:
    """Callable the loop invokes once per tick: ``live(stream, t)`` -> ``stream.push_live(t, *y)``.

    ``start``: the tracked output where the run's reference starts (the target until dragged);
    ``rest``: the model's rest output (the centre of the default box).
    """

    def __init__(self, model: MechanicalModel, start, rest=None, backend: str | None = None, show: bool = True):
        import matplotlib

        if backend:
            matplotlib.use(backend)
        import matplotlib.pyplot as plt

        if show:
            require_display()
        self.plt, self.model = plt, model
        self.target = np.asarray(start, dtype=float).copy()
        self.box = np.array(model.output_box(self.target if rest is None else rest))
        self.dragged = min(2, model.ny)  # how many outputs the mouse moves
        self.dragging = False
        self.fig, self.ax = plt.subplots(figsize=(7, 4))
        names = model.outputs
        pad = 0.05 * (self.box[:, 1] - self.box[:, 0])
        self.ax.set_xlim(self.box[0, 0] - pad[0], self.box[0, 1] + pad[0])
        self.ax.set_xlabel(self._label(names[0]))
        if self.dragged == 2:
            self.ax.set_ylim(self.box[1, 0] - pad[1], self.box[1, 1] + pad[1])
            self.ax.set_ylabel(self._label(names[1]))
            self.ax.set_aspect("equal")
        else:
            self.ax.set_yticks([])
        self.ax.add_patch(matplotlib.patches.Rectangle(
            (self.box[0, 0], self.box[1, 0] if self.dragged == 2 else -1.0), self.box[0, 1] - self.box[0, 0],
            (self.box[1, 1] - self.box[1, 0]) if self.dragged == 2 else 2.0, fill=False, ls=":", color="gray"))
        self.ax.set_title(f"{model.name}: drag the target of {', '.join(names[:self.dragged])}")
        (self.marker,) = self.ax.plot(*self._shown(), "o", ms=14, mfc="none", mec="tab:red", mew=2)
        self.fig.canvas.mpl_connect("button_press_event", self.on_press)
        self.fig.canvas.mpl_connect("motion_notify_event", self.on_motion)
        self.fig.canvas.mpl_connect("button_release_event", self.on_release)
        if show:
            plt.show(block=False)

    def _label(self, name: str) -> str:
        unit = self.model.units.get(name, "")
        return f"{name} [{unit}]" if unit else name

    def _shown(self) -> tuple[list[float], list[float]]:
        return [self.target[0]], [self.target[1] if self.dragged == 2 else 0.0]

    def on_press(self, event) -> None:
        if event.inaxes is self.ax and event.xdata is not None:
            self.dragging = True
            self.on_motion(event)

    def on_motion(self, event) -> None:
        if self.dragging and event.inaxes is self.ax and event.xdata is not None:
            picked = (event.xdata, event.ydata)[:self.dragged]
            for i, v in enumerate(picked):
                self.target[i] = np.clip(v, *self.box[i])
            self.marker.set_data(*self._shown())

    def on_release(self, event) -> None:
        self.dragging = False

    def __call__(self, stream, t: float) -> None:
        stream.push_live(t, *map(float, self.target))
        self.fig.canvas.draw_idle()
        self.fig.canvas.flush_events()

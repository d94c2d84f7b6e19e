"""The notebook API: one closed loop from Python, and a saved run read back.

    import virhc
    run = virhc.simulate(model="crane", controller="rhc", rate_hz=10, horizon=15, target="inproc")
    run.rms_error          # tracking RMS of the model's outputs, in their units
    run.trace              # a pandas DataFrame, one row a tick
    run.plot()             # outputs against their reference, and the commands
    same = virhc.load_run(run.directory)

:func:`simulate` takes the keys of a run file (``virhc run --config``; docs/sweeps.md lists
them): every CONFIGURE field by name (``q_diag``, ``limits``, ``meas_std``, ``budget_us``, ...)
and the run's own (``model``, ``controller``, ``rate_hz``, ``horizon``, ``duration_s``,
``scenario``, ``seed``, ``target``, ``plant_params``, ...). It checks them as a run file is
checked, so a bad value is refused by name before anything starts. The crane's own plant
scenarios beyond ``nominal`` and ``realistic`` (``limited``, ``servo``, ``sensing``,
``mismatch``) run on the crane's loop, as ``virhc run --scenario limited`` does.

Targets: ``inproc`` (the default: the firmware's code in this process through the core's
binding, virhc/host/inproc.py; no binary, no pty; in lockstep it commands what the host
firmware does; one such firmware per process), ``host`` (the host firmware on a pty), ``qemu`` (the emulated board), or a
pyserial URL / device path (a real board).
"""
from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: The crane's scenarios that only its own plant has (virhc/host/plant.py).
_CRANE_ONLY_SCENARIOS = ("limited", "servo", "sensing", "mismatch")


@dataclass
class Run:
    """A finished run: its folder, summary.json as a dict, and trace.csv as a DataFrame."""

    directory: Path
    summary: dict
    trace: Any  # pandas.DataFrame

    @property
    def config(self) -> dict | None:
        """The full configuration the run used (``virhc run --config DIR/summary.json`` repeats it)."""
        return self.summary.get("config")

    @property
    def outputs(self) -> list[str]:
        """The model's tracked outputs: the trace's columns that have a ``ref_`` twin."""
        return [c[4:] for c in self.trace.columns if c.startswith("ref_") and c[4:] in self.trace.columns]

    @property
    def rms_error(self) -> float:
        """Tracking RMS over the run (the crane's loop reports it in metres as ``rms_error_m``)."""
        return float(self.summary.get("rms_error", self.summary.get("rms_error_m")))

    def plot(self, path: str | Path | None = None):
        """Each output against its reference over time, and the commanded inputs; returns the
        matplotlib Figure (written to ``path`` when given)."""
        import matplotlib

        if path is not None:
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        outputs = self.outputs
        commands = [c for c in self.trace.columns if c.startswith("cmd_") and not c.startswith(("cmd_v_", "cmd_flags",
                                                                                              "cmd_late"))]
        fig, axes = plt.subplots(len(outputs) + 1, 1, sharex=True, figsize=(8, 1.8 * (len(outputs) + 1)),
                                 squeeze=False)
        t = self.trace["t"]
        for ax, name in zip(axes[:, 0], outputs):
            ax.plot(t, self.trace[f"ref_{name}"], "k--", lw=1, label="reference")
            ax.plot(t, self.trace[name], lw=1.2, label="plant")
            ax.set_ylabel(name)
        axes[0, 0].legend(loc="upper right", fontsize=8)
        ax = axes[-1, 0]
        for name in commands:
            ax.step(t, self.trace[name], where="post", lw=1, label=name[4:])
        ax.set_ylabel("command")
        ax.set_xlabel("t [s]")
        if commands:
            ax.legend(loc="upper right", fontsize=8)
        s = self.summary
        fig.suptitle(f"{s.get('model', 'crane')}: {s.get('controller')} at {s.get('rate_hz'):g} Hz, "
                     f"{s.get('scenario')}, {s.get('target')}; RMS {self.rms_error:.4g}")
        fig.tight_layout()
        if path is not None:
            fig.savefig(path, dpi=120)
        return fig

    def __repr__(self) -> str:
        s = self.summary
        return (f"Run({s.get('model', 'crane')}, {s.get('controller')} at {s.get('rate_hz'):g} Hz on "
                f"{s.get('target')}, {s.get('scenario')}: RMS {self.rms_error:.4g}, {len(self.trace)} ticks, "
                f"{str(self.directory)!r})")


def load_run(directory: str | Path) -> Run:
    """A run's folder (``virhc run --out DIR``, :func:`simulate`, a sweep's ``runs/<id>/``) read back."""
    import pandas as pd

    directory = Path(directory)
    summary_path, trace_path = directory / "summary.json", directory / "trace.csv"
    for path in (summary_path, trace_path):
        if not path.is_file():
            raise FileNotFoundError(f"{directory} is not a run folder: {path.name} is missing")
    return Run(directory, json.loads(summary_path.read_text()), pd.read_csv(trace_path))


def simulate(model: str = "crane", controller: str = "rhc", *, target: str = "inproc", out: str | Path | None = None,
             progress: bool = False, **settings: Any) -> Run:
    """Run one closed loop and return it (see the module docstring for the keys and targets).

    ``out``: the run's folder (default: a new temporary folder, in :attr:`Run.directory`).
    ``progress``: a tqdm bar while it runs.
    """
    directory = Path(out) if out is not None else Path(tempfile.mkdtemp(prefix="virhc-run-"))
    scenario = settings.get("scenario", "nominal")
    if scenario in _CRANE_ONLY_SCENARIOS:
        _simulate_crane(model, controller, target, directory, progress, settings)
    else:
        from .host.model_run import run_model
        from .host.run_config import request_from_config

        request = request_from_config({"model": model, "controller": controller, "target": target, **settings},
                                      where="simulate()")
        run_model(request.spec, request.target, directory, request.settings, request.scenario, progress=progress,
                  faults=request.faults, mouse=request.mouse)
    return load_run(directory)


def _simulate_crane(model: str, controller: str, target: str, directory: Path, progress: bool,
                    settings: dict) -> None:
    """The crane's own loop, for the scenarios only its plant has."""
    from .host.experiment import run_one
    from .host.settings import RunSettings

    if model != "crane":
        raise ValueError(f"scenario {settings['scenario']!r} is the crane's own; model {model!r} has nominal and "
                         "realistic")
    names = {"rate_hz": "rate_hz", "horizon": "horizon", "duration_s": "duration_s", "scenario": "scenario",
             "seed": "seed"}
    unknown = sorted(set(settings) - set(names))
    if unknown:
        raise ValueError(f"simulate(): {unknown[0]!r} is not a setting of the crane's {settings['scenario']} "
                         f"scenario run (it takes {', '.join(names)})")
    run_settings = RunSettings(controller=controller, **settings)
    run_settings.validate()
    run_one(run_settings, target, directory, progress=progress)

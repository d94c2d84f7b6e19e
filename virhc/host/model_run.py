"""``python -m virhc run --model NAME|FILE.py``: one closed-loop run of any model.

The model description (a shipped model's name, or the path of a model file) gives everything:
the firmware is built for it when missing (``build-<name>/`` for the host, ``build-board-<name>/``
for the emulated board; a model file's C is generated into ``build-<name>/generated``), the
plant is the generic :class:`virhc.host.model_plant.ModelPlant` of the same description, and the loop
is :func:`virhc.host.model_loop.run_model_loop`. Writes ``summary.json``, ``trace.csv`` and
``tracking.png`` (each output against its reference, and the commanded inputs).

Plant scenarios of a generic model: ``nominal`` (ideal servos, exact instant measurements, the
model's parameters) and ``realistic`` (30 ms servo lag at the model's speed and acceleration
limits, the model's measurement noise, one 30 fps frame of latency, 3 % dropouts).
"""
from __future__ import annotations

import contextlib
import csv
import fcntl
import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path


from virhc.codegen.model import MechanicalModel
from virhc.models import get_model, is_model_path

from .consistency import describe
from .link import FaultInjection, Link, ProcessWatch
from .model_loop import (ModelLoopResult, ModelLoopSettings, hello, model_codec, model_firmware_path,
                         nominal_plant, run_model_loop, start_model_firmware, summary)
from .model_plant import ModelPlantConfig, true_params
from ..paths import BUNDLED_BIN, SOURCE_ROOT, WORK_ROOT, bundled
from .targets import Target

SCENARIOS = ("nominal", "realistic")
DEFAULT_MODEL = "crane"  # CMake's default VIRHC_MODEL: its build is `make build`'s


def plant_config(model: MechanicalModel, scenario: str) -> ModelPlantConfig:
    """The plant of a generic model's scenario (see the module docstring)."""
    if scenario == "nominal":
        return nominal_plant(model)
    if scenario != "realistic":
        raise ValueError(f"scenario {scenario!r}: a generic model has {', '.join(SCENARIOS)}")
    limits = [model.limit(n) for n in model.kinematic]
    noise = model.measured_std
    # A model driven by forces alone has no servos: one value for none (inf: no limit).
    return ModelPlantConfig(servo_tau=0.03, accel_max=tuple(l.accel for l in limits) or math.inf,
                            speed_max=tuple(l.speed for l in limits) or math.inf,
                            noise_std=tuple(noise.get(n, 0.0) for n in model.configs), latency_s=1 / 30,
                            dropout_prob=0.03, description="30 ms servo lag at the model's limits, its "
                                                           "measurement noise, 1 frame latency, 3 % dropouts")


# --- the firmware of a model ------------------------------------------------------------------
def _run(cmd: list[str], what: str, env: dict | None = None) -> None:
    proc = subprocess.run(cmd, cwd=WORK_ROOT, capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        raise RuntimeError(f"{what} failed ({' '.join(cmd)}):\n{proc.stdout[-3000:]}{proc.stderr[-3000:]}")


@contextlib.contextmanager
def _build_lock(build: Path):
    """One configure / build of a tree at a time across processes (a study's parallel runs each
    ensure the firmware; the second one then finds it up to date)."""
    created = not build.exists()
    build.mkdir(parents=True, exist_ok=True)
    lock_path = build / ".virhc-build.lock"
    with open(lock_path, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        except BaseException:
            # A model refused at generation leaves no empty tree behind.
            if created and [p.name for p in build.iterdir()] == [lock_path.name]:
                lock_path.unlink()
                build.rmdir()
            raise
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _eigen_prefix() -> str:
    import sysconfig

    return sysconfig.get_paths()["purelib"] + "/cmeel.prefix"


def _suffix(discretization: str) -> str:
    return "" if discretization == "vi" else f"-{discretization}"


def generated_dir(model: MechanicalModel, spec: str, discretization: str = "vi") -> Path | None:
    """Where a model file's C, or a shipped model's under another discretization than the
    VI, goes (None: a shipped model's VI, whose C is checked in)."""
    if not is_model_path(spec) and discretization == "vi":
        return None
    out = WORK_ROOT / f"build-{model.name}{_suffix(discretization)}" / "generated"
    cmd = [sys.executable, "-m", "virhc", "codegen", "--model", str(Path(spec).resolve()) if is_model_path(spec) else spec,
           "--discretization", discretization, "--out", str(out)]
    proc = subprocess.run(cmd, cwd=WORK_ROOT, capture_output=True, text=True)
    lines = proc.stderr.splitlines()
    errors = [line.removeprefix("error: ") for line in lines if line.startswith("error: ")]
    if proc.returncode == 2 and errors:  # the generator refused the model, naming the culprit
        raise ValueError("\n".join(errors))
    if proc.returncode != 0:
        raise RuntimeError(f"generating {model.name} ({discretization}) failed ({' '.join(cmd)}):\n"
                           f"{proc.stdout[-3000:]}{proc.stderr[-3000:]}")
    for line in lines:  # what the model leaves unlimited
        if line.startswith("warning: "):
            print(line, file=sys.stderr)
    return out


def build_dir(model: MechanicalModel, board: bool = False, discretization: str = "vi") -> Path:
    """``build-<name>[-<discretization>]``; for the board selected (host.qemu.get_board)
    ``build-board-...`` (the M7) or ``build-board-m4f-...``. The default model's VI is ``make
    build``'s build/ and ``make board``'s build-board/ or ``make board-m4f``'s build-board-m4f/."""
    from .targets import board_build_dir

    if model.name == DEFAULT_MODEL and discretization == "vi":
        return board_build_dir() if board else Path(os.environ.get("VIRHC_BUILD_DIR", WORK_ROOT / "build"))
    name = f"{model.name}{_suffix(discretization)}"
    if not board:
        return WORK_ROOT / f"build-{name}"
    crane = board_build_dir()  # build-board-<name> beside the crane's build-board, -m4f likewise
    return crane.parent / f"{crane.name}-{name}"


def _board_configuration() -> dict[str, str]:
    """What tools/build-board.sh configures a tree of the selected board with: the M4F
    computes in float, its FPU's own type (as ``make board-m4f``)."""
    from .board_sizing import get_sizing
    from .qemu import get_board

    board = get_board().name
    return {"VIRHC_BOARD": board, **({"VIRHC_REAL": "float"} if board == "m4f" else {}),
            **get_sizing().board_cmake(board)}


def ensure_host_firmware(model: MechanicalModel, spec: str, discretization: str = "vi") -> Path:
    """The host firmware of ``model`` (stepped by ``discretization``), configured and built as
    needed (``VIRHC_FIRMWARE`` overrides the default model's VI, as for ``make build``'s crane_fw)."""
    if model.name == DEFAULT_MODEL and discretization == "vi" and os.environ.get("VIRHC_FIRMWARE"):
        return Path(os.environ["VIRHC_FIRMWARE"])
    build = build_dir(model, discretization=discretization)
    if discretization == "vi" and not is_model_path(spec):  # a shipped model: the wheel may have it
        wheels = bundled(f"{model.name}_fw", BUNDLED_BIN, model_firmware_path(model, build).is_file())
        if wheels is not None:
            return wheels
    with _build_lock(build):
        return _configure_and_build(model, spec, discretization, build)


def ensure_core_module(model: MechanicalModel, spec: str, discretization: str = "vi") -> Path | None:
    """The build tree holding ``model``'s core module (virhc_core_<name>, the in-process target),
    configured and built as needed; None: the installed wheel's own (the default model's VI)."""
    from .core_binding import BUNDLED_MODULES

    build = build_dir(model, discretization=discretization)
    name = f"virhc_core_{model.name}.*"
    own = any((build / "python").glob(name))
    if discretization == "vi" and not is_model_path(spec) and bundled(name, BUNDLED_MODULES, own) is not None:
        return None
    with _build_lock(build):
        _configure_and_build(model, spec, discretization, build, target=f"virhc_core_{model.name}")
    return build


def ensure_vi_module(model: MechanicalModel, spec: str) -> Path:
    """The build tree holding ``model``'s VI module alone (virhc_vi_<name>, what `virhc codegen
    bench` times): a model file's own tree ``build-<name>/``, configured and built as needed. A
    shipped model's is in every host build, `make build`'s too."""
    build = build_dir(model)
    with _build_lock(build):
        _configure_and_build(model, spec, "vi", build, target=f"virhc_vi_{model.name}")
    return build


def _configure_and_build(model: MechanicalModel, spec: str, discretization: str, build: Path,
                         target: str | None = None) -> Path:
    """Configure ``build`` for the model (when new or for other generated C) and build ``target``
    (default the model's host firmware); returns the firmware's path."""
    gen = generated_dir(model, spec, discretization)
    cache = build / "CMakeCache.txt"
    # (Re)configure when the tree is new, or was configured for other generated C.
    if not cache.is_file() or (gen is not None and f"VIRHC_GENERATED_DIR:PATH={gen}\n" not in cache.read_text()):
        generator = ["-G", "Ninja"] if shutil.which("ninja") and not cache.is_file() else []
        _run(["cmake", "-S", str(SOURCE_ROOT), "-B", str(build), *generator, "-DCMAKE_BUILD_TYPE=Release",
              f"-DCMAKE_PREFIX_PATH={_eigen_prefix()}", f"-DVIRHC_MODEL={model.name}",
              f"-DPython_EXECUTABLE={sys.executable}",  # nanobind for the core module, from this Python
              *([f"-DVIRHC_GENERATED_DIR={gen}"] if gen else [])], f"configuring {build}")
    target = target or f"{model.name}_fw"
    _run(["cmake", "--build", str(build), "--target", target], f"building {target}")
    return model_firmware_path(model, build)


def ensure_board_firmware(model: MechanicalModel, spec: str, discretization: str = "vi") -> Path:
    """The emulated board's ELF of ``model`` (stepped by ``discretization``), built with
    tools/build-board.sh as needed."""
    build = build_dir(model, board=True, discretization=discretization)
    with _build_lock(build):
        gen = generated_dir(model, spec, discretization)
        env = dict(os.environ, BOARD_BUILD=str(build), VIRHC_MODEL=model.name, **_board_configuration())
        if gen:
            env["VIRHC_GENERATED_DIR"] = str(gen)
        _run([str(SOURCE_ROOT / "tools" / "build-board.sh"), f"{model.name}_fw"], f"building the board's {model.name}_fw",
             env=env)
    return build / "runtime" / "hal" / "board" / f"{model.name}_fw.elf"


def open_model_target(model: MechanicalModel, spec: str, target: str,
                      faults: FaultInjection | None = None, discretization: str = "vi") -> Target:
    """``host``, ``qemu`` or a pyserial URL, with the model's codec and its INFO checked (the
    firmware's model stepped by ``discretization``); ``faults`` damages or drops frames on the
    way to the target."""
    if target == "host":
        return start_model_firmware(model, ensure_host_firmware(model, spec, discretization), faults=faults,
                                    discretization=discretization)
    if target == "inproc":  # the firmware's code in this process, through the core's binding
        from .inproc import start_in_process

        return start_in_process(model.name, faults, build_dir=ensure_core_module(model, spec, discretization),
                                description=model, discretization=discretization)
    from .link import open_port

    if target == "qemu":
        from .qemu import QemuBoard

        board = QemuBoard(ensure_board_firmware(model, spec, discretization))
        try:
            board.start()
            link = Link(board.open_serial(timeout=0.05), faults, ProcessWatch("QEMU", board.process),
                        codec=model_codec(model))
            return Target("qemu", link, hello(link, model, 30.0, discretization), board=board)
        except BaseException:
            board.stop()
            raise
    link = Link(open_port(target), faults, codec=model_codec(model))
    try:
        return Target(target, link, hello(link, model, 5.0, discretization))
    except BaseException:
        link.close()
        raise


# --- outputs ---------------------------------------------------------------------------------
def board_figures(res: ModelLoopResult, elf: Path) -> dict:
    """Instructions per optimizing step (the board clock counts instructions) and the ELF's size."""
    from .board_figures import elf_sizes
    from .qemu import firmware_board, firmware_precision, instructions_from_us

    steps = sorted(instructions_from_us(int(us)) for us, it in zip(res.compute_us, res.iterations) if it > 0)
    return {"name": firmware_board(elf), "precision": firmware_precision(elf),
            "instructions_per_step": {"median": steps[len(steps) // 2] if steps else None,
                                      "max": steps[-1] if steps else None},
            "elf": elf_sizes(elf)}


def _reals(values) -> list[str]:
    return [repr(float(v)) for v in values]  # round-trips exactly


def write_trace(path: Path, model: MechanicalModel, res: ModelLoopResult) -> None:
    cols = (["t"] + [f"ref_{n}" for n in model.outputs] + list(model.outputs) + [f"q_{n}" for n in model.configs]
            + [f"cmd_v_{n}" for n in model.inputs] + [f"cmd_{n}" for n in model.inputs]
            + ["flags", "solver_status", "iterations", "compute_us"])
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for k in range(len(res.t) - 1):
            w.writerow([f"{res.t[k]:.6f}", *_reals(res.y_ref[k]), *_reals(res.y_true[k]),
                        *_reals(res.q_true[k]), *_reals(res.velocity[k]), *_reals(res.target[k]),
                        int(res.flags[k]), int(res.solver_status[k]), int(res.iterations[k]),
                        int(res.compute_us[k])])
        # Where the plant ended (no command follows it), as the crane's trace has it: the summary's
        # RMS is over every row.
        k = len(res.t) - 1
        w.writerow([f"{res.t[k]:.6f}", *_reals(res.y_ref[k]), *_reals(res.y_true[k]), *_reals(res.q_true[k])])


def plot_tracking(path: Path, model: MechanicalModel, res: ModelLoopResult, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = model.ny + 1
    fig, axes = plt.subplots(rows, 1, figsize=(8, 2.2 * rows), sharex=True, squeeze=False)
    for i, name in enumerate(model.outputs):
        ax = axes[i, 0]
        ax.plot(res.t, res.y_ref[:, i], "k--", lw=1, label="reference")
        ax.plot(res.t, res.y_true[:, i], lw=1.5, label="plant")
        ax.set_ylabel(f"{name} [{model.units.get(name, '')}]".replace(" []", ""))
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[0, 0].set_title(title, fontsize=10)
    ax = axes[-1, 0]
    for j, name in enumerate(model.inputs):
        line, = ax.step(res.t[:-1], res.target[:, j], where="post", lw=1, label=f"{name} commanded")
        lim = model.limit(name)
        for bound in (lim.min, lim.max):
            if math.isfinite(bound):
                ax.axhline(bound, color=line.get_color(), ls=":", lw=0.8)
    ax.set_ylabel("inputs")
    ax.set_xlabel("t [s]")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_model(spec: str, target: str, out: Path | None, settings: ModelLoopSettings, scenario: str,
              progress: bool = True, faults: FaultInjection | None = None, mouse: bool = False,
              on_tick=None) -> dict:
    """One run of the model ``spec`` (name or file) on ``target``; writes its outputs to ``out``
    (None: nothing written). ``faults``: frames damaged or dropped on the way to the target;
    ``mouse``: the reference is dragged live (a window opens; needs a display)."""
    model = get_model(spec)
    settings.plant = plant_config(model, scenario)
    if mouse:  # before any firmware is built or started
        from .mouse import require_display

        require_display()
    t0 = time.monotonic()
    if progress:
        print(f"{model.name}: preparing the {target} firmware ...", file=sys.stderr)
    tgt = open_model_target(model, spec, target, faults if faults is not None and faults.active else None,
                            settings.discretization)
    try:
        live = None
        if mouse:
            from virhc.codegen.api import DiscreteModel

            from .mouse import MouseReference

            cfg = settings.configure_message(tgt.link.codec, model)
            dm = DiscreteModel(model, 1.0 / settings.rate_hz, **dict(zip(model.params, cfg.params)))
            live = MouseReference(model, start=dm.builtin_reference([0.0], cfg.reference)[0],
                                  rest=dm.rest_output())
        res = run_model_loop(model, tgt.link, settings, info=tgt.info, target_name=tgt.name, progress=progress,
                             live_reference=live, on_tick=None if on_tick is None else lambda k: on_tick(k, tgt))
    finally:
        tgt.close()
    info = run_summary(model, spec, target, scenario, settings, res, faults, mouse)
    info["wall_s"] = round(time.monotonic() - t0, 2)
    if tgt.board is not None:
        info["board"] = board_figures(res, Path(tgt.board.elf))
    if out is None:
        return {"summary": info, "result": res, "paths": []}
    return {"summary": info, "result": res, "paths": write_run(out, model, res, info)}


def run_summary(model: MechanicalModel, spec: str, target: str, scenario: str, settings: ModelLoopSettings,
                res: ModelLoopResult, faults: FaultInjection | None = None, mouse: bool = False) -> dict:
    """summary.json of a run: what ran, its figures (the paper's normed cost with the run's
    weights among them), and its full configuration."""
    from .model_metrics import normed_cost

    info = {"model": model.name, "hash": model.fingerprint(settings.discretization),
            "discretization": settings.discretization, "target": target, "scenario": scenario,
            "controller": settings.controller, "rate_hz": settings.rate_hz, "horizon": settings.horizon,
            "duration_s": settings.duration_s, "mode": "realtime" if settings.realtime else "lockstep",
            "reference": "mouse" if mouse else ("streamed" if settings.points is not None else "built-in"),
            "output_unit": output_unit(model),
            "plant_params": true_params(model, settings.plant, settings.plant_params),
            "substeps": int(res.started.substeps), **summary(res, measurement_noise=any(v > 0 for v in (settings.plant or nominal_plant(model)).noise_std))}
    if settings.points is None and not mouse:  # the normed cost is against the built-in reference map
        info["normed_cost"] = normed_cost(model, res)
    if faults is not None and faults.active:
        info["injected"] = faults.report()
    # Everything this run was configured with: `python -m virhc run --config summary.json` repeats it.
    from .run_config import describe_run

    info["config"] = describe_run(spec, target, scenario, settings, faults, mouse)
    return info


def write_run(out: Path, model: MechanicalModel, res: ModelLoopResult, info: dict) -> list[Path]:
    """A run's folder: summary.json, trace.csv and tracking.png (virhc.load_run reads it back)."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(info, indent=2) + "\n")
    write_trace(out / "trace.csv", model, res)
    plot_tracking(out / "tracking.png", model, res, f"{model.name}: {info['controller']} at {info['rate_hz']:g} Hz, "
                                                    f"{info['scenario']}, {info['target']}")
    return [out / "summary.json", out / "trace.csv", out / "tracking.png"]


def output_unit(model: MechanicalModel) -> str:
    """The unit of the tracking error, the norm of the output error: the outputs' unit when they
    share one, else a note that they do not (or that the model gives none)."""
    units = {model.units.get(n, "") for n in model.outputs}
    if len(units) == 1 and "" not in units:
        return units.pop()
    if units == {""}:
        return "output units (the model gives none)"
    return "mixed units: " + ", ".join(f"{n} {model.units.get(n, '') or '-'}" for n in model.outputs)


def format_model_summary(s: dict, paths) -> str:
    from .report import _us

    status = ", ".join(f"{k} {v}" for k, v in s["solver_status"].items() if v)
    unit = s.get("output_unit") or "output units"
    cost = f"   normed cost {s['normed_cost']:.5f}" if s.get("normed_cost") is not None else ""
    lines = [f"{s['controller']} on {s['model']} at {s['rate_hz']:g} Hz on {s['target']} ({s['scenario']}): "
             f"{s['duration_s']:g} s",
             (f"  tracking     RMS {s['rms_error']:.4g} {unit}   max {s['max_error']:.4g} {unit}{cost}"
              if unit.split()[0] not in ("output", "mixed") else
              f"  tracking     RMS {s['rms_error']:.4g}   max {s['max_error']:.4g} ({unit}){cost}"),
             f"  optimizer    median {_us(s['compute_us_median'])}   max {_us(s['compute_us_max'])}   iterations "
             f"median {s['iterations_median']} max {s['iterations_max']}",
             f"  per tick     median {_us(s.get('tick_us_median'))}   max {_us(s.get('tick_us_max'))}   budget "
             f"{_us(s.get('budget_us'))}   deadline misses {s['deadline_misses_firmware']}",
             f"  solver       {status or 'not run'}",
             f"  link         {s['mode']}; lost ticks {s['lost_ticks']}, late commands {s['late_commands']}",
             *([f"  estimator    NIS {describe(s['nis'])}"] if s.get("nis") else []),
             f"  wrote        {'  '.join(str(p) for p in paths)}"]
    if "board" in s:
        ins, elf = s["board"]["instructions_per_step"], s["board"]["elf"] or {}
        lines.insert(-1, f"  board        {ins['median']} instructions per step (median), max {ins['max']}; "
                         f"flash {elf.get('flash_bytes')} B, RAM {elf.get('ram_bytes')} B")
    return "\n".join(lines)


def check_generic_options(args) -> None:
    """The options of ``run`` a generic model does not have, refused by name."""
    if args.scenario not in SCENARIOS:
        raise ValueError(f"--scenario {args.scenario}: a generic model has {', '.join(SCENARIOS)}")


def settings_from_args(args, model: MechanicalModel) -> ModelLoopSettings:
    params, plant_params = dict(args.param), dict(args.plant_param)
    for option, given in (("--param", params), ("--plant-param", plant_params)):
        unknown = sorted(set(given) - set(model.params))
        if unknown:
            raise ValueError(f"{option} {', '.join(unknown)}: {model.name} has parameters {', '.join(model.params)}")
    defaults = model_codec(model).classes["Configure"]()
    overrides = {"tolerance": args.tolerance, "max_iterations": args.max_iterations, "budget_us": args.budget_us}
    if params:
        overrides["params"] = tuple(params.get(n, v) for n, v in zip(model.params, defaults.params))
    if args.servo_tau is not None:
        overrides["servo_tau"] = (args.servo_tau,) * model.nk + (0.0,) * (model.nu - model.nk)
    if args.latency is not None:
        overrides["latency_s"] = args.latency
    if args.substeps is not None and args.substeps != "auto":
        overrides["substeps"] = args.substeps
    if args.cold_start or args.input_bounds is not None or args.terminal_lqr is not None:
        from . import protocol as proto
        from .settings import with_flags

        overrides["flags"] = with_flags(defaults.flags, {proto.CFG_COLD_START: args.cold_start or None,
                                                         proto.CFG_INPUT_BOUNDS: args.input_bounds,
                                                         proto.CFG_TERMINAL_LQR: args.terminal_lqr})
    rate = defaults.rate_hz if args.rate is None else args.rate
    horizon = defaults.horizon if args.horizon is None else args.horizon
    points = None
    if args.reference not in (None, "mouse"):
        from .settings import load_reference_csv

        points = load_reference_csv(args.reference, model.outputs)
    settings = ModelLoopSettings(controller=args.controller, rate_hz=rate, horizon=horizon,
                                 duration_s=args.duration, seed=args.seed, configure=overrides, points=points,
                                 realtime=args.realtime or args.reference == "mouse",
                                 discretization=args.discretization, plant_params=plant_params or None)
    if args.substeps == "auto":
        from .run_config import resolve_auto_substeps

        settings.configure["substeps"] = resolve_auto_substeps("--substeps auto: ", model,
                                                               settings.configure_message(model_codec(model), model))
    return settings


__all__ = ["SCENARIOS", "check_generic_options", "ensure_board_firmware", "ensure_host_firmware",
           "format_model_summary", "open_model_target", "plant_config", "run_model", "settings_from_args"]

"""Run files: one closed-loop run of any model written down, checked, and repeatable.

A run file (TOML, or JSON) is a flat table of settings; everything left out is the default
(the model's for its tuning, limits, parameters and reference; the protocol schema's for the
rest)::

    model = "crane"             # a shipped model or a model file (relative to this file)
    controller = "rhc"          # ik, lqr, rhc, full-ff, full-fb
    rate_hz = 10.0
    horizon = 15
    duration_s = 10.0
    scenario = "realistic"      # nominal, realistic (the generic plant's)
    seed = 3                    # plant noise
    discretization = "vi"       # vi, vi-left, euler, rk4
    substeps = 2                # VI steps per control interval, or "auto" (docs/models.md)
    target = "host"             # host, qemu, or a pyserial URL / device path
    realtime = false
    cold_start = false
    input_bounds = true         # RHC plans within the limits, path constraints and state bounds
    terminal_lqr = false        # RHC's terminal cost: the LQR's cost-to-go (default: the model's flags)
    q_diag = [100, 100, 0.1, 0.1, 0.01, 0.01, 0.1, 0.1]   # every CONFIGURE field by its name:
    budget_us = 0               # r_diag, p_diag, limits, meas_std, proc_std, tolerance,
    params = { m = 0.13 }       # max_iterations, watchdog_s, reference, params
    reference = { tper = 12.0 } # by name (or the whole list in order)
    plant_params = { m = 0.15 } # the simulated plant's (true) parameters
    start_offset = { xm = 0.01 }            # the plant's start, moved (configuration name -> offset)
    reference_file = "points.csv"           # stream these points (t, y...) instead of the built-in reference
    faults = { drop_prob = 0.05, seed = 1 } # frames damaged / dropped on the way to the target

Every key and value is checked before anything starts, with the protocol schema's ranges
(virhc/codegen/protocol/catalog.py) and the relations the firmware would refuse: a bad one is refused
naming the key and the value. :func:`describe_run` writes the full configuration a run used
(every CONFIGURE field as sent, streamed points inline); run_model records it as summary.json's
``config`` key, which :func:`load` reads back, so ``python -m virhc run --config DIR/summary.json``
repeats a run. Command-line flags given explicitly override the file (:func:`track_explicit`
tells them from argparse's defaults).
"""
from __future__ import annotations

import argparse
import json
import math
import operator
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from virhc.codegen.discretizations import DISCRETIZATIONS
from virhc.codegen.model import MechanicalModel
from virhc.models import get_model, is_model_path
from virhc.codegen.protocol import SCHEMA, model_dims

from . import protocol as proto
from .link import FaultInjection
from .settings import CONTROLLERS

if TYPE_CHECKING:  # imported where used: this module stays light for the command line to import
    from .model_loop import ModelLoopSettings

CONFIGURE = SCHEMA.message("CONFIGURE")
# CONFIGURE fields the run's own keys carry (controller, rate, horizon, duration) or that follow
# from other keys (flags: cold_start, input_bounds, terminal_lqr and the reference source).
_RUN_CARRIED = ("controller", "flags", "rate_hz", "horizon", "duration_s")
CONFIGURE_KEYS = tuple(f.name for f in CONFIGURE.fields if f.name not in _RUN_CARRIED)
_BY_NAME = ("params", "reference")  # arrays a file may also give as a table by element name
RUN_KEYS = ("model", "controller", "rate_hz", "horizon", "duration_s", "scenario", "seed", "discretization",
            "target", "realtime", "cold_start", "input_bounds", "terminal_lqr", "plant_params", "start_offset", "reference_file",
            "reference_points", "reference_mouse", "faults")
KEYS = RUN_KEYS + CONFIGURE_KEYS
TABLES = ("params", "reference", "plant_params", "start_offset", "faults")  # merged key by key
FAULT_KEYS = ("corrupt_prob", "drop_prob", "setup_corrupt_prob", "setup_drop_prob", "seed")
SCENARIOS = ("nominal", "realistic")  # virhc.host.model_run's: a run file always runs the generic path
DEFAULTS = {"model": "crane", "controller": "rhc", "duration_s": 10.0, "scenario": "nominal", "seed": 0,
            "discretization": "vi", "target": "host", "realtime": False, "cold_start": False}


_CODECS: dict[int, tuple[MechanicalModel, proto.Codec]] = {}


def _codec(model: MechanicalModel) -> proto.Codec:
    """The model's codec, built once per model object (building one takes ~40 ms: a sweep checks
    hundreds of runs); the model is kept with it so that its id is not reused."""
    from .model_loop import model_codec

    if id(model) not in _CODECS:
        _CODECS[id(model)] = (model, model_codec(model))
    return _CODECS[id(model)][1]


class ConfigError(ValueError):
    """A run configuration that names an unknown key or carries a bad value."""


# --- reading ------------------------------------------------------------------------------
def _toml_loads(text: str) -> dict:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # the same parser, as a package before Python 3.11
        import tomli as tomllib
    return tomllib.loads(text)


def load(path: str | Path) -> dict:
    """The run configuration in ``path``: a TOML run file, a JSON one, or the ``config`` key of a
    summary.json (or a sweep's saved row). Relative model files and reference files are taken
    relative to the file's folder."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"run file {path} does not exist")
    text = path.read_text()
    try:
        data = json.loads(text) if path.suffix == ".json" else _toml_loads(text)
    except ValueError as err:  # json.JSONDecodeError and tomllib.TOMLDecodeError both are
        raise ConfigError(f"{path}: not valid {'JSON' if path.suffix == '.json' else 'TOML'}: {err}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a table of settings")
    if path.suffix == ".json" and "config" in data:
        data = data["config"]
    config = dict(data)
    for key in ("model", "reference_file"):
        value = config.get(key)
        if isinstance(value, str) and (key == "reference_file" or is_model_path(value)) \
                and not Path(value).is_absolute():
            config[key] = str((path.parent / value).resolve())
    return config


def merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict:
    """``base`` with ``over``'s settings in force; tables (params, plant_params, ...) merge key by
    key, and a reference source given in ``over`` replaces ``base``'s."""
    out = dict(base)
    if any(k in over for k in ("reference_file", "reference_points", "reference_mouse")):
        for k in ("reference_file", "reference_points", "reference_mouse"):
            out.pop(k, None)
    for key, value in over.items():
        if key in TABLES and isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = {**out[key], **value}
        else:
            out[key] = value
    return out


# --- checking -------------------------------------------------------------------------------
def _bad(where: str, key: str, value: Any, why: str) -> ConfigError:
    return ConfigError(f"{where}{key} = {value!r}: {why}")


def _number(where: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _bad(where, key, value, "expected a number")
    if not math.isfinite(value):
        raise _bad(where, key, value, "expected a finite number")
    return float(value)


def _integer(where: str, key: str, value: Any, lo: int = 0, hi: int | None = None) -> int:
    if isinstance(value, bool):
        raise _bad(where, key, value, "expected an integer")
    try:
        v = operator.index(value)
    except TypeError:
        if isinstance(value, float) and value.is_integer():
            v = int(value)
        else:
            raise _bad(where, key, value, "expected an integer") from None
    if v < lo or (hi is not None and v > hi):
        raise _bad(where, key, value, f"must be in [{lo}, {hi}]" if hi is not None else f"must be >= {lo}")
    return v


def _flag(where: str, key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise _bad(where, key, value, "expected true or false")
    return value


def _text(where: str, key: str, value: Any, choices=None) -> str:
    if not isinstance(value, str):
        raise _bad(where, key, value, "expected a string")
    if choices is not None and value not in choices:
        raise _bad(where, key, value, f"choose one of {', '.join(choices)}")
    return value


def _table(where: str, key: str, value: Any, names, what: str) -> dict[str, float]:
    if not isinstance(value, Mapping):
        raise _bad(where, key, value, f"expected a table of {what} by name")
    unknown = [n for n in value if n not in names]
    if unknown:
        raise _bad(where, f"{key}.{unknown[0]}", value[unknown[0]], f"unknown {what}; known: {', '.join(names)}")
    return {n: _number(where, f"{key}.{n}", v) for n, v in value.items()}


def _in_range(where: str, key: str, value: float, rng, unit: str) -> None:
    if rng is not None and not rng.contains(value):
        raise _bad(where, key, value, f"out of its range {rng.text()} {unit}".rstrip())


def _per(unit: str, power: str = "^2") -> str:
    """``1/<unit><power>``, the unit in parentheses when it has a space or a slash."""
    return f"1/({unit}){power}" if (" " in unit or "/" in unit) else f"1/{unit}{power}"


def element_unit(model: MechanicalModel, key: str, i: int, schema_unit: str) -> str:
    """The unit of element ``i`` of CONFIGURE array ``key`` for ``model``, from the units the
    model gives its inputs and configurations (the schema's unit is the same for every model:
    "1/input unit^2"); the schema's where the model gives none."""
    def unit(name: str) -> str:
        return model.units.get(name, "")

    if key == "r_diag":
        u = unit(model.inputs[i])
        return _per(u) if u else schema_unit
    if key in ("q_diag", "p_diag", "proc_std"):
        # x = [q, p (momenta: no unit given), v (kinematic velocities)]
        nq, nd = model.nq, model.nd
        u = (unit(model.configs[i]) if i < nq else "" if i < nq + nd
             else (f"{unit(model.kinematic[i - nq - nd])}/s" if unit(model.kinematic[i - nq - nd]) else ""))
        if not u:
            return schema_unit
        return u if key == "proc_std" else _per(u)
    if key == "meas_std":
        return unit(model.configs[i]) or schema_unit
    return schema_unit


def _configure_value(where: str, model: MechanicalModel, dims: dict, key: str, value: Any, default) -> Any:
    """One CONFIGURE field of a run file, checked against the schema's type and range."""
    f = CONFIGURE.field(key)
    if f.is_array:
        n = f.length(dims)
        if key in _BY_NAME and isinstance(value, Mapping):
            names = list(model.params) if key == "params" else list(model.reference_defaults)
            given = _table(where, key, value, names, "parameter" if key == "params" else "reference parameter")
            value = [given.get(name, d) for name, d in zip(names, default)]
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
            raise _bad(where, key, value, f"expected a list of {n} numbers")
        if len(value) != n:
            raise _bad(where, key, value, f"expected {n} values, got {len(value)}")
        out = [_number(where, f"{key}[{i}]", v) for i, v in enumerate(value)]
        for i, (v, rng) in enumerate(zip(out, f.element_ranges(dims))):
            _in_range(where, f"{key}[{i}]", v, rng, element_unit(model, key, i, f.unit))
        return tuple(out)
    if f.type == "f64":
        v = _number(where, key, value)
    else:
        v = _integer(where, key, value, 0, (1 << (8 * {"u8": 1, "u16": 2, "u32": 4, "u64": 8}[f.type])) - 1)
    _in_range(where, key, float(v), f.range, f.unit)
    return v


def resolve_auto_substeps(where: str, model: MechanicalModel, cfg: Any) -> int:
    """``substeps = "auto"`` for the CONFIGURE ``cfg`` (virhc.host.substeps_auto)."""
    from .substeps_auto import choose_substeps

    try:
        k, _ = choose_substeps(model, float(cfg.rate_hz), int(cfg.horizon), dict(zip(model.params, cfg.params)),
                               cfg.reference)
    except ValueError as err:
        raise ConfigError(f"{where}{err}") from None
    return k


def _check_relations(where: str, model: MechanicalModel, cfg: Any) -> None:
    """What the firmware refuses for relations between fields (protocol.md section 9), said first."""
    period_us = 1e6 / cfg.rate_hz
    if cfg.budget_us > period_us:
        raise _bad(where, "budget_us", cfg.budget_us, f"at most 1e6 / rate_hz = {period_us:.0f} us")
    if cfg.substeps < 1:
        raise _bad(where, "substeps", cfg.substeps, "must be >= 1 (or auto)")
    if not 1.0 / cfg.rate_hz < cfg.watchdog_s <= cfg.duration_s:
        raise _bad(where, "watchdog_s", cfg.watchdog_s, f"must be more than 1 / rate_hz = {1 / cfg.rate_hz:g} s "
                                                        f"and at most duration_s = {cfg.duration_s:g} s")
    nu, limits = model.nu, cfg.limits
    for j, name in enumerate(model.inputs):
        lo, hi, speed = limits[2 * j], limits[2 * j + 1], limits[2 * nu + j]
        if not lo < hi:
            raise _bad(where, f"limits[{2 * j}:{2 * j + 2}]", [lo, hi], f"min must be below max (input {name})")
        if speed > model.limit(name).speed:
            raise _bad(where, f"limits[{2 * nu + j}]", speed,
                       f"over the model's speed limit {model.limit(name).speed:g} (input {name})")
        if name in model.kinematic:
            b_lo, b_hi = model.plausible_bounds(name)
            if lo < b_lo or hi > b_hi:
                raise _bad(where, f"limits[{2 * j}:{2 * j + 2}]", [lo, hi],
                           f"outside the plausibility bounds [{b_lo:g}, {b_hi:g}] of input {name}")
    for (name, p), v in zip(model.reference_defaults.items(), cfg.reference):
        if not p.min <= v <= p.max:
            raise _bad(where, f"reference.{name}", v, f"out of its range [{p.min:g}, {p.max:g}] {p.unit}".rstrip())


@dataclass
class RunRequest:
    """A checked run configuration, ready for :func:`virhc.host.model_run.run_model`."""

    spec: str  # model name or file
    target: str
    scenario: str
    settings: ModelLoopSettings
    faults: FaultInjection | None = None
    mouse: bool = False


def request_from_config(config: Mapping[str, Any], where: str = "") -> RunRequest:
    """Check every key and value of ``config`` (``where`` prefixes the messages, e.g. the file)
    and build the run. Raises :class:`ConfigError` naming the key and the value."""
    from .model_loop import ModelLoopSettings

    where = f"{where}: " if where else ""
    unknown = [k for k in config if k not in KEYS]
    if unknown:
        raise ConfigError(f"{where}unknown key {unknown[0]!r} (= {config[unknown[0]]!r}); a run file has "
                          f"{', '.join(KEYS)}")
    c = {**DEFAULTS, **config}
    spec = _text(where, "model", c["model"])
    try:
        model = get_model(spec)
    except (KeyError, ImportError, SyntaxError) as err:
        raise _bad(where, "model", spec, str(err.args[0] if err.args else err)) from None
    controller = _text(where, "controller", c["controller"], list(CONTROLLERS))
    try:
        scenario = _text(where, "scenario", c["scenario"], SCENARIOS)
    except ConfigError as err:  # say where the crane's other scenarios are
        raise ConfigError(f"{err} (a run file runs the generic plant, virhc/host/model_plant.py; the crane's own "
                          f"plant and its servo, sensing, mismatch, limited scenarios: run without --config)") from None
    discretization = _text(where, "discretization", c["discretization"], DISCRETIZATIONS)
    target = _text(where, "target", c["target"])
    seed = _integer(where, "seed", c["seed"], 0, 2**63 - 1)
    realtime, cold_start = _flag(where, "realtime", c["realtime"]), _flag(where, "cold_start", c["cold_start"])
    codec = _codec(model)
    defaults = codec.classes["Configure"]()
    dims = model_dims(model)
    rate = _configure_value(where, model, dims, "rate_hz", c.get("rate_hz", defaults.rate_hz), None)
    horizon = _configure_value(where, model, dims, "horizon", c.get("horizon", defaults.horizon), None)
    if horizon < 1:
        raise _bad(where, "horizon", horizon, "must be >= 1 step")
    duration = _configure_value(where, model, dims, "duration_s", c["duration_s"], None)
    auto_substeps = c.get("substeps") == "auto"
    overrides = {k: _configure_value(where, model, dims, k, c[k], getattr(defaults, k))
                 for k in CONFIGURE_KEYS if k in c and not (k == "substeps" and auto_substeps)}
    flags = defaults.flags | (proto.CFG_COLD_START if cold_start else 0)
    for key, bit in (("input_bounds", proto.CFG_INPUT_BOUNDS), ("terminal_lqr", proto.CFG_TERMINAL_LQR)):
        if key in c:
            flags = flags | bit if _flag(where, key, c[key]) else flags & ~bit
    if flags != defaults.flags:
        overrides["flags"] = flags
    plant_params = _table(where, "plant_params", c.get("plant_params", {}), list(model.params), "parameter")
    start_offset = _table(where, "start_offset", c.get("start_offset", {}), list(model.configs), "configuration")
    points, mouse = _reference_source(where, model, c)
    settings = ModelLoopSettings(controller=controller, rate_hz=rate, horizon=horizon, duration_s=duration,
                                 seed=seed, configure=overrides, plant_params=plant_params or None,
                                 start_offset=start_offset, points=points, realtime=realtime or mouse,
                                 discretization=discretization)
    # The scenario's plant now, not only when the run starts: what CONFIGURE is resolved to (the
    # servos and latency the prediction is told, virhc/host/prediction.py) depends on it, and a
    # sweep records and keys its runs by that resolved configuration.
    from .model_run import plant_config

    settings.plant = plant_config(model, scenario)
    if auto_substeps:
        settings.configure["substeps"] = resolve_auto_substeps(where, model, settings.configure_message(codec, model))
    _check_relations(where, model, settings.configure_message(codec, model))
    return RunRequest(spec, target, scenario, settings, _faults(where, c.get("faults", {})), mouse)


def _reference_source(where: str, model: MechanicalModel, c: Mapping) -> tuple[np.ndarray | None, bool]:
    given = [k for k in ("reference_file", "reference_points", "reference_mouse") if k in c]
    if len(given) > 1:
        raise _bad(where, given[1], c[given[1]], f"give one reference source, not {' and '.join(given)}")
    if "reference_mouse" in c:
        return None, _flag(where, "reference_mouse", c["reference_mouse"])
    if "reference_file" in c:
        from .settings import load_reference_csv

        try:
            return load_reference_csv(_text(where, "reference_file", c["reference_file"]), model.outputs), False
        except ValueError as err:
            raise _bad(where, "reference_file", c["reference_file"], str(err)) from None
    if "reference_points" in c:
        rows = c["reference_points"]
        try:
            pts = np.asarray(rows, dtype=float)
        except (TypeError, ValueError):
            raise _bad(where, "reference_points", rows, "expected rows of numbers") from None
        if pts.ndim != 2 or pts.shape[1] != 1 + model.ny or len(pts) < 2:
            raise _bad(where, "reference_points", f"{pts.shape} array",
                       f"expected at least two rows t, {', '.join(model.outputs)}")
        if not np.all(np.isfinite(pts)) or np.any(np.diff(pts[:, 0]) <= 0):
            raise _bad(where, "reference_points", "...", "times must increase and every value be finite")
        return pts, False
    return None, False


def _faults(where: str, value: Any) -> FaultInjection | None:
    if not isinstance(value, Mapping):
        raise _bad(where, "faults", value, f"expected a table of {', '.join(FAULT_KEYS)}")
    unknown = [k for k in value if k not in FAULT_KEYS]
    if unknown:
        raise _bad(where, f"faults.{unknown[0]}", value[unknown[0]], f"unknown; known: {', '.join(FAULT_KEYS)}")
    if not value:
        return None
    probs = {k: _number(where, f"faults.{k}", v) for k, v in value.items() if k != "seed"}
    seed = _integer(where, "faults.seed", value.get("seed", 1), 0)
    try:
        return FaultInjection(**probs, seed=seed)
    except ValueError as err:
        raise _bad(where, "faults", dict(value), str(err)) from None


# --- writing -------------------------------------------------------------------------------
def describe_run(spec: str, target: str, scenario: str, settings: ModelLoopSettings,
                 faults: FaultInjection | None = None, mouse: bool = False) -> dict:
    """The full configuration of a run, every key resolved (JSON-able; reads back with
    :func:`request_from_config` into the same run)."""
    model = get_model(spec)
    cfg = settings.configure_message(_codec(model), model)
    out: dict[str, Any] = {
        "model": str(Path(spec).resolve()) if is_model_path(spec) else spec, "controller": settings.controller,
        "rate_hz": float(cfg.rate_hz), "horizon": int(cfg.horizon), "duration_s": float(cfg.duration_s),
        "scenario": scenario, "seed": int(settings.seed), "discretization": settings.discretization,
        "target": target, "realtime": bool(settings.realtime), "cold_start": bool(cfg.flags & proto.CFG_COLD_START),
        "input_bounds": bool(cfg.flags & proto.CFG_INPUT_BOUNDS), "terminal_lqr": bool(cfg.flags & proto.CFG_TERMINAL_LQR)}
    for key in CONFIGURE_KEYS:
        value = getattr(cfg, key)
        if key == "params":
            out[key] = dict(zip(model.params, map(float, value)))
        elif key == "reference":
            out[key] = dict(zip(model.reference_defaults, map(float, value)))
        else:
            out[key] = [float(v) for v in value] if CONFIGURE.field(key).is_array else value
    out["plant_params"] = {n: float(v) for n, v in {**model.params, **(settings.plant_params or {})}.items()}
    if settings.start_offset:
        out["start_offset"] = {n: float(v) for n, v in settings.start_offset.items()}
    if mouse:
        out["reference_mouse"] = True
    elif settings.points is not None:
        out["reference_points"] = np.asarray(settings.points, dtype=float).tolist()
    if faults is not None and faults.active:
        out["faults"] = {k: getattr(faults, k) for k in FAULT_KEYS}
    return out


# --- the command line -------------------------------------------------------------------------
class _Default:
    """An argparse default in a wrapper, so a value the user typed (even the default's) can be
    told from one nobody gave: only flags given explicitly override a run file."""

    def __init__(self, value: Any):
        self.value = value

    def __repr__(self) -> str:
        return repr(self.value)


def track_explicit(parser: argparse.ArgumentParser) -> None:
    """Wrap the defaults of ``parser``'s options (see :func:`explicit_flags`)."""
    for action in parser._actions:
        # append actions copy and extend their default list: an empty one already says "not given"
        if action.dest != "help" and not isinstance(action, argparse._AppendAction):
            action.default = _Default(action.default)


def explicit_flags(args: argparse.Namespace) -> set[str]:
    """Unwrap the defaults :func:`track_explicit` wrapped (``args`` is usable as before) and
    return the destinations the command line gave."""
    given = set()
    for dest, value in vars(args).items():
        if isinstance(value, _Default):
            setattr(args, dest, value.value)
        elif not (isinstance(value, list) and not value) and dest not in ("func", "command"):
            given.add(dest)
    return given


# flag destination -> run file key
_FLAG_KEYS = {"model": "model", "discretization": "discretization", "controller": "controller", "rate": "rate_hz",
              "horizon": "horizon", "duration": "duration_s", "scenario": "scenario", "target": "target",
              "seed": "seed", "realtime": "realtime", "cold_start": "cold_start", "input_bounds": "input_bounds",
              "terminal_lqr": "terminal_lqr",
              "max_iterations": "max_iterations", "budget_us": "budget_us", "tolerance": "tolerance",
              "substeps": "substeps"}
_FAULT_FLAGS = {"corrupt_prob": "corrupt_prob", "drop_prob": "drop_prob", "setup_corrupt_prob": "setup_corrupt_prob",
                "setup_drop_prob": "setup_drop_prob", "fault_seed": "seed"}


def config_from_flags(args: argparse.Namespace, given: set[str]) -> dict:
    """The run file keys the command line set explicitly."""
    out = {key: getattr(args, dest) for dest, key in _FLAG_KEYS.items() if dest in given}
    if "param" in given:
        out["params"] = dict(args.param)
    if "plant_param" in given:
        out["plant_params"] = dict(args.plant_param)
    faults = {key: getattr(args, dest) for dest, key in _FAULT_FLAGS.items() if dest in given}
    if faults:
        out["faults"] = faults
    if "reference" in given:
        out.update({"reference_mouse": True} if args.reference == "mouse" else {"reference_file": args.reference})
    return out


def run_from_cli(args: argparse.Namespace, given: set[str]) -> int:
    """``python -m virhc run --config FILE [flags]``: the file's run, flags given over it, on
    the generic path (every model, the crane included)."""
    from .model_run import format_model_summary, run_model

    config = merge(load(args.config), config_from_flags(args, given))
    if config.get("loop") == "crane":  # a summary.json of the crane's own loop (virhc run without --config)
        from .experiment import run_crane_config
        from .report import format_summary

        res, paths = run_crane_config(config, Path(args.out), progress=not args.no_progress)
        print(format_summary(res["summary"], paths))
        return 0
    request = request_from_config(config, where=str(args.config))
    res = run_model(request.spec, request.target, Path(args.out), request.settings, request.scenario,
                    progress=not args.no_progress, faults=request.faults, mouse=request.mouse)
    print(format_model_summary(res["summary"], res["paths"]))
    return 0


__all__ = ["CONFIGURE_KEYS", "ConfigError", "KEYS", "RunRequest", "config_from_flags", "describe_run",
           "explicit_flags", "load", "merge", "request_from_config", "run_from_cli", "track_explicit"]

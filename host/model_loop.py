"""A model-generic closed loop: :class:`host.model_plant.ModelPlant` <-> link <-> ``<model>_fw``.

The crane's loop (:mod:`host.runner`) streams references, survives lost ticks and writes
reports; this one is the small core any model shares, in lockstep:

    HELLO -> INFO (model name and hash checked against the model description)
    CONFIGURE (the model's defaults: the codec's ``Configure()``) -> ACK, START -> STARTED
    per tick k: plant.measure() -> MEASUREMENT(k, k / rate, valid, q)
                -> COMMAND (+ TELEMETRY in RUN) -> plant.advance(COMMAND velocity, 1 / rate)
    STOP -> ACK, GET_FAULTS -> FAULTS

The link must carry the model's codec (:func:`model_codec`); :func:`start_model_firmware`
starts a host build of ``<model>_fw`` on a pty and returns such a link, checked.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from codegen.api import DiscreteModel
from codegen.model import MechanicalModel
from codegen.protocol import model_defaults, model_dims

from . import protocol as proto
from .link import Link, LinkError
from .model_plant import ModelPlant, ModelPlantConfig, true_params
from .settings import CONTROLLERS  # "ik", "lqr", "rhc", "full-ff", "full-fb"
from .targets import Target, start_on_pty


class ModelMismatch(LinkError):
    """The firmware runs another model (name or hash) than the host's description."""


def model_codec(model: MechanicalModel) -> proto.Codec:
    """The protocol codec of ``model``: its array sizes, its CONFIGURE defaults."""
    return proto.build_codec(proto.SCHEMA, model_dims(model), model_defaults(model))


def nominal_plant(model: MechanicalModel) -> ModelPlantConfig:
    """Ideal servos, no noise, no latency, no dropouts, the model's own parameters."""
    return ModelPlantConfig(servo_tau=0.0, accel_max=math.inf, speed_max=math.inf,
                            noise_std=(0.0,) * model.nq, latency_s=0.0, dropout_prob=0.0,
                            description="nominal")


def check_info(info: Any, model: MechanicalModel) -> None:
    """Raise :class:`ModelMismatch` unless INFO names ``model`` with its fingerprint, and
    LinkError unless it speaks this protocol version with the model's sizes."""
    expected = int(model.fingerprint(), 16)
    if info.model_name != model.name or info.model_hash != expected:
        raise ModelMismatch(f"the firmware runs model {info.model_name!r} hash {info.model_hash:016x}, but the "
                            f"host's model description is {model.name!r} hash {expected:016x}: build "
                            f"{model.name}_fw from this description (cmake -DVIRHC_MODEL={model.name})")
    if info.param_names != ",".join(model.params):
        raise ModelMismatch(f"the firmware's parameters are {info.param_names!r}, the model description's "
                            f"{','.join(model.params)!r}")
    dims = model_dims(model)
    got = {k: getattr(info, k) for k in ("nq", "nx", "nu", "ny", "nr")}
    want = {k: dims[k] for k in got}
    if info.protocol_version != proto.VERSION or got != want:
        raise LinkError(f"the firmware speaks protocol v{info.protocol_version} with sizes {got}; the host "
                        f"speaks v{proto.VERSION} with {want} for {model.name!r}")


def hello(link: Link, model: MechanicalModel, timeout: float = 2.0) -> Any:
    """HELLO -> INFO, checked with :func:`check_info`."""
    info = link.request(link.codec.classes["Hello"](), [link.codec.classes["Info"]], timeout=timeout)
    check_info(info, model)
    return info


def model_firmware_path(model: MechanicalModel, build_dir: str | Path) -> Path:
    return Path(build_dir) / "bin" / f"{model.name}_fw"


def start_model_firmware(model: MechanicalModel, exe: str | Path, timeout: float = 10.0) -> Target:
    """Start a host build ``exe`` of the model's firmware on a pty; HELLO checked.

    The process is ended by its PID in ``Target.close``.
    """
    exe = Path(exe)
    if not exe.is_file():
        raise FileNotFoundError(f"firmware {exe} not found: cmake -DVIRHC_MODEL={model.name}, "
                                f"then build the target {model.name}_fw")
    return start_on_pty(exe, lambda link, t: hello(link, model, t), codec=model_codec(model), timeout=timeout)


# --- the loop ---------------------------------------------------------------------------
@dataclass
class ModelLoopSettings:
    """One run. ``configure`` overrides CONFIGURE fields by name (e.g. ``{"q_diag": ...}``);
    everything else is the model's default. ``plant=None`` is :func:`nominal_plant`."""

    controller: str = "rhc"
    rate_hz: float = 10.0
    horizon: int = 15
    duration_s: float = 8.0
    plant: ModelPlantConfig | None = None
    plant_params: Mapping[str, float] | None = None  # the true plant's parameters (else the model's)
    seed: int = 0
    configure: Mapping[str, Any] = field(default_factory=dict)
    reply_timeout_s: float = 2.0
    # The plant starts at rest at the reference's start, moved by these offsets (configuration
    # name -> offset; the result must satisfy the constraints), e.g. a pole tilted from upright.
    start_offset: Mapping[str, float] = field(default_factory=dict)
    # Streamed reference: rows (t, y...) of the tracked output instead of the built-in reference,
    # sent as REFERENCE_POINTs a little ahead of the window that needs them.
    points: np.ndarray | None = None

    @property
    def steps(self) -> int:
        return int(round(self.duration_s * self.rate_hz))

    def configure_message(self, codec: proto.Codec) -> Any:
        if self.controller not in CONTROLLERS:
            raise ValueError(f"unknown controller {self.controller!r}; choose one of {', '.join(CONTROLLERS)}")
        # duration_s bounds watchdog_s and sizes a full-horizon plan: the run's own length.
        fields = dict(controller=CONTROLLERS[self.controller], rate_hz=float(self.rate_hz),
                      horizon=int(self.horizon), duration_s=float(self.duration_s))
        msg = codec.classes["Configure"](**{**fields, **self.configure})
        if self.points is not None:
            msg.flags |= proto.CFG_STREAMED_REFERENCE
        return msg

    def lookahead_s(self) -> float:
        """How far ahead of now streamed points are sent: the RHC window and a second more."""
        return (self.horizon + 2) / self.rate_hz + 1.0


@dataclass
class ModelLoopResult:
    """A run. ``t``, ``q_true``, ``y_true`` and ``y_ref`` have ``steps + 1`` rows (tick k at
    ``t = k / rate``, then the end); the per-tick arrays have ``steps`` rows. Telemetry
    arrays hold what TELEMETRY reported for that tick."""

    info: Any
    configure: Any
    started: Any
    faults: Any
    t: np.ndarray
    q_true: np.ndarray
    y_true: np.ndarray
    y_ref: np.ndarray
    measured: np.ndarray
    velocity: np.ndarray  # COMMAND velocity (steps, nu)
    target: np.ndarray  # COMMAND target (steps, nu)
    mode: np.ndarray
    flags: np.ndarray  # COMMAND flags
    solver_status: np.ndarray
    measurement_status: np.ndarray
    iterations: np.ndarray
    cost: np.ndarray
    compute_us: np.ndarray
    tick_us: np.ndarray
    deadline_missed: np.ndarray

    @property
    def error(self) -> np.ndarray:
        """Tracking error norm per row of ``t``."""
        return np.linalg.norm(self.y_true - self.y_ref, axis=1)

    def rms_error(self, t_from: float = 0.0) -> float:
        e = self.error[self.t >= t_from]
        return float(np.sqrt(np.mean(e**2)))

    def status_counts(self) -> dict[str, int]:
        return {s.name.lower(): int(np.sum(self.solver_status == int(s))) for s in proto.SolverStatus}


def run_model_loop(model: MechanicalModel, link: Link, settings: ModelLoopSettings,
                   info: Any | None = None) -> ModelLoopResult:
    """Close the loop for ``settings.duration_s`` on an open link (carrying the model's codec).

    ``info``: an INFO already received (else HELLO is sent); checked against ``model``
    either way. Raises LinkError on an ERROR reply, silence, or a firmware that leaves RUN.
    """
    codec = link.codec
    if codec.dims != model_dims(model):
        raise ValueError(f"the link's codec has sizes {codec.dims}, model {model.name!r} needs {model_dims(model)}")
    c = codec.classes
    info = hello(link, model) if info is None else info
    check_info(info, model)
    cfg = settings.configure_message(codec)

    # The controller's view (CONFIGURE params and reference) gives the reference. The plant
    # starts at rest where that reference starts, as the plant's own (true) parameters place it
    # (they may differ from the controller's); built before START, so a bad start changes nothing.
    dt, steps = 1.0 / settings.rate_hz, settings.steps
    dm = DiscreteModel(model, dt, **dict(zip(model.params, cfg.params)))
    t = np.arange(steps + 1) / settings.rate_hz  # MEASUREMENT time = tick / rate
    points = settings.points
    if points is None:
        y_ref = np.asarray(dm.builtin_reference(t, cfg.reference)).reshape(steps + 1, -1)
    else:  # the firmware's rule: linear between points, held at both ends
        points = np.asarray(points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 1 + model.ny:
            raise ValueError(f"streamed points need columns t, {', '.join(model.outputs)}; got shape {points.shape}")
        y_ref = np.stack([np.interp(t, points[:, 0], points[:, 1 + i]) for i in range(model.ny)], axis=-1)
    plant_config = settings.plant or nominal_plant(model)
    true = true_params(model, plant_config, settings.plant_params)
    q0 = DiscreteModel(model, dt, **true).reference_configuration(y_ref[0])
    for name, offset in settings.start_offset.items():
        q0[model.configs.index(name)] += offset
    plant = ModelPlant(model, plant_config, q0, seed=settings.seed, params=settings.plant_params)

    link.request(cfg, [c["Ack"]], timeout=settings.reply_timeout_s)
    sent = 0

    def stream(until: float) -> int:  # points are not ACKed: a refusal arrives as an ERROR later
        n = sent
        while points is not None and n < len(points) and points[n, 0] <= until:
            link.send(c["ReferencePoint"](time=float(points[n, 0]), y=tuple(map(float, points[n, 1:]))))
            n += 1
        return n
    sent = stream(settings.lookahead_s())
    started = link.request(c["Start"](), [c["Started"]], timeout=10.0)

    nq, nu = model.nq, model.nu
    q_true, y_true = np.full((steps + 1, nq), np.nan), np.full((steps + 1, model.ny), np.nan)
    measured = np.full((steps, nq), np.nan)
    velocity, target = np.full((steps, nu), np.nan), np.full((steps, nu), np.nan)
    ints = {name: np.zeros(steps, dtype=np.int64) for name in
            ("mode", "flags", "solver_status", "measurement_status", "iterations", "compute_us", "tick_us",
             "deadline_missed")}
    ints["measurement_status"][:] = -1  # no TELEMETRY
    cost = np.full(steps, np.nan)
    try:
        for k in range(steps + 1):
            q_true[k], y_true[k] = plant.configs(), plant.output()
            if k == steps:
                break
            sent = stream(t[k] + settings.lookahead_s())
            valid, q = plant.measure()
            measured[k] = q
            seq = link.send(c["Measurement"](tick=k, time=float(t[k]), flags=proto.MEAS_VALID if valid else 0,
                                             q=tuple(q)))
            cmd = link.wait([c["Command"]], seq, settings.reply_timeout_s)
            if cmd is None or isinstance(cmd, c["Error"]):
                raise LinkError(f"tick {k}: no COMMAND for the MEASUREMENT ({cmd!r})"
                                + (f"; {link.peer_state()}" if link.peer_state() else ""))
            ints["mode"][k], ints["flags"][k] = cmd.mode, cmd.flags
            velocity[k], target[k] = cmd.velocity, cmd.target
            if cmd.mode != proto.Mode.RUN:
                raise LinkError(f"tick {k}: the firmware left RUN (mode {proto.Mode(cmd.mode).name}, "
                                f"flags 0x{cmd.flags:02x})")
            tel = link.wait([c["Telemetry"]], seq, settings.reply_timeout_s)
            if isinstance(tel, c["Telemetry"]):
                for name in ("solver_status", "measurement_status", "iterations", "compute_us", "tick_us",
                             "deadline_missed"):
                    ints[name][k] = getattr(tel, name)
                cost[k] = tel.cost
            # Kinematic inputs follow their velocity; force inputs are held at their target.
            plant.advance(np.asarray(cmd.velocity[:model.nk], dtype=float), dt,
                          np.asarray(cmd.target[model.nk:], dtype=float))
    finally:
        try:
            link.request(c["Stop"](), [c["Ack"]], timeout=settings.reply_timeout_s)
        except LinkError:
            pass  # the loop's own error says more
    faults = link.request(c["GetFaults"](), [c["Faults"]], timeout=settings.reply_timeout_s)
    return ModelLoopResult(info=info, configure=cfg, started=started, faults=faults, t=t, q_true=q_true,
                           y_true=y_true, y_ref=y_ref, measured=measured, velocity=velocity, target=target,
                           cost=cost, **ints)


def summary(result: ModelLoopResult, t_from: float = 0.0) -> dict:
    """A few numbers of a run (JSON-able)."""
    ok = result.measurement_status >= 0
    return {"rms_error": result.rms_error(t_from), "max_error": float(result.error[result.t >= t_from].max()),
            "solver_status": result.status_counts(),
            "iterations_median": float(np.median(result.iterations[ok])) if ok.any() else None,
            "iterations_max": int(result.iterations[ok].max()) if ok.any() else None,
            "compute_us_median": float(np.median(result.compute_us[ok])) if ok.any() else None,
            "compute_us_max": int(result.compute_us[ok].max()) if ok.any() else None,
            "faults": dataclasses.asdict(result.faults)}

"""A model-generic closed loop: :class:`virhc.host.model_plant.ModelPlant` <-> link <-> ``<model>_fw``.

    HELLO -> INFO (model name, hash, sizes and limits checked against the model description)
    CONFIGURE (the model's defaults: the codec's ``Configure()``) -> ACK, START -> STARTED
    per tick k: plant.measure() -> MEASUREMENT(k, k / rate, valid, q)
                -> COMMAND (+ TELEMETRY in RUN) -> plant.advance(COMMAND velocity, 1 / rate)
    STOP -> ACK, GET_FAULTS -> FAULTS

Lockstep by default (the plant waits for each command); ``realtime`` paces ticks by the wall
clock. A tick whose COMMAND does not come in time is lost and the previous command stays in
force (:mod:`virhc.host.loop_book`, shared with the crane's own loop :mod:`virhc.host.runner`). The
reference is the model's built-in one, points of the tracked output streamed from a file a
little ahead of the window that needs them, or live points (the mouse).

The link must carry the model's codec (:func:`model_codec`); :func:`start_model_firmware`
starts a host build of ``<model>_fw`` on a pty and returns such a link, checked.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from virhc.codegen.api import DiscreteModel
from virhc.codegen.model import MechanicalModel
from virhc.codegen.protocol import model_defaults, model_dims

from . import protocol as proto
from .consistency import nis_summary
from .link import FaultInjection, Link, LinkError
from .loop_book import LoopBook, ReplyTimes, lockstep_exchange, lossy, realtime_exchange
from .model_plant import ModelPlant, ModelPlantConfig, true_params
from .prediction import configure_flags_of, known_actuation_of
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


def check_info(info: Any, model: MechanicalModel, discretization: str = "vi") -> None:
    """Raise :class:`ModelMismatch` unless INFO names ``model`` stepped by ``discretization``
    with its fingerprint and limits, and LinkError unless it speaks this protocol version with
    the model's sizes."""
    if info.protocol_version != proto.VERSION:
        raise LinkError(f"the firmware speaks protocol v{info.protocol_version}, the host v{proto.VERSION}: "
                        f"rebuild {model.name}_fw from this checkout")
    if info.discretization != discretization:
        raise ModelMismatch(f"the firmware steps its model with {info.discretization!r}, the host expects "
                            f"{discretization!r}")
    expected = int(model.fingerprint(discretization), 16)
    if info.model_name != model.name or info.model_hash != expected:
        raise ModelMismatch(f"the firmware runs model {info.model_name!r} hash {info.model_hash:016x}, but the "
                            f"host's model description is {model.name!r} hash {expected:016x}: build "
                            f"{model.name}_fw from this description (cmake -DVIRHC_MODEL={model.name})")
    if info.param_names != ",".join(model.params):
        raise ModelMismatch(f"the firmware's parameters are {info.param_names!r}, the model description's "
                            f"{','.join(model.params)!r}")
    dims = model_dims(model)
    got = {k: getattr(info, k) for k in ("nq", "nx", "nu", "ny", "nr", "nyc")}
    want = {k: dims[k] for k in got}
    if got != want:
        raise LinkError(f"the firmware's model sizes are {got}; the host's for {model.name!r} are {want}")
    limits = [model.limit(n) for n in model.inputs]
    for field, attr in (("input_min", "min"), ("input_max", "max"), ("input_speed_max", "speed")):
        expected_values = tuple(float(getattr(lim, attr)) for lim in limits)
        if tuple(getattr(info, field)) != expected_values:
            raise ModelMismatch(f"the firmware's {field} is {tuple(getattr(info, field))}, the model "
                                f"description's {expected_values} (inputs {', '.join(model.inputs)})")


def hello(link: Link, model: MechanicalModel, timeout: float = 2.0, discretization: str = "vi") -> Any:
    """HELLO -> INFO, checked with :func:`check_info`."""
    info = link.request(link.codec.classes["Hello"](), [link.codec.classes["Info"]], timeout=timeout)
    check_info(info, model, discretization)
    return info


def model_firmware_path(model: MechanicalModel, build_dir: str | Path) -> Path:
    return Path(build_dir) / "bin" / f"{model.name}_fw"


def start_model_firmware(model: MechanicalModel, exe: str | Path, timeout: float = 10.0,
                         faults: FaultInjection | None = None, discretization: str = "vi") -> Target:
    """Start a host build ``exe`` of the model's firmware on a pty; HELLO checked (the
    firmware's model stepped by ``discretization``). ``faults`` damages or drops frames on the
    way to the firmware.

    The process is ended by its PID in ``Target.close``.
    """
    exe = Path(exe)
    if not exe.is_file():
        raise FileNotFoundError(f"firmware {exe} not found: cmake -DVIRHC_MODEL={model.name}, "
                                f"then build the target {model.name}_fw")
    return start_on_pty(exe, lambda link, t: hello(link, model, t, discretization), faults, codec=model_codec(model),
                        timeout=timeout)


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
    realtime: bool = False  # pace ticks by the wall clock (a late COMMAND is a deadline miss)
    discretization: str = "vi"  # the discrete map the firmware's model must step with

    @property
    def steps(self) -> int:
        return int(round(self.duration_s * self.rate_hz))

    def configure_message(self, codec: proto.Codec, model: MechanicalModel) -> Any:
        if self.controller not in CONTROLLERS:
            raise ValueError(f"unknown controller {self.controller!r}; choose one of {', '.join(CONTROLLERS)}")
        # duration_s bounds watchdog_s and sizes a full-horizon plan: the run's own length.
        fields = dict(controller=CONTROLLERS[self.controller], rate_hz=float(self.rate_hz),
                      horizon=int(self.horizon), duration_s=float(self.duration_s))
        # What the plant's servos and sensor are known to do (virhc/host/prediction.py), unless set.
        plant = self.plant if self.plant is not None else nominal_plant(model)
        known = known_actuation_of(plant, model.nk, codec.classes["Configure"]().limits, self.rate_hz)
        msg = codec.classes["Configure"](**{**fields, **known, **self.configure})
        if "flags" not in self.configure:
            msg.flags |= configure_flags_of(plant)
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
    velocity: np.ndarray  # COMMAND velocity in force (steps, nu)
    target: np.ndarray  # COMMAND target in force (steps, nu)
    mode: np.ndarray
    flags: np.ndarray  # COMMAND flags
    solver_status: np.ndarray
    measurement_status: np.ndarray
    iterations: np.ndarray
    cost: np.ndarray
    nis: np.ndarray  # TELEMETRY nis (NaN: none fused, or no TELEMETRY)
    compute_us: np.ndarray
    tick_us: np.ndarray
    budget_us: np.ndarray  # TELEMETRY budget_us: the optimizer's time per tick (0: no TELEMETRY)
    deadline_missed: np.ndarray
    answered: np.ndarray  # a COMMAND came in time for this tick (else the previous one stayed in force)
    x_true: np.ndarray  # the plant's state in the controller's layout [q, p_d, v_k] (steps + 1, nx)
    estimate: np.ndarray  # TELEMETRY's estimate (steps, nx; NaN where none came)
    lost_ticks: int = 0  # ticks that never got a COMMAND
    late_commands: int = 0  # COMMANDs that came after their tick was over
    stray_errors: int = 0

    @property
    def error(self) -> np.ndarray:
        """Tracking error norm per row of ``t``."""
        return np.linalg.norm(self.y_true - self.y_ref, axis=1)

    def rms_error(self, t_from: float = 0.0) -> float:
        e = self.error[self.t >= t_from]
        return float(np.sqrt(np.mean(e**2)))

    def status_counts(self) -> dict[str, int]:
        """Solver statuses of the ticks that reported TELEMETRY."""
        reported = self.solver_status[self.measurement_status >= 0]
        return {s.name.lower(): int(np.sum(reported == int(s))) for s in proto.SolverStatus}


class _ReferenceStream:
    """The reference points sent to the firmware: a file's (``points``), a little ahead of the
    window that needs them, and live ones (the mouse) as they come; and the reference the
    firmware follows at each tick, by its rule (linear between points, held at both ends)."""

    def __init__(self, link, model: MechanicalModel, points: np.ndarray | None, lookahead_s: float):
        self.link, self.ny, self.lookahead = link, model.ny, lookahead_s
        self.points = points
        self.sent = 0
        self.live: list[np.ndarray] = []  # the latest live point only matters: (t, y...)

    def pump(self, t_now: float) -> None:
        """Send the file's points up to ``t_now`` + the lookahead (points are not ACKed: a
        refused one comes back as an ERROR later)."""
        point = self.link.codec.classes["ReferencePoint"]
        while self.points is not None and self.sent < len(self.points) \
                and self.points[self.sent, 0] <= t_now + self.lookahead:
            row = self.points[self.sent]
            self.link.send(point(time=float(row[0]), y=tuple(map(float, row[1:]))))
            self.sent += 1

    def push_live(self, t: float, *y: float) -> None:
        """A live point of the tracked output at run time ``t`` (the mouse calls this)."""
        if len(y) != self.ny:
            raise ValueError(f"a live reference point needs {self.ny} outputs, got {len(y)}")
        self.link.send(self.link.codec.classes["ReferencePoint"](time=float(t), y=tuple(map(float, y))))
        self.live = [np.array([t, *y], dtype=float)]


def _progress_bar(settings: ModelLoopSettings, model: MechanicalModel):
    from tqdm import tqdm

    return tqdm(total=settings.steps, unit="tick", leave=False,
                desc=f"{model.name} {settings.controller} {settings.rate_hz:g} Hz")


def run_model_loop(model: MechanicalModel, link: Link, settings: ModelLoopSettings,
                   info: Any | None = None, target_name: str = "host", progress: bool = False,
                   live_reference: Callable[[Any, float], None] | None = None,
                   on_tick: Callable[[int], None] | None = None) -> ModelLoopResult:
    """Close the loop for ``settings.duration_s`` on an open link (carrying the model's codec).

    ``info``: an INFO already received (else HELLO is sent); checked against ``model`` either
    way. A MEASUREMENT without a COMMAND in time is a lost tick: the plant keeps the previous
    command (the link's fault injection makes such ticks on purpose). ``live_reference(stream,
    t)`` is called every tick before the measurement and may ``stream.push_live(t, *y)`` (the
    mouse); ``on_tick(k)`` after every tick (the soak samples memory there). Raises LinkError
    on an ERROR reply, on silence longer than the firmware's watchdog, or on a firmware that
    leaves RUN.
    """
    codec = link.codec
    if codec.dims != model_dims(model):
        raise ValueError(f"the link's codec has sizes {codec.dims}, model {model.name!r} needs {model_dims(model)}")
    c = codec.classes
    info = hello(link, model, discretization=settings.discretization) if info is None else info
    check_info(info, model, settings.discretization)
    cfg = settings.configure_message(codec, model)
    if cfg.substeps > info.max_substeps:
        raise ValueError(f"substeps {cfg.substeps} is over this firmware's max_substeps {info.max_substeps} "
                         f"(its build's VIRHC_MAX_SUBSTEPS): give at most {info.max_substeps}, or a lower rate")
    if live_reference is not None:
        cfg.flags |= proto.CFG_STREAMED_REFERENCE

    # The controller's view (CONFIGURE params and reference) gives the reference. The plant
    # starts at rest where that reference starts, as the plant's own (true) parameters place it
    # (they may differ from the controller's); built before START, so a bad start changes nothing.
    dt, steps = 1.0 / settings.rate_hz, settings.steps
    dm = DiscreteModel(model, dt, **dict(zip(model.params, cfg.params)))
    t = np.arange(steps + 1) / settings.rate_hz  # MEASUREMENT time = tick / rate
    points = settings.points
    if points is not None:
        points = np.asarray(points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 1 + model.ny:
            raise ValueError(f"streamed points need columns t, {', '.join(model.outputs)}; got shape {points.shape}")
        y_ref = np.stack([np.interp(t, points[:, 0], points[:, 1 + i]) for i in range(model.ny)], axis=-1)
    elif live_reference is not None:  # filled in as the points come; until then the firmware
        # stands still where the built-in reference starts
        y_ref = np.tile(np.asarray(dm.builtin_reference(np.zeros(1), cfg.reference)).reshape(1, -1), (steps + 1, 1))
    else:
        y_ref = np.asarray(dm.builtin_reference(t, cfg.reference)).reshape(steps + 1, -1)
    plant_config = settings.plant or nominal_plant(model)
    true = true_params(model, plant_config, settings.plant_params)
    q0 = DiscreteModel(model, dt, **true).reference_configuration(y_ref[0])
    for name, offset in settings.start_offset.items():
        q0[model.configs.index(name)] += offset
    plant = ModelPlant(model, plant_config, q0, seed=settings.seed, params=settings.plant_params)

    link.request(cfg, [c["Ack"]], timeout=settings.reply_timeout_s)
    stream = _ReferenceStream(link, model, points, settings.lookahead_s())
    stream.pump(0.0)
    started = link.request(c["Start"](), [c["Started"]], timeout=10.0 if target_name in ("host", "inproc") else 600.0)
    times = ReplyTimes.for_target(target_name, dt, float(cfg.watchdog_s), lossy(link))
    book = LoopBook(link, times)

    nq, nu = model.nq, model.nu
    q_true, y_true = np.full((steps + 1, nq), np.nan), np.full((steps + 1, model.ny), np.nan)
    x_true, estimate = np.full((steps + 1, model.nx), np.nan), np.full((steps, model.nx), np.nan)
    measured = np.full((steps, nq), np.nan)
    velocity, target = np.full((steps, nu), np.nan), np.full((steps, nu), np.nan)
    answered = np.zeros(steps, dtype=bool)
    ints = {name: np.zeros(steps, dtype=np.int64) for name in
            ("mode", "flags", "solver_status", "measurement_status", "iterations", "compute_us", "tick_us",
             "budget_us", "deadline_missed")}
    ints["measurement_status"][:] = -1  # no TELEMETRY
    cost, nis = np.full(steps, np.nan), np.full(steps, np.nan)
    # What is in force before the first COMMAND: rest where the reference starts (no push).
    in_force_v, in_force_target = np.zeros(nu), np.concatenate([q0[[model.configs.index(n) for n in model.kinematic]],
                                                                np.zeros(model.nf)])
    bar = _progress_bar(settings, model) if progress else None
    wall0 = time.monotonic()
    book.answered()
    try:
        for k in range(steps + 1):
            q_true[k], y_true[k], x_true[k] = plant.configs(), plant.output(), plant.discrete_state()
            if live_reference is not None and k < steps:
                live_reference(stream, t[k])
            if stream.live:
                y_ref[k] = stream.live[-1][1:]
            if k == steps:
                break
            stream.pump(t[k])
            valid, q = plant.measure()
            measured[k] = q
            msg = c["Measurement"](tick=k, time=float(t[k]), flags=proto.MEAS_VALID if valid else 0, q=tuple(q))
            if settings.realtime:
                seq, cmd, tel = realtime_exchange(link, msg, wall0 + (k + 1) * dt, wall0 + k * dt)
            else:
                seq, cmd, tel = lockstep_exchange(link, msg, times)
            book.sort_out(seq)  # first: a late COMMAND of an earlier tick is a sign of life too
            if cmd is None:
                book.missed(k)
            elif cmd.mode != proto.Mode.RUN:
                raise book.stopped(cmd)
            else:
                book.answered()
                answered[k] = True
                ints["mode"][k], ints["flags"][k] = cmd.mode, cmd.flags
                in_force_v = np.asarray(cmd.velocity, dtype=float)
                in_force_target = np.asarray(cmd.target, dtype=float)
            velocity[k], target[k] = in_force_v, in_force_target
            if tel is not None:
                for name in ("solver_status", "measurement_status", "iterations", "compute_us", "tick_us",
                             "budget_us", "deadline_missed"):
                    ints[name][k] = getattr(tel, name)
                cost[k], nis[k] = tel.cost, tel.nis
                estimate[k] = tel.estimate
            # Kinematic inputs follow their velocity; force inputs are held at their target. A
            # lost tick leaves the previous command in force.
            plant.advance(in_force_v[:model.nk], dt, in_force_target[model.nk:])
            if bar is not None:
                bar.update(1)
            if on_tick is not None:
                on_tick(k)
    finally:
        if bar is not None:
            bar.close()
        try:
            link.request(c["Stop"](), [c["Ack"]], timeout=settings.reply_timeout_s)
        except LinkError:
            pass  # the loop's own error says more
    book.sort_out(None)  # every reply sent before the ACK is in now
    faults = link.request(c["GetFaults"](), [c["Faults"]], timeout=settings.reply_timeout_s)
    return ModelLoopResult(info=info, configure=cfg, started=started, faults=faults, t=t, q_true=q_true,
                           y_true=y_true, y_ref=y_ref, measured=measured, velocity=velocity, target=target,
                           cost=cost, nis=nis, answered=answered, x_true=x_true, estimate=estimate, lost_ticks=book.lost,
                           late_commands=book.late,
                           stray_errors=book.stray_errors, **ints)


def summary(result: ModelLoopResult, t_from: float = 0.0, measurement_noise: bool = True) -> dict:
    """A few numbers of a run (JSON-able); ``measurement_noise``: the plant's measurements are
    noisy (else the estimator's NIS is not judged)."""
    ok = result.measurement_status >= 0
    return {"lost_ticks": result.lost_ticks, "late_commands": result.late_commands,
            "horizon_capacity": result.info.horizon_capacity,
            "deadline_misses_firmware": int(result.deadline_missed[ok].sum()),
            "rms_error": result.rms_error(t_from), "max_error": float(result.error[result.t >= t_from].max()),
            "solver_status": result.status_counts(),
            "iterations_median": float(np.median(result.iterations[ok])) if ok.any() else None,
            "iterations_max": int(result.iterations[ok].max()) if ok.any() else None,
            "compute_us_median": float(np.median(result.compute_us[ok])) if ok.any() else None,
            "compute_us_max": int(result.compute_us[ok].max()) if ok.any() else None,
            "compute_us_mean": float(np.mean(result.compute_us[ok])) if ok.any() else None,
            "compute_us_std": float(np.std(result.compute_us[ok])) if ok.any() else None,
            "tick_us_median": float(np.median(result.tick_us[ok])) if ok.any() else None,
            "tick_us_max": int(result.tick_us[ok].max()) if ok.any() else None,
            "budget_us": int(result.budget_us[ok][0]) if ok.any() else None,
            "nis": nis_summary(result.nis, result.info.nq, measurement_noise),
            "faults": dataclasses.asdict(result.faults)}

"""What a closed-loop run is configured with, and its CONFIGURE message.

The defaults are the protocol schema's (virhc/codegen/protocol/catalog.py, where the cost
weights are explained): protocol.md documents the same values.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from virhc.models import CRANE

from . import protocol as proto

CONTROLLERS = {m.name.lower().replace("_", "-"): int(m) for m in proto.Controller}
CONTROLLER_LABELS = {"ik": "Inverse Kinematics", "lqr": "LQR", "rhc": "RHC", "full-ff": "Full Horizon no Feedback",
                     "full-fb": "Full Horizon w/ Feedback"}

_DEFAULT = proto.Configure()  # every field at the schema's default
Q_DIAG = _DEFAULT.q_diag
R_DIAG = _DEFAULT.r_diag
P_DIAG = _DEFAULT.p_diag
LIMITS = _DEFAULT.limits  # xr_min, xr_max, r_min, r_max, v_xr_max, v_r_max
SUPERELLIPSE = _DEFAULT.reference  # rx, ry, n, tper, r0
MEAS_STD = _DEFAULT.meas_std  # a camera tracker (what the EKF assumes)
PROC_STD = _DEFAULT.proc_std
#: The model's parameters in CONFIGURE params order (INFO param_names).
PARAM_NAMES = tuple(CRANE.params)


def with_flags(flags: int, wanted: dict[int, bool | None]) -> int:
    """``flags`` with each bit of ``wanted`` set (True) or cleared (False); None leaves it."""
    for bit, on in wanted.items():
        if on is not None:
            flags = (flags | bit) if on else (flags & ~bit)
    return flags

@dataclass
class RunSettings:
    controller: str = proto.Controller(_DEFAULT.controller).name.lower().replace("_", "-")
    rate_hz: float = _DEFAULT.rate_hz
    horizon: int = _DEFAULT.horizon
    duration_s: float = _DEFAULT.duration_s
    scenario: str = "nominal"
    seed: int = 0
    cold_start: bool = False
    max_iterations: int = _DEFAULT.max_iterations
    budget_us: int = _DEFAULT.budget_us
    tolerance: float = _DEFAULT.tolerance
    realtime: bool = False
    reference: str | None = None  # None (superellipse), a CSV path, or "mouse"
    q_diag: tuple = Q_DIAG
    r_diag: tuple = R_DIAG
    p_diag: tuple = P_DIAG
    limits: tuple = LIMITS
    superellipse: tuple = SUPERELLIPSE
    meas_std: tuple = MEAS_STD
    proc_std: tuple = PROC_STD
    watchdog_s: float = _DEFAULT.watchdog_s
    params: dict = field(default_factory=dict)  # the controller's model parameters by name (else the model's)
    # The prediction's servo time constant (one for every kinematic input) and measurement
    # latency; None: the plant scenario's (virhc/host/prediction.py), 0: ideal / none.
    servo_tau: float | None = None
    latency_s: float | None = None
    input_bounds: bool | None = None  # RHC plans within the limits; None: as the scenario asks (limited)
    terminal_lqr: bool | None = None  # RHC's terminal cost is the LQR's cost-to-go; None: as the scenario asks
    substeps: int | str = _DEFAULT.substeps  # VI steps per control interval, or "auto" (virhc.host.substeps_auto)
    extra: dict = field(default_factory=dict)

    def validate(self, horizon_capacity: int | None = None) -> None:
        """Raise ValueError naming the bad value (before anything is started)."""
        for name, value in self.params.items():
            if name not in PARAM_NAMES:
                raise ValueError(f"unknown model parameter {name!r}; the model has {', '.join(PARAM_NAMES)}")
            if not math.isfinite(value):
                raise ValueError(f"model parameter {name} must be a finite number, got {value!r}")
        if self.controller not in CONTROLLERS:
            raise ValueError(f"unknown controller {self.controller!r}; choose one of {', '.join(CONTROLLERS)}")
        for label, name, value in (("rate", "rate_hz", self.rate_hz), ("duration", "duration_s", self.duration_s)):
            spec = proto.Configure.SPEC.field(name)  # the range the firmware applies
            if not spec.range.contains(float(value)):
                raise ValueError(f"{label} must be in {spec.range.text()} {spec.unit}, got {value!r}")
        if self.horizon < 1:
            raise ValueError(f"horizon must be >= 1 step, got {self.horizon}")
        if horizon_capacity is not None:
            if self.controller == "rhc" and self.horizon > horizon_capacity:
                raise ValueError(f"horizon {self.horizon} is over the target's capacity of {horizon_capacity} steps")
            if self.controller.startswith("full") and self.steps > horizon_capacity:
                raise ValueError(f"a full-horizon plan of {self.steps} steps ({self.duration_s:g} s at "
                                 f"{self.rate_hz:g} Hz) is over the target's capacity of {horizon_capacity}")
        for label, name, value in (("servo time constant", "servo_tau", self.servo_tau),
                                   ("latency", "latency_s", self.latency_s)):
            spec = proto.Configure.SPEC.field(name)
            if value is not None and not spec.range.contains(float(value)):
                raise ValueError(f"{label} must be in {spec.range.text()} s, got {value!r}")
        if self.latency_s is not None and self.latency_s > 1.0 / self.rate_hz:
            raise ValueError(f"latency {self.latency_s:g} s is over one period at {self.rate_hz:g} Hz "
                             f"(the estimator interpolates within one period)")
        if self.substeps != "auto" and not (isinstance(self.substeps, int) and 1 <= self.substeps <= 255):
            raise ValueError(f"substeps must be a whole number in 1..255 or auto, got {self.substeps!r}")
        if self.budget_us < 0 or self.budget_us > 1e6 / self.rate_hz:
            raise ValueError(f"budget must be in [0, {1e6 / self.rate_hz:.0f}] us at {self.rate_hz:g} Hz, "
                             f"got {self.budget_us}")

    @property
    def model_params(self) -> dict:
        """The controller's model parameters by name: the model's, with ``params`` over them."""
        return {name: float(self.params.get(name, v)) for name, v in CRANE.params.items()}

    @property
    def h0(self) -> float:
        """The rail height the controller (and so its reference) assumes [m]."""
        return self.model_params["h0"]

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def steps(self) -> int:
        return int(round(self.duration_s * self.rate_hz))

    @property
    def streamed(self) -> bool:
        return self.reference is not None

    def _plant(self):
        """The scenario's plant as virhc/host/prediction.py reads it."""
        from .model_plant import config_from_crane
        from .plant import SCENARIOS

        return config_from_crane(SCENARIOS[self.scenario])

    def prediction(self) -> dict:
        """CONFIGURE ``servo_tau``, ``latency_s`` and ``limits``: the scenario's unless set
        (virhc/host/prediction.py)."""
        from .prediction import known_actuation_of

        nu = len(self.r_diag)
        known = known_actuation_of(self._plant(), nu, LIMITS, self.rate_hz)
        if tuple(self.limits) != tuple(LIMITS):
            known["limits"] = tuple(self.limits)
        if self.servo_tau is not None:
            known["servo_tau"] = (float(self.servo_tau),) * nu
        if self.latency_s is not None:
            known["latency_s"] = float(self.latency_s)
        return known

    def prediction_flags(self) -> int:
        """CONFIGURE flags the scenario asks for (input_bounds and terminal_lqr with servos of
        limited acceleration), each unless ``input_bounds`` / ``terminal_lqr`` says otherwise."""
        from .prediction import configure_flags_of

        return with_flags(configure_flags_of(self._plant()), {proto.CFG_INPUT_BOUNDS: self.input_bounds,
                                                              proto.CFG_TERMINAL_LQR: self.terminal_lqr})

    def configure_message(self) -> proto.Configure:
        flags = (proto.CFG_COLD_START if self.cold_start else 0) | (
            proto.CFG_STREAMED_REFERENCE if self.streamed else 0) | self.prediction_flags()
        return proto.Configure(
            controller=CONTROLLERS[self.controller], flags=flags, horizon=self.horizon,
            max_iterations=self.max_iterations, rate_hz=self.rate_hz, budget_us=self.budget_us,
            tolerance=self.tolerance, duration_s=self.duration_s, q_diag=self.q_diag, r_diag=self.r_diag,
            p_diag=self.p_diag, reference=self.superellipse, meas_std=self.meas_std,
            proc_std=self.proc_std, watchdog_s=self.watchdog_s,
            params=tuple(self.model_params.values()), substeps=self.resolved_substeps(), **self.prediction())

    def resolved_substeps(self) -> int:
        """``substeps``, with ``auto`` resolved for this rate, horizon, model and reference."""
        if self.substeps != "auto":
            return int(self.substeps)
        from .substeps_auto import choose_substeps

        return choose_substeps(CRANE, self.rate_hz, self.horizon, self.model_params, self.superellipse)[0]

    def weights(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return np.diag(self.q_diag), np.diag(self.r_diag), np.diag(self.p_diag)


def load_reference_csv(path: str | Path, names: Sequence[str] = ("xm", "ym")) -> np.ndarray:
    """Timestamped points ``t, <names...>`` of the tracked output (header optional; default the
    crane's payload ``t, xm, ym``); times must increase."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"reference file {path} does not exist")
    cols = 1 + len(names)
    what = ", ".join(("t", *names))
    rows = []
    with path.open() as fh:
        for n, line in enumerate(fh, 1):
            text = line.split("#")[0].strip()
            if not text:
                continue
            parts = [p.strip() for p in text.replace(";", ",").split(",")]
            try:
                rows.append([float(p) for p in parts[:cols]])
            except ValueError:
                if n == 1:
                    continue  # a header line
                raise ValueError(f"{path}:{n}: expected '{what}' numbers, got {line.strip()!r}") from None
            if len(parts) < cols or not all(math.isfinite(v) for v in rows[-1]):
                raise ValueError(f"{path}:{n}: expected {cols} finite numbers {what}, got {line.strip()!r}")
    pts = np.array(rows, dtype=float).reshape(-1, cols)
    if len(pts) < 2:
        raise ValueError(f"{path}: needs at least two points")
    if np.any(np.diff(pts[:, 0]) <= 0):
        k = int(np.argmax(np.diff(pts[:, 0]) <= 0)) + 1
        raise ValueError(f"{path}: times must increase (point {k + 1} at t={pts[k, 0]:g})")
    return pts

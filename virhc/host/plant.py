"""The simulated real plant: the crane in continuous time, velocity servos, a camera tracker.

This is deliberately *not* the controller's model at the controller's step. The payload is
integrated in pendulum coordinates (string angle ``th`` from the vertical, ``om = th'``) with
``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10), while the robot position ``xr`` and the
string length ``r`` follow velocity servos (:mod:`virhc.host.servo`) whose motion over a control
period is known in closed form. Payload ``(xm, ym) = (xr + r sin th, h0 - r cos th)``.

Equations (unit vectors ``e_r = (sin th, -cos th)`` from robot to payload, ``e_t = (cos th,
sin th)``; payload velocity ``v = xr' e_x + r' e_r + r om e_t``, acceleration
``a = xr'' e_x + (r'' - r om^2) e_r + (r om' + 2 r' om) e_t``; forces gravity ``-m g e_y``,
damping ``-c v``, tension ``-T e_r``):

* tangential: ``r om' = -g sin th - (c/m) v_t - xr'' cos th - 2 r' om``, ``v_t = xr' cos th + r om``
  (``r''`` is along ``e_r``, so it does not appear);
* radial: ``T = m (g cos th + r om^2 - xr'' sin th - r'') - c v_r``, ``v_r = xr' sin th + r'``.

Slack is not modelled (the string stays taut); instead ``min_tension`` and ``slack_events``
(onsets of ``T < 0`` along the smooth motion) report when a real string would go slack.

Ideal servos (``tau = 0``, no acceleration limit) make ``xr'``, ``r'`` jump at the start of a
period. The choice made here: the jump is resisted by an impulsive string tension only, which
acts along the string, so the payload's inertial velocity keeps its tangential component ``v_t``
(``om`` changes by ``-dxr' cos th / r``) while its radial component becomes ``v_r`` of the new
servo velocities, as the inextensible string demands. If that impulse would have to push
(``v_r`` increases, e.g. the winch suddenly pays out faster) a real string would go slack:
such jumps are counted in ``slack_impulses``, separately from ``slack_events``, and the largest
such radial velocity jump is ``max_slack_dv`` (m/s): gravity takes up a slack of that size in
roughly ``dv / g`` seconds, so tiny values (a robot jump while the string is nearly vertical
gives ``dxr' sin th``) are harmless, large ones mean the ideal-servo run is not physical.

Measurements: ``q = [xm, ym, xr, r]`` at ``time - latency_s`` (the initial configuration before
t = 0) plus Gaussian noise; with probability ``dropout_prob`` a measurement is missing.

Scenarios (:data:`SCENARIOS`): ``nominal`` is the controller's own assumptions (ideal servos,
exact instant measurements, nominal mass and damping). ``realistic``: servos with a 30 ms lag,
1.5 m/s and 20 m/s^2 on both axes (a light, stiff carriage; the paper's 1 m wide path in 10 s
needs ~0.5 m/s); a 30 fps camera tracker with 3 mm noise on the payload, 1 mm on the robot and
winch, one frame (33 ms) of latency and 3 % lost frames; the payload 10 % heavier and twice the
nominal damping (drag and string friction are the least known parameters). ``servo``,
``sensing`` and ``mismatch`` switch on one of those three groups alone. ``limited`` is
``realistic`` with servos that accelerate at 4 m/s^2 instead of 20 (a heavier carriage):
the unconstrained controllers ask for velocity changes such servos cannot make
(docs/constraints.md has the measured effect).
"""
from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from virhc.models import CRANE

from .servo import Piece, VelocityServo

M_NOMINAL = CRANE.params["m"]  # kg, payload mass (the model description's)
C_NOMINAL = CRANE.params["c"]  # N s/m, linear damping on the payload
G = CRANE.params["g"]
RTOL, ATOL = 1e-10, 1e-12
CONSTRAINT_TOL = 1e-9  # m, m/s: how consistent q0 and qdot0 must be


@dataclass(frozen=True)
class PlantConfig:
    servo_tau: float  # s, 0 = ideal
    accel_max: float  # m/s^2 (inf = none); both servos
    speed_max: float  # m/s (inf = none); both servos
    noise_std: tuple[float, float, float, float]  # m, on xm, ym, xr, r
    latency_s: float
    dropout_prob: float
    mass_scale: float  # true mass = M_NOMINAL * mass_scale
    damping_scale: float  # true c = C_NOMINAL * damping_scale
    description: str = ""
    plan_within_limits: bool = False  # the controller plans within the servos' limits (virhc/host/prediction.py)

    def __post_init__(self):
        if len(self.noise_std) != 4 or not all(s >= 0 and math.isfinite(s) for s in self.noise_std):
            raise ValueError(f"noise_std must be 4 finite values >= 0, got {self.noise_std!r}")
        if not (math.isfinite(self.latency_s) and self.latency_s >= 0):
            raise ValueError(f"latency_s must be finite and >= 0, got {self.latency_s!r}")
        if not 0 <= self.dropout_prob < 1:
            raise ValueError(f"dropout_prob must be in [0, 1), got {self.dropout_prob!r}")
        if not (self.mass_scale > 0 and math.isfinite(self.mass_scale)):
            raise ValueError(f"mass_scale must be finite and > 0, got {self.mass_scale!r}")
        if not (self.damping_scale >= 0 and math.isfinite(self.damping_scale)):
            raise ValueError(f"damping_scale must be finite and >= 0, got {self.damping_scale!r}")


_IDEAL = dict(servo_tau=0.0, accel_max=math.inf, speed_max=math.inf)
_PERFECT_SENSING = dict(noise_std=(0.0, 0.0, 0.0, 0.0), latency_s=0.0, dropout_prob=0.0)
# Realistic values: see the module docstring for why.
_REAL_SERVO = dict(servo_tau=0.03, accel_max=20.0, speed_max=1.5)
# Servos of a heavier carriage: what an input-bounded controller has to respect.
_LIMITED_SERVO = dict(_REAL_SERVO, accel_max=4.0)
_REAL_SENSING = dict(noise_std=(0.003, 0.003, 0.001, 0.001), latency_s=1 / 30, dropout_prob=0.03)
_REAL_MISMATCH = dict(mass_scale=1.1, damping_scale=2.0)
_NO_MISMATCH = dict(mass_scale=1.0, damping_scale=1.0)

SCENARIOS: dict[str, PlantConfig] = {
    "nominal": PlantConfig(**_IDEAL, **_PERFECT_SENSING, **_NO_MISMATCH,
                           description="ideal servos, exact instant measurements, nominal parameters"),
    "realistic": PlantConfig(**_REAL_SERVO, **_REAL_SENSING, **_REAL_MISMATCH,
                             description="30 ms servo lag, 1.5 m/s, 20 m/s^2; 3/1 mm noise, 1 frame "
                                         "latency at 30 fps, 3 % dropouts; mass +10 %, damping x2"),
    "limited": PlantConfig(**_LIMITED_SERVO, **_REAL_SENSING, **_REAL_MISMATCH, plan_within_limits=True,
                           description="realistic with servos at 1.5 m/s and 4 m/s^2"),
    # One factor at a time, to tell which imperfection costs what.
    "servo": PlantConfig(**_REAL_SERVO, **_PERFECT_SENSING, **_NO_MISMATCH,
                         description="realistic servos only"),
    "sensing": PlantConfig(**_IDEAL, **_REAL_SENSING, **_NO_MISMATCH,
                           description="realistic measurements only"),
    "mismatch": PlantConfig(**_IDEAL, **_PERFECT_SENSING, **_REAL_MISMATCH,
                            description="realistic parameter mismatch only"),
}


@dataclass(frozen=True)
class _Segment:
    """``[t0, t1]`` on which both servos are on one smooth piece; ``sol`` gives ``(th, om)``."""

    t0: float
    t1: float
    sol: object  # scipy OdeSolution
    xr: Piece
    r: Piece


class CranePlant:
    """The true crane driven by velocity commands; see the module docstring for the physics.

    ``q0 = [xm, ym, xr, r]`` must satisfy the string constraint; ``qdot0`` (default rest) must
    have the radial payload velocity the string allows. Attributes: ``time``, ``slack_events``,
    ``min_tension`` (N), ``slack_impulses``, ``max_slack_dv`` (m/s), all over the run so far.
    """

    def __init__(self, config: PlantConfig, q0, qdot0=None, seed: int = 0, h0: float = CRANE.params["h0"]):
        self.config = config
        self.h0 = float(h0)
        self.m = M_NOMINAL * config.mass_scale
        self.c = C_NOMINAL * config.damping_scale
        q0 = np.asarray(q0, dtype=float).reshape(-1)
        qdot0 = np.zeros(4) if qdot0 is None else np.asarray(qdot0, dtype=float).reshape(-1)
        if q0.size != 4 or qdot0.size != 4:
            raise ValueError(f"q0 and qdot0 must have 4 entries [xm, ym, xr, r], got {q0.size}, {qdot0.size}")
        if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(qdot0))):
            raise ValueError(f"q0 and qdot0 must be finite, got {q0}, {qdot0}")
        xm, ym, xr, r = q0
        if r <= 0:
            raise ValueError(f"string length r = {r} must be > 0")
        dist = math.hypot(xm - xr, ym - self.h0)
        if abs(dist - r) > CONSTRAINT_TOL:
            raise ValueError(f"q0 violates the string constraint: payload-robot distance {dist:.12g} m "
                             f"!= r = {r:.12g} m (mismatch {dist - r:.3g} m)")
        th = math.atan2(xm - xr, self.h0 - ym)
        wx, wy = qdot0[0] - qdot0[2], qdot0[1]  # payload velocity relative to the robot
        radial = wx * math.sin(th) - wy * math.cos(th)
        if abs(radial - qdot0[3]) > CONSTRAINT_TOL:
            raise ValueError(f"qdot0 violates the string constraint: radial payload velocity "
                             f"{radial:.12g} m/s relative to the robot != r' = {qdot0[3]:.12g} m/s")
        om = (wx * math.cos(th) + wy * math.sin(th)) / r
        self._y = np.array([th, om])
        self._servos = tuple(VelocityServo(config.servo_tau, config.accel_max, config.speed_max, x, v)
                             for x, v in ((xr, qdot0[2]), (r, qdot0[3])))
        self._t = 0.0
        self._q_start = np.array([xr + r * math.sin(th), self.h0 - r * math.cos(th), xr, r])
        self._history: deque[_Segment] = deque()
        self._rng = np.random.default_rng(seed)
        self._last_valid = np.zeros(4)
        self.slack_events = 0
        self.slack_impulses = 0
        self.max_slack_dv = 0.0
        self._slack = False
        self.min_tension = math.inf
        self._note_tension(self.tension())

    # -- true state now -------------------------------------------------------------
    @property
    def time(self) -> float:
        return self._t

    def _now(self):
        (th, om), (sx, sr) = self._y, self._servos
        return th, om, sx.x, sx.v, sr.x, sr.v

    def _configs(self, th, xr, r) -> np.ndarray:
        return np.array([xr + r * math.sin(th), self.h0 - r * math.cos(th), xr, r])

    def configs(self) -> np.ndarray:
        """True ``q = [xm, ym, xr, r]`` now."""
        th, _, xr, _, r, _ = self._now()
        return self._configs(th, xr, r)

    def velocities(self) -> np.ndarray:
        """True ``qdot = [xm', ym', xr', r']`` now (servo velocities before the next command)."""
        th, om, _, vx, r, vr = self._now()
        s, c = math.sin(th), math.cos(th)
        return np.array([vx + vr * s + r * c * om, -vr * c + r * s * om, vx, vr])

    def payload(self) -> np.ndarray:
        """True payload position ``(xm, ym)`` now."""
        return self.configs()[:2]

    def angle(self) -> tuple[float, float]:
        """String angle from the vertical and its rate, ``(th, th')``, now."""
        return float(self._y[0]), float(self._y[1])

    def discrete_state(self) -> np.ndarray:
        """True state in the controller's coordinates ``[q, m (xm', ym'), xr', r']``.

        The momentum is the continuous one (true mass times payload velocity), not the VI's
        discrete momentum ``p_k = D2 Ld(q_{k-1}, q_k)``, which differs by O(dt) impulses
        (gravity's ``dt/2`` share, the constraint impulse, trep's left-end damping).
        """
        qd = self.velocities()
        return np.r_[self.configs(), self.m * qd[:2], qd[2:]]

    def tension(self) -> float:
        """String tension (N) now, with the servo accelerations of the current piece (0 at rest)."""
        th, om, _, vx, r, vr = self._now()
        seg = self._history[-1] if self._history else None
        ax = seg.xr.eval(self._t)[2] if seg else 0.0
        ar = seg.r.eval(self._t)[2] if seg else 0.0
        return self._tension(th, om, vx, ax, r, vr, ar)

    def _tension(self, th, om, vx, ax, r, vr, ar):
        s, c = np.sin(th), np.cos(th)
        return self.m * (G * c + r * om**2 - ax * s - ar) - self.c * (vx * s + vr)

    # -- dynamics ---------------------------------------------------------------------
    def _rhs(self, px: Piece, pr: Piece):
        k = self.c / self.m

        def f(t, y):
            th, om = y
            _, vx, ax = px.eval(t)
            r, vr, _ = pr.eval(t)
            s, c = math.sin(th), math.cos(th)
            return [om, (-G * s - k * (vx * c + r * om) - ax * c - 2.0 * vr * om) / r]
        return f

    def advance(self, velocity_cmd, duration: float) -> None:
        """Hold the command ``(v_xr, v_r)`` (m/s) for ``duration`` s (0 does nothing)."""
        cmd = np.asarray(velocity_cmd, dtype=float).reshape(-1)
        if cmd.size != 2:
            raise ValueError(f"velocity command must be (v_xr, v_r), got {cmd.size} values")
        if not np.all(np.isfinite(cmd)):
            raise ValueError(f"velocity command must be finite, got {cmd}")
        duration = float(duration)
        if not (math.isfinite(duration) and duration >= 0):
            raise ValueError(f"duration must be finite and >= 0 s, got {duration!r}")
        if duration == 0:
            return
        t0, t1 = self._t, self._t + duration
        th, om, _, vx_old, _, vr_old = self._now()
        plans = [s.plan(t0, v, duration) for s, v in zip(self._servos, cmd)]
        vx_new, vr_new, r = plans[0][0].v0, plans[1][0].v0, plans[1][0].x0
        if vx_new != vx_old or vr_new != vr_old:  # ideal-servo jump: impulsive tension only
            om -= (vx_new - vx_old) * math.cos(th) / r  # keeps v_t = xr' cos th + r om
            dv_radial = (vx_new - vx_old) * math.sin(th) + (vr_new - vr_old)
            if dv_radial > 1e-12:  # the impulse m (v_r- - v_r+) would have to push
                self.slack_impulses += 1
                self.max_slack_dv = max(self.max_slack_dv, dv_radial)
        y = np.array([th, om])
        breaks = sorted({t0, t1, *(p.t1 for plan in plans for p in plan)})
        for a, b in zip(breaks[:-1], breaks[1:]):
            if b <= a:
                continue
            px = next(p for p in plans[0] if p.t0 <= a < p.t1)
            pr = next(p for p in plans[1] if p.t0 <= a < p.t1)
            sol = solve_ivp(self._rhs(px, pr), (a, b), y, method="DOP853", rtol=RTOL, atol=ATOL,
                            dense_output=True)
            if not sol.success:
                raise RuntimeError(f"plant integration failed on [{a}, {b}]: {sol.message}")
            y = sol.y[:, -1]
            self._history.append(_Segment(a, b, sol.sol, px, pr))
            self._track_tension(sol, px, pr)
        self._y = y
        self._t = t1
        # Keep enough dense output to serve the delayed measurement.
        cutoff = self._t - self.config.latency_s
        while len(self._history) > 1 and self._history[0].t1 < cutoff:
            self._history.popleft()

    def _track_tension(self, sol, px: Piece, pr: Piece) -> None:
        # Solver steps and three points inside each: fine enough to catch a dip.
        ts = sol.t
        ts = np.sort(np.r_[ts, (ts[:-1, None] + np.diff(ts)[:, None] * np.array([0.25, 0.5, 0.75])).ravel()])
        th, om = sol.sol(ts)
        kx = np.array([px.eval(t) for t in ts]).T
        kr = np.array([pr.eval(t) for t in ts]).T
        for tension in self._tension(th, om, kx[1], kx[2], kr[0], kr[1], kr[2]):
            self._note_tension(tension)

    def _note_tension(self, tension: float) -> None:
        self.min_tension = min(self.min_tension, float(tension))
        slack = tension < 0
        if slack and not self._slack:
            self.slack_events += 1
        self._slack = slack

    def _configs_at(self, t: float) -> np.ndarray:
        """True ``q`` at a past time ``t`` within the kept history (the start before t = 0)."""
        if not self._history or t < self._history[0].t0:
            if t <= 0 or not self._history:
                return self._q_start.copy()
            raise ValueError(f"t = {t} is older than the kept history (from {self._history[0].t0})")
        i = max(0, bisect.bisect_right([s.t0 for s in self._history], t) - 1)
        seg = self._history[i]
        t = min(t, seg.t1)
        th = float(seg.sol(t)[0])
        return self._configs(th, seg.xr.eval(t)[0], seg.r.eval(t)[0])

    # -- sensing -------------------------------------------------------------------------
    def measure(self) -> tuple[bool, np.ndarray]:
        """``(valid, q)``: the tracker's ``[xm, ym, xr, r]`` showing the plant ``latency_s`` ago.

        A dropout returns ``valid = False`` with the last valid measurement (zeros if none yet),
        never NaN. Both random draws happen on every call, so the noise sequence does not depend
        on which measurements drop out.
        """
        cfg = self.config
        dropped = self._rng.random() < cfg.dropout_prob
        noise = self._rng.standard_normal(4) * np.asarray(cfg.noise_std)
        if dropped:
            return False, self._last_valid.copy()
        q = self._configs_at(self._t - cfg.latency_s) if cfg.latency_s > 0 else self.configs()
        self._last_valid = q + noise
        return True, self._last_valid.copy()

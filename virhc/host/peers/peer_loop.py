"""The closed loop over a peer controller: the crane's simulated plant (virhc/host/plant.py), the
firmware's reference (virhc/host/reference.py) and tick timing, in lockstep, with no link.

Per tick k: measure, give the peer its state (state_sources.py) and the reference
configurations at t_k .. t_{k+N+1}, apply its velocity command for one period. The command
is not clamped: a peer's violations are what it commands (see ``violations``). What a peer is
told of the servos and bounds is the firmware's prediction (peer_actuation.py).
"""
from __future__ import annotations

import math

import numpy as np

from virhc.models import CRANE

from ..metrics import normed_cost, stats, tracking_errors
from ..plant import SCENARIOS, CranePlant
from ..reference import Superellipse
from ..settings import RunSettings
from . import peer_actuation, state_sources

H0 = CRANE.params["h0"]
TOL = 1e-6  # m, m/s: rounding, not a violation


def peer_settings(rate_hz: float, scenario: str, horizon: int = 15, duration_s: float = 10.0,
                  seed: int = 0) -> RunSettings:
    """The firmware's RHC settings for the same run: weights, limits, reference, parameters."""
    return RunSettings(controller="rhc", rate_hz=rate_hz, horizon=horizon, duration_s=duration_s,
                       scenario=scenario, seed=seed)


def violations(settings: RunSettings, x_kin: np.ndarray, velocity: np.ndarray) -> dict:
    """Command components beyond a limit, as commanded (the peers' commands are not clamped).

    ``x_kin`` (ticks, 8): the true VI state ``[q, p, v]`` at each command's tick (kinematic
    configurations ``q[2:4]``, servo velocities ``v``); ``velocity`` the commands ``vc``.
    speed: ``|vc|`` over the speed limit the controller is told (the configured one, at most the
    servo's: peer_actuation.py); position: the commanded configuration ``q + dt vc`` outside its
    range; accel: beyond the plant servo's acceleration, where it has one (``realistic``
    20 m/s^2, ``limited`` 4 m/s^2): ``|vc - v| > accel_max tau``, where the servo's initial
    acceleration ``(vc - v) / tau`` saturates (``accel_max dt`` for a lag-free servo), which on
    ``limited`` is the bound the controllers are told; beyond_servo_speed: over the plant's
    servo speed (kept for the record: at most the speed count, the speed limit is the servo's)."""
    cfg = SCENARIOS[settings.scenario]
    xr_min, xr_max, r_min, r_max, vx_max, vr_max = peer_actuation.of(settings).limits
    ok = np.all(np.isfinite(velocity), axis=1)
    vc, q, v = velocity[ok], x_kin[ok, 2:4], x_kin[ok, 6:8]
    speed = int(np.sum(np.abs(vc) > np.array([vx_max, vr_max]) + TOL))
    target = q + settings.dt * vc
    position = int(np.sum(target < np.array([xr_min, r_min]) - TOL) + np.sum(target > np.array([xr_max, r_max]) + TOL))
    accel = 0
    if math.isfinite(cfg.accel_max):
        jump = cfg.accel_max * (cfg.servo_tau if cfg.servo_tau > 0 else settings.dt)
        accel = int(np.sum(np.abs(vc - v) > jump + TOL))
    servo = int(np.sum(np.abs(vc) > cfg.speed_max + TOL)) if math.isfinite(cfg.speed_max) else 0
    return {"speed": speed, "position": position, "accel": accel, "total": speed + position + accel,
            "beyond_servo_speed": servo}


def run_peer(peer, settings: RunSettings, state: str = "true", progress: bool = False) -> dict:
    """One closed-loop run of ``peer`` (an object with ``state_kind``, ``step``); a summary and traces."""
    dt, n, steps = settings.dt, settings.horizon, settings.steps
    ref = Superellipse(*settings.superellipse, h0=settings.h0)
    q_ref = ref.configs(np.arange(steps + n + 2) * dt)  # every tick's window, once
    cfg = SCENARIOS[settings.scenario]
    plant = CranePlant(cfg, q_ref[0], seed=settings.seed, h0=H0)
    source = state_sources.make(state, dt, peer_actuation.of(settings).latency_s)
    q_true = np.full((steps + 1, 4), np.nan)
    x_true = np.full((steps + 1, 8), np.nan)
    vel = np.full((steps, 2), np.nan)
    solve_us, step_us, iters, status = (np.zeros(steps) for _ in range(4))
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=steps, unit="tick", desc=f"{peer.name} {settings.rate_hz:g} Hz", leave=False)
    ended = None  # why a run stopped before its end (a diverged loop the plant cannot follow)
    last = steps
    for k in range(steps + 1):
        q_true[k], x_true[k] = plant.configs(), plant.discrete_state()
        if k == steps:
            break
        valid, q = plant.measure()
        x_cont, x_disc = source(plant, valid, q)
        out = peer.step(x_cont if peer.state_kind == "continuous" else x_disc, q_ref[k: k + n + 2])
        vel[k] = out["u"]
        solve_us[k], step_us[k] = out["solve_us"], out["step_us"]
        iters[k], status[k] = out["iterations"], out["status"]
        try:
            if not np.all(np.isfinite(vel[k])) or np.max(np.abs(vel[k])) > 100.0:
                raise RuntimeError(f"{peer.name}: command {vel[k]} at tick {k}")
            plant.advance(vel[k], dt)
        except RuntimeError as err:  # the figures so far stand; the row says where it ended
            ended, last = {"tick": k, "t": k * dt, "reason": str(err)}, k
            break
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    q_true, x_true, vel = q_true[: last + 1], x_true[: last + 1], vel[:last]
    solve_us, step_us, iters, status = solve_us[:last], step_us[:last], iters[:last], status[:last]
    err = tracking_errors(q_true[:, :2], q_ref[: last + 1])
    u_cmd = q_true[:-1, 2:] + dt * vel  # the kinematic configuration commanded for tick k+1
    summary = {
        "controller": peer.name, "label": getattr(peer, "label", peer.name), "rate_hz": settings.rate_hz,
        "horizon": n, "scenario": settings.scenario, "state": state, "steps": steps, "seed": settings.seed,
        "rms_error_m": float(np.sqrt(np.mean(err ** 2))), "max_error_m": float(err.max()),
        "normed_cost": normed_cost(settings, x_true, u_cmd, q_ref[: last + 1]),
        "violations": violations(settings, x_true[:-1], vel),
        "solve_us": stats(solve_us), "step_us": stats(step_us),
        "iterations": {"median": float(np.median(iters)), "max": int(iters.max())},
        "failed_solves": int(np.sum(status != 0)),
        "status_counts": {str(int(c)): int(m) for c, m in zip(*np.unique(status, return_counts=True))},
        "plant": {"slack_events": plant.slack_events, "min_tension_n": plant.min_tension},
        "ended_early": ended,
    }
    return {"summary": summary, "t": np.arange(last + 1) * dt, "q_true": q_true, "x_true": x_true,
            "q_ref": q_ref[: last + 1], "error": err, "velocity": vel}

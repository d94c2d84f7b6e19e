"""The simulated real plant (virhc/host/plant.py, virhc/host/servo.py).

The plant shares no code with the controller's VI; the first tests compare the two on the
same ideal-servo motion, which also checks the plant's treatment of the velocity jumps (without
the tangential-continuity rule the two disagree by ~0.57 m over this run).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from virhc import codegen
from virhc.host.plant import C_NOMINAL, G, M_NOMINAL, SCENARIOS, CranePlant, PlantConfig
from virhc.host.servo import VelocityServo

NOMINAL = SCENARIOS["nominal"]


def _q(th, r=1.0, xr=0.0, h0=1.0):
    return np.array([xr + r * math.sin(th), h0 - r * math.cos(th), xr, r])


def _cfg(**kw) -> PlantConfig:
    return dataclasses.replace(NOMINAL, **kw)


def _swing_energy(plant: CranePlant) -> float:
    """Kinetic plus potential energy, potential zero at the bottom of the swing."""
    q, qd = plant.configs(), plant.velocities()
    return 0.5 * plant.m * (qd[0] ** 2 + qd[1] ** 2) + plant.m * G * (q[1] - (plant.h0 - q[3]))


# --- against the controller's VI at a fine step --------------------------------------
PERIOD, HORIZON = 0.1, 5.0


def _cmd(k: int) -> np.ndarray:
    t = k * PERIOD
    return np.array([0.4 * math.sin(2 * math.pi * t / 2.5), 0.15 * math.sin(2 * math.pi * t / 1.7 + 0.5)])


def _plant_vs_vi(dt: float, c: float) -> float:
    """Max payload distance plant vs VI at the period ends over 5 s of swinging and driving."""
    q0 = _q(0.3)
    plant = CranePlant(_cfg(damping_scale=c / C_NOMINAL), q0)
    mdl = codegen.load_model("crane", dt=dt, c=c)
    x = mdl.state_from_continuous(q0, np.zeros(4))
    rho, err = q0[2:].copy(), 0.0
    for k in range(round(HORIZON / PERIOD)):
        v = _cmd(k)
        plant.advance(v, PERIOD)
        for _ in range(round(PERIOD / dt)):  # u_k = rho_{k+1}: the ideal servos' path
            rho = rho + v * dt
            x = mdl.step(x, rho)
        assert np.allclose(x[2:4], plant.configs()[2:], atol=1e-12)
        err = max(err, float(np.linalg.norm(x[:2] - plant.payload())))
    return err


def test_plant_matches_fine_vi_undamped_second_order():
    # Measured: 2.13e-5 m at dt = 0.002, 5.33e-6 m at dt = 0.001 (ratio 4.00). Bound with ~50 %
    # margin; the ratio pins the order, i.e. plant and VI converge to the same motion.
    e2, e1 = _plant_vs_vi(0.002, 0.0), _plant_vs_vi(0.001, 0.0)
    assert e1 < 8e-6, f"plant vs VI (dt=1e-3, c=0): {e1:.3g} m"
    assert 3.6 < e2 / e1 < 4.4, f"undamped error ratio {e2 / e1:.3f} (errors {e2:.3g}, {e1:.3g})"


def test_plant_matches_fine_vi_damped_first_order():
    # trep's f^+ = 0 makes the damped VI first order (README). Measured: 8.51e-4 m at dt = 0.002,
    # 4.27e-4 m at dt = 0.001 (ratio 1.99).
    e2, e1 = _plant_vs_vi(0.002, C_NOMINAL), _plant_vs_vi(0.001, C_NOMINAL)
    assert e1 < 6e-4, f"plant vs VI (dt=1e-3, c=0.05): {e1:.3g} m"
    assert 1.8 < e2 / e1 < 2.2, f"damped error ratio {e2 / e1:.3f} (errors {e2:.3g}, {e1:.3g})"


# --- invariants -----------------------------------------------------------------------
def test_energy_conserved_undamped_with_servos_at_rest():
    th, r, om = 0.5, 0.8, 0.7  # swinging, not from rest
    qdot0 = [r * om * math.cos(th), r * om * math.sin(th), 0, 0]
    plant = CranePlant(_cfg(damping_scale=0.0), _q(th, r=r, xr=0.2), qdot0=qdot0)
    e0 = _swing_energy(plant)
    worst = 0.0
    for _ in range(100):
        plant.advance([0.0, 0.0], 0.1)
        worst = max(worst, abs(_swing_energy(plant) - e0) / e0)
    assert plant.time == pytest.approx(10.0)
    assert worst < 1e-8, f"relative energy error {worst:.3g} over 10 s"


def test_payload_stays_at_distance_r():
    plant = CranePlant(SCENARIOS["realistic"], _q(0.2))
    for k in range(120):
        plant.advance(_cmd(k) * 2, 1 / 30)
        q, qd = plant.configs(), plant.velocities()
        d = q[:2] - [q[2], plant.h0]
        assert abs(np.linalg.norm(d) - q[3]) < 1e-9
        assert abs(d @ (qd[:2] - [qd[2], 0]) / q[3] - qd[3]) < 1e-9  # radial rate = r'


def test_tension_at_rest_and_by_radial_balance():
    plant = CranePlant(NOMINAL, _q(0.0))
    assert plant.tension() == pytest.approx(M_NOMINAL * G, rel=1e-12)
    # Tension from Newton's law along the string, with the payload acceleration by central
    # differences of the dense output (error ~1e-10 / h^2 + h^2), inside a lagged-servo piece.
    plant = CranePlant(_cfg(servo_tau=0.2, mass_scale=1.3, damping_scale=3.0), _q(0.4))
    plant.advance([0.8, -0.3], 0.1)
    t, h = 0.05, 1e-3
    seg = plant._history[-1]
    p = [plant._configs_at(t + s * h)[:2] for s in (-1, 0, 1)]
    acc, vel = (p[2] - 2 * p[1] + p[0]) / h**2, (p[2] - p[0]) / (2 * h)
    th, om = seg.sol(t)
    (_, vx, ax), (r, vr, ar) = seg.xr.eval(t), seg.r.eval(t)
    e_r = np.array([math.sin(th), -math.cos(th)])
    force = plant.m * acc - [0, -plant.m * G] + plant.c * vel  # = -T e_r
    assert plant._tension(th, om, vx, ax, r, vr, ar) == pytest.approx(-force @ e_r, abs=1e-4)


def test_slack_is_reported():
    # Lowering faster than free fall: the string would go slack.
    plant = CranePlant(_cfg(servo_tau=0.05), _q(0.1))
    plant.advance([0.0, 5.0], 0.2)
    assert plant.slack_events == 1 and plant.min_tension < 0
    # Ideal servo paying out suddenly: the string would have to push.
    plant = CranePlant(NOMINAL, _q(0.1))
    plant.advance([0.0, 0.1], 0.1)
    assert plant.slack_impulses == 1 and plant.slack_events == 0
    assert plant.max_slack_dv == pytest.approx(0.1)
    plant.advance([0.0, 0.0], 0.1)  # stopping the winch pulls: no new event
    assert plant.slack_impulses == 1 and plant.min_tension > 0


# --- servos ---------------------------------------------------------------------------
def test_servo_lag_reaches_63_percent_at_tau():
    tau = 0.05
    plant = CranePlant(_cfg(servo_tau=tau), _q(0.0))
    plant.advance([1.0, -0.5], tau)
    assert plant.velocities()[2:] == pytest.approx([1 - math.exp(-1), -0.5 * (1 - math.exp(-1))], abs=1e-12)
    assert plant.configs()[2] == pytest.approx(tau * math.exp(-1), abs=1e-12)  # int of 1 - e^{-t/tau}


def test_servo_speed_and_acceleration_limits():
    a_max, v_max = 4.0, 1.5
    plant = CranePlant(_cfg(servo_tau=0.03, accel_max=a_max, speed_max=v_max), _q(0.0))
    dt, v = 0.002, [0.0]
    for _ in range(300):
        plant.advance([5.0, 0.0], dt)
        v.append(plant.velocities()[2])
    acc = np.diff(v) / dt
    # Ramp at a_max until 0.12 m/s (= a_max tau) short of 1.5 m/s at 0.345 s, then the lag.
    assert max(v) <= v_max + 1e-12 and v[-1] == pytest.approx(v_max - 0.12 * math.exp(-0.255 / 0.03))
    assert acc.max() <= a_max * (1 + 1e-9) and acc[0] == pytest.approx(a_max)
    # The ramp hands over to the lag where they agree: the acceleration stays continuous.
    servo = VelocityServo(0.03, a_max, v_max, 0.0)
    ramp, lag = servo.plan(0.0, 1.0, 1.0)
    assert ramp.eval(ramp.t1)[1:] == pytest.approx(lag.eval(lag.t0)[1:], abs=1e-12)
    # tau = 0 with an acceleration limit ramps to the command, then coasts.
    servo = VelocityServo(0.0, 2.0, math.inf, 0.0)
    servo.plan(0.0, 1.0, 1.0)
    assert (servo.x, servo.v) == pytest.approx((0.75, 1.0), abs=1e-12)


def test_ideal_servo_is_exact():
    plant = CranePlant(NOMINAL, _q(0.2, xr=0.1))
    plant.advance([0.3, -0.1], 0.5)
    plant.advance([-0.2, 0.04], 0.25)
    assert plant.configs()[2:] == pytest.approx([0.1 + 0.15 - 0.05, 1.0 - 0.05 + 0.01], abs=1e-15)
    assert plant.velocities()[2:] == pytest.approx([-0.2, 0.04], abs=0)


def test_velocity_jump_keeps_tangential_inertial_velocity():
    plant = CranePlant(NOMINAL, _q(0.3))
    plant.advance([0.2, 0.0], 0.37)
    th = plant.angle()[0]
    e_t, e_r = np.array([math.cos(th), math.sin(th)]), np.array([math.sin(th), -math.cos(th)])
    before = plant.velocities()[:2]
    plant.advance([-0.5, -0.3], 1e-10)  # the jump, and no time for anything else
    after = plant.velocities()[:2]
    assert after @ e_t == pytest.approx(before @ e_t, abs=1e-9)
    assert after @ e_r == pytest.approx(-0.5 * math.sin(th) - 0.3, abs=1e-9)  # xr' sin th + r'
    assert np.linalg.norm(after - before) > 0.1


# --- measurements ---------------------------------------------------------------------
def test_noise_statistics():
    std = (0.003, 0.002, 0.001, 0.0005)
    plant = CranePlant(_cfg(noise_std=std), _q(0.3))
    plant.advance([0.1, 0.0], 0.2)
    truth = plant.configs()
    z = np.array([plant.measure()[1] for _ in range(4000)]) - truth
    assert np.all(np.abs(z.std(axis=0) / std - 1) < 0.1), z.std(axis=0)
    assert np.all(np.abs(z.mean(axis=0)) < 4 * np.array(std) / math.sqrt(len(z)))


def test_latency_returns_the_delayed_state():
    lag = 0.05
    cfg = _cfg(servo_tau=0.03, accel_max=4.0, speed_max=1.5)
    delayed, truth = CranePlant(dataclasses.replace(cfg, latency_s=lag), _q(0.2)), CranePlant(cfg, _q(0.2))
    assert np.array_equal(delayed.measure()[1], _q(0.2))  # before t = 0: the initial state
    past = {}
    for k in range(60):
        past[k] = truth.configs()
        for p in (delayed, truth):
            p.advance(_cmd(k), 0.01)
        if k >= 4:
            valid, q = delayed.measure()
            assert valid and q == pytest.approx(past[k - 4], abs=1e-9)
    assert not np.allclose(delayed.measure()[1], truth.configs(), atol=1e-3)


def test_dropouts():
    plant = CranePlant(_cfg(dropout_prob=0.1, noise_std=(0.001,) * 4), _q(0.0))
    results = [plant.measure() for _ in range(5000)]
    valid = np.array([v for v, _ in results])
    assert abs(1 - valid.mean() - 0.1) < 0.013  # 3 sigma of a binomial mean
    for (v0, q0), (v1, q1) in zip(results[:-1], results[1:]):
        assert np.all(np.isfinite(q1))
        if not v1:
            assert np.array_equal(q1, q0)  # the last valid measurement (or a repeat of it)


def test_seeds():
    def run(seed):
        plant = CranePlant(SCENARIOS["realistic"], _q(0.1), seed=seed)
        out = []
        for k in range(30):
            plant.advance(_cmd(k), 1 / 30)
            v, q = plant.measure()
            out.append(np.r_[float(v), q])
        return np.array(out)
    a, b, c = run(7), run(7), run(8)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


# --- parameter mismatch ---------------------------------------------------------------
def test_mismatch_scales_change_the_dynamics():
    def decay(**kw):
        plant = CranePlant(_cfg(**kw), _q(0.2))
        e0 = _swing_energy(plant)
        for _ in range(50):
            plant.advance([0.0, 0.0], 0.1)
        return math.log(e0 / _swing_energy(plant))  # ~ (c/m) t for a lightly damped swing
    base = decay()
    assert base == pytest.approx(C_NOMINAL / M_NOMINAL * 5.0, rel=0.05)
    assert decay(damping_scale=2.0) == pytest.approx(2 * base, rel=0.03)
    assert decay(mass_scale=2.0) == pytest.approx(base / 2, rel=0.03)
    plant = CranePlant(_cfg(mass_scale=1.1), _q(0.2), qdot0=[0.5 * math.cos(0.2), 0.5 * math.sin(0.2), 0, 0])
    assert plant.discrete_state()[4:6] == pytest.approx(1.1 * M_NOMINAL * plant.velocities()[:2])


# --- configuration and bad inputs -----------------------------------------------------
def test_scenarios():
    n, r = SCENARIOS["nominal"], SCENARIOS["realistic"]
    assert (n.servo_tau, n.latency_s, n.dropout_prob, n.mass_scale, n.damping_scale) == (0, 0, 0, 1, 1)
    assert math.isinf(n.accel_max) and math.isinf(n.speed_max) and not any(n.noise_std)
    assert 0.01 <= r.servo_tau <= 0.1 and r.speed_max == 1.5 and 1 <= r.accel_max <= 30
    assert r.latency_s == pytest.approx(1 / 30) and 0 < r.dropout_prob < 0.1
    assert (r.mass_scale, r.damping_scale) == (1.1, 2.0)


def test_bad_inputs():
    plant = CranePlant(NOMINAL, _q(0.1))
    with pytest.raises(ValueError, match="finite"):
        plant.advance([math.nan, 0.0], 0.1)
    with pytest.raises(ValueError, match="finite"):
        plant.advance([0.0, math.inf], 0.1)
    with pytest.raises(ValueError, match="v_xr, v_r"):
        plant.advance([0.0], 0.1)
    with pytest.raises(ValueError, match="duration"):
        plant.advance([0.0, 0.0], -0.1)
    with pytest.raises(ValueError, match="duration"):
        plant.advance([0.0, 0.0], math.nan)
    assert plant.time == 0.0
    q = _q(0.1)
    q[0] += 0.01
    with pytest.raises(ValueError, match=r"string constraint.*mismatch"):
        CranePlant(NOMINAL, q)
    with pytest.raises(ValueError, match="qdot0 violates the string constraint"):
        CranePlant(NOMINAL, _q(0.0), qdot0=[0, 0.1, 0, 0])
    with pytest.raises(ValueError, match="r = -1"):
        CranePlant(NOMINAL, [0, 2, 0, -1])
    with pytest.raises(ValueError, match="dropout_prob"):
        _cfg(dropout_prob=1.5)

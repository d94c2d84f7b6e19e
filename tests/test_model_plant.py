"""The generic continuous-time plant (virhc/host/model_plant.py).

It is checked against the crane's own plant (virhc/host/plant.py, pendulum coordinates, written
independently), against a fine-step VI of each shipped model (virhc/codegen/vi.py, the controller's
discretization), and on invariants: energy without damping, the constraint, the momentum at an
ideal-servo jump. Measured values are in the comments next to their bounds.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from virhc import codegen
from virhc.models import CRANE, PENDCART
from virhc.host.model_plant import ModelPlant, ModelPlantConfig, config_from_crane
from virhc.host.plant import SCENARIOS, CranePlant


def _ideal(model, **kw) -> ModelPlantConfig:
    base = dict(servo_tau=0.0, accel_max=math.inf, speed_max=math.inf, noise_std=(0.0,) * model.nq,
                latency_s=0.0, dropout_prob=0.0)
    return ModelPlantConfig(**{**base, **kw})


def _crane_q(th, r=1.0, xr=0.0, h0=CRANE.params["h0"]):
    return np.array([xr + r * math.sin(th), h0 - r * math.cos(th), xr, r])


PERIOD = 0.1  # s, 10 Hz commands


def _crane_cmd(t: float) -> np.ndarray:
    return np.array([0.4 * math.sin(2 * math.pi * t / 2.5), 0.15 * math.sin(2 * math.pi * t / 1.7 + 0.5)])


def _pendcart_cmd(t: float) -> np.ndarray:
    return np.array([0.5 * math.sin(2 * math.pi * t / 2.0)])


# --- against CranePlant -------------------------------------------------------------------
@pytest.mark.parametrize("scenario", ["nominal", "realistic"])
def test_crane_matches_crane_plant(scenario):
    # nominal: ideal servos, so every period starts with a velocity jump (the impulse rule);
    # realistic: 30 ms lagged, rate- and speed-limited servos, mass x1.1 and damping x2
    # through param_scale, noise, one frame of latency and dropouts.
    # The realistic run drives 3x harder, enough for the string to go slack twice (neither
    # plant models slack: both keep it taut). Measured over 5 s: configs and momenta within
    # 5.8e-12 (nominal) and 1.2e-11 (realistic), measurements within 1.7e-11; the bound leaves
    # a factor of ~100.
    cfg = SCENARIOS[scenario]
    q0 = _crane_q(0.3)
    crane, plant = CranePlant(cfg, q0, seed=3), ModelPlant(CRANE, config_from_crane(cfg), q0, seed=3)
    assert plant.params["m"] == pytest.approx(CRANE.params["m"] * cfg.mass_scale)
    worst, worst_meas = 0.0, 0.0
    for k in range(50):
        cmd = _crane_cmd(k * PERIOD) * (3.0 if scenario == "realistic" else 1.0)
        crane.advance(cmd, PERIOD)
        plant.advance(cmd, PERIOD)
        worst = max(worst, float(np.abs(crane.configs() - plant.configs()).max()),
                    float(np.abs(crane.discrete_state() - plant.discrete_state()).max()))
        # Same seed, same draws: the measurements agree too, dropouts included.
        (v1, z1), (v2, z2) = crane.measure(), plant.measure()
        assert v1 == v2
        worst_meas = max(worst_meas, float(np.abs(z1 - z2).max()))
    assert plant.time == pytest.approx(5.0)
    assert worst < 1e-9, f"ModelPlant vs CranePlant: {worst:.3g}"
    assert worst_meas < 1e-9, f"measurements differ by {worst_meas:.3g}"
    # The tension is -lambda (J_d = e_r). The minima are taken at different solver points yet
    # agree to a relative 2.5e-12 (nominal) and 1.3e-11 (realistic, a negative minimum).
    assert -plant.multiplier_max[0] == pytest.approx(crane.min_tension, rel=1e-8, abs=1e-10)


# --- against a fine-step VI ---------------------------------------------------------------
def _plant_vs_vi(model, q0, cmd, dt: float, c: float, horizon: float = 5.0) -> float:
    """Max dynamic-configuration difference, plant vs VI at period ends, ideal servos."""
    plant = ModelPlant(model, _ideal(model), q0, params={"c": c})
    mdl = codegen.load_model(model.name, dt=dt, c=c)
    x = mdl.state_from_continuous(q0, np.zeros(model.nq))
    rho, err = np.array(q0[model.nd:], dtype=float), 0.0
    for k in range(round(horizon / PERIOD)):
        v = cmd(k * PERIOD)
        plant.advance(v, PERIOD)
        for _ in range(round(PERIOD / dt)):  # u_k = rho_{k+1}: the ideal servos' path
            rho = rho + v * dt
            x = mdl.step(x, rho)
        assert np.allclose(x[model.nd:model.nq], plant.configs()[model.nd:], atol=1e-12)
        err = max(err, float(np.abs(x[:model.nd] - plant.configs()[:model.nd]).max()))
    return err


# (model, c, bound at dt = 1e-3, expected ratio of the errors at dt = 2e-3 and 1e-3).
# Measured errors at dt = 2e-3 / 1e-3: crane undamped 2.10e-5 / 5.26e-6 (ratio 4.00), damped
# 8.44e-4 / 4.24e-4 (1.99); pendcart undamped 1.07e-4 / 2.67e-5 (4.00), damped 9.58e-4 /
# 4.60e-4 (2.08). Damped, trep's f^+ = 0 makes the VI first order; undamped it is second order.
VI_CASES = [("crane", 0.0, 8e-6, 4.0), ("crane", CRANE.params["c"], 6e-4, 2.0),
            ("pendcart", 0.0, 4e-5, 4.0), ("pendcart", PENDCART.params["c"], 7e-4, 2.0)]


@pytest.mark.parametrize("name,c,bound,ratio", VI_CASES)
def test_matches_fine_vi(name, c, bound, ratio):
    model, q0, cmd = {"crane": (CRANE, _crane_q(0.3), _crane_cmd),
                      "pendcart": (PENDCART, np.array([0.4, 0.0]), _pendcart_cmd)}[name]
    e2, e1 = _plant_vs_vi(model, q0, cmd, 0.002, c), _plant_vs_vi(model, q0, cmd, 0.001, c)
    assert e1 < bound, f"{name} plant vs VI (dt=1e-3, c={c}): {e1:.3g}"
    # The ratio pins the order: plant and VI converge to the same motion.
    assert 0.9 * ratio < e2 / e1 < 1.1 * ratio, f"error ratio {e2 / e1:.3f} (errors {e2:.3g}, {e1:.3g})"


# --- invariants ---------------------------------------------------------------------------
def test_pendcart_energy_conserved_undamped_with_servo_at_rest():
    m, l = PENDCART.params["m"], PENDCART.params["l"]
    th0, om0 = 1.0, 2.0
    plant = ModelPlant(PENDCART, _ideal(PENDCART), [th0, 0.2], qdot0=[om0, 0.0], params={"c": 0.0})
    e0 = plant.energy()
    assert e0 == pytest.approx(0.5 * m * (l * om0) ** 2 - m * PENDCART.params["g"] * l * math.cos(th0), rel=1e-14)
    scale = 0.5 * m * (l * om0) ** 2  # the kinetic energy swapped with potential energy
    worst = 0.0
    for _ in range(100):
        plant.advance([0.0], PERIOD)
        worst = max(worst, abs(plant.energy() - e0) / scale)
    # Measured 1.9e-10 of the kinetic scale over 10 s (the swing goes over the top: th' > 0).
    assert worst < 1e-8, f"relative energy error {worst:.3g} over 10 s"
    # Damping on (the default c) takes energy out: the force sign is the VI's.
    damped = ModelPlant(PENDCART, _ideal(PENDCART), [th0, 0.2], qdot0=[om0, 0.0])
    for _ in range(100):
        damped.advance([0.0], PERIOD)
    assert damped.energy() < e0 - 0.1 * scale


@pytest.mark.parametrize("scenario", ["nominal", "realistic"])
def test_crane_constraint_drift_stays_small(scenario):
    plant = ModelPlant(CRANE, config_from_crane(SCENARIOS[scenario]), _crane_q(0.2))
    for k in range(60):
        plant.advance(_crane_cmd(k / 30) * 2, 1 / 30)
    # Measured 6.7e-16 (nominal: constant-velocity pieces) and 1.3e-12 (realistic) at the
    # accepted solver steps, before each projection.
    assert plant.max_constraint_drift < 1e-9, plant.max_constraint_drift
    if scenario == "realistic":
        assert plant.max_constraint_drift > 1e-14  # it is measured, not left at 0
    q, qd = plant.configs(), plant.velocities()
    d = q[:2] - [q[2], plant.params["h0"]]
    assert abs(np.linalg.norm(d) - q[3]) < 1e-14  # projected at the end of every piece
    assert abs(d @ (qd[:2] - [qd[2], 0]) / q[3] - qd[3]) < 1e-13  # radial rate = r'


def test_pendcart_velocity_jump_keeps_momentum():
    plant = ModelPlant(PENDCART, _ideal(PENDCART), [0.5, 0.0], qdot0=[1.0, 0.2])
    plant.advance([0.3], 0.37)
    before, v_before = plant.momentum(), plant.velocities()
    plant.advance([-0.6], 1e-10)  # the jump, and no time for anything else
    assert plant.momentum() == pytest.approx(before, abs=1e-9)
    th = plant.configs()[0]
    l = PENDCART.params["l"]  # p = m l^2 th' + m l cos(th) xc' is kept, so th' takes the change
    assert plant.velocities()[0] - v_before[0] == pytest.approx(0.9 * math.cos(th) / l, rel=1e-6)


def test_crane_at_rest_holds_with_tension_m_g():
    plant = ModelPlant.at_rest(CRANE, _ideal(CRANE, param_scale={"m": 2.0}))
    assert plant.configs() == pytest.approx([0.0, 0.0, 0.0, 1.0], abs=1e-12)
    assert plant.output() == pytest.approx([0.0, 0.0], abs=1e-12)
    m_g = 2.0 * CRANE.params["m"] * CRANE.params["g"]
    assert plant.constraint_forces() == pytest.approx([-m_g], rel=1e-12)  # tension = -lambda
    plant.advance([0.0, 0.0], 1.0)
    assert plant.configs() == pytest.approx([0.0, 0.0, 0.0, 1.0], abs=1e-12)
    assert plant.discrete_state() == pytest.approx([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0], abs=1e-12)


# --- measurements ---------------------------------------------------------------------------
def test_latency_returns_the_delayed_state():
    lag = 0.05
    cfg = _ideal(PENDCART, servo_tau=0.03, accel_max=4.0, speed_max=1.5)
    q0 = [0.3, 0.1]
    delayed = ModelPlant(PENDCART, dataclasses.replace(cfg, latency_s=lag), q0)
    truth = ModelPlant(PENDCART, cfg, q0)
    assert np.array_equal(delayed.measure()[1], q0)  # before t = 0: the initial state
    past = {}
    for k in range(40):
        past[k] = truth.configs()
        for p in (delayed, truth):
            p.advance(_pendcart_cmd(k * 0.01) * 3, 0.01)
        if k >= 4:
            valid, q = delayed.measure()
            assert valid and q == pytest.approx(past[k - 4], abs=1e-9)
    assert not np.allclose(delayed.measure()[1], truth.configs(), atol=1e-3)


def test_dropouts_return_the_last_valid_measurement():
    plant = ModelPlant(PENDCART, _ideal(PENDCART, dropout_prob=0.2, noise_std=(0.01, 0.001)), [0.1, 0.0])
    results = [plant.measure() for _ in range(2000)]
    valid = np.array([v for v, _ in results])
    assert abs(1 - valid.mean() - 0.2) < 0.027  # 3 sigma of a binomial mean
    assert results[0][0] or np.array_equal(results[0][1], np.zeros(2))  # zeros before any valid one
    for (_, q0), (v1, q1) in zip(results[:-1], results[1:]):
        assert np.all(np.isfinite(q1))
        if not v1:
            assert np.array_equal(q1, q0)
    noise = np.array([q for v, q in results if v]) - [0.1, 0.0]
    assert noise.std(axis=0) == pytest.approx([0.01, 0.001], rel=0.1)


# --- configuration and bad inputs -----------------------------------------------------------
def test_config_validation_names_the_bad_value():
    ok = dict(servo_tau=0.0, accel_max=math.inf, speed_max=math.inf, noise_std=(0.0, 0.0),
              latency_s=0.0, dropout_prob=0.0)
    for key, bad, match in (("servo_tau", -0.1, "servo_tau.*-0.1"), ("servo_tau", (0.0, math.nan), "servo_tau"),
                            ("accel_max", 0.0, "accel_max.*0.0"), ("speed_max", (1.0, -2.0), "speed_max.*-2.0"),
                            ("noise_std", (0.0, math.inf), "noise_std.*inf"),
                            ("latency_s", -1.0, "latency_s.*-1.0"), ("dropout_prob", 1.5, "dropout_prob.*1.5"),
                            ("param_scale", {"c": -2.0}, r"param_scale\['c'\].*-2.0")):
        with pytest.raises(ValueError, match=match):
            ModelPlantConfig(**{**ok, key: bad})
    cfg = ModelPlantConfig(**ok, param_scale={"c": 2.0})
    with pytest.raises(TypeError):
        cfg.param_scale["c"] = 3.0  # frozen all the way down


def test_plant_validation_names_the_mismatch():
    cfg = _ideal(CRANE)
    with pytest.raises(ValueError, match="noise_std needs 4 values"):
        ModelPlant(CRANE, dataclasses.replace(cfg, noise_std=(0.0,) * 2), _crane_q(0.1))
    with pytest.raises(ValueError, match=r"servo_tau needs 1 or 2 values.*3"):
        ModelPlant(CRANE, dataclasses.replace(cfg, servo_tau=(0.0, 0.0, 0.0)), _crane_q(0.1))
    with pytest.raises(ValueError, match=r"param_scale names unknown parameter\(s\) \['mass'\]"):
        ModelPlant(CRANE, dataclasses.replace(cfg, param_scale={"mass": 1.1}), _crane_q(0.1))
    with pytest.raises(ValueError, match=r"params names unknown parameter\(s\) \['dt'\]"):
        ModelPlant(CRANE, cfg, _crane_q(0.1), params={"dt": 0.1})
    with pytest.raises(ValueError, match=r"params\['c'\] must be a finite number, got nan"):
        ModelPlant(CRANE, cfg, _crane_q(0.1), params={"c": math.nan})
    with pytest.raises(ValueError, match="must have 4 entries.*got 3, 4"):
        ModelPlant(CRANE, cfg, [0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="finite"):
        ModelPlant(CRANE, cfg, [math.nan, 0.0, 0.0, 1.0])
    q = _crane_q(0.1)
    q[0] += 0.01
    with pytest.raises(ValueError, match=r"q0 violates constraint 0 .*h\[0\] = 0.00"):
        ModelPlant(CRANE, cfg, q)
    with pytest.raises(ValueError, match=r"qdot0 violates constraint 0 .*\(J qdot0\)\[0\] = 0.1"):
        ModelPlant(CRANE, cfg, _crane_q(0.0), qdot0=[0, -0.1, 0, 0])  # the payload rising
    # Within 1e-9 is accepted (and projected exactly).
    q = _crane_q(0.1)
    q[0] += 5e-10
    ModelPlant(CRANE, cfg, q)
    plant = ModelPlant(PENDCART, _ideal(PENDCART), [0.1, 0.0])
    with pytest.raises(ValueError, match=r"1 entries \['xc'\], got 2"):
        plant.advance([0.0, 0.0], 0.1)
    with pytest.raises(ValueError, match="finite"):
        plant.advance([math.inf], 0.1)
    with pytest.raises(ValueError, match="duration.*-0.1"):
        plant.advance([0.0], -0.1)
    with pytest.raises(ValueError, match="duration.*nan"):
        plant.advance([0.0], math.nan)
    assert plant.time == 0.0

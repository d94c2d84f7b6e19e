"""Structure the midpoint VI must preserve, on every shipped model.

Long runs go through the compiled generated C (the code the runtime uses);
the order check uses the Python API and an independent continuous reference.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from virhc import codegen
from model_cases import CASES, initial_angles
from vi_driver import VIDriver

MODELS = ["crane", "pendcart", "crane3d"]
STEPS = 10_000


def _angles(s: np.ndarray):
    """The angle (scalar) of a one-angle case, the angles (array) of a several-angle one."""
    return s[0] if s.size == 1 else s


def _initial_state(mdl, case, th0=0.4, t0=0.0):
    prm = mdl.params
    th, om = initial_angles(case, th0)
    return mdl.state_from_continuous(case.angle_to_q(t0, _angles(th), prm),
                                     case.angle_to_qdot(t0, _angles(th), _angles(om), prm))


@pytest.mark.parametrize("model", MODELS)
def test_holonomic_constraint_holds_to_1e_12_over_1e4_steps(built, model):
    case = CASES[model]
    mdl = codegen.load_model(model, dt=0.1)
    us = np.array([case.rho((k + 1) * mdl.dt) for k in range(STEPS)])
    drv = VIDriver(built, model)
    try:
        xs = drv.rollout(_initial_state(mdl, case), mdl.prm, us, mdl.nx)
    finally:
        drv.close()
    assert xs.shape == (STEPS, mdl.nx) and np.all(np.isfinite(xs))
    h = np.array([mdl.constraint(x[:mdl.nq]) for x in xs[:: max(1, STEPS // 2000)]])
    assert h.shape[1] == mdl.fn.dims.nc
    worst = float(np.abs(h).max()) if h.size else 0.0
    assert worst <= 1e-12, f"max |h| = {worst:.3g}"


def _midpoint_energy(mdl, xs):
    q = xs[:, :mdl.nq]
    qm, qd = (q[1:] + q[:-1]) / 2, (q[1:] - q[:-1]) / mdl.dt
    return np.array([mdl.energy(a, b) for a, b in zip(qm, qd)])


def _energy_swing_and_drift(mdl, xs) -> tuple[float, float]:
    """The midpoint energy's largest excursion and its drift (mean of the last tenth against
    the first) along states ``xs``, both relative to the largest kinetic energy: the energy
    swapped with potential energy over a swing (the potential's zero is arbitrary, so |E|
    itself is no scale)."""
    q = xs[:, :mdl.nq]
    energy = _midpoint_energy(mdl, xs)
    qd = (q[1:] - q[:-1]) / mdl.dt
    scale = np.array([mdl.energy(a, b) - mdl.energy(a, 0 * b) for a, b in zip(q[1:], qd)]).max()
    tenth = len(energy) // 10
    return (float(np.abs(energy - energy[0]).max() / scale),
            float(abs(energy[-tenth:].mean() - energy[:tenth].mean()) / scale))


@pytest.mark.parametrize("model", MODELS)
def test_energy_is_bounded_without_drift_when_undamped(built, model):
    case = CASES[model]
    mdl = codegen.load_model(model, dt=0.1, c=0.0)
    x0 = _initial_state(mdl, case, th0=0.8)
    x0[mdl.nq + mdl.model.nd:] = 0.0  # kinematic configs at rest: energy is conserved
    us = np.tile(x0[mdl.model.nd:mdl.nq], (STEPS, 1))
    drv = VIDriver(built, model)
    try:
        xs = drv.rollout(x0, mdl.prm, us, mdl.nx)
    finally:
        drv.close()
    swing, drift = _energy_swing_and_drift(mdl, np.vstack([x0, xs]))
    print(f"{model}: energy oscillation {swing:.3g}, drift {drift:.3g} of the kinetic scale")
    # A symplectic method's energy error oscillates with an O(dt^2) amplitude and
    # does not drift; a non-symplectic one of this order drifts by O(1) here.
    assert swing < 0.1, f"energy error {swing:.3g}"
    assert drift < 1e-3, f"energy drift {drift:.3g} (oscillation {swing:.3g})"


DTS = [0.1, 0.05, 0.025, 0.0125, 0.00625, 0.003]


def _order(model: str, damping_scale: float) -> tuple[float, list[float]]:
    case = CASES[model]
    base = codegen.load_model(model)
    c = base.params["c"] * damping_scale
    horizon = 3.0
    th0 = 0.4
    prm = {**base.params, "c": c}
    th, om = initial_angles(case, th0)
    n = th.size
    ref = solve_ivp(lambda t, s: case.angle_ode(t, s, prm), (0, horizon), np.r_[th, om],
                    method="DOP853", rtol=1e-13, atol=1e-13, dense_output=True)
    nd = base.model.nd
    errors = []
    for dt in DTS:
        mdl = codegen.load_model(model, dt=dt, c=c)
        x = _initial_state(mdl, case, th0=th0)
        err = 0.0
        for k in range(round(horizon / dt)):
            t = (k + 1) * dt
            x = mdl.step(x, case.rho(t))
            err = max(err, np.linalg.norm(x[:nd] - case.angle_to_q(t, _angles(ref.sol(t)[:n]), prm)[:nd]))
        errors.append(err)
    slope = float(np.polyfit(np.log(DTS), np.log(errors), 1)[0])
    return slope, errors


@pytest.mark.parametrize("model", MODELS)
def test_observed_order_is_two_against_continuous_reference(model):
    slope, errors = _order(model, damping_scale=0.0)
    print(f"{model}: undamped order {slope:.3f}, errors {errors}")
    assert abs(slope - 2.0) <= 0.1, f"observed order {slope:.3f}, errors {errors}"


@pytest.mark.parametrize("model", ["crane", "crane3d"])
def test_trep_forcing_makes_the_damped_crane_first_order(model):
    # trep puts the whole force impulse on the left (f^- = dt f, f^+ = 0): with
    # damping the global error is O(dt). This documents that choice.
    slope, errors = _order(model, damping_scale=1.0)
    print(f"{model}: damped order {slope:.3f}, errors {errors}")
    assert 0.8 <= slope <= 1.2, f"observed order {slope:.3f}, errors {errors}"


def test_unforced_cartpole_energy_is_bounded_without_drift(built):
    """The force-input model has no constraint and no kinematic path: unforced (F = 0) and
    undamped, its energy must oscillate without drift too, through the generated C. The pole
    starts 0.8 rad from upright at rest, so it falls and swings through the bottom and back."""
    mdl = codegen.load_model("cartpole", dt=0.1, b=0.0, c=0.0)
    x0 = mdl.state_from_continuous(np.array([0.0, 0.8]), np.zeros(2))
    drv = VIDriver(built, "cartpole")
    try:
        xs = drv.rollout(x0, mdl.prm, np.zeros((STEPS, mdl.nu)), mdl.nx)
    finally:
        drv.close()
    assert np.all(np.isfinite(xs))
    swing, drift = _energy_swing_and_drift(mdl, np.vstack([x0, xs]))
    print(f"cartpole: energy oscillation {swing:.3g}, drift {drift:.3g} of the kinetic scale")
    assert swing < 0.1, f"energy error {swing:.3g}"
    assert drift < 1e-3, f"energy drift {drift:.3g} (oscillation {swing:.3g})"

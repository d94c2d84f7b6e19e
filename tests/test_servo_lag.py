"""The prediction's velocity servos (virhc/codegen/servo_lag.py, runtime/core/servo_lag.hpp): the
wrapped step is the servo's exact motion, and its derivatives are exact."""
from __future__ import annotations

import math

import numpy as np
import pytest

from virhc import codegen
from virhc.codegen.servo_lag import ServoLagModel

TAU = (0.03, 0.05)


def _model(rate=30.0, tau=TAU):
    return ServoLagModel(codegen.load_model("crane", dt=1.0 / rate), tau)


def _moving_state(mdl):
    q_prev = np.array([0.05, -0.98, 0.02, 1.0])
    q_prev[:2] = [q_prev[2] + 0.2 * q_prev[3], -math.sqrt(q_prev[3] ** 2 - (0.2 * q_prev[3]) ** 2)]
    x = mdl.base.rest_state(q_prev)
    x[6:] = (0.4, -0.2)  # the servos already moving
    return x


def test_kinematic_inputs_follow_the_first_order_servo_in_closed_form():
    mdl = _model()
    x = _moving_state(mdl)
    u = x[2:4] + np.array([0.03, 0.01])  # commanded velocities (0.9, 0.3) m/s at 30 Hz
    x_next = mdl.step(x, u)
    dt = mdl.dt
    for i, tau in enumerate(TAU):
        vc, v0 = (u[i] - x[2 + i]) / dt, x[6 + i]
        a = math.exp(-dt / tau)
        assert x_next[2 + i] == pytest.approx(x[2 + i] + vc * dt + (v0 - vc) * tau * (1 - a), abs=1e-14)
        assert x_next[6 + i] == pytest.approx(vc + (v0 - vc) * a, abs=1e-13)
    # A servo's lag leaves the actuator short of the commanded configuration.
    assert abs(x_next[2] - u[0]) > 1e-3


def test_zero_time_constants_are_the_plain_vi():
    base = codegen.load_model("crane", dt=0.1)
    mdl = ServoLagModel(base, (0.0, 0.0))
    x = _moving_state(mdl)
    u = x[2:4] + 0.02
    np.testing.assert_array_equal(mdl.step(x, u)[:6], base.step(x, u)[:6])
    np.testing.assert_allclose(mdl.step(x, u)[6:], (u - x[2:4]) / 0.1, rtol=1e-13)


@pytest.mark.parametrize("rate", [10.0, 30.0])
def test_jacobians_and_hessians_match_finite_differences(rate):
    mdl = _model(rate)
    x = _moving_state(mdl)
    u = x[2:4] + np.array([0.02, -0.01])
    a, b = mdl.linearize(x, u)
    h = 1e-6
    y = np.r_[x, u]

    def f(yy):
        return mdl.step(yy[:mdl.nx], yy[mdl.nx:])

    jac = np.column_stack([(f(y + h * e) - f(y - h * e)) / (2 * h) for e in np.eye(y.size)])
    np.testing.assert_allclose(np.hstack([a, b]), jac, atol=1e-6, rtol=1e-6)
    z = np.linspace(0.3, 1.1, mdl.nx)
    hxx, hxu, huu = mdl.hessian_z(x, u, z)

    def grad(yy):
        aa, bb = mdl.linearize(yy[:mdl.nx], yy[mdl.nx:])
        return z @ np.hstack([aa, bb])

    hess = np.column_stack([(grad(y + h * e) - grad(y - h * e)) / (2 * h) for e in np.eye(y.size)])
    np.testing.assert_allclose(np.block([[hxx, hxu], [hxu.T, huu]]), hess, atol=1e-5, rtol=1e-5)


def test_bad_time_constants_are_refused_by_name():
    base = codegen.load_model("crane", dt=0.1)
    with pytest.raises(ValueError, match="2 entries"):
        ServoLagModel(base, (0.03,))
    with pytest.raises(ValueError, match=">= 0"):
        ServoLagModel(base, (-0.01, 0.0))

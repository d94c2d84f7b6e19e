"""Far from nominal at dt = 0.2 the implicit step has no real solution: error, never a number."""
from __future__ import annotations

import numpy as np
import pytest

from virhc import codegen
from vi_driver import VIDriver, VIDriverError

DT = 0.2


def _no_solution_state():
    """Payload straight under a 0.3 m string, moving sideways at 2 m/s."""
    mdl = codegen.load_model("crane", dt=DT)
    r = 0.3
    q = np.array([0.0, 1.0 - r, 0.0, r])
    x = mdl.state_from_continuous(q, np.array([2.0, 0.0, 0.0, 0.0]))
    u = q[2:].copy()
    return mdl, x, u


def test_the_state_provably_has_no_real_solution():
    # The dynamic rows say (m/dt + c)(q2 - q1) = p1 - dt/2 m g e_y - lambda n1, so q2 lies
    # on a line through q1 along the string direction n1; the constraint needs q2 on the
    # circle of radius r around the robot. The line misses the circle: no solution.
    mdl, x, u = _no_solution_state()
    m, g, c, h0 = (mdl.params[k] for k in ("m", "g", "c", "h0"))
    q1, p1 = x[:2], x[4:6]
    n1 = (q1 - np.array([x[2], h0])) / x[3]
    point = q1 + (p1 - DT / 2 * m * g * np.array([0.0, 1.0])) / (m / DT + c)
    pivot = np.array([u[0], h0])
    offset = point - pivot
    distance = abs(offset[0] * n1[1] - offset[1] * n1[0])
    assert distance > u[1] * 1.2


def test_python_raises_a_clear_error():
    mdl, x, u = _no_solution_state()
    with pytest.raises(codegen.VIStepError, match="VI step failed"):
        mdl.step(x, u)


def test_compiled_c_reports_an_error(built):
    mdl, x, u = _no_solution_state()
    drv = VIDriver(built, "crane")
    try:
        with pytest.raises(VIDriverError, match="error (not-converged|non-finite)"):
            drv.step(x, u, mdl.prm)
        # The driver survives and still answers a good request.
        good = drv.step(np.r_[0.0, 0.0, 0.0, 1.0, 0, 0, 0, 0], np.array([0.0, 1.0]), mdl.prm)
        assert np.all(np.isfinite(good))
    finally:
        drv.close()

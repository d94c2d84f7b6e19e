"""The C++ optimizer against the readable Python reference (virhc/host/reference_optimizer.py)."""
from __future__ import annotations

import numpy as np
import pytest

from virhc.host.reference_optimizer import METHODS, ProjectionOptimizer, rollout
from optimizer_problems import (Bounds, OptimizerDriver, bounded_problems, full_horizon, reference_window,
                                with_lqr_terminal)


def _python(pb, tol, schedule, max_iterations=50):
    mdl = pb.model()
    opt = ProjectionOptimizer.from_guess(mdl, pb.cost(), pb.x0, pb.guess, tolerance=tol, barrier=pb.barrier())
    first, first_iters, second = schedule
    reps = []
    for i in range(max_iterations):
        rep = opt.iterate(METHODS[first if i < first_iters else second])
        reps.append(rep)
        if rep.converged or rep.line_search_failed:
            break
    return opt, reps


def _rel(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(np.max(np.abs(b)), 1e-300))


CASES = [
    ("window 10 Hz N=15 at t=2 s", lambda: reference_window(10, 20, 15), 1e-6, (0, 1, 2)),
    ("window 30 Hz N=15 at t=0", lambda: reference_window(30, 0, 15), 1e-6, (0, 1, 2)),
    ("window 6 Hz N=10 at t=5 s", lambda: reference_window(6, 30, 10), 1e-6, (0, 1, 2)),
    ("full horizon 10 Hz", lambda: full_horizon(10), 1e-6, (1, 2, 2)),
    ("full horizon 6 Hz quasi only", lambda: full_horizon(6), 1e-6, (1, 50, 1)),
] + [
    # Input bounds as barriers, active at the optimum (and one infeasible warm start).
    (f"bounded: {name}", lambda name=name: bounded_problems()[name], 1e-6, (0, 1, 2))
    for name in bounded_problems()
] + [
    # The inputs through 30 ms velocity servos (the realistic plant's), at both rates.
    ("servo 30 ms: window 10 Hz N=15 at t=2 s", lambda: servo_window(10, 20, 15), 1e-6, (0, 1, 2)),
    ("servo 30 ms: window 30 Hz N=15 at t=0", lambda: servo_window(30, 0, 15), 1e-6, (0, 1, 2)),
    # The limited plant's servos: 1.5 m/s, 4 m/s^2 on the servos' own velocity change.
    ("servo 30 ms, speed and acceleration bounds: 30 Hz at t=0", lambda: servo_window(30, 0, 15, bounds=Bounds(
        speed=(1.5, 1.5), accel=(4.0, 4.0))), 1e-6, (0, 1, 2)),
    # CONFIGURE terminal_lqr: a full terminal matrix, the LQR's cost-to-go (alone, and as limited sends it).
    ("terminal LQR cost-to-go: window 10 Hz N=15 at t=2 s", lambda: with_lqr_terminal(reference_window(10, 20, 15)),
     1e-6, (0, 1, 2)),
    ("terminal LQR, servo 30 ms, speed and acceleration bounds: 30 Hz at t=0", lambda: with_lqr_terminal(
        servo_window(30, 0, 15, bounds=Bounds(speed=(1.5, 1.5), accel=(4.0, 4.0)))), 1e-6, (0, 1, 2)),
    # Output costs on the payload position, beside the state cost and instead of it.
    ("output cost: window 10 Hz N=15 at t=2 s", lambda: output_window(10, 20, 15), 1e-6, (0, 1, 2)),
    ("output cost only (Q, P on the string): window 30 Hz N=15 at t=0", lambda: output_window(
        30, 0, 15, output_only=True), 1e-6, (0, 1, 2)),
    ("output cost, quasi only: window 6 Hz N=10 at t=5 s", lambda: output_window(6, 30, 10), 1e-6, (1, 50, 1)),
    ("output cost with speed bounds and servos: 30 Hz at t=0", lambda: output_window(
        30, 0, 15, output_only=True, tau=(0.03, 0.03), bounds=Bounds(speed=(1.5, 1.5))), 1e-6, (0, 1, 2)),
]


def output_window(rate, start, n, output_only=False, tau=None, bounds=None):
    """A window with W = W_N = diag(300, 300) on (xm, ym); ``output_only``: the payload's state weights
    zero (only the output cost sees it)."""
    pb = reference_window(rate, start, n)
    pb.y_weight, pb.y_weight_terminal = (300.0, 300.0), (300.0, 300.0)
    if output_only:
        pb.q, pb.p = pb.q.copy(), pb.p.copy()
        pb.q[:2] = pb.p[:2] = 0.0
    pb.servo_tau, pb.bounds = tau, bounds
    return pb


def servo_window(rate, start, n, tau=(0.03, 0.03), bounds=None):
    pb = reference_window(rate, start, n)
    pb.servo_tau, pb.bounds = tau, bounds
    return pb


@pytest.mark.parametrize("name,make,tol,schedule", CASES, ids=[c[0] for c in CASES])
def test_cpp_matches_python_reference(built, name, make, tol, schedule):
    pb = make()
    py_opt, py_reps = _python(pb, tol, schedule)
    cpp = OptimizerDriver(built).optimize(pb, tol, schedule, max_iterations=50)
    assert cpp["done"] == "ok"
    assert len(cpp["iterations"]) == len(py_reps), "different iteration counts"
    for i, (c, p) in enumerate(zip(cpp["iterations"], py_reps)):
        assert METHODS[c["method"]] == p.method, f"iteration {i}: method"
        assert c["converged"] == p.converged and c["trials"] == p.trials, f"iteration {i}"
        assert c["barrier_lowered"] == p.barrier_lowered and c["eps"] == pytest.approx(p.eps, rel=1e-15)
        assert abs(c["cost"] - p.cost) <= 1e-8 * abs(p.cost), f"iteration {i}: cost {c['cost']} vs {p.cost}"
        assert abs(c["dcost"] - p.dcost) <= 1e-8 * max(abs(p.dcost), 1e-6), f"iteration {i}: dcost"
    assert _rel(cpp["X"], py_opt.traj.X) <= 1e-8
    assert _rel(cpp["U"], py_opt.traj.U) <= 1e-8
    assert py_reps[-1].converged


def test_every_accepted_iterate_is_feasible_and_lowers_the_cost():
    pb = reference_window(10, 20, 15)
    mdl = pb.model()
    opt = ProjectionOptimizer.from_guess(mdl, pb.cost(), pb.x0, pb.guess, tolerance=1e-9)
    previous = opt.J
    for i in range(30):
        rep = opt.iterate("steepest" if i == 0 else "newton")
        if rep.converged:
            break
        assert not rep.line_search_failed
        assert rep.cost < previous
        # Re-simulating the accepted inputs reproduces the trajectory: it is feasible.
        again = rollout(mdl, pb.x0, opt.traj.U)
        assert np.allclose(again.X, opt.traj.X, rtol=0, atol=1e-12)
        previous = rep.cost
    assert rep.converged


def test_full_horizon_converges_to_1e_6_in_cpp(built):
    for rate in (6, 10, 30):
        cpp = OptimizerDriver(built).optimize(full_horizon(rate), 1e-6, (1, 2, 2), max_iterations=100)
        last = cpp["iterations"][-1]
        assert last["converged"] and abs(last["dcost"]) < 1e-6, (rate, last)
        costs = [it["cost"] for it in cpp["iterations"]]
        assert all(b <= a for a, b in zip([cpp["start"]] + costs, costs))

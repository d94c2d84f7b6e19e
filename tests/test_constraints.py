"""Input bounds in the optimizer: relaxed log barriers on the kinematic
inputs' position, speed and acceleration, in C++ (runtime/core/input_barrier.hpp) and in the
Python twin (virhc/host/reference_optimizer.py). docs/constraints.md describes the method.

Parity of whole bounded optimizations is in test_optimizer_parity.py; here: the barrier's
derivatives, that the bounds hold where the unconstrained optimum breaks them, an infeasible
warm start, and closed loops with the bounds on that never need the firmware's clamp.
"""
from __future__ import annotations

import csv
import dataclasses
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from virhc.host.reference_optimizer import METHODS, ProjectionOptimizer, relaxed_log, rollout
from optimizer_problems import Bounds, OptimizerDriver, bounded_problems

ROOT = Path(__file__).resolve().parent.parent
DT = 0.1
# Every bound type at once, and their state: the robot at 0.2 m moving at 0.5 m/s, the string at 1 m.
ALL_BOUNDS = Bounds(umin=(-0.5, 0.3), umax=(0.5, 1.5), speed=(1.5, 1.5), accel=(4.0, 4.0))
X_BASE = np.array([0.25, -0.9, 0.2, 1.0, 0.01, -0.02, 0.5, 0.0])
# u: well inside; within delta of the speed bound (the quadratic part); beyond the speed and the
# acceleration bound (an infeasible iterate); beyond a position bound.
POINTS = {"interior": (0.25, 1.01), "near speed bound": (0.2 + 0.1 * 1.5 * (1 - 0.02 - 0.5e-3), 1.0),
          "beyond speed": (0.42, 0.95), "beyond position": (0.56, 1.0)}


def _cpp_barrier(built, x, u, b: Bounds, eps):
    f = lambda a: np.asarray(a, dtype=float)
    out = OptimizerDriver(built).core.barrier(DT, f(x), f(u), f(b.umin), f(b.umax), f(b.speed), f(b.accel), eps,
                                              b.delta_per_eps, b.margin)
    return out["f"], out["gx"], out["gu"], out["hxx"], out["hxu"], out["huu"]


def test_relaxed_log_is_c2_where_its_pieces_meet():
    delta = 1e-3
    for a, b in zip(relaxed_log(delta * (1 + 1e-12), delta), relaxed_log(delta, delta)):
        assert a == pytest.approx(b, rel=1e-9)
    f0, d10, d20 = relaxed_log(-1.0, delta)  # far outside: finite, pushing back in
    assert np.isfinite(f0) and d10 < 0 and d20 > 0


@pytest.mark.parametrize("point", list(POINTS))
def test_barrier_gradient_and_hessian_against_finite_differences(built, point):
    x, u = X_BASE, np.array(POINTS[point])
    eps = 1e-3
    barrier = ALL_BOUNDS.barrier(DT)
    f, gx, gu, hxx, hxu, huu = _cpp_barrier(built, x, u, ALL_BOUNDS, eps)
    # The twins agree.
    pf, pgx, pgu, phxx, phxu, phuu = barrier.stage(eps, x, u)
    assert f == pytest.approx(pf, rel=1e-12)
    for a, b in ((gx, pgx), (gu, pgu), (hxx, phxx), (hxu, phxu), (huu, phuu)):
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(b).max()))
    # Central differences of the value (gradient) and of the gradient (Hessian), over (x, u).
    z = np.concatenate([x, u])
    grad = np.concatenate([gx, gu])
    hess = np.block([[hxx, hxu], [hxu.T, huu]])

    def value_grad(zz):
        s = barrier.stage(eps, zz[:8], zz[8:])
        return s[0], np.concatenate([s[1], s[2]])

    h = 1e-7
    fd_g = np.zeros(10)
    fd_h = np.zeros((10, 10))
    for j in range(10):
        e = np.zeros(10)
        e[j] = h
        (fp, gp), (fm, gm) = value_grad(z + e), value_grad(z - e)
        fd_g[j] = (fp - fm) / (2 * h)
        fd_h[:, j] = (gp - gm) / (2 * h)
    scale_g, scale_h = max(1.0, np.abs(grad).max()), max(1.0, np.abs(hess).max())
    assert np.allclose(grad, fd_g, rtol=0, atol=1e-6 * scale_g), (grad, fd_g)
    assert np.allclose(hess, fd_h, rtol=0, atol=1e-6 * scale_h)
    assert np.allclose(hess, hess.T)


@pytest.mark.parametrize("name", [n for n in bounded_problems() if "infeasible" not in n])
def test_bounded_optimum_respects_the_bounds_the_unconstrained_one_breaks(built, name):
    pb = bounded_problems()[name]
    barrier = pb.barrier()
    drv = OptimizerDriver(built)
    free = drv.optimize(dataclasses.replace(pb, bounds=None), 1e-6, (0, 1, 2), max_iterations=50)
    assert free["iterations"][-1]["converged"]
    broken = barrier.violation(free["X"], free["U"])
    assert broken > 0.1, f"the unconstrained optimum should break a bound (by {broken:.3f})"
    cpp = drv.optimize(pb, 1e-6, (0, 1, 2), max_iterations=50)
    last = cpp["iterations"][-1]
    assert last["converged"] and last["eps"] == pb.bounds.eps_final
    # Within the bounds, and close to the active one: the margin plus what eps / z keeps free
    # (2.0 to 3.2 % of the bound's scale in these problems).
    assert -0.05 < cpp["violation"] <= 0.0
    assert barrier.violation(cpp["X"], cpp["U"]) == pytest.approx(cpp["violation"], abs=1e-12)


def test_infeasible_warm_start_is_penalized_not_an_error(built):
    pb = bounded_problems()["infeasible warm start 10 Hz"]
    barrier = pb.barrier()
    start = rollout(pb.model(), pb.x0, pb.guess)
    assert barrier.violation(start.X, start.U) > 0.5  # 3 m/s against 1.5
    cpp = OptimizerDriver(built).optimize(pb, 1e-6, (0, 1, 2), max_iterations=50)
    assert cpp["done"] == "ok" and cpp["iterations"][-1]["converged"]
    assert cpp["violation"] <= 0.0
    # Within one barrier weight every accepted step lowers the cost (Armijo).
    its = cpp["iterations"]
    for a, b in zip([{"cost": cpp["start"], "eps": pb.bounds.eps_start}] + its, its):
        if a["eps"] == b["eps"] and not b["converged"] and not b["barrier_lowered"]:
            assert b["cost"] < a["cost"]


def test_every_bounded_iterate_is_a_vi_rollout():
    pb = bounded_problems()["speed 30 Hz N=15 at t=0"]
    mdl = pb.model()
    opt = ProjectionOptimizer.from_guess(mdl, pb.cost(), pb.x0, pb.guess, barrier=pb.barrier())
    for i in range(50):
        rep = opt.iterate(METHODS[0 if i == 0 else 2])
        assert not rep.line_search_failed
        again = rollout(mdl, pb.x0, opt.traj.U)
        assert np.allclose(again.X, opt.traj.X, rtol=0, atol=1e-12)
        if rep.converged:
            break
    assert rep.converged and opt.eps == pb.bounds.eps_final


@pytest.fixture(scope="module")
def bounds_firmware() -> Path:
    """The host firmware with the barriers on by default (the build option VIRHC_INPUT_BARRIERS)."""
    out = Path(os.environ.get("VIRHC_BOUNDS_BUILD_DIR", ROOT / "build-bounds"))
    if not (out / "CMakeCache.txt").is_file():
        subprocess.run(["cmake", "-S", str(ROOT), "-B", str(out), "-G", "Ninja" if shutil.which("ninja") else
                        "Unix Makefiles", "-DCMAKE_BUILD_TYPE=Release", "-DVIRHC_INPUT_BARRIERS=ON"],
                       check=True, capture_output=True)
    proc = subprocess.run(["cmake", "--build", str(out), "-j", "2", "--target", "crane_fw"], capture_output=True,
                          text=True)
    if proc.returncode != 0:
        pytest.fail(f"build failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    return out


def test_host_firmware_with_bounds_never_clamps_on_the_nominal_plant(bounds_firmware, tmp_path, monkeypatch):
    """30 Hz: unconstrained, the first commands ask 3.8 m/s of the 3 m/s robot and are clamped."""
    from virhc.host import protocol as proto
    from virhc.host.experiment import run_one
    from virhc.host.settings import RunSettings

    # VIRHC_FIRMWARE wins over VIRHC_BUILD_DIR (and other tests set it): name this binary itself.
    monkeypatch.setenv("VIRHC_FIRMWARE", str(bounds_firmware / "bin" / "crane_fw"))
    res, _ = run_one(RunSettings(controller="rhc", rate_hz=30.0, horizon=15, scenario="nominal"), "host", tmp_path,
                     progress=False)
    rows = [r for r in csv.DictReader(open(tmp_path / "trace.csv")) if r.get("cmd_flags")]
    assert len(rows) == 300
    assert not any(int(r["cmd_flags"]) & proto.CMD_CLAMPED for r in rows)
    assert max(abs(float(r[k])) for r in rows for k in ("cmd_v_xr",)) <= 3.0 * (1 - 0.02) + 1e-9
    summary = res["summary"]
    assert summary["solver_status"]["converged"] == 300
    assert summary["rms_error_m"] < 0.0095  # 0.87 cm measured (0.77 cm unconstrained with two clamps)

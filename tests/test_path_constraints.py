"""Bounds on force inputs and path constraints c(q, u, prm) <= 0 on the optimizer's plan.

The model declares its path constraints (virhc/codegen/model.py, PathConstraints); codegen emits
c, its Jacobian and its curvature contracted with a weight vector (virhc/codegen/path_constraints.py);
the optimizer keeps them, and the force inputs' ranges, by the same relaxed log barriers as the
kinematic inputs' bounds (runtime/core/path_barrier.hpp, input_barrier.hpp; the Python twin in
virhc/host/reference_optimizer.py). docs/constraints.md describes the method. The shipped case is
the cart-pole's rail |xc| <= 1.8 m (tests/path_problems.py).
"""
from __future__ import annotations

import dataclasses
import re
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from virhc.codegen import MODELS, get_model
from virhc.codegen.api import DiscreteModel
from virhc.codegen.model import PathConstraints
from virhc.models.cartpole import CARTPOLE
from model_firmware_support import configure_model_build
from path_problems import PROBLEMS, CartpoleDriver, cartpole_build_dir, python_optimize

ROOT = Path(__file__).resolve().parent.parent
GEN = ROOT / "generated_c"
DT = 1.0 / 30.0
# The cart-pole's hash before it had the rail: the other facts are what they were.
CARTPOLE_HASH_WITHOUT_RAIL = "590a953080edbe4d"


@pytest.fixture(scope="module")
def cartpole_core() -> CartpoleDriver:
    """The cart-pole's core module (build-cartpole/, only that target)."""
    build = cartpole_build_dir()
    cache = build / "CMakeCache.txt"
    if not cache.is_file() or "VIRHC_MODEL:STRING=cartpole" not in cache.read_text():
        configure_model_build(CARTPOLE, build)
    proc = subprocess.run(["cmake", "--build", str(build), "-j", "2", "--target", "virhc_core_cartpole"],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.fail(f"build failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    return CartpoleDriver(build)


# --- the declaration -----------------------------------------------------------------------
def _rail(q, u, p):
    return ca.vertcat(q[0] - 1.8, -1.8 - q[0])


@pytest.mark.parametrize("kwargs,message", [
    (dict(names=("a",), scales=(1.0, 2.0)), "1 names"),
    (dict(names=("a", "A"), scales=(1.0, 1.0)), "unique"),
    (dict(names=("a b",), scales=(1.0,)), "identifiers"),
    (dict(names=("a",), scales=(0.0,)), "'a': scale must be finite and > 0, got 0.0"),
    (dict(names=("a",), scales=(float("inf"),)), "got inf"),
    (dict(names=(), scales=()), "at least one"),
])
def test_bad_declarations_are_refused_naming_the_value(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        PathConstraints(_rail, **kwargs)


def test_a_function_of_the_wrong_size_is_refused():
    with pytest.raises(ValueError, match=r"2 entries but 1 names \['rail'\]"):
        dataclasses.replace(CARTPOLE, path_constraints=PathConstraints(_rail, ("rail",), (1.0,)))


def test_the_hash_covers_path_constraints_and_is_unchanged_without():
    assert dataclasses.replace(CARTPOLE, path_constraints=None).fingerprint() == CARTPOLE_HASH_WITHOUT_RAIL
    wider = dataclasses.replace(CARTPOLE, path_constraints=PathConstraints(_rail, ("a", "b"), (1.8, 1.0)))
    assert len({CARTPOLE.fingerprint(), wider.fingerprint(), CARTPOLE_HASH_WITHOUT_RAIL}) == 3


@pytest.mark.parametrize("name", sorted(MODELS))
def test_dims_header_counts_the_path_constraints(name):
    model = get_model(name)
    up = name.upper()
    text = (GEN / f"{name}_dims.h").read_text()
    assert re.search(rf"#define {up}_PATH_CONSTRAINTS {model.npc}\b", text)
    functions = re.findall(rf"int {name}_vi_(path_\w+)\(const", (GEN / f"{name}_vi.h").read_text())
    assert functions == (["path_constraint", "path_jacobian", "path_hessian_w"] if model.npc else [])
    if model.npc:
        scales = ", ".join(repr(s) for s in model.path_constraints.scales)
        assert f"#define {up}_PATH_CONSTRAINT_SCALES {{{scales}}}" in text


# --- the emitted derivatives ---------------------------------------------------------------------
def _curved(q, u, p):
    # Nonlinear in q and u and in a parameter: the pole tip's height, and a force-dependent bound.
    return ca.vertcat(p["l"] * ca.cos(q[1]) - 0.45 + 0.1 * q[0] ** 2, u[0] ** 2 / 400.0 + q[0] * u[0] / 50.0 - 1.0)


@pytest.mark.parametrize("model_kind", ["rail", "curved"])
def test_path_derivatives_against_finite_differences(model_kind):
    model = CARTPOLE if model_kind == "rail" else dataclasses.replace(
        CARTPOLE, path_constraints=PathConstraints(_curved, ("tip_low", "force_cart"), (0.1, 1.0)))
    mdl = DiscreteModel(model, DT)
    rng = np.random.default_rng(4)
    h = 1e-6
    for _ in range(5):
        x, u = rng.normal(size=4) * [0.5, 0.3, 1.0, 0.1], rng.normal(size=1) * 10
        wc = rng.normal(size=2)
        cx, cu = mdl.path_jacobian(x, u)
        jac = np.hstack([cx, cu])
        hxx, hxu, huu = mdl.path_hessian_w(x, u, wc)
        hess = np.block([[hxx, hxu], [hxu.T, huu]])
        y = np.r_[x, u]
        fd_j, fd_h = np.zeros((2, 5)), np.zeros((5, 5))
        for j in range(5):
            e = np.zeros(5)
            e[j] = h
            cp, cm = mdl.path_constraint(y[:4] + e[:4], y[4:] + e[4:]), mdl.path_constraint(y[:4] - e[:4], y[4:] - e[4:])
            fd_j[:, j] = (cp - cm) / (2 * h)
            jp = np.hstack(mdl.path_jacobian(y[:4] + e[:4], y[4:] + e[4:]))
            jm = np.hstack(mdl.path_jacobian(y[:4] - e[:4], y[4:] - e[4:]))
            fd_h[:, j] = wc @ (jp - jm) / (2 * h)
        assert np.allclose(jac, fd_j, rtol=0, atol=1e-7 * max(1.0, np.abs(jac).max()))
        assert np.allclose(hess, fd_h, rtol=0, atol=1e-7 * max(1.0, np.abs(hess).max()))
        assert np.allclose(hess, hess.T)
    if model_kind == "rail":
        assert not np.any(hess)  # affine: the barrier's curvature is beta'' g g' alone


# A cart near the rail's end: well inside, within delta of the bound (the quadratic piece), beyond it.
POINTS = {"inside": 1.2, "near the end": 1.8 * (1 - 0.02 - 0.5e-3) , "beyond": 1.85, "beyond the other": -1.9}


@pytest.mark.parametrize("point", list(POINTS))
def test_cpp_path_barrier_matches_the_twin_and_finite_differences(cartpole_core, point):
    eps = 1e-3
    x, u = np.array([POINTS[point], 0.05, 0.3, -0.01]), np.array([3.0])
    pb = PROBLEMS["rail"]
    twin = dataclasses.replace(pb.barrier(), umin=np.array([-np.inf]), umax=np.array([np.inf]), dt=DT)
    out = cartpole_core.core.path_barrier(DT, x, u, eps, 1.0, 0.02)
    pf, pgx, pgu, phxx, phxu, phuu = twin.stage(eps, x, u)
    assert out["f"] == pytest.approx(pf, rel=1e-12)
    for key, b in (("gx", pgx), ("gu", pgu), ("hxx", phxx), ("hxu", phxu), ("huu", phuu)):
        a = np.reshape(out[key], np.shape(b))  # a 4 x 1 or 1 x 1 matrix comes back as a vector
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(b).max())), key
    # Central differences of the twin's gradient give its Hessian.
    h = 1e-7
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        fd = (twin.stage(eps, x + e, u)[1] - twin.stage(eps, x - e, u)[1]) / (2 * h)
        assert np.allclose(phxx[:, j], fd, rtol=0, atol=1e-6 * max(1.0, np.abs(phxx).max()))
    fd_g = (twin.stage_value(eps, x + [h, 0, 0, 0], u) - twin.stage_value(eps, x - [h, 0, 0, 0], u)) / (2 * h)
    assert pgx[0] == pytest.approx(fd_g, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("force", [0.0, 19.5, 21.0, -25.0])
def test_force_bound_derivatives_match_the_twin(cartpole_core, force):
    eps = 1e-3
    x, u = np.array([0.1, 0.02, 0.0, 0.0]), np.array([force])
    pb = PROBLEMS["force"]
    out = cartpole_core.core.barrier(DT, x, u, np.array([-20.0]), np.array([20.0]), np.zeros(1), np.zeros(1), eps,
                                     1.0, 0.02)
    pf, pgx, pgu, phxx, phxu, phuu = pb.barrier().stage(eps, x, u)
    assert out["f"] == pytest.approx(pf, rel=1e-12)
    assert not np.any(out["gx"]) and not np.any(out["hxx"]) and not np.any(out["hxu"])  # a force: u alone
    assert out["gu"] == pytest.approx(pgu, rel=1e-12)
    assert np.ravel(out["huu"]) == pytest.approx(np.ravel(phuu), rel=1e-12)  # 1 x 1 comes back as a vector
    h = 1e-6
    fd = (pb.barrier().stage_value(eps, x, u + h) - pb.barrier().stage_value(eps, x, u - h)) / (2 * h)
    assert pgu[0] == pytest.approx(fd, rel=1e-6)


# --- whole optimizations ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(PROBLEMS))
def test_cpp_matches_python_reference(cartpole_core, name):
    pb = PROBLEMS[name]
    py_opt, py_reps = python_optimize(pb)
    cpp = cartpole_core.optimize(pb)
    assert cpp["done"] == "ok"
    assert len(cpp["iterations"]) == len(py_reps), "different iteration counts"
    for i, (c, p) in enumerate(zip(cpp["iterations"], py_reps)):
        assert c["method"] == ["steepest", "quasi", "newton"].index(p.method), f"iteration {i}: method"
        assert c["converged"] == p.converged and c["trials"] == p.trials, f"iteration {i}"
        assert c["barrier_lowered"] == p.barrier_lowered and c["eps"] == pytest.approx(p.eps, rel=1e-15)
        assert abs(c["cost"] - p.cost) <= 1e-8 * abs(p.cost), f"iteration {i}: cost {c['cost']} vs {p.cost}"
        assert abs(c["dcost"] - p.dcost) <= 1e-8 * max(abs(p.dcost), 1e-6), f"iteration {i}: dcost"
    scale = lambda a: max(np.max(np.abs(a)), 1e-300)
    assert np.max(np.abs(cpp["X"] - py_opt.traj.X)) <= 1e-8 * scale(py_opt.traj.X)
    assert np.max(np.abs(cpp["U"] - py_opt.traj.U)) <= 1e-8 * scale(py_opt.traj.U)
    assert py_reps[-1].converged
    if pb.constrained():
        assert cpp["violation"] == pytest.approx(py_opt.barrier.violation(py_opt.traj.X, py_opt.traj.U), abs=1e-12)


@pytest.mark.parametrize("name,broken_by", [("rail", 0.2), ("force", 1.0), ("rail and force", 2.0)])
def test_constrained_plan_keeps_what_the_unconstrained_one_breaks(cartpole_core, name, broken_by):
    pb = PROBLEMS[name]
    check = pb.checker()
    free = cartpole_core.optimize(dataclasses.replace(pb, force_bounds=False, path=False))
    assert free["iterations"][-1]["converged"]
    assert check.violation(free["X"], free["U"]) > broken_by  # in the bound's scale
    cpp = cartpole_core.optimize(pb)
    last = cpp["iterations"][-1]
    assert last["converged"] and last["eps"] == pytest.approx(1e-4)
    # Every stage's configuration (the plan's x_0..x_{N-1}) on the rail, every force within the motor's.
    if pb.path:
        assert -0.05 < check.path_violation(cpp["X"], cpp["U"]) <= 0.0
        assert np.max(np.abs(cpp["X"][:-1, 0])) <= 1.8
    if pb.force_bounds:
        assert np.max(np.abs(cpp["U"])) <= 20.0
    assert -0.05 < cpp["violation"] <= 0.0


# --- closed loop through the firmware ---------------------------------------------------------------
def test_firmware_rhc_keeps_the_cart_on_the_rail_with_constraints_on():
    """The cart-pole's firmware against its simulated plant, the tip's target ramped from 1.0 m to
    1.9 m (past the rail's end at 1.8 m): with CONFIGURE flags input_bounds the cart stops short
    of the end (1.77 m measured; unconstrained it goes to 1.90 m), every window converging."""
    from model_firmware_support import assert_rhc_converged, assert_safe_run, run_loops, shipped_model_firmware
    from virhc.host import protocol as proto
    from virhc.host.model_loop import ModelLoopSettings

    exe = shipped_model_firmware(CARTPOLE)
    t = np.arange(0.0, 8.0, 1.0 / 30.0)
    points = np.c_[t, 1.0 + 0.9 * np.clip((t - 0.5) / 1.5, 0.0, 1.0)]
    runs = run_loops(CARTPOLE, exe, {
        on: ModelLoopSettings(controller="rhc", rate_hz=30.0, horizon=30, duration_s=6.0, points=points,
                              configure={"flags": proto.CFG_INPUT_BOUNDS if on else 0}) for on in (False, True)})
    for r in runs.values():
        assert_safe_run(CARTPOLE, r, 6.0, 30.0)
        assert_rhc_converged(r)
    assert np.max(runs[False].q_true[:, 0]) > 1.85
    assert 1.7 < np.max(runs[True].q_true[:, 0]) <= 1.8

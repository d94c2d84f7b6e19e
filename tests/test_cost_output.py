"""The cost output y(x, u) and its derivatives: declaration, codegen, compiled C, the stage term.

The model may declare a cost output (virhc/codegen/model.py, CostOutput; default its tracked output);
codegen emits its value, its Jacobians and its curvature contracted with a weight vector
(virhc/codegen/cost_output.py) for every model; the optimizer's output cost 1/2 |y - y_ref|_W^2
(runtime/core/output_cost.hpp, the twin's OutputCost) uses them.
"""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from virhc.codegen import MODELS, get_model
from virhc.codegen.api import DiscreteModel
from virhc.codegen.model import CostOutput
from virhc.host.reference_optimizer import OutputCost
from virhc.models.cartpole import CARTPOLE
from virhc.models.crane import CRANE
from model_cases import CASES, sample_state
from vi_driver import VIDriver

ROOT = Path(__file__).resolve().parent.parent
GEN = ROOT / "generated_c"


def _crane_cost(x, u, p):
    # Nonlinear in the state and in the input: the payload position, the string's angle from the
    # vertical, the robot's step and a product of state and input.
    xm, ym, xr, r = x[0], x[1], x[2], x[3]
    return ca.vertcat(xm, ym, ca.atan2(xm - xr, -ym), (u[0] - xr) ** 2 + 0.1 * r * u[1] + 0.05 * x[6] * u[0])


CRANE_COST = dataclasses.replace(CRANE, cost_output=CostOutput(_crane_cost, ("xm", "ym", "angle", "mixed")))


# --- the declaration -----------------------------------------------------------------------
@pytest.mark.parametrize("names,message", [
    ((), "at least one entry"),
    (("a", "A"), "unique"),
    (("a b",), "identifiers"),
])
def test_bad_declarations_are_refused_naming_the_value(names, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        CostOutput(_crane_cost, names)


def test_a_function_of_the_wrong_size_is_refused_naming_both():
    with pytest.raises(ValueError, match=r"4 entries but 2 names \['a', 'b'\]"):
        dataclasses.replace(CRANE, cost_output=CostOutput(_crane_cost, ("a", "b")))


def test_the_default_is_the_tracked_output_and_the_hash_is_unchanged_without():
    assert CRANE.cost_outputs == CRANE.outputs and CRANE.ny_cost == CRANE.ny
    assert CRANE_COST.cost_outputs == ["xm", "ym", "angle", "mixed"] and CRANE_COST.ny_cost == 4
    # The crane's hash is its generated header's, written before cost outputs existed.
    assert f'"{CRANE.fingerprint()}"' in (GEN / "crane_dims.h").read_text()
    assert CRANE_COST.fingerprint() != CRANE.fingerprint()


def test_the_tuning_takes_output_weights_of_the_cost_outputs_size():
    dataclasses.replace(CRANE_COST, tuning={"y_weight": (1.0, 1.0, 0.0, 0.0)})
    with pytest.raises(ValueError, match=r"tuning y_weight needs 4 finite values >= 0"):
        dataclasses.replace(CRANE_COST, tuning={"y_weight": (1.0, 1.0)})
    with pytest.raises(ValueError, match=r"tuning y_weight_terminal needs 2 finite values >= 0"):
        dataclasses.replace(CRANE, tuning={"y_weight_terminal": (1.0, -1.0)})


@pytest.mark.parametrize("name", sorted(MODELS))
def test_every_dims_header_sizes_the_cost_output_and_its_functions_come_last(name):
    model = get_model(name)
    up = name.upper()
    text = (GEN / f"{name}_dims.h").read_text()
    assert re.search(rf"#define {up}_NYC {model.ny_cost}\b", text)
    names = ", ".join(f'"{n}"' for n in model.cost_outputs)
    assert f"#define {up}_COST_OUTPUT_NAMES {{{names}}}" in text
    functions = re.findall(rf"int {name}_vi_(\w+)\(const casadi_real", (GEN / f"{name}_vi.h").read_text())
    assert functions[-3:] == ["cost_output", "cost_jacobian", "cost_hessian_w"]


# --- the derivatives -----------------------------------------------------------------------
def _fd_check(mdl: DiscreteModel, x, u, wy, h=1e-6):
    nx, nu = mdl.nx, mdl.nu
    yx, yu = mdl.cost_jacobian(x, u)
    hxx, hxu, huu = mdl.cost_hessian_w(x, u, wy)
    jac, hess = np.hstack([yx, yu]), np.block([[hxx, hxu], [hxu.T, huu]])
    z = np.r_[x, u]
    fd_j, fd_h = np.zeros_like(jac), np.zeros_like(hess)
    for j in range(nx + nu):
        e = np.zeros(nx + nu)
        e[j] = h
        zp, zm = z + e, z - e
        fd_j[:, j] = (mdl.cost_output(zp[:nx], zp[nx:]) - mdl.cost_output(zm[:nx], zm[nx:])) / (2 * h)
        jp, jm = np.hstack(mdl.cost_jacobian(zp[:nx], zp[nx:])), np.hstack(mdl.cost_jacobian(zm[:nx], zm[nx:]))
        fd_h[:, j] = wy @ (jp - jm) / (2 * h)
    assert np.allclose(jac, fd_j, rtol=0, atol=1e-7 * max(1.0, np.abs(jac).max()))
    assert np.allclose(hess, fd_h, rtol=0, atol=1e-7 * max(1.0, np.abs(hess).max()))
    assert np.allclose(hess, hess.T, rtol=0, atol=1e-14)
    return hess


def test_a_nonlinear_input_dependent_cost_output_against_finite_differences():
    mdl = DiscreteModel(CRANE_COST, 0.1)
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = np.array([0.1, -0.8, 0.0, 0.8]) + rng.normal(size=4) * 0.05
        x = np.r_[q, rng.normal(size=2) * 0.1, rng.normal(size=2) * 0.2]
        u = q[2:] + rng.normal(size=2) * 0.05
        hess = _fd_check(mdl, x, u, rng.normal(size=4))
        assert np.any(hess[8:, 8:]) and np.any(hess[:8, 8:])  # the input's curvature is there


@pytest.mark.parametrize("name", sorted(MODELS))
def test_the_default_cost_output_is_the_tracked_output_with_its_derivatives(name):
    model = get_model(name)
    mdl = DiscreteModel(model, 0.1)
    rng = np.random.default_rng(6)
    for _ in range(3):
        x, u = sample_state(CASES[name], mdl, rng)
        assert np.array_equal(mdl.cost_output(x, u), mdl.output(x[:mdl.nq]))
        _fd_check(mdl, x, u, rng.normal(size=mdl.nyc))


# --- the compiled C ------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(MODELS))
def test_compiled_cost_functions_match_casadi(built, name):
    drv = VIDriver(built, name)
    mdl = DiscreteModel(get_model(name), 0.1)
    rng = np.random.default_rng(7)
    for _ in range(50):
        x, u = sample_state(CASES[name], mdl, rng)
        wy = rng.normal(size=mdl.nyc)
        pairs = [(drv.numbers("cost_output", x, u, mdl.prm), mdl.cost_output(x, u)),
                 (drv.numbers("cost_jacobian", x, u, mdl.prm),
                  np.concatenate([np.ravel(m, order="F") for m in mdl.cost_jacobian(x, u)])),
                 (drv.numbers("cost_hessian_w", x, u, wy, mdl.prm),
                  np.concatenate([np.ravel(m, order="F") for m in mdl.cost_hessian_w(x, u, wy)]))]
        for c_val, py_val in pairs:
            assert np.allclose(c_val, py_val, rtol=1e-13, atol=1e-13)


# --- the stage term, C++ against the twin ---------------------------------------------------
@pytest.mark.parametrize("exact", [False, True])
def test_cpp_output_cost_matches_the_twin(built, exact):
    from optimizer_problems import OptimizerDriver

    core = OptimizerDriver(built).core
    mdl = DiscreteModel(CRANE, 0.1)
    rng = np.random.default_rng(8)
    w = np.array([300.0, 50.0])
    twin = OutputCost(mdl, w, w)
    for _ in range(5):
        x, u = sample_state(CASES["crane"], mdl, rng)
        xr, ur = sample_state(CASES["crane"], mdl, rng)
        got = core.output_cost(0.1, x, u, xr, ur, w, exact)
        f, gx, gu, hxx, hxu, huu = twin.stage(w, x, u, xr, ur, exact)
        e = mdl.output(x[:4]) - mdl.output(xr[:4])
        assert got["f"] == pytest.approx(0.5 * e @ (w * e), rel=1e-14) == f
        for key, value in (("gx", gx), ("gu", gu), ("hxx", hxx), ("hxu", hxu), ("huu", huu)):
            assert np.allclose(got[key], value, rtol=1e-14, atol=1e-14), key
        assert got["gx"][:2] == pytest.approx(w * e, rel=1e-14)  # y = (xm, ym): the gradient is W e


def test_cpp_output_cost_is_zero_without_weights(built):
    from optimizer_problems import OptimizerDriver

    core = OptimizerDriver(built).core
    x = np.array([0.1, -0.8, 0.0, 0.8, 0.01, 0.02, 0.1, 0.0])
    got = core.output_cost(0.1, x, x[2:4], np.zeros(8), np.zeros(2), np.zeros(2), True)
    assert got["f"] == 0.0 and not np.any(got["gx"]) and not np.any(got["hxx"])

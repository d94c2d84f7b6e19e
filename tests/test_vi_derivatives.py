"""Exact derivatives of the VI step against central finite differences."""
from __future__ import annotations

import numpy as np
import pytest

from virhc import codegen
from model_cases import CASES, sample_state

MODELS = ["crane", "pendcart", "crane3d", "cartpole"]


def _central(fun, y, eps):
    cols = []
    for i in range(y.size):
        e = np.zeros_like(y)
        e[i] = eps
        cols.append((fun(y + e) - fun(y - e)) / (2 * eps))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("dt", [0.1, 1 / 30])
def test_linearization_matches_finite_differences(model, dt):
    mdl = codegen.load_model(model, dt=dt)
    rng = np.random.default_rng(5)
    for _ in range(10):
        x, u = sample_state(CASES[model], mdl, rng)
        a, b = mdl.linearize(x, u)
        a_fd = _central(lambda xx: mdl.step(xx, u), x, 1e-6)
        b_fd = _central(lambda uu: mdl.step(x, uu), u, 1e-6)
        scale = max(1.0, np.abs(a).max(), np.abs(b).max())
        assert np.abs(a - a_fd).max() <= 1e-6 * scale
        assert np.abs(b - b_fd).max() <= 1e-6 * scale


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("dt", [0.1, 1 / 30])
def test_second_order_terms_match_finite_differences(model, dt):
    mdl = codegen.load_model(model, dt=dt)
    rng = np.random.default_rng(6)
    for _ in range(10):
        x, u = sample_state(CASES[model], mdl, rng)
        z = rng.normal(0, 1, mdl.nx)
        hxx, hxu, huu = mdl.hessian_z(x, u, z)
        # d/dy of the gradient (A^T z, B^T z) of z^T f.
        gx = lambda xx, uu: mdl.linearize(xx, uu)[0].T @ z
        gu = lambda xx, uu: mdl.linearize(xx, uu)[1].T @ z
        hxx_fd = _central(lambda xx: gx(xx, u), x, 1e-5)
        hxu_fd = _central(lambda uu: gx(x, uu), u, 1e-5)
        huu_fd = _central(lambda uu: gu(x, uu), u, 1e-5)
        scale = max(1.0, np.abs(hxx).max(), np.abs(huu).max())
        assert np.abs(hxx - hxx_fd).max() <= 1e-6 * scale
        assert np.abs(hxu - hxu_fd).max() <= 1e-6 * scale
        assert np.abs(huu - huu_fd).max() <= 1e-6 * scale
        assert np.allclose(hxx, hxx.T, atol=1e-12 * scale) and np.allclose(huu, huu.T, atol=1e-12 * scale)


def test_derivatives_accept_the_converged_solution_without_resolving():
    mdl = codegen.load_model("crane", dt=0.1)
    x, u = sample_state(CASES["crane"], mdl, np.random.default_rng(1))
    w, iterations = mdl.solve(x, u)
    assert 1 <= iterations <= codegen.NEWTON_MAX_ITER
    a1, b1 = mdl.linearize(x, u, w)
    a2, b2 = mdl.linearize(x, u)
    assert np.array_equal(a1, a2) and np.array_equal(b1, b2)

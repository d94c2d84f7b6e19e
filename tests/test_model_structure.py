"""The structure a model's step declares to the runtime (``<model>_dims.h``), which the Riccati
kernels of runtime/core/riccati.cpp rely on to skip exact zeros:

* ``KINEMATIC_ROWS_SEPARATE``: rows q_kin,i and v_i of (A, B) are nonzero only in A's columns
  q_kin,i, v_i and B's column i (x_kin,i+ = u_i, v_i+ = (u_i - q_kin,i) / dt);
* ``VELOCITY_COLUMNS_ZERO``: A's columns of the kinematic velocities are zero.

The generator decides them symbolically (virhc/codegen/emit.py); here they are held against the
linearization evaluated at random points, and the decision against steps that break them.
"""
from __future__ import annotations

import re
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from conftest import ROOT
from virhc import codegen
from virhc.codegen import emit

MODELS = ["crane", "pendcart", "crane3d", "cartpole"]


def _macro(model: str, name: str) -> int:
    text = (ROOT / "generated_c" / f"{model}_dims.h").read_text()
    return int(re.search(rf"#define {model.upper()}_{name} (\S+)", text).group(1))


@pytest.mark.parametrize("model", MODELS)
def test_every_shipped_model_declares_both_and_its_linearization_has_them(model):
    assert _macro(model, "KINEMATIC_ROWS_SEPARATE") == 1 and _macro(model, "VELOCITY_COLUMNS_ZERO") == 1
    dm = codegen.load_model(model, dt=0.1)
    nd, nk, nx, nu = dm.model.nd, dm.model.nk, dm.nx, dm.nu
    rng = np.random.default_rng(7)
    x0 = dm.rest_state(dm.rest_configuration())
    checked = 0
    for _ in range(5):
        x = np.asarray(x0, dtype=float) + 0.05 * rng.standard_normal(nx)
        u = np.concatenate([x[nd:nd + nk] + 0.02 * rng.standard_normal(nk), 0.1 * rng.standard_normal(nu - nk)])
        try:
            a, b = dm.linearize(x, u)
        except codegen.VIStepError:
            continue
        a, b = np.asarray(a), np.asarray(b)
        checked += 1
        assert np.all(a[:, 2 * nd + nk:] == 0.0), "a column of a kinematic velocity is not zero"
        for i in range(nk):
            for row in (nd + i, nd + nk + nd + i):
                others = [c for c in range(nx) if c not in (nd + i, nd + nk + nd + i)]
                assert np.all(a[row, others] == 0.0) and np.all(np.delete(b[row], i) == 0.0), (model, row)
    assert checked >= 3, f"only {checked} of 5 random points had a VI solution"


def _step_with(a_of, nd=1, nk=1):
    """A fake step whose linearize returns A = a_of(x) (B = the kinematic identity)."""
    nx, nu = 2 * nd + 2 * nk, nk
    x, u, w, prm = (ca.SX.sym(n, k) for n, k in (("x", nx), ("u", nu), ("w", 1), ("prm", 1)))
    b = ca.SX.zeros(nx, nu)
    b[nd, 0] = 1
    fn = ca.Function("linearize", [x, u, w, prm], [a_of(x), b], ["x", "u", "w", "prm"], ["A", "B"])
    return SimpleNamespace(dims=SimpleNamespace(nd=nd, nk=nk, nx=nx, nu=nu), linearize=fn)


def test_the_generator_says_no_when_a_step_breaks_them():
    def separate(x):
        a = ca.SX.zeros(4, 4)
        a[0, 0], a[0, 1], a[2, 0], a[1, 1], a[3, 1] = x[1], 1, ca.sin(x[0]), 1, -10
        return a

    def coupled(x):  # the kinematic row reads the dynamic configuration
        a = separate(x)
        a[1, 0] = x[0]
        return a

    def reads_velocity(x):
        a = separate(x)
        a[0, 3] = 0.5
        return a

    assert emit.kinematic_rows_separate(_step_with(separate)) and emit.velocity_columns_zero(_step_with(separate))
    assert not emit.kinematic_rows_separate(_step_with(coupled))
    assert not emit.velocity_columns_zero(_step_with(reads_velocity))

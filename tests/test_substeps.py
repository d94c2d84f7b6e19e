"""K VI steps per control interval: the chained map's derivatives, its C++ / Python parity, K = 1."""
from __future__ import annotations

import numpy as np
import pytest

from virhc import codegen
from virhc.codegen.substeps import SubstepModel
from virhc.host import core_binding
from model_cases import CASES, sample_state
from optimizer_problems import Bounds, OptimizerDriver, reference_window
from virhc.host.reference_optimizer import METHODS, ProjectionOptimizer

MODELS = ["crane", "pendcart", "crane3d", "cartpole"]


def _central(fun, y, eps):
    cols = []
    for i in range(y.size):
        e = np.zeros_like(y)
        e[i] = eps
        cols.append((fun(y + e) - fun(y - e)) / (2 * eps))
    return np.stack(cols, axis=-1)


def _substep_model(model, dt, k):
    return SubstepModel(codegen.load_model(model, dt=dt / k), k)


def _check_derivatives(step, lin, hes, x, u, z, tol=1e-6):
    """``lin(x, u) -> (A, B)`` and ``hes(x, u, z)`` against central differences of ``step``."""
    a, b = lin(x, u)
    a_fd = _central(lambda xx: step(xx, u), x, 1e-6)
    b_fd = _central(lambda uu: step(x, uu), u, 1e-6)
    scale = max(1.0, np.abs(a).max(), np.abs(b).max())
    assert np.abs(a - a_fd).max() <= tol * scale
    assert np.abs(b - b_fd).max() <= tol * scale
    hxx, hxu, huu = hes(x, u, z)
    gx = lambda xx, uu: lin(xx, uu)[0].T @ z
    gu = lambda xx, uu: lin(xx, uu)[1].T @ z
    hxx_fd = _central(lambda xx: gx(xx, u), x, 1e-5)
    hxu_fd = _central(lambda uu: gx(x, uu), u, 1e-5)
    huu_fd = _central(lambda uu: gu(x, uu), u, 1e-5)
    scale = max(1.0, np.abs(hxx).max(), np.abs(huu).max())
    assert np.abs(hxx - hxx_fd).max() <= tol * scale
    assert np.abs(hxu - hxu_fd).max() <= tol * scale
    assert np.abs(huu - huu_fd).max() <= tol * scale
    assert np.allclose(hxx, hxx.T, atol=1e-12 * scale) and np.allclose(huu, huu.T, atol=1e-12 * scale)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("k", [1, 2, 4])
def test_python_chained_derivatives_match_finite_differences(model, k):
    mdl = _substep_model(model, 0.1, k)
    rng = np.random.default_rng(11)
    for _ in range(4):
        x, u = sample_state(CASES[model], mdl, rng)
        z = rng.normal(0, 1, mdl.nx)
        _check_derivatives(mdl.step, lambda xx, uu: mdl.linearize(xx, uu),
                           lambda xx, uu, zz: mdl.hessian_z(xx, uu, zz), x, u, z)


@pytest.fixture(scope="module")
def core(built):
    return core_binding.load("crane", built)


def _interval(core, dt, x, u, z, k):
    f = lambda a: np.ascontiguousarray(a, dtype=float)
    out = core.vi_interval(dt, f(x), f(u), f(z), k)
    assert out["status"] == "ok", out
    return out


@pytest.mark.parametrize("k", [1, 2, 4])
def test_cpp_chained_derivatives_match_finite_differences(core, k):
    dt = 0.1
    mdl = _substep_model("crane", dt, k)
    rng = np.random.default_rng(12)
    z0 = np.zeros(mdl.nx)
    step = lambda xx, uu: _interval(core, dt, xx, uu, z0, k)["x_next"]
    lin = lambda xx, uu: (lambda o: (o["A"], o["B"]))(_interval(core, dt, xx, uu, z0, k))
    hes = lambda xx, uu, zz: (lambda o: (o["Hxx"], o["Hxu"], o["Huu"]))(_interval(core, dt, xx, uu, zz, k))
    for _ in range(4):
        x, u = sample_state(CASES["crane"], mdl, rng)
        z = rng.normal(0, 1, mdl.nx)
        _check_derivatives(step, lin, hes, x, u, z)


@pytest.mark.parametrize("k", [2, 4, 8])
def test_cpp_chained_map_matches_the_python_twin(core, k):
    dt = 1 / 6
    mdl = _substep_model("crane", dt, k)
    rng = np.random.default_rng(13)
    for _ in range(4):
        x, u = sample_state(CASES["crane"], mdl, rng)
        z = rng.normal(0, 1, mdl.nx)
        out = _interval(core, dt, x, u, z, k)
        w, _ = mdl.solve(x, u)
        assert np.abs(out["w"].reshape(-1) - w).max() <= 1e-10
        assert np.abs(out["x_next"] - mdl.state(x, u, w)).max() <= 1e-10
        a, b = mdl.linearize(x, u, w)
        hxx, hxu, huu = mdl.hessian_z(x, u, z, w)
        for cpp, py in [(out["A"], a), (out["B"], b), (out["Hxx"], hxx), (out["Hxu"], hxu), (out["Huu"], huu)]:
            assert np.abs(cpp - py).max() <= 1e-9 * max(1.0, np.abs(py).max())


def test_one_substep_is_the_single_vi_step(core):
    """K = 1 is the VI step itself (the chaining is skipped, not applied with identities)."""
    mdl = codegen.load_model("crane", dt=0.1)
    rng = np.random.default_rng(14)
    x, u = sample_state(CASES["crane"], mdl, rng)
    z = rng.normal(0, 1, mdl.nx)
    vi = core_binding.load_vi("crane")
    prm = np.ascontiguousarray(mdl.prm)
    out = _interval(core, 0.1, x, u, z, 1)
    st, _, x_next, _ = vi.step(np.ascontiguousarray(x), np.ascontiguousarray(u), prm)
    assert np.array_equal(out["x_next"], x_next)
    w = np.ascontiguousarray(out["w"].reshape(-1))
    a, b = vi.linearize(np.ascontiguousarray(x), np.ascontiguousarray(u), w, prm)
    assert np.array_equal(out["A"], a) and np.array_equal(out["B"], b)


def test_composed_map_keeps_the_kinematic_velocity_columns_zero(core):
    """The reduced Riccati step needs A's kinematic-velocity columns zero for the composed map too."""
    mdl = _substep_model("crane", 0.1, 4)
    x, u = sample_state(CASES["crane"], mdl, np.random.default_rng(15))
    out = _interval(core, 0.1, x, u, np.zeros(mdl.nx), 4)
    assert out["velocity_free"]
    v_cols = mdl.nq + mdl.model.nd + np.arange(mdl.model.nk)
    assert np.all(out["A"][:, v_cols] == 0.0)
    # ... and a velocity in x does not move the interval's end (the finite differences agree).
    x2 = x.copy()
    x2[v_cols] += 0.3
    assert np.array_equal(_interval(core, 0.1, x2, u, np.zeros(mdl.nx), 4)["x_next"], out["x_next"])


def test_substeps_out_of_range_are_refused(core):
    x, u = sample_state(CASES["crane"], codegen.load_model("crane", dt=0.1), np.random.default_rng(16))
    for k in (0, core.max_substeps + 1):
        with pytest.raises(ValueError, match="substeps"):
            core.vi_interval(0.1, x, u, np.zeros(8), k)


def _substep_window(rate, start, n, k, bounds=None):
    pb = reference_window(rate, start, n)
    pb.substeps, pb.bounds = k, bounds
    pb.x0 = pb.model().rest_state(pb.xref[0, :4])  # at rest for a step of dt / k
    return pb


@pytest.mark.parametrize("name,make", [
    ("K=4 at 2 Hz N=10 at t=2 s", lambda: _substep_window(2, 4, 10, 4)),
    ("K=2 at 6 Hz N=12 at t=0, speed bounds", lambda: _substep_window(6, 0, 12, 2, Bounds(speed=(1.5, 1.5)))),
], ids=["k4-2hz", "k2-6hz-bounds"])
def test_cpp_optimizer_with_substeps_matches_the_python_twin(built, name, make):
    """The optimizer over the chained map: C++ and the Python reference take the same iterations."""
    pb = make()
    opt = ProjectionOptimizer.from_guess(pb.model(), pb.cost(), pb.x0, pb.guess, tolerance=1e-6,
                                         barrier=pb.barrier())
    reps = []
    for i in range(50):
        rep = opt.iterate(METHODS[0 if i < 1 else 2])
        reps.append(rep)
        if rep.converged or rep.line_search_failed:
            break
    cpp = OptimizerDriver(built).optimize(pb, 1e-6, (0, 1, 2), max_iterations=50)
    assert cpp["done"] == "ok" and reps[-1].converged
    assert len(cpp["iterations"]) == len(reps)
    for c, p in zip(cpp["iterations"], reps):
        assert METHODS[c["method"]] == p.method and c["trials"] == p.trials
        assert abs(c["cost"] - p.cost) <= 1e-8 * abs(p.cost)
    scale = np.abs(opt.traj.X).max()
    assert np.abs(cpp["X"] - opt.traj.X).max() <= 1e-8 * scale
    assert np.abs(cpp["U"] - opt.traj.U).max() <= 1e-8 * scale


def test_run_file_substeps_auto_and_refusals():
    from virhc.host.run_config import ConfigError, request_from_config

    req = request_from_config({"model": "crane", "rate_hz": 2.0, "substeps": "auto"})
    assert req.settings.configure["substeps"] == 4  # the crane at 2 Hz: 3 substeps are 5.6 mm off
    assert request_from_config({"model": "crane", "rate_hz": 10.0, "substeps": "auto"}).settings.configure[
        "substeps"] == 1
    assert request_from_config({"model": "crane", "substeps": 3}).settings.configure["substeps"] == 3
    for bad in (0, "two", 1.5, 256):
        with pytest.raises(ConfigError, match="substeps"):
            request_from_config({"model": "crane", "substeps": bad})


def test_cli_substeps_argument():
    import argparse

    from virhc.host.arg_types import substeps

    assert substeps("auto") == "auto" and substeps("4") == 4
    for bad in ("0", "x", "300"):
        with pytest.raises(argparse.ArgumentTypeError, match=bad):
            substeps(bad)


def test_auto_refuses_naming_the_best_when_no_k_is_accurate_enough():
    from virhc.host import substeps_auto

    model = codegen.get_model("crane")
    with pytest.raises(ValueError, match=r"no K in 1\.\.2 .*\(K = 2 comes closest"):
        substeps_auto.choose_substeps(model, 2.0, 10, dict(model.params),
                                      [p.default for p in model.reference_defaults.values()], max_substeps=2)

"""The binding's own contract (virhc/host/core_binding.py, runtime/python): how it is found, what it
refuses, and that its optimizer runs the core's one solve loop (schedule, cap, status)."""
from __future__ import annotations

import numpy as np
import pytest

from virhc.host import core_binding, protocol as proto
from optimizer_problems import OptimizerDriver, reference_window


def test_a_missing_module_names_the_target_that_builds_it(tmp_path):
    # A name no test loads (a loaded module is reused, whatever tree is asked for).
    with pytest.raises(core_binding.BindingNotBuilt, match=r"--target virhc_core_nosuch.*VIRHC_MODEL=nosuch"):
        core_binding.load("nosuch", tmp_path)


def test_a_module_loaded_from_one_tree_is_not_passed_off_as_anothers(built, tmp_path):
    core_binding.load("crane", built)
    with pytest.raises(RuntimeError, match="already loaded"):
        core_binding.load("crane", tmp_path)


def test_the_core_module_is_this_builds_model(built):
    core = core_binding.load("crane", built)
    assert core.model == "crane" and core.vi.model == "crane"
    assert (core.vi.nx, core.vi.nu) == (8, 2)
    assert core_binding.load_vi("cartpole", built).model == "cartpole"


def test_wrong_sizes_are_refused_not_read_past(built):
    core = core_binding.load("crane", built)
    with pytest.raises(ValueError, match="x: expected 8 numbers, got 7"):
        core.vi.step(np.zeros(7), np.zeros(2), np.ones(core.vi.nprm))
    pb = reference_window(10, 0, 5)
    with pytest.raises(ValueError, match="guess"):
        core.optimize(pb.dt, pb.x0, pb.q, pb.r, pb.p, pb.xref, pb.uref, pb.guess[:-1], 1e-6)


def test_the_iteration_cap_and_schedule_are_the_solve_loops(built):
    pb = reference_window(10, 0, 15)
    drv = OptimizerDriver(built)
    capped = drv.optimize(pb, 1e-12, (0, 1, 2), max_iterations=2)
    # The first iteration is steepest as scheduled (a later one may fall back from Newton).
    assert len(capped["iterations"]) == 2 and capped["iterations"][0]["method"] == 0
    assert capped["status"] == int(proto.SolverStatus.BUDGET)
    free = drv.optimize(pb, 1e-6, (0, 1, 2), max_iterations=50)
    assert free["status"] == int(proto.SolverStatus.CONVERGED) and free["iterations"][-1]["converged"]
    assert [it["iteration"] for it in free["iterations"]] == list(range(len(free["iterations"])))

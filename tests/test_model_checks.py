"""A model that cannot work is refused at generation, by the entries a user runs (`virhc
codegen --model FILE.py`, `virhc build --model FILE.py`, `virhc run --model FILE.py`), with a
message that names the culprit and no traceback; what it leaves unlimited is a warning.

The model files are in tests/models/defects/, one defect each (virhc/codegen/model_checks.py
and MechanicalModel's own checks)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from virhc.codegen.model_checks import check_model
from virhc.models import MODELS, load_model_file

ROOT = Path(__file__).resolve().parent.parent
DEFECTS = ROOT / "tests" / "models" / "defects"

REFUSED = {
    "redundant_constraint": r"constraint 1 (entry 1 of constraints(q, p), counted from 0) is redundant",
    "rest_beyond_limit": r"the rest output (rest_output) y = [0, 0] needs input 'r' at 1 m, outside its limits "
                         r"[0.3, 0.8]",
    "start_outside_range": "the built-in reference's start (builtin_reference at t = 0) puts output 'ym' at -0.6 m, "
                           "outside its output_range [-0.45, 0.65]",
    "long_name": "model name 'crane_with_a_long_name' has 22 characters, more than the 16 INFO's model_name "
                 "carries",
    "limits_reversed": "limits of input 'r' need min < max, got [1.2, 0.3]",
}


def _virhc(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "virhc", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=300)


def _assert_refused(proc: subprocess.CompletedProcess, message: str) -> None:
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    assert message in proc.stderr, proc.stderr
    assert proc.stderr.lstrip().splitlines()[-1].startswith("error: "), proc.stderr


@pytest.mark.parametrize("defect", sorted(REFUSED))
def test_codegen_refuses_the_model_naming_the_culprit(defect, tmp_path):
    out = tmp_path / "gen"
    _assert_refused(_virhc("codegen", "--model", str(DEFECTS / f"{defect}.py"), "--out", str(out)), REFUSED[defect])
    assert not out.exists() or not any(out.iterdir())  # nothing generated from it


@pytest.mark.parametrize("defect", ["redundant_constraint", "long_name", "limits_reversed"])
def test_build_refuses_the_model_before_building(defect):
    model_file = DEFECTS / f"{defect}.py"
    _assert_refused(_virhc("build", "--model", str(model_file)), REFUSED[defect])
    # No tree is left behind for a model refused at generation.
    assert not list(ROOT.glob("build-crane_twice*")), "a refused model left its build tree"


def test_run_refuses_a_name_longer_than_info_carries(tmp_path):
    _assert_refused(_virhc("run", "--model", str(DEFECTS / "long_name.py"), "--out", str(tmp_path / "run"),
                           "--no-progress"), REFUSED["long_name"])


def test_a_missing_limit_is_a_warning_naming_the_input(tmp_path):
    proc = _virhc("codegen", "--model", str(DEFECTS / "missing_limit.py"), "--out", str(tmp_path / "gen"))
    assert proc.returncode == 0, proc.stderr
    assert ("warning: model 'crane_free_winch': input 'r' has no limits: its position range and speed are "
            "unlimited") in proc.stderr
    assert "'xr'" not in proc.stderr  # the rail has its limits
    assert (tmp_path / "gen" / "crane_free_winch_vi.c").is_file()


def test_a_partial_limit_warns_of_what_it_leaves_out():
    import dataclasses

    from virhc.codegen.model import KinematicLimits

    crane = MODELS["crane"]
    m = dataclasses.replace(crane, name="crane_slack", limits={**crane.limits, "xr": KinematicLimits(min=-1.0, max=1.0)})
    assert check_model(m) == ["model 'crane_slack': input 'xr' has no speed limit: unlimited"]


def test_a_model_without_constraints_or_forces_generates_and_steps(tmp_path):
    proc = _virhc("codegen", "--model", str(DEFECTS / "no_constraints.py"), "--out", str(tmp_path / "gen"))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # its one input is limited: nothing to warn about
    from virhc.codegen.api import DiscreteModel

    model = load_model_file(DEFECTS / "no_constraints.py")
    assert model.n_constraints() == 0
    dm = DiscreteModel(model, 0.05)
    x = dm.state_from_continuous([0.1, 0.0], [0.0, 0.0])
    x1 = dm.step(x, [0.0])
    # Undamped, unforced: the pendulum swings back towards hanging down.
    assert np.all(np.isfinite(x1)) and x1[0] < 0.1


def test_no_constraints_hashes_as_an_empty_constraint():
    import dataclasses

    import casadi as ca

    model = load_model_file(DEFECTS / "no_constraints.py")
    explicit = dataclasses.replace(model, constraints=lambda q, p: ca.SX(0, 1),
                                   forces=lambda q, qd, p: ca.SX.zeros(1))
    assert model.fingerprint() == explicit.fingerprint()


def test_force_inputs_without_forces_are_refused():
    import dataclasses

    cartpole = MODELS["cartpole"]
    with pytest.raises(ValueError, match=r"force inputs \['F'\] need forces"):
        dataclasses.replace(cartpole, name="cartpole_idle", forces=None)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_every_shipped_model_passes_the_checks_without_warnings(name):
    assert check_model(MODELS[name]) == []


def test_the_user_model_of_the_guide_passes_the_checks():
    assert check_model(load_model_file(ROOT / "tests" / "models" / "double_pendulum_cart.py")) == []


def test_a_constraint_on_the_inputs_alone_is_refused_where_the_system_rests():
    # The robot held at xr = 0: independent of the string constraint in q, but with no gradient
    # in the payload's configurations, so the integrator's multiplier for it has no equation.
    # The reference map still solves (the robot rests at 0), so the check at its solution is
    # what names it.
    import dataclasses

    import casadi as ca

    crane = MODELS["crane"]
    string = crane.constraints
    m = dataclasses.replace(crane, name="crane_fixed_xr",
                            constraints=lambda q, p: ca.vertcat(string(q, p), q[2]))
    with pytest.raises(ValueError, match=r"constraint 1 \(entry 1 of constraints\(q, p\), counted from 0\) is "
                                         r"redundant: at the reference configuration of the rest output .* its "
                                         r"gradient in the dynamic configurations \['xm', 'ym'\]"):
        check_model(m)


def test_an_output_the_others_fix_is_refused_naming_it():
    import dataclasses

    import casadi as ca

    crane = MODELS["crane"]
    m = dataclasses.replace(crane, name="crane_xm_twice", output=lambda q, p: ca.vertcat(q[0], q[1], 2.0 * q[0]),
                            output_names=("xm", "ym", "xm2"), output_range={},
                            rest_output=lambda p: ca.vertcat(0.0, p["h0"] - 1.0, 0.0),
                            reference_guess=lambda y, p: ca.vertcat(y[0], y[1], y[0], p["h0"] - y[1]),
                            builtin_reference=None, reference_params={})
    with pytest.raises(ValueError, match=r"output 'xm2' cannot move independently at the reference guess"):
        check_model(m)

"""The controller facts a model description carries (limits, measured set, output,
reference map, rest, bounds, units), their Python evaluation and the fingerprint."""
from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

from virhc import codegen
from virhc.codegen.emit import dims_header
from virhc.codegen.model import KinematicLimits, MechanicalModel
from virhc.codegen.vi import build_vi
from model_cases import CASES, crane_inverse_kinematics

MODELS = ["crane", "pendcart", "crane3d"]


def _minimal(**overrides) -> MechanicalModel:
    """A point mass on a spring, with a kinematic anchor: only the required fields."""
    fields = dict(
        name="spring", dynamic=("x",), kinematic=("a",), params={"k": 2.0, "m": 0.5},
        lagrangian=lambda q, qd, p: 0.5 * p["m"] * qd[0] ** 2 - 0.5 * p["k"] * (q[0] - q[1]) ** 2,
        constraints=lambda q, p: ca.SX(0, 1),
        forces=lambda q, qd, p: ca.SX.zeros(1))
    fields.update(overrides)
    return MechanicalModel(**fields)


# --- the reference map -------------------------------------------------------------
@pytest.mark.parametrize("dt", [0.1, 1 / 30])
def test_crane_reference_map_is_the_closed_form_inverse_kinematics(dt):
    rng = np.random.default_rng(11)
    worst = 0.0
    for i in range(500):
        h0 = rng.uniform(0.8, 2.0) if i % 2 else 1.0  # also off the default rail height
        crane = codegen.load_model("crane", dt=dt, h0=h0)
        y = CASES["crane"].sample_y(rng, crane.params)
        q = crane.reference_configuration(y)
        worst = max(worst, float(np.max(np.abs(q - crane_inverse_kinematics(y, crane.params)))))
    assert worst <= 1e-12, f"reference map vs closed-form IK: {worst:.3g}"


def test_crane_reference_map_converges_from_perturbed_guesses():
    rng = np.random.default_rng(12)
    crane = codegen.load_model("crane")
    for _ in range(200):
        y = CASES["crane"].sample_y(rng, crane.params)
        ik = crane_inverse_kinematics(y, crane.params)
        q0 = ik + rng.normal(0, 0.2, 4)
        q0[3] = abs(q0[3]) + 0.05
        q = crane.reference_configuration(y, q0=q0)
        assert np.max(np.abs(q - ik)) <= 1e-12


@pytest.mark.parametrize("model", MODELS)
def test_reference_map_solution_is_a_constrained_minimum(model):
    """KKT residual zero, output reached, constraints hold, and no feasible neighbour is cheaper."""
    rng = np.random.default_rng(13)
    mdl = codegen.load_model(model)
    m = mdl.model
    prm, p = m.symbolic_params()
    qs = ca.SX.sym("q", m.nq)
    cost = ca.Function("ref_cost", [qs, prm], [m.reference_cost_expr(qs, p)])
    feasible_jac = ca.Function("feasible_jac", [qs, prm], [ca.jacobian(ca.vertcat(
        m.output_expr(qs, p), ca.vec(m.constraints(qs, p))), qs)])
    for _ in range(100):
        y = CASES[model].sample_y(rng, mdl.params)
        z, iterations = mdl.reference_solve(y)
        assert iterations <= codegen.REFERENCE_MAX_ITER
        assert np.linalg.norm(mdl.reference_kkt(y, z)) <= codegen.REFERENCE_TOL
        q = z[:mdl.nq]
        assert np.max(np.abs(mdl.output(q) - y)) <= 1e-12
        assert np.max(np.abs(mdl.constraint(q)), initial=0.0) <= 1e-12
        # Feasible neighbours: project random perturbations back with Newton on
        # [output(q) - y; h(q)] (minimum-norm steps), then compare the cost.
        c0 = float(cost(q, mdl.prm))
        for _ in range(5):
            qn = q + rng.normal(0, 1e-3, mdl.nq)
            for _ in range(20):
                g = np.r_[mdl.output(qn) - y, mdl.constraint(qn)]
                qn = qn - np.linalg.lstsq(np.asarray(feasible_jac(qn, mdl.prm)), g, rcond=None)[0]
            assert np.max(np.abs(np.r_[mdl.output(qn) - y, mdl.constraint(qn)])) <= 1e-12
            assert float(cost(qn, mdl.prm)) >= c0 - 1e-12


def test_pendcart_reference_map_hangs_the_bob_under_the_cart():
    mdl = codegen.load_model("pendcart")
    for y in (-0.7, 0.0, 0.45):
        z, _ = mdl.reference_solve([y])
        assert np.allclose(z[:2], [0.0, y], atol=1e-14)
        assert np.all(mdl.reference_kkt([y], z) == 0.0)


@pytest.mark.parametrize("model", MODELS)
def test_rest_configuration_is_an_equilibrium_of_the_vi(model):
    mdl = codegen.load_model(model, dt=0.1)
    q = mdl.rest_configuration()
    assert np.allclose(mdl.output(q), mdl.rest_output(), atol=1e-14)
    x = mdl.rest_state(q)
    assert np.max(np.abs(mdl.step(x, q[mdl.model.nd:]) - x)) <= 1e-13


def test_crane_rest_is_hanging_one_metre_below_the_robot():
    for h0 in (1.0, 1.7):
        crane = codegen.load_model("crane", h0=h0)
        assert np.allclose(crane.rest_configuration(), [0.0, h0 - 1.0, 0.0, 1.0], atol=1e-14)


def test_unreachable_reference_is_a_clear_error():
    crane = codegen.load_model("crane")
    with pytest.raises(codegen.ReferenceMapError, match="reference map failed"):
        crane.reference_configuration([0.0, np.nan])
    with pytest.raises(ValueError, match="y_ref must have 2 entries"):
        crane.reference_configuration([0.0])


# --- the facts and their defaults -----------------------------------------------------
def test_crane_facts_are_those_the_runtime_retypes_today():
    m = codegen.get_model("crane")
    assert (m.limit("xr").min, m.limit("xr").max, m.limit("xr").speed) == (-1.0, 1.0, 3.0)
    assert (m.limit("r").min, m.limit("r").max, m.limit("r").speed) == (0.3, 1.5, 2.0)
    assert m.measured_std == {"xm": 0.002, "ym": 0.002, "xr": 0.0005, "r": 0.0005}
    assert m.outputs == ["xm", "ym"] and m.ny == 2
    assert m.plausible_bounds("xr") == (-1.25, 1.25) and m.plausible_bounds("r") == (0.001, 1.75)
    assert m.units["h0"] == "m" and m.meanings["h0"] == "rail height"


def test_a_minimal_model_gets_sensible_defaults():
    m = _minimal()
    assert m.outputs == ["x"] and m.ny == 1
    assert m.measured_std == {"x": 0.0, "a": 0.0}
    assert m.limit("a") == KinematicLimits()
    assert m.plausible_bounds("x") == (-math.inf, math.inf)
    fn = build_vi(m)
    assert fn.dims.nref == 3
    # Default cost |q|^2 / 2 with x = y: the anchor goes to 0.
    z = np.zeros(3)
    for _ in range(3):
        z = np.asarray(fn.reference_newton([0.4], z, [0.1, 2.0, 0.5])[0]).ravel()
    assert np.allclose(z[:2], [0.4, 0.0], atol=1e-15)
    text = dims_header(m, fn)
    assert "#include <math.h>" in text and "#define SPRING_INPUT_MIN {(-HUGE_VAL)}" in text
    assert "#define SPRING_PLAUSIBLE_MAX {HUGE_VAL, HUGE_VAL}" in text


def test_bounded_models_have_a_dims_header_without_includes():
    for name in MODELS:
        m = codegen.get_model(name)
        assert "#include" not in dims_header(m, build_vi(m))


@pytest.mark.parametrize("bad, match", [
    (dict(limits={"x": KinematicLimits(-1, 1)}), "limits names unknown"),
    (dict(measured={"b": 0.1}), "measured names unknown"),
    (dict(measured={"x": -0.1}), "must be finite and >= 0"),
    (dict(measured={}), "at least one configuration must be measured"),
    (dict(workspace={"x": (1.0, -1.0)}), "needs lo < hi"),
    (dict(output=lambda q, p: q[0]), "give output and output_names together"),
    (dict(output=lambda q, p: q, output_names=("y",)), "output has 2 entries but 1 names"),
    (dict(units={"k": 'N"m'}), "one line"),
])
def test_inconsistent_facts_are_refused(bad, match):
    with pytest.raises(ValueError, match=match):
        _minimal(**bad)


@pytest.mark.parametrize("args, match", [((1.0, -1.0), r"limits of input 'a' need min < max, got \[1.0, -1.0\]"),
                                         ((-1.0, 1.0, 0.0), "input 'a': speed and acceleration limits must be positive"),
                                         ((math.nan, 1.0), "limits of input 'a' must be numbers, not NaN")])
def test_bad_limits_are_refused_naming_the_input(args, match):
    with pytest.raises(ValueError, match=match):
        _minimal(limits={"a": KinematicLimits(*args)})


# --- the fingerprint -----------------------------------------------------------------
def _variants(m: MechanicalModel):
    lim = dict(m.limits)
    yield "limit", dataclasses.replace(m, limits={**lim, "r": dataclasses.replace(lim["r"], max=1.6)})
    yield "speed", dataclasses.replace(m, limits={**lim, "xr": dataclasses.replace(lim["xr"], speed=2.5)})
    yield "accel", dataclasses.replace(m, limits={**lim, "xr": dataclasses.replace(lim["xr"], accel=10.0)})
    yield "measured", dataclasses.replace(m, measured={"xm": 0.002, "ym": 0.002, "xr": 0.0005})
    yield "noise", dataclasses.replace(m, measured={**m.measured, "xm": 0.003})
    yield "output", dataclasses.replace(m, output=lambda q, p: ca.vertcat(q[0], q[1] + 0.0 * q[3] - 0.01),
                                        output_names=("xm", "ym"))
    yield "output names", dataclasses.replace(m, output_names=("x", "y"), output_range={})
    yield "cost", dataclasses.replace(m, reference_cost=lambda q, p: 2 * (q[2] - q[0]) ** 2)
    yield "guess", dataclasses.replace(m, reference_guess=lambda y, p: ca.vertcat(y, y[0], 1.0))
    yield "rest", dataclasses.replace(m, rest_output=lambda p: ca.vertcat(0.0, p["h0"] - 0.9))
    yield "workspace", dataclasses.replace(m, workspace={**m.workspace, "xm": (-4.0, 5.0)})
    yield "units", dataclasses.replace(m, units={**m.units, "c": "kg/s"})
    yield "meanings", dataclasses.replace(m, meanings={**m.meanings, "c": "damping"})


def test_fingerprint_changes_with_every_fact():
    crane = codegen.get_model("crane")
    seen = {crane.fingerprint(): "crane"}
    for what, variant in _variants(crane):
        fp = variant.fingerprint()
        assert fp not in seen, f"changing the {what} left the hash at {seen.get(fp)}'s"
        seen[fp] = what
    # And it is a pure function of the description.
    assert dataclasses.replace(crane).fingerprint() == crane.fingerprint()


def test_fingerprint_defaults_are_stable_and_distinct_from_explicit_values():
    assert _minimal().fingerprint() == _minimal().fingerprint()
    assert _minimal(limits={"a": KinematicLimits(-1, 1)}).fingerprint() != _minimal().fingerprint()


def test_output_range_is_a_host_fact_outside_the_hash():
    """The mouse's box may change without a rebuild: not hashed; its names must be outputs."""
    m = codegen.get_model("crane")
    moved = dataclasses.replace(m, output_range={"xm": (-0.5, 0.5)})
    assert moved.fingerprint() == m.fingerprint()
    assert moved.output_box([0.0, 0.0]) == [(-0.5, 0.5), (-1.0, 1.0)]  # the rest output +- 1 without an entry
    with pytest.raises(ValueError, match="output_range names unknown"):
        dataclasses.replace(m, output_range={"r": (0.3, 1.5)})
    with pytest.raises(ValueError, match="output_range of 'xm' needs lo < hi"):
        dataclasses.replace(m, output_range={"xm": (1.0, 1.0)})

"""The compiled generated C against the CasADi evaluation, and its hygiene."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from virhc import codegen
from model_cases import CASES, sample_state
from vi_driver import VIDriver

ROOT = Path(__file__).resolve().parent.parent
GEN = ROOT / "generated_c"
MODELS = ["crane", "pendcart", "crane3d", "cartpole"]
RATES_HZ = [6.0, 10.0, 30.0]


def _rel(a, b) -> float:
    a, b = np.ravel(a), np.ravel(b)
    scale = max(np.max(np.abs(b)), 1e-300)
    return float(np.max(np.abs(a - b)) / scale) if a.size else 0.0


@pytest.mark.parametrize("model", MODELS)
def test_compiled_c_matches_casadi_on_200_points(built, model):
    rng = np.random.default_rng(2)
    drv = VIDriver(built, model)
    worst = {}
    try:
        for i in range(200):
            mdl = codegen.load_model(model, dt=1.0 / RATES_HZ[i % 3])
            x, u = sample_state(CASES[model], mdl, rng)
            prm, fn = mdl.prm, mdl.fn
            w, _ = mdl.solve(x, u)
            w_off = w + rng.normal(0, 1e-3, w.size)  # a point where Newton still has work
            z = rng.normal(0, 1, mdl.nx)
            checks = {
                "guess": (drv.numbers("guess", x, u, prm), fn.guess(x, u, prm)),
                "newton": (drv.numbers("newton", x, u, w_off, prm),
                           np.concatenate([np.ravel(np.asarray(v)) for v in fn.newton(x, u, w_off, prm)])),
                "state": (drv.numbers("state", x, u, w, prm), fn.state(x, u, w, prm)),
                "linearize": (drv.numbers("linearize", x, u, w, prm),
                              np.concatenate([np.ravel(np.asarray(m), order="F") for m in fn.linearize(x, u, w, prm)])),
                "hessian_z": (drv.numbers("hessian_z", x, u, w, z, prm),
                              np.concatenate([np.ravel(np.asarray(m), order="F") for m in fn.hessian_z(x, u, w, z, prm)])),
                "step": (drv.step(x, u, prm), mdl.step(x, u)),
                "rest_state": (drv.numbers("rest_state", x[:mdl.nq], prm), fn.rest_state(x[:mdl.nq], prm)),
            }
            for name, (c_val, py_val) in checks.items():
                worst[name] = max(worst.get(name, 0.0), _rel(c_val, np.asarray(py_val, dtype=float)))
    finally:
        drv.close()
    assert set(worst) == {"guess", "newton", "state", "linearize", "hessian_z", "step", "rest_state"}
    for name, err in worst.items():
        assert err <= 1e-12, f"{model} {name}: relative difference {err:.3g}"


def _compile_object(tmp_path: Path, source: Path) -> Path:
    obj = tmp_path / (source.stem + ".o")
    subprocess.run(["gcc", "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Wno-unused-parameter",
                    "-Werror", "-O2", "-c", str(source), "-o", str(obj)], check=True)
    return obj


@pytest.mark.parametrize("model", MODELS)
def test_generated_c_is_plain_c99_without_heap_or_mutable_state(tmp_path, model):
    source = GEN / f"{model}_vi.c"
    text = source.read_text()
    assert re.findall(r"#include\s*<([^>]+)>", text) == ["math.h"]
    assert not re.findall(r'#include\s*"', text)
    for word in ("malloc", "calloc", "realloc", "free(", "printf"):
        assert word not in text, f"{source.name} mentions {word}"
    obj = _compile_object(tmp_path, source)
    symbols = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout.split("\n")
    rows = [line.split() for line in symbols if line.strip()]
    # Writable data (D/d initialized, B/b zeroed, C common) would be static mutable state.
    writable = [r for r in rows if len(r) == 3 and r[1] in "DdBbC"]
    assert not writable, f"mutable state in {source.name}: {writable}"
    external = [r[2] for r in rows if len(r) == 3 and r[1].isupper() and r[1] != "U"]
    assert external and all(s.startswith(f"{model}_vi_") for s in external), external
    undefined = sorted(r[1] for r in rows if len(r) == 2 and r[0] == "U")
    assert set(undefined) <= {"sqrt", "sin", "cos", "sincos", "fmax", "fmin", "fabs", "tan", "atan2", "exp", "log", "pow"}


@pytest.mark.parametrize("name", sorted(p.name for p in GEN.iterdir()))
def test_every_generated_file_has_banner_and_no_timestamp(name):
    text = (GEN / name).read_text()
    assert text.startswith("/* GENERATED FILE - DO NOT EDIT.")
    assert "python -m virhc codegen" in text.split("*/")[0]
    assert not re.search(r"\b20\d\d-\d\d-\d\d\b|\d\d:\d\d:\d\d", text), "timestamp in generated file"


@pytest.mark.parametrize("model", MODELS)
def test_dims_header_matches_python(model):
    mdl = codegen.load_model(model)
    text = (GEN / f"{model}_dims.h").read_text()
    up = model.upper()

    def macro(name):
        return re.search(rf"#define {up}_{name} (\S+)", text).group(1)

    assert int(macro("NX")) == mdl.nx and int(macro("NU")) == mdl.nu and int(macro("NW")) == mdl.nw
    assert int(macro("GENERATOR_VERSION")) == codegen.GENERATOR_VERSION
    assert macro("MODEL_HASH").strip('"') == mdl.model.fingerprint()
    assert float(macro("NEWTON_TOL")) == codegen.NEWTON_TOL
    for i, n in enumerate(mdl.state_names):
        assert int(macro(f"IX_{n.upper()}")) == i


# --- the tracked output, the reference map and the controller facts ------------------
def _facts(drv) -> dict:
    return drv.facts()


@pytest.mark.parametrize("model", MODELS)
def test_compiled_reference_map_and_output_match_casadi_on_200_points(built, model):
    rng = np.random.default_rng(5)
    drv = VIDriver(built, model)
    worst = {}
    try:
        for i in range(200):
            # Parameters off their defaults too (the functions take prm at run time).
            overrides = {k: v * rng.uniform(0.8, 1.25) for k, v in codegen.get_model(model).params.items()}
            mdl = codegen.load_model(model, dt=1.0 / RATES_HZ[i % 3], **(overrides if i % 2 else {}))
            prm, fn = mdl.prm, mdl.fn
            q = CASES[model].sample_q(rng)
            y = CASES[model].sample_y(rng, mdl.params)
            z, _ = mdl.reference_solve(y)
            z_off = z + rng.normal(0, 1e-2, z.size)  # where Newton still has work
            checks = {
                "output": (drv.numbers("output", q, prm), fn.output(q, prm)),
                "output_jacobian": (drv.numbers("output_jacobian", q, prm),
                                    np.ravel(np.asarray(fn.output_jacobian(q, prm)), order="F")),
                "rest_output": (drv.numbers("rest_output", prm), fn.rest_output(prm)),
                "reference_guess": (drv.numbers("reference_guess", y, prm), fn.reference_guess(y, prm)),
                "reference_kkt": (drv.numbers("reference_kkt", y, z_off, prm), fn.reference_kkt(y, z_off, prm)),
                "reference_newton": (drv.numbers("reference_newton", y, z_off, prm),
                                     np.concatenate([np.ravel(np.asarray(v))
                                                     for v in fn.reference_newton(y, z_off, prm)])),
            }
            iterations, z_c = drv.reference_solve(y, prm)
            # The C loop and the Python loop take the same iterations to the same point.
            assert iterations == mdl.reference_solve(y)[1]
            checks["reference_solve"] = (z_c, z)
            for name, (c_val, py_val) in checks.items():
                worst[name] = max(worst.get(name, 0.0), _rel(c_val, np.asarray(py_val, dtype=float)))
    finally:
        drv.close()
    assert set(worst) == {"output", "output_jacobian", "rest_output", "reference_guess", "reference_kkt",
                          "reference_newton", "reference_solve"}
    for name, err in worst.items():
        assert err <= 1e-12, f"{model} {name}: relative difference {err:.3g}"


@pytest.mark.parametrize("model", ["crane", "crane3d"])
def test_compiled_crane_reference_map_is_the_closed_form_ik(built, model):
    from model_cases import crane3d_inverse_kinematics, crane_inverse_kinematics
    ik = {"crane": crane_inverse_kinematics, "crane3d": crane3d_inverse_kinematics}[model]
    rng = np.random.default_rng(6)
    drv = VIDriver(built, model)
    worst = 0.0
    try:
        for i in range(500):
            mdl = codegen.load_model(model, h0=1.0 if i % 2 else rng.uniform(0.8, 2.0))
            y = CASES[model].sample_y(rng, mdl.params)
            q = drv.reference_solve(y, mdl.prm)[1][:mdl.nq]
            worst = max(worst, float(np.max(np.abs(q - ik(y, mdl.params)))))
    finally:
        drv.close()
    assert worst <= 1e-12, f"C reference map vs closed-form IK: {worst:.3g}"


@pytest.mark.parametrize("model", MODELS)
def test_emitted_controller_facts_equal_the_description(built, model):
    m = codegen.get_model(model)
    drv = VIDriver(built, model)
    try:
        facts = _facts(drv)
    finally:
        drv.close()

    def reals(key):
        return [float(t) for t in facts[key]]

    def words(names):
        return list(names)

    lim = [m.limit(n) for n in m.inputs]
    measured = m.measured_std
    assert list(facts["sizes"]) == [m.ny, m.nq + m.ny + m.n_constraints(), len(measured), len(measured)]
    assert reals("kin_min") == [l.min for l in lim] and reals("kin_max") == [l.max for l in lim]
    assert reals("kin_speed") == [l.speed for l in lim] and reals("kin_accel") == [l.accel for l in lim]
    assert facts["measured"] == [1 if n in measured else 0 for n in m.configs]
    assert reals("meas_std") == [measured.get(n, 0.0) for n in m.configs]
    assert reals("plausible_min") == [m.plausible_bounds(n)[0] for n in m.configs]
    assert reals("plausible_max") == [m.plausible_bounds(n)[1] for n in m.configs]
    assert facts["config_names"] == m.configs and facts["output_names"] == m.outputs
    assert facts["param_names"] == m.param_names
    assert facts["config_units"] == words(m.units.get(n, "") for n in m.configs)
    assert facts["param_units"] == words(["s"] + [m.units.get(n, "") for n in m.params])
    assert facts["config_meanings"] == words(m.meanings.get(n, "") for n in m.configs)
    assert facts["param_meanings"] == words(["time step"] + [m.meanings.get(n, "") for n in m.params])
    assert facts["description"] == m.description


@pytest.mark.parametrize("model", MODELS)
def test_dims_header_controller_macros_match_python(model):
    mdl = codegen.load_model(model)
    m = mdl.model
    text = (GEN / f"{model}_dims.h").read_text()
    up = model.upper()

    def macro(name):
        return re.search(rf"#define {up}_{name} (.+?)(  /\*.*)?$", text, re.M).group(1)

    assert int(macro("NY")) == mdl.ny and int(macro("NREF")) == mdl.nref
    assert int(macro("NMEAS")) == len(m.measured_std)
    for i, n in enumerate(m.outputs):
        assert int(macro(f"IY_{n.upper()}")) == i
    assert float(macro("REFERENCE_TOL")) == codegen.REFERENCE_TOL
    assert int(macro("REFERENCE_MAX_ITER")) == codegen.REFERENCE_MAX_ITER
    # What the runtime includes today is all still there, unchanged in meaning.
    for name in ("GENERATOR_VERSION", "MODEL_NAME", "MODEL_HASH", "MODEL_HASH_U64", "NQ", "ND", "NK", "NC",
                 "NX", "NU", "NW", "NPRM", "DEFAULT_PRM", "NEWTON_TOL", "NEWTON_MAX_ITER"):
        assert macro(name)
    assert int(macro("GENERATOR_VERSION")) == codegen.GENERATOR_VERSION


def _function_blocks(text: str) -> dict[str, str]:
    """Each generated function's comment line and body, by function name."""
    return {m.group(1): m.group(0) for m in re.finditer(r"^/\* (\w+):\(.*?^}$", text, re.M | re.S)}


@pytest.mark.parametrize("model", MODELS)
def test_vi_function_bodies_do_not_depend_on_the_new_functions(tmp_path, model):
    """The VI's own functions come first, and their generated code is byte-identical to
    what CasADi writes for them alone: the controller's arithmetic is unchanged."""
    import casadi as ca
    from virhc.codegen import emit
    fn = codegen.api._functions(model)
    names = [f.name() for f in fn.emitted()]
    vi_names = [f"{model}_vi_{s}" for s in ("guess", "newton", "state", "linearize", "hessian_z", "rest_state")]
    assert names[:6] == vi_names
    cg = ca.CodeGenerator(f"{model}_vi", emit._CODEGEN_OPTIONS)
    for f in fn.emitted()[:6]:
        cg.add(f)
    cg.generate(str(tmp_path) + "/")
    alone = _function_blocks((tmp_path / f"{model}_vi.c").read_text())
    shipped = _function_blocks((GEN / f"{model}_vi.c").read_text())
    assert set(alone) == set(vi_names) and set(shipped) == set(names)
    for name in vi_names:
        assert shipped[name] == alone[name], f"{name}'s generated body changed"

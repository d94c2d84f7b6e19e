"""The compiled generated C against the CasADi evaluation, and its hygiene."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import codegen
from model_cases import CASES, sample_state
from vi_driver import VIDriver

ROOT = Path(__file__).resolve().parent.parent
GEN = ROOT / "generated_c"
MODELS = ["crane", "pendcart"]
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
                "hessian_z": (drv.numbers("hessian", x, u, w, z, prm),
                              np.concatenate([np.ravel(np.asarray(m), order="F") for m in fn.hessian_z(x, u, w, z, prm)])),
                "step": (drv.step(x, u, prm), mdl.step(x, u)),
                "rest_state": (drv.numbers("rest", x[:mdl.nq], prm), fn.rest_state(x[:mdl.nq], prm)),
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
    assert set(undefined) <= {"sqrt", "sin", "cos", "sincos", "fmax", "fabs", "tan", "atan2", "exp", "log", "pow"}


@pytest.mark.parametrize("name", sorted(p.name for p in GEN.iterdir()))
def test_every_generated_file_has_banner_and_no_timestamp(name):
    text = (GEN / name).read_text()
    assert text.startswith("/* GENERATED FILE - DO NOT EDIT.")
    assert "python -m codegen" in text.split("*/")[0]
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

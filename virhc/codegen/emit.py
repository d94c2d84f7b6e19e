"""Emit a model's VI as malloc-free C99 into ``generated_c/``.

For model ``<name>`` three files are written:

* ``<name>_vi.c`` / ``<name>_vi.h``: CasADi-generated SX code of the functions in
  :class:`virhc.codegen.vi.VIFunctions.emitted` (dense outputs, no work arrays, only
  ``<math.h>``, every external symbol prefixed ``<name>_vi_``);
* ``<name>_dims.h``: sizes, state / input / parameter / output indices, default
  parameters, Newton settings, the model hash and the generator version, and the
  model's controller facts: names and units, input limits, the measured
  configurations and their default noise, plausibility bounds, and the number of path
  constraints (``<NAME>_PATH_CONSTRAINTS``, 0 without; their functions follow the VI's in
  ``<name>_vi.c``: :mod:`virhc.codegen.path_constraints`) and the size and names of the cost
  output (``<NAME>_NYC``; its functions are the last ones: :mod:`virhc.codegen.cost_output`).

Output is a pure function of the model and the pinned CasADi version: no
timestamps, no paths, so regenerating is byte-identical.

``discretization`` (virhc/codegen/discretizations.py) emits another discrete map behind the
same names and sizes; the default, ``"vi"``, writes exactly what it always wrote. Any
other one adds ``<NAME>_DISCRETIZATION`` to the dims header and enters the model hash.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import casadi as ca

from .api import NEWTON_MAX_ITER, NEWTON_TOL, REFERENCE_MAX_ITER, REFERENCE_TOL
from .discretizations import W_LAYOUT, build, check_discretization
from .model import MechanicalModel
from .protocol import model_defaults
from .version import GENERATOR_VERSION
from .vi import VIFunctions

CASADI_VERSION = "3.8.2"

_CODEGEN_OPTIONS = {
    "with_header": True,
    "casadi_real": "double",
    "casadi_int": "int",
    "with_mem": False,
    "with_export": False,
    "verbose": False,
}


def banner(model: MechanicalModel, discretization: str = "vi") -> str:
    if discretization == "vi":
        return (
            f"/* GENERATED FILE - DO NOT EDIT.\n"
            f" * Written by virhc codegen (generator version {GENERATOR_VERSION}, CasADi {ca.__version__})\n"
            f" * from model \"{model.name}\" (hash {model.fingerprint()}).\n"
            f" * Regenerate with `python -m virhc codegen`; `python -m virhc codegen --check` tells if stale.\n"
            f" */\n"
        )
    option = f"--discretization {discretization} --model {model.name} --out DIR"
    return (
        f"/* GENERATED FILE - DO NOT EDIT.\n"
        f" * Written by virhc codegen (generator version {GENERATOR_VERSION}, CasADi {ca.__version__})\n"
        f" * from model \"{model.name}\" (hash {model.fingerprint(discretization)}),\n"
        f" * discretization {discretization}: not the VI, behind its names (virhc/codegen/discretizations.py).\n"
        f" * Regenerate with `python -m virhc codegen {option}`; add --check to tell if stale.\n"
        f" */\n"
    )


def _macro(name: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in name).upper()


def _c_double(value: float) -> str:
    value = float(value)
    if value != value:
        raise ValueError("NaN has no place in a generated header")
    if value in (float("inf"), float("-inf")):
        # HUGE_VAL is +infinity under IEEE 754; the header includes <math.h> for it.
        return "HUGE_VAL" if value > 0 else "(-HUGE_VAL)"
    text = repr(value)
    return text if any(c in text for c in ".en") else text + ".0"


def _c_string(text: str) -> str:
    if any(c in text for c in '"\\\n') or "*/" in text:
        raise ValueError(f"cannot emit {text!r} as a C string macro")
    return f'"{text}"'


def _array(items) -> str:
    return "{" + ", ".join(items) + "}"


def kinematic_rows_separate(fn: VIFunctions) -> bool:
    """Whether the linearization's kinematic rows are one small block per kinematic input.

    Row q_kin,i of (A, B) (the next kinematic configuration) and row v_i (its velocity) may
    be nonzero only in A's columns q_kin,i and v_i and in B's column i: the step's
    kinematic part is x_kin,i+ = u_i, v_i+ = (u_i - q_kin,i) / dt. The check is on the
    emitted linearize function's entries (structural zeros are exact zeros), so it holds
    for every point and parameter value. runtime/core/riccati.cpp skips the other entries
    of those rows when it is true (the servo wrapper, servo_lag.hpp, keeps the blocks).
    """
    d = fn.dims
    args = [ca.SX.sym(n, fn.linearize.size1_in(i)) for i, n in enumerate(fn.linearize.name_in())]
    a_mat, b_mat = fn.linearize(*args)
    nq, nd = d.nd + d.nk, d.nd
    for i in range(d.nk):
        cols_a = {nd + i, nq + nd + i}
        for row in (nd + i, nq + nd + i):
            if any(not a_mat[row, c].is_zero() for c in range(d.nx) if c not in cols_a):
                return False
            if any(not b_mat[row, c].is_zero() for c in range(d.nu) if c != i):
                return False
    return True


def velocity_columns_zero(fn: VIFunctions) -> bool:
    """Whether the linearization's columns of the kinematic velocities are zero: no row of
    the step reads v (it is carried for the cost and the rate bounds). The servo wrapper
    (servo_lag.hpp) makes them nonzero, so the runtime uses it only without servos."""
    d = fn.dims
    args = [ca.SX.sym(n, fn.linearize.size1_in(i)) for i, n in enumerate(fn.linearize.name_in())]
    a_mat, _ = fn.linearize(*args)
    first_v = 2 * d.nd + d.nk
    return all(a_mat[r, c].is_zero() for r in range(d.nx) for c in range(first_v, d.nx))


def dims_header(model: MechanicalModel, fn: VIFunctions, discretization: str = "vi") -> str:
    """The ``<name>_dims.h`` text: everything the runtime sizes itself from."""
    d = fn.dims
    up = model.name.upper()
    guard = f"{up}_DIMS_H"
    hash_ = model.fingerprint(discretization)
    lines = [banner(model, discretization), f"#ifndef {guard}", f"#define {guard}", ""]
    lim = [model.limit(n) for n in model.inputs]
    bounds = [model.plausible_bounds(n) for n in model.configs]
    facts = [v for l in lim for v in (l.min, l.max, l.speed, l.accel)] + [v for b in bounds for v in b]
    if any(v in (float("inf"), float("-inf")) for v in facts):
        lines += ["#include <math.h>  /* HUGE_VAL: an unlimited bound */", ""]

    def define(name: str, value, comment: str = "") -> None:
        tail = f"  /* {comment} */" if comment else ""
        lines.append(f"#define {up}_{name} {value}{tail}")

    define("GENERATOR_VERSION", GENERATOR_VERSION, "emitted interface version")
    define("MODEL_NAME", f'"{model.name}"')
    define("MODEL_HASH", f'"{hash_}"', "hash of the symbolic model")
    define("MODEL_HASH_U64", f"0x{hash_}ULL")
    if discretization != "vi":
        # Absent for the VI (its header stays as it was); the hash above includes it.
        define("DISCRETIZATION", _c_string(discretization), "the discrete map (virhc/codegen/discretizations.py)")
    lines.append("")
    define("NQ", d.nq, "configurations, dynamic first")
    define("ND", d.nd, "dynamic configurations")
    define("NK", d.nk, "kinematic configurations")
    define("NC", d.nc, "holonomic constraints")
    define("NX", d.nx, "state [q, p, v]")
    define("NF", d.nf, "force inputs")
    define("NU", d.nu, "input u_k = [rho_{k+1}, f_k]: kinematic configurations, then forces")
    define("NW", d.nw, W_LAYOUT[discretization])
    define("NPRM", d.nprm, "run-time parameters, dt first")
    define("KINEMATIC_ROWS_SEPARATE", int(kinematic_rows_separate(fn)),
           "A, B rows q_kin,i and v_i: nonzero only in columns q_kin,i, v_i and u_i")
    define("VELOCITY_COLUMNS_ZERO", int(velocity_columns_zero(fn)), "A's columns v: zero (no row reads v)")
    lines.append("")
    state = model.state_names
    for i, n in enumerate(state):
        define(f"IX_{_macro(n)}", i)
    for i, n in enumerate(model.inputs):
        define(f"IU_{_macro(n)}", i)
    for i, n in enumerate(model.param_names):
        define(f"PRM_{_macro(n)}", i)
    lines.append("")
    defaults = ["0.1"] + [_c_double(v) for v in model.params.values()]
    define("DEFAULT_PRM", "{" + ", ".join(defaults) + "}", ", ".join(model.param_names))
    define("NEWTON_TOL", _c_double(NEWTON_TOL), "2-norm of the step residual")
    define("NEWTON_MAX_ITER", NEWTON_MAX_ITER)
    lines += ["", "/* The model's controller facts (virhc/codegen/model.py; docs/models.md). */"]
    define("MODEL_DESCRIPTION", _c_string(model.description))
    define("NY", d.ny, "tracked outputs y = h(q, prm)")
    define("NREF", d.nref, "reference map unknowns [q, nu, lambda]")
    for i, n in enumerate(model.outputs):
        define(f"IY_{_macro(n)}", i)
    meaning = model.meanings
    define("CONFIG_NAMES", _array(_c_string(n) for n in model.configs))
    define("CONFIG_UNITS", _array(_c_string(model.units.get(n, "")) for n in model.configs))
    define("CONFIG_MEANINGS", _array(_c_string(meaning.get(n, "")) for n in model.configs))
    define("OUTPUT_NAMES", _array(_c_string(n) for n in model.outputs))
    define("PARAM_NAMES", _array(_c_string(n) for n in model.param_names), "dt first")
    define("PARAM_UNITS", _array(_c_string(model.units.get(n, "s" if n == "dt" else ""))
                                 for n in model.param_names))
    define("PARAM_MEANINGS", _array(_c_string(meaning.get(n, "time step" if n == "dt" else ""))
                                    for n in model.param_names))
    lines.append("")
    define("INPUT_MIN", _array(_c_double(l.min) for l in lim),
           "limits per input: position (a force input: force) range")
    define("INPUT_MAX", _array(_c_double(l.max) for l in lim))
    define("INPUT_SPEED_MAX", _array(_c_double(l.speed) for l in lim), "|rate| limits")
    define("INPUT_ACCEL_MAX", _array(_c_double(l.accel) for l in lim), "|acceleration| limits (planning only)")
    measured = model.measured_std
    define("NMEAS", len(measured), "measured configurations")
    define("MEASURED", _array("1" if n in measured else "0" for n in model.configs), "per configuration")
    define("MEAS_STD_DEFAULT", _array(_c_double(measured.get(n, 0.0)) for n in model.configs),
           "default measurement noise std, per configuration (0 if not measured)")
    # The estimator's noise as CONFIGURE sends it by default (the model's tuning): the core's
    # own default, so a configuration built in C++ and one from the host agree.
    tuning = model_defaults(model)
    define("FILTER_MEAS_STD", _array(_c_double(v) for v in tuning["meas_std"]),
           "CONFIGURE meas_std default, per configuration")
    define("FILTER_PROC_STD", _array(_c_double(v) for v in tuning["proc_std"]),
           "CONFIGURE proc_std default, per state")
    define("PLAUSIBLE_MIN", _array(_c_double(b[0]) for b in bounds), "plausibility bounds, per configuration")
    define("PLAUSIBLE_MAX", _array(_c_double(b[1]) for b in bounds))
    refs = model.reference_defaults
    define("NR", len(refs), "parameters of the built-in reference")
    for i, n in enumerate(refs):
        define(f"IR_{_macro(n)}", i)
    define("REF_PARAM_NAMES", _array(_c_string(n) for n in refs))
    define("REF_PARAM_UNITS", _array(_c_string(v.unit) for v in refs.values()))
    define("REF_PARAM_DEFAULT", _array(_c_double(v.default) for v in refs.values()))
    define("REF_PARAM_MIN", _array(_c_double(v.min) for v in refs.values()), "accepted range, per parameter")
    define("REF_PARAM_MAX", _array(_c_double(v.max) for v in refs.values()))
    define("REFERENCE_TOL", _c_double(REFERENCE_TOL), "2-norm of the reference map's KKT residual")
    define("REFERENCE_MAX_ITER", REFERENCE_MAX_ITER)
    lines += ["", "/* Path constraints c(q, u, prm) <= 0 (virhc/codegen/path_constraints.py): the runtime "
              "compiles their code only when there are some. */"]
    define("PATH_CONSTRAINTS", model.npc, "c(q, u, prm) <= 0 per stage of a plan")
    if model.npc:
        for i, n in enumerate(model.path_names):
            define(f"IPC_{_macro(n)}", i)
        define("PATH_CONSTRAINT_NAMES", _array(_c_string(n) for n in model.path_names))
        define("PATH_CONSTRAINT_SCALES", _array(_c_double(v) for v in model.path_scales),
               "the barrier's slack is -c / scale")
    lines += ["", "/* The cost output y(x, u, prm) the output cost weighs (virhc/codegen/cost_output.py; "
              "default: the tracked output). */"]
    define("NYC", model.ny_cost, "cost outputs: the length of CONFIGURE y_weight")
    define("COST_OUTPUT_NAMES", _array(_c_string(n) for n in model.cost_outputs))
    lines += ["", f"#endif /* {guard} */", ""]
    return "\n".join(lines)


def _casadi_sources(model: MechanicalModel, fn: VIFunctions) -> dict[str, str]:
    stem = f"{model.name}_vi"
    cg = ca.CodeGenerator(stem, _CODEGEN_OPTIONS)
    for f in fn.emitted():  # the path constraints' and the cost output's last (VIFunctions)
        cg.add(f)
    with tempfile.TemporaryDirectory() as tmp:
        cg.generate(tmp + "/")
        return {p.name: p.read_text() for p in sorted(Path(tmp).iterdir())}


def emit_model(model: MechanicalModel, discretization: str = "vi") -> dict[str, str]:
    """File name -> content for one model under ``discretization``."""
    check_discretization(discretization)
    if ca.__version__ != CASADI_VERSION:
        raise RuntimeError(f"codegen is pinned to CasADi {CASADI_VERSION} (found {ca.__version__}); "
                           f"install the pinned version: pip install casadi=={CASADI_VERSION}")
    fn = build(model, discretization)
    files = {name: banner(model, discretization) + text for name, text in _casadi_sources(model, fn).items()}
    files[f"{model.name}_dims.h"] = dims_header(model, fn, discretization)
    return files


def emit_all(models, discretization: str = "vi") -> dict[str, str]:
    files: dict[str, str] = {}
    for model in models:
        files.update(emit_model(model, discretization))
    return dict(sorted(files.items()))

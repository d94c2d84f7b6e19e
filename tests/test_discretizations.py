"""The discretizations other than the VI (virhc/codegen/discretizations.py) behind the VI's interface.

Exact derivatives against finite differences, the compiled C against CasADi, the orders of
Euler and RK4 against a fine reference, the constraint drift over long runs, the VI's own
output unchanged, and (slow) the RK4 crane built into the real firmware answering HELLO.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from virhc import codegen
from virhc.codegen import discretizations as disc
from virhc.codegen.emit import emit_model
from model_cases import CASES, sample_state
from test_generated_c import RATES_HZ, _rel
from test_vi_derivatives import _central
from vi_driver import VIDriver

ROOT = Path(__file__).resolve().parent.parent
MODELS = ["crane", "pendcart", "cartpole"]
OTHERS = ["vi-left", "euler", "rk4"]
FUNCTIONS = ("guess", "newton", "state", "linearize", "hessian_z", "rest_state", "output", "output_jacobian",
             "reference_guess", "reference_kkt", "reference_newton", "rest_output", "builtin_reference")


# --- the interface and the VI's own output ----------------------------------------------------
@pytest.mark.parametrize("model", MODELS)
def test_vi_output_and_hash_are_unchanged(model):
    m = codegen.get_model(model)
    shipped = {n: (ROOT / "generated_c" / n).read_text() for n in emit_model(m)}
    assert emit_model(m, "vi") == emit_model(m) == shipped
    assert m.fingerprint("vi") == m.fingerprint()
    hashes = {d: m.fingerprint(d) for d in disc.DISCRETIZATIONS}
    assert len(set(hashes.values())) == len(hashes), hashes


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("name", OTHERS)
def test_same_functions_and_header_as_the_vi(model, name):
    m = codegen.get_model(model)
    vi, other = disc.build(m, "vi"), disc.build(m, name)
    for fn in FUNCTIONS:
        a, b = getattr(vi, fn), getattr(other, fn)
        assert a.name() == b.name() == f"{model}_vi_{fn}"
        assert a.name_in() == b.name_in() and a.name_out() == b.name_out()
        # Only w's size may differ (an explicit map's w is [q2_dyn, dp]).
        for i, arg in enumerate(a.name_in()):
            if arg != "w":
                assert a.size_in(i) == b.size_in(i), (fn, arg)
        for i, out in enumerate(a.name_out()):
            if out != "w0" and out != "w_next":
                assert a.size_out(i) == b.size_out(i), (fn, out)
    files_vi, files = emit_model(m), emit_model(m, name)
    assert set(files) == set(files_vi)
    header = files[f"{model}_dims.h"]
    up = model.upper()
    assert f'#define {up}_DISCRETIZATION "{name}"' in header and "DISCRETIZATION" not in files_vi[f"{model}_dims.h"]
    assert f'#define {up}_MODEL_HASH "{m.fingerprint(name)}"' in header
    macros = lambda text: {l.split()[1] for l in text.splitlines() if l.startswith("#define")}
    assert macros(header) == macros(files_vi[f"{model}_dims.h"]) | {f"{up}_DISCRETIZATION"}
    assert f"#define {up}_NW {other.dims.nw} " in header


def test_vi_left_differs_from_the_vi_only_through_force_inputs():
    crane_vi, crane_left = emit_model(codegen.get_model("crane")), emit_model(codegen.get_model("crane"), "vi-left")
    strip = lambda text: text.split("*/", 1)[1]  # past the banner, which names the hash
    assert strip(crane_vi["crane_vi.c"]) == strip(crane_left["crane_vi.c"])
    cart = disc.load("cartpole", "vi-left", dt=0.1)
    ref = codegen.load_model("cartpole", dt=0.1)
    x, u = sample_state(CASES["cartpole"], ref, np.random.default_rng(3))
    assert np.abs(cart.step(x, u) - ref.step(x, u)).max() > 1e-3
    assert np.array_equal(cart.step(x, np.r_[0.0]), ref.step(x, np.r_[0.0]))  # no input force: the same


def test_cli_writes_elsewhere_and_never_into_generated_c(tmp_path):
    run = lambda *a: subprocess.run([sys.executable, "-m", "virhc", "codegen", *a], cwd=ROOT, capture_output=True, text=True)
    bad = run("--discretization", "rk4", "--model", "pendcart")
    assert bad.returncode == 2 and "--out" in bad.stderr
    ok = run("--discretization", "rk4", "--model", "pendcart", "--out", str(tmp_path))
    assert ok.returncode == 0, ok.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pendcart_dims.h", "pendcart_vi.c", "pendcart_vi.h"]
    assert (tmp_path / "pendcart_vi.c").read_text() == emit_model(codegen.get_model("pendcart"), "rk4")["pendcart_vi.c"]
    check = run("--discretization", "rk4", "--model", "pendcart", "--out", str(tmp_path), "--check")
    assert check.returncode == 0, check.stderr


# --- the explicit maps behind the Newton loop ---------------------------------------------------
@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("name", ["euler", "rk4"])
def test_explicit_map_newton_stops_at_once_and_state_through_keeps_its_meaning(model, name):
    mdl = disc.load(model, name, dt=0.1)
    fn, nd, nq = mdl.fn, mdl.model.nd, mdl.nq
    rng = np.random.default_rng(4)
    for _ in range(5):
        x, u = sample_state(CASES[model], mdl, rng)
        w, iterations = mdl.solve(x, u)
        assert iterations == 1
        assert float(np.linalg.norm(np.asarray(fn.residual(x, u, w, mdl.prm)))) == 0.0
        x_next = mdl.step(x, u)
        assert np.allclose(x_next[:nd], w[:nd], rtol=0, atol=0)
        # The runtime's state_through: x = [q_prev, 0, 0], w = [q_dyn, 0], u = the kinematic part.
        q_prev, q = x[:nq], x_next[:nq]
        x1 = np.r_[q_prev, np.zeros(mdl.nx - nq)]
        u_rest = np.r_[q[nd:], np.zeros(mdl.model.nf)]
        through = np.asarray(fn.state(x1, u_rest, np.r_[q[:nd], np.zeros(nd)], mdl.prm)).ravel()
        qdot = (q - q_prev) / mdl.dt
        assert np.allclose(through, mdl.state_from_continuous(q, qdot), rtol=0, atol=1e-12)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("name", OTHERS)
def test_derivatives_match_finite_differences(model, name):
    mdl = disc.load(model, name, dt=0.1)
    rng = np.random.default_rng(5)
    for _ in range(5):
        x, u = sample_state(CASES[model], mdl, rng)
        a, b = mdl.linearize(x, u)
        a_fd = _central(lambda xx: mdl.step(xx, u), x, 1e-6)
        b_fd = _central(lambda uu: mdl.step(x, uu), u, 1e-6)
        scale = max(1.0, np.abs(a).max(), np.abs(b).max())
        assert np.abs(a - a_fd).max() <= 1e-6 * scale
        assert np.abs(b - b_fd).max() <= 1e-6 * scale
        z = rng.normal(0, 1, mdl.nx)
        hxx, hxu, huu = mdl.hessian_z(x, u, z)
        gx = lambda xx, uu: mdl.linearize(xx, uu)[0].T @ z
        gu = lambda xx, uu: mdl.linearize(xx, uu)[1].T @ z
        scale = max(1.0, np.abs(hxx).max(), np.abs(huu).max())
        assert np.abs(hxx - _central(lambda xx: gx(xx, u), x, 1e-5)).max() <= 1e-6 * scale
        assert np.abs(hxu - _central(lambda uu: gx(x, uu), u, 1e-5)).max() <= 1e-6 * scale
        assert np.abs(huu - _central(lambda uu: gu(x, uu), u, 1e-5)).max() <= 1e-6 * scale


def test_rest_state_is_a_fixed_point_of_the_explicit_maps():
    # Hanging straight down under a still robot nothing moves, whatever the method.
    for name in ("euler", "rk4"):
        mdl = disc.load("crane", name, dt=0.5)
        x = mdl.rest_state([0.1, 0.2, 0.1, 0.8])
        assert np.allclose(mdl.step(x, x[2:4]), x, rtol=0, atol=1e-15)


# --- the compiled C -------------------------------------------------------------------------
def _module_name(model: str, name: str) -> str:
    return f"virhc_vi_{model}_{name.replace('-', '_')}"


@pytest.fixture(scope="session")
def variant_modules(tmp_path_factory) -> Path:
    """Every model's emitted other discretizations, each compiled into a binding module of its
    own (runtime/python/vi_variants) in one CMake tree; returns the tree."""
    import shutil

    tmp = tmp_path_factory.mktemp("vi_variants")
    variants = []
    for model in MODELS:
        for name in OTHERS:
            src = tmp / "src" / f"{model}-{name}"
            src.mkdir(parents=True)
            for fname, text in emit_model(codegen.get_model(model), name).items():
                (src / fname).write_text(text)
            variants.append(f"{_module_name(model, name)}={model}={src}")
    build = tmp / "build"
    gen = "Ninja" if shutil.which("ninja") else "Unix Makefiles"
    for cmd in (["cmake", "-S", str(ROOT / "runtime" / "python" / "vi_variants"), "-B", str(build), "-G", gen,
                 f"-DPython_EXECUTABLE={sys.executable}", f"-DVIRHC_VI_VARIANTS={';'.join(variants)}"],
                ["cmake", "--build", str(build), "-j", "2"]):
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            pytest.fail(f"{' '.join(cmd)} failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    return build


def _variant_driver(build: Path, model: str, name: str) -> VIDriver:
    from virhc.host.core_binding import load_module

    module = load_module(_module_name(model, name), build, "the variant_modules fixture's tree")
    return VIDriver(None, model, module=module)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("name", OTHERS)
def test_compiled_c_matches_casadi(variant_modules, model, name):
    drv = _variant_driver(variant_modules, model, name)
    rng = np.random.default_rng(2)
    worst = {}
    try:
        for i in range(30):
            mdl = disc.load(model, name, dt=1.0 / RATES_HZ[i % 3])
            x, u = sample_state(CASES[model], mdl, rng)
            prm, fn = mdl.prm, mdl.fn
            w, _ = mdl.solve(x, u)
            w_off = w + rng.normal(0, 1e-3, w.size)
            z = rng.normal(0, 1, mdl.nx)
            checks = {
                "guess": (drv.numbers("guess", x, u, prm), fn.guess(x, u, prm)),
                "newton": (drv.numbers("newton", x, u, w_off, prm),
                           np.concatenate([np.ravel(np.asarray(v)) for v in fn.newton(x, u, w_off, prm)])),
                "state": (drv.numbers("state", x, u, w_off, prm), fn.state(x, u, w_off, prm)),
                "linearize": (drv.numbers("linearize", x, u, w, prm),
                              np.concatenate([np.ravel(np.asarray(m), order="F") for m in fn.linearize(x, u, w, prm)])),
                "hessian_z": (drv.numbers("hessian_z", x, u, w, z, prm),
                              np.concatenate([np.ravel(np.asarray(m), order="F")
                                              for m in fn.hessian_z(x, u, w, z, prm)])),
                "step": (drv.step(x, u, prm), mdl.step(x, u)),
                "rest_state": (drv.numbers("rest_state", x[:mdl.nq], prm), fn.rest_state(x[:mdl.nq], prm)),
            }
            for key, (c_val, py_val) in checks.items():
                worst[key] = max(worst.get(key, 0.0), _rel(c_val, np.asarray(py_val, dtype=float)))
            if name in disc.EXPLICIT:
                assert drv.step_iterations(x, u, prm)[0] == 1  # the C loop stops at once too
    finally:
        drv.close()
    for key, err in worst.items():
        assert err <= 1e-12, f"{model} {name} {key}: relative difference {err:.3g}"


# --- orders and constraint drift ------------------------------------------------------------
def _continuous_reference(model: str, x0: np.ndarray, u: np.ndarray, horizon: float) -> np.ndarray:
    """``q_dyn(horizon)`` of the continuous system with the kinematic inputs held still and the
    force inputs constant (so every dt represents the input exactly), by DOP853 at 1e-13 on the
    index-1 equations of the same Lagrangian, written out here independently of the maps."""
    m = codegen.get_model(model)
    nd, nq, nk = m.nd, m.nq, m.nk
    prm, p = m.symbolic_params()
    q, qdot = ca.SX.sym("q", nq), ca.SX.sym("qdot", nq)
    lag = m.lagrangian(q, qdot, p)
    mom = ca.gradient(lag, qdot)[:nd]
    force = m.forces_expr(q, qdot, p, ca.DM(u[nk:])) if m.nf else m.forces_expr(q, qdot, p)
    # Euler-Lagrange: d/dt mom = dL/dq + f + G^T lam, with mom = M qd (the kinetic energy is quadratic).
    mass = ca.jacobian(mom, qdot)[:, :nd]
    rhs = ca.gradient(lag, q)[:nd] - ca.jacobian(mom, q)[:, :nd] @ qdot[:nd] + force
    # The kinematic configurations are held still: qdot = [qd, 0].
    qd = ca.SX.sym("qd", nd)
    still = lambda e: ca.substitute(e, qdot, ca.vertcat(qd, ca.SX.zeros(nk)))
    mass, rhs = still(mass), still(rhs)
    h = ca.vec(m.constraints(q, p))
    if h.numel():
        g = ca.jacobian(h, q)[:, :nd]
        kkt = ca.blockcat([[mass, g.T], [g, ca.SX.zeros(h.numel(), h.numel())]])
        acc = ca.solve(kkt, ca.vertcat(rhs, -ca.jacobian(g @ qd, q)[:, :nd] @ qd))[:nd]
    else:
        acc = ca.solve(mass, rhs)
    prm_value = codegen.load_model(model).prm
    f = ca.Function("f", [q, qd, prm], [acc])
    qk = u[:nk]

    def ode(_, s):
        return np.r_[s[nd:], np.asarray(f(np.r_[s[:nd], qk], s[nd:], prm_value)).ravel()]

    qd0 = np.linalg.solve(np.asarray(ca.Function("M", [q, prm], [mass])(x0[:nq], prm_value)), x0[nq:nq + nd])
    sol = solve_ivp(ode, (0.0, horizon), np.r_[x0[:nd], qd0], method="DOP853", rtol=1e-13, atol=1e-13)
    assert sol.success, sol.message
    return sol.y[:nd, -1]


def _swing(model: str):
    """A start off equilibrium at rest (momentum zero), and the input held."""
    if model == "crane":
        th, r = 0.4, 0.9
        q = np.array([r * np.sin(th), 1.0 - r * np.cos(th), 0.0, r])
        return np.r_[q, 0.0, 0.0, 0.0, 0.0], q[2:]
    # The cart-pole hanging (theta = pi) 0.5 rad off, pushed while it swings.
    return np.array([0.0, np.pi - 0.5, 0.0, 0.0]), np.array([2.0])


def _order(model: str, name: str, dts: list[float], horizon: float = 2.0):
    x0, u = _swing(model)
    ref = _continuous_reference(model, x0, u, horizon)
    errors = []
    for dt in dts:
        mdl = disc.load(model, name, dt=dt)
        x = x0.copy()
        for _ in range(round(horizon / dt)):
            x = mdl.step(x, u)
        errors.append(float(np.linalg.norm(x[:mdl.model.nd] - ref)))
    return float(np.polyfit(np.log(dts), np.log(errors), 1)[0]), errors


@pytest.mark.parametrize("model", ["crane", "cartpole"])
@pytest.mark.parametrize("name,dts,order", [("rk4", [0.05, 0.025, 0.0125, 0.00625], 4.0),
                                            ("euler", [0.01, 0.005, 0.0025, 0.00125], 1.0)])
def test_observed_order_against_a_fine_reference(model, name, dts, order):
    slope, errors = _order(model, name, dts)
    print(f"{model} {name}: order {slope:.3f}, errors {errors}")
    assert abs(slope - order) <= 0.15 * order, f"observed order {slope:.3f}, errors {errors}"


def _crane_run(name: str, rate_hz: float, seconds: float = 10.0):
    """The crane under tests/model_cases.py's moving robot and winch from a 0.4 rad swing:
    max |h| while the run stays sane, and the time it left (None: it did not)."""
    case = CASES["crane"]
    mdl = disc.load("crane", name, dt=1.0 / rate_hz)
    x = mdl.state_from_continuous(case.angle_to_q(0.0, 0.4, mdl.params), case.angle_to_qdot(0.0, 0.4, 0.0, mdl.params))
    worst = 0.0
    for k in range(round(seconds * rate_hz)):
        try:
            x = mdl.step(x, case.rho((k + 1) * mdl.dt))
        except codegen.VIStepError:
            return worst, (k + 1) * mdl.dt
        # The payload beyond 10 m (the string is at most 1.5 m) or its momentum beyond 10 N s
        # (80 m/s): the map has left the physics.
        if not (np.all(np.isfinite(x)) and np.abs(x).max() < 10.0):
            return worst, (k + 1) * mdl.dt
        worst = max(worst, float(np.abs(mdl.constraint(x[:mdl.nq])).max()))
    return worst, None


@pytest.mark.parametrize("rate_hz", [10.0, 2.0])
@pytest.mark.parametrize("name", ["vi", "rk4", "euler"])
def test_crane_constraint_drift_over_10_s(rate_hz, name):
    """The projection holds |h| at round-off for as long as the map stays sane; RK4 and the VI
    stay sane for 10 s at both rates, explicit Euler (amplifying the swing) leaves (reported)."""
    worst, left = _crane_run(name, rate_hz)
    print(f"crane {name} at {rate_hz:g} Hz: max |h| {worst:.3g}" + (f", diverged at t = {left:g} s" if left else ""))
    assert worst <= 1e-12, f"max |h| {worst:.3g}"
    assert (left is None) == (name != "euler"), left


# --- the real firmware ----------------------------------------------------------------------
@pytest.mark.slow
def test_rk4_crane_firmware_runs_the_loop_and_reports_its_map(tmp_path):
    """``run --discretization rk4`` generates the RK4 crane into build-crane-rk4/, builds
    crane_fw from it and closes the loop: INFO names the map and the RK4 fingerprint (not the
    VI's: the host refuses a firmware of another map), and RHC tracks the superellipse.
    Slow the first time (the 0.5 MB RK4 C file), a few seconds when up to date."""
    from virhc.host.model_loop import ModelLoopSettings, ModelMismatch, start_model_firmware
    from virhc.host.model_run import ensure_host_firmware, run_model

    model = codegen.get_model("crane")
    exe = ensure_host_firmware(model, "crane", "rk4")
    with start_model_firmware(model, exe, discretization="rk4") as target:
        info = target.info
    assert info.model_name == "crane" and info.discretization == "rk4"
    assert info.model_hash == int(model.fingerprint("rk4"), 16) != int(model.fingerprint(), 16)
    with pytest.raises(ModelMismatch, match="'rk4'.*'vi'"):
        start_model_firmware(model, exe).close()
    res = run_model("crane", "host", tmp_path, ModelLoopSettings(controller="rhc", duration_s=4.0,
                                                                  discretization="rk4"), "nominal", progress=False)
    s = res["summary"]
    assert s["discretization"] == "rk4" and s["hash"] == model.fingerprint("rk4")
    # Measured 1.47 cm RMS over the first 4 s (the VI: 1.5 cm; the start transient dominates).
    assert s["rms_error"] < 0.03 and s["solver_status"]["converged"] == 40, s


def test_cmake_option_generates_the_map_at_configure_time(tmp_path):
    """``-DVIRHC_DISCRETIZATION=euler`` generates the Euler crane into the build tree and builds
    the runtime against it (no CMAKE_PREFIX_PATH: cmake/find_eigen.cmake finds the venv's
    Eigen); an unknown map is refused naming the choices."""
    build = tmp_path / "b"
    proc = subprocess.run(["cmake", "-S", str(ROOT), "-B", str(build), "-DVIRHC_DISCRETIZATION=euler"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    dims = (build / "generated_euler" / "crane_dims.h").read_text()
    assert '#define CRANE_DISCRETIZATION "euler"' in dims
    assert codegen.get_model("crane").fingerprint("euler") in dims
    assert f"VIRHC_GENERATED_DIR:PATH={ROOT / 'generated_c'}" in (build / "CMakeCache.txt").read_text()
    bad = subprocess.run(["cmake", "-S", str(ROOT), "-B", str(tmp_path / "c"), "-DVIRHC_DISCRETIZATION=rk5"],
                         capture_output=True, text=True)
    assert bad.returncode != 0 and "choose vi, vi-left, euler or rk4" in bad.stderr

/**
 * @file optimizer_binding.cpp
 * @brief The C++ optimizer, Riccati code and input barriers of this build's model for Python.
 *
 * What the tests hold to the Python reference (virhc/host/reference_optimizer.py) and to SciPy,
 * and the solver-alone timing of virhc/host/bench.py. The optimizer runs the core's own solve loop
 * (runtime/core/solve.hpp) with a per-iteration observer, so what is tested is what the
 * firmware runs. Every vector's size is the build's model's (model_types.hpp).
 */
#include <time.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include <nanobind/stl/string.h>

#include "arrays.hpp"
#include "core_binding.hpp"
#include "optimizer.hpp"
#include "reference.hpp"
#include "riccati.hpp"
#include "solve.hpp"

namespace virhc_py {

using namespace virhc;

namespace {

template <class M>
M take_eigen(const In& a, const char* what) {
  M m;
  take(a, m.data(), static_cast<std::size_t>(m.size()), what);
  return m;
}

/** A row-major NumPy copy of a (column-major) Eigen matrix or vector. */
template <class M>
nb::object give_eigen(const M& m) {
  if (M::ColsAtCompileTime == 1) return give(m.data(), {static_cast<std::size_t>(m.rows())});
  return give_colmajor(m.data(), static_cast<std::size_t>(m.rows()), static_cast<std::size_t>(m.cols()));
}

/** Stacked stages (n, dim) of an array, checked. */
template <class V>
void take_stages(const In& a, V* dst, int n, const char* what) {
  const std::size_t dim = static_cast<std::size_t>(V::SizeAtCompileTime);
  if (a.size() != dim * static_cast<std::size_t>(n))
    throw nb::value_error((std::string(what) + ": expected " + std::to_string(n) + " x " + std::to_string(dim) +
                           " numbers, got " + std::to_string(a.size()))
                              .c_str());
  for (int k = 0; k < n; ++k) dst[k] = V::Map(a.data() + k * dim);
}

template <class V>
nb::object give_stages(const V* src, int n) {
  const int dim = static_cast<int>(V::SizeAtCompileTime);
  std::vector<double> flat(static_cast<std::size_t>(n) * dim);
  for (int k = 0; k < n; ++k)
    for (int i = 0; i < dim; ++i) flat[static_cast<std::size_t>(k) * dim + i] = src[k][i];
  return give(flat.data(), {static_cast<std::size_t>(n), static_cast<std::size_t>(dim)});
}

Params params_at(double dt) {
  Params prm = default_params();
  prm[0] = dt;  // dt is the parameter vector's first entry for every model
  return prm;
}

// The optimizer holds fixed-size arrays of kMaxHorizon stages (a few hundred kB): static
// storage, as in the firmware; one call at a time (the GIL is held throughout).
ModelVi& vi() {
  static ModelVi v;
  return v;
}
Optimizer& optimizer() {
  static Optimizer o(&vi());
  return o;
}

struct IterationLog {
  nb::list rows;
};

void log_iteration(void* ctx, int index, const IterationReport& rep, const Optimizer& opt) {
  nb::dict d;
  d["iteration"] = index;
  d["method"] = static_cast<int>(rep.method);
  d["cost"] = rep.cost;
  d["dcost"] = rep.dcost;
  d["trials"] = rep.trials;
  d["converged"] = rep.converged;
  d["status"] = static_cast<int>(rep.status);
  d["barrier_lowered"] = rep.barrier_lowered;
  d["eps"] = opt.barrier_eps();
  static_cast<IterationLog*>(ctx)->rows.append(d);
}

Input vec_input(nb::handle d, const char* key, double absent) {
  if (!d.is_valid() || d.is_none() || !nb::cast<nb::dict>(d).contains(key)) return Input::Constant(absent);
  const In a = nb::cast<In>(nb::cast<nb::dict>(d)[key]);
  return take_eigen<Input>(a, key);
}

double num(nb::dict d, const char* key, double dflt) { return d.contains(key) ? nb::cast<double>(d[key]) : dflt; }

/**
 * optimize: from a rollout of @p guess from @p x0, iterate with @p first_method for
 * @p first_iterations, then @p method, until converged, no progress, or @p max_iterations.
 */
nb::dict optimize(double dt, const In& x0a, const In& qa, const In& ra, const In& pa, const In& xrefa,
                  const In& urefa, const In& guessa, double tol, int first_method, int first_iterations, int method,
                  int max_iterations, nb::object bounds, nb::object servo_tau, nb::object y_weight,
                  nb::object y_weight_terminal, int substeps) {
  ModelVi& v = vi();
  if (v.set_substeps(substeps) != Status::Ok) throw nb::value_error("substeps: expected 1 .. max_substeps");
  v.set_params(params_at(dt));
  v.set_servo_tau(Input::Zero());
  Optimizer& opt = optimizer();
  nb::dict out;
  if (urefa.size() % kNu != 0) throw nb::value_error("uref: expected N x nu numbers");
  const int n = static_cast<int>(urefa.size() / kNu);
  const State x0 = take_eigen<State>(x0a, "x0");
  CostWeights w;
  w.q = take_eigen<State>(qa, "q");
  w.r = take_eigen<Input>(ra, "r");
  if (!y_weight.is_none()) w.y = take_eigen<CostOutput>(nb::cast<In>(y_weight), "y_weight");
  if (!y_weight_terminal.is_none())
    w.y_terminal = take_eigen<CostOutput>(nb::cast<In>(y_weight_terminal), "y_weight_terminal");
  // p: the terminal weight's diagonal (nx numbers) or the whole matrix (nx x nx, row-major).
  const bool full_p = pa.size() == static_cast<std::size_t>(kNx * kNx);
  if (full_p) {
    MatA pm;
    for (int i = 0; i < kNx; ++i)
      for (int j = 0; j < kNx; ++j) pm(i, j) = pa.data()[i * kNx + j];
    opt.set_terminal_matrix(pm);
    w.p = pm.diagonal();
  } else {
    opt.clear_terminal_matrix();
    w.p = take_eigen<State>(pa, "p");
  }
  if (opt.set_horizon(n) != Status::Ok) {
    out["done"] = "bad-horizon";
    return out;
  }
  opt.set_weights(w);
  opt.set_tolerance(tol);
  static State xref[kMaxHorizon + 1];
  static Input uref[kMaxHorizon], guess[kMaxHorizon];
  take_stages(xrefa, xref, n + 1, "xref");
  take_stages(urefa, uref, n, "uref");
  take_stages(guessa, guess, n, "guess");
  for (int k = 0; k <= n; ++k) opt.xref(k) = xref[k];
  for (int k = 0; k < n; ++k) opt.uref(k) = uref[k];
  InputBounds b;
  BarrierSettings s;
  s.enabled = !bounds.is_none();
  if (s.enabled) {
    const nb::dict d = nb::cast<nb::dict>(bounds);
    b.min = vec_input(d, "umin", -INFINITY);
    b.max = vec_input(d, "umax", INFINITY);
    b.speed = vec_input(d, "speed", 0.0);
    b.accel = vec_input(d, "accel", 0.0);
    s.eps_start = num(d, "eps_start", s.eps_start);
    s.eps_final = num(d, "eps_final", s.eps_final);
    s.eps_factor = num(d, "eps_factor", s.eps_factor);
    s.delta_per_eps = num(d, "delta_per_eps", s.delta_per_eps);
    s.margin = num(d, "margin", s.margin);
    s.path_constraints = num(d, "path", 1.0) != 0.0;  // the model's path constraints (if any) too
  }
  if (!servo_tau.is_none()) v.set_servo_tau(take_eigen<Input>(nb::cast<In>(servo_tau), "servo_tau"));
  b.accel_gain = v.accel_gain();
  opt.set_barrier(b, s);
  const Status st = opt.start_rollout(x0, guess);
  if (st != Status::Ok) {
    out["done"] = message(st);
    return out;
  }
  out["start"] = opt.cost();
  IterationLog log;
  const SolveSchedule schedule{static_cast<Method>(first_method), first_iterations, static_cast<Method>(method),
                               max_iterations};
  const SolveLoopReport rep = run_solve_loop(opt, schedule, nullptr, &log_iteration, &log);
  out["iterations"] = log.rows;
  out["status"] = static_cast<int>(rep.status);
  static State xs[kMaxHorizon + 1];
  static Input us[kMaxHorizon];
  for (int k = 0; k <= n; ++k) xs[k] = opt.x(k);
  for (int k = 0; k < n; ++k) us[k] = opt.u(k);
  out["X"] = give_stages(xs, n + 1);
  out["U"] = give_stages(us, n);
  out["violation"] = opt.bound_violation();
  out["done"] = "ok";
  return out;
}

/**
 * One control interval of @p substeps VI steps from (x, u): x_next, the chained A, B and the
 * second-order term (Hxx, Hxu, Huu) of z' f, and the substep solutions w (substeps x nw).
 */
nb::dict vi_interval(double dt, const In& xa, const In& ua, const In& za, int substeps) {
  ModelVi v(params_at(dt));
  if (v.set_substeps(substeps) != Status::Ok) throw nb::value_error("substeps: expected 1 .. max_substeps");
  const State x = take_eigen<State>(xa, "x");
  const Input u = take_eigen<Input>(ua, "u");
  const State z = take_eigen<State>(za, "z");
  State x_next;
  StepSolution w = StepSolution::Zero();
  MatA a, hxx;
  MatB b, hxu;
  MatUU huu;
  int iterations = 0;
  nb::dict out;
  Status st = v.step(x, u, &x_next, &w, &iterations);
  if (st == Status::Ok) st = v.linearize(x, u, w, &a, &b);
  if (st == Status::Ok) st = v.hessian_z(x, u, w, z, &hxx, &hxu, &huu);
  out["status"] = message(st);
  out["iterations"] = iterations;
  if (st != Status::Ok) return out;
  out["x_next"] = give_eigen(x_next);
  out["A"] = give_eigen(a);
  out["B"] = give_eigen(b);
  out["Hxx"] = give_eigen(hxx);
  out["Hxu"] = give_eigen(hxu);
  out["Huu"] = give_eigen(huu);
  out["w"] = give(w.data(), {static_cast<std::size_t>(substeps), static_cast<std::size_t>(kNw)});
  out["velocity_free"] = v.linearization_velocity_free();
  return out;
}

/** The infinite-horizon LQR at rest at @p q_eq: K, P and the linearization A, B. */
nb::dict dare(double dt, const In& qa, const In& ra, const In& qeqa) {
  const State q = take_eigen<State>(qa, "q");
  const Input r = take_eigen<Input>(ra, "r");
  const Config q_eq = take_eigen<Config>(qeqa, "q_eq");
  const ModelVi v(params_at(dt));
  State x_eq, x_next;
  StepSolution w;
  // At rest the kinematic inputs hold the kinematic configurations; force inputs are zero.
  Input u_eq = Input::Zero();
  u_eq.head<kNk>() = q_eq.tail<kNk>();
  MatA a, p;
  MatB b;
  Gain k;
  nb::dict out;
  if (v.rest_state(q_eq, &x_eq) != Status::Ok || v.step(x_eq, u_eq, &x_next, &w) != Status::Ok ||
      v.linearize(x_eq, u_eq, w, &a, &b) != Status::Ok) {
    out["error"] = "linearization";
    return out;
  }
  const Status st = dare_gain(a, b, q.asDiagonal(), r.asDiagonal(), &k, &p);
  if (st != Status::Ok) {
    out["error"] = message(st);
    return out;
  }
  out["K"] = give_eigen(k);
  out["P"] = give_eigen(p);
  out["A"] = give_eigen(a);
  out["B"] = give_eigen(b);
  return out;
}

/**
 * The time-varying LQ by the core's backward recursion (lq_step), then its forward pass from
 * dx = 0. Arrays are stacked by stage: A (N, nx, nx), B (N, nx, nu), q (N+1, nx), r (N, nu),
 * Q (N, nx, nx), S (N, nx, nu), R (N, nu, nu), QN (nx, nx). Returns (dU, dX) or raises.
 */
nb::tuple lq(const In& aa, const In& ba, const In& qa, const In& ra, const In& qqa, const In& sa, const In& rra,
             const In& qna) {
  const std::size_t nmat = static_cast<std::size_t>(kNx) * kNx;
  if (aa.size() % nmat != 0 || aa.size() == 0) throw nb::value_error("A: expected N x nx x nx numbers");
  const int n = static_cast<int>(aa.size() / nmat);
  if (n > kMaxHorizon) throw nb::value_error("lq: N above the horizon capacity");
  // Row-major NumPy matrices in, column-major Eigen: take each matrix through its transpose.
  std::vector<MatA> a(n), qq(n);
  std::vector<MatB> b(n), s(n);
  std::vector<MatUU> rr(n);
  std::vector<State> q(n + 1);
  std::vector<Input> r(n);
  auto mats = [n](const In& src, auto* dst, const char* what) {
    using M = std::remove_reference_t<decltype(*dst)>;
    using RowMajor = Eigen::Matrix<double, M::RowsAtCompileTime, M::ColsAtCompileTime,
                                   M::ColsAtCompileTime == 1 ? Eigen::ColMajor : Eigen::RowMajor>;
    const std::size_t sz = static_cast<std::size_t>(M::SizeAtCompileTime);
    if (src.size() != sz * n) throw nb::value_error((std::string(what) + ": wrong size").c_str());
    for (int k = 0; k < n; ++k) dst[k] = Eigen::Map<const RowMajor>(src.data() + k * sz);
  };
  mats(aa, a.data(), "A");
  mats(ba, b.data(), "B");
  if (qa.size() != static_cast<std::size_t>(kNx) * (n + 1)) throw nb::value_error("q: expected (N+1) x nx");
  for (int k = 0; k <= n; ++k) q[k] = State::Map(qa.data() + k * kNx);
  mats(ra, r.data(), "r");
  mats(qqa, qq.data(), "Q");
  mats(sa, s.data(), "S");
  mats(rra, rr.data(), "R");
  if (qna.size() != nmat) throw nb::value_error("QN: expected nx x nx");
  MatA p = Eigen::Map<const Eigen::Matrix<double, kNx, kNx, Eigen::RowMajor>>(qna.data());
  std::vector<Gain> kk(n);
  std::vector<Input> c(n), du(n);
  std::vector<State> dx(n + 1);
  State bvec = q[n];
  for (int k = n - 1; k >= 0; --k) {
    if (lq_step(a[k], b[k], q[k], r[k], qq[k], s[k], rr[k], &p, &bvec, &kk[k], &c[k]) != Status::Ok)
      throw std::runtime_error("lq: not positive definite (no minimizer)");
  }
  dx[0] = State::Zero();
  for (int k = 0; k < n; ++k) {
    du[k] = -kk[k] * dx[k] - c[k];
    dx[k + 1] = a[k] * dx[k] + b[k] * du[k];
  }
  return nb::make_tuple(give_stages(du.data(), n), give_stages(dx.data(), n + 1));
}

/** A stage's barrier gradient and Hessian, filled through out(), returned with its value as a dict. */
struct StageTerms {
  State gx = State::Zero();
  Input gu = Input::Zero();
  MatA hxx = MatA::Zero();
  MatB hxu = MatB::Zero();
  MatUU huu = MatUU::Zero();
  BarrierDerivatives out() { return {&gx, &gu, &hxx, &hxu, &huu}; }
  nb::dict dict(double f) const {
    nb::dict d;
    d["f"] = f;
    d["gx"] = give_eigen(gx);
    d["gu"] = give_eigen(gu);
    d["hxx"] = give_eigen(hxx);
    d["hxu"] = give_eigen(hxu);
    d["huu"] = give_eigen(huu);
    return d;
  }
};

/** One stage's barrier value, gradient and Hessian (input_barrier.hpp) at weight @p eps. */
nb::dict barrier(double dt, const In& xa, const In& ua, const In& mina, const In& maxa, const In& speeda,
                 const In& accela, double eps, double delta_per_eps, double margin) {
  InputBounds b;
  BarrierSettings s;
  const State x = take_eigen<State>(xa, "x");
  const Input u = take_eigen<Input>(ua, "u");
  b.min = take_eigen<Input>(mina, "umin");
  b.max = take_eigen<Input>(maxa, "umax");
  b.speed = take_eigen<Input>(speeda, "speed");
  b.accel = take_eigen<Input>(accela, "accel");
  s.delta_per_eps = delta_per_eps;
  s.margin = margin;
  StageTerms t;
  return t.dict(stage_barrier(b, s, eps, dt, x, u, t.out()));
}

/** One stage's path-constraint barrier (path_barrier.hpp) at weight @p eps: {f, gx, gu, hxx, hxu, huu, c}. */
nb::dict path_barrier(double dt, const In& xa, const In& ua, double eps, double delta_per_eps, double margin) {
  if constexpr (kNpc == 0) {
    throw nb::value_error("this build's model has no path constraints");
  } else {
    ModelVi& v = vi();
    v.set_substeps(1);
    v.set_params(params_at(dt));
    v.set_servo_tau(Input::Zero());
    BarrierSettings s;
    s.delta_per_eps = delta_per_eps;
    s.margin = margin;
    const State x = take_eigen<State>(xa, "x");
    const Input u = take_eigen<Input>(ua, "u");
    StageTerms t;
    const double f = stage_path_barrier(v, s, eps, x, u, t.out());
    PathValues c;
    if (v.path_constraint(x, u, &c) != Status::Ok) throw nb::value_error("path_constraint failed");
    nb::dict out = t.dict(f);
    out["c"] = give_eigen(c);
    return out;
  }
}

/** One stage's output cost (output_cost.hpp) with weights @p wa: {f, gx, gu, hxx, hxu, huu}. */
nb::dict stage_output_cost(double dt, const In& xa, const In& ua, const In& xrefa, const In& urefa, const In& wa,
                           bool exact) {
  ModelVi& v = vi();
  v.set_params(params_at(dt));
  v.set_servo_tau(Input::Zero());
  OutputCostDerivatives out;
  StageTerms t;
  out.gx = &t.gx;
  out.gu = &t.gu;
  out.hxx = &t.hxx;
  out.hxu = &t.hxu;
  out.huu = &t.huu;
  out.exact = exact;
  const double f = output_cost(v, take_eigen<CostOutput>(wa, "w"), take_eigen<State>(xa, "x"),
                               take_eigen<Input>(ua, "u"), take_eigen<State>(xrefa, "xref"),
                               take_eigen<Input>(urefa, "uref"), out);
  return t.dict(f);
}

std::uint64_t now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000000u + static_cast<std::uint64_t>(ts.tv_nsec);
}

/**
 * The solver alone on RHC windows, timed here: each window's reference from the model's
 * built-in reference at its defaults, a rollout of its guess, then Newton to |dcost| < tol
 * (at most 100 iterations, no budget) -- what the firmware's compute_us covers.
 * windows: t_start (W,), x_start (W, nx), guesses (W, N, nu).
 */
nb::list solve_windows(double rate, int n, double tol, const In& qa, const In& ra, const In& pa, const In& ta,
                       const In& xa, const In& ga) {
  const double dt = 1.0 / rate;
  CostWeights weights;
  weights.q = take_eigen<State>(qa, "q");
  weights.r = take_eigen<Input>(ra, "r");
  weights.p = take_eigen<State>(pa, "p");
  const std::size_t count = ta.size();
  if (xa.size() != count * kNx || ga.size() != count * n * kNu)
    throw nb::value_error("solve_windows: x_start must be (W, nx) and guesses (W, N, nu)");
  static ModelVi v;
  v.set_params(params_at(dt));
  static Optimizer opt(&v);
  if (opt.set_horizon(n) != Status::Ok) throw nb::value_error("solve_windows: N above the horizon capacity");
  opt.set_weights(weights);
  opt.set_tolerance(tol);
  static Reference ref(&v);
  static Input guess[kMaxHorizon];
  static Input us[kMaxHorizon];
  const SolveSchedule schedule{Method::Newton, 0, Method::Newton, 100};
  nb::list rows;
  for (std::size_t w = 0; w < count; ++w) {
    const double t0 = ta.data()[w];
    const State x0 = State::Map(xa.data() + w * kNx);
    for (int k = 0; k < n; ++k) guess[k] = Input::Map(ga.data() + (w * n + k) * kNu);
    for (int i = 0; i <= n; ++i) {
      opt.xref(i) = ref.state(t0 + i * dt);
      if (i < n) opt.uref(i) = ref.input(t0 + i * dt, dt);
    }
    const std::uint64_t start = now_ns();
    const Status st = opt.start_rollout(x0, guess);
    SolveLoopReport rep;
    if (st == Status::Ok) rep = run_solve_loop(opt, schedule);
    const double us_taken = (now_ns() - start) * 1e-3;
    for (int k = 0; k < n; ++k) us[k] = opt.u(k);
    nb::dict d;
    d["us"] = us_taken;
    d["iterations"] = st == Status::Ok ? rep.iterations : 0;
    d["cost"] = opt.cost();
    d["dcost"] = st == Status::Ok ? rep.dcost : 0.0;
    d["status"] = static_cast<int>(st == Status::Ok ? rep.status : SolveStatus::Failed);
    d["U"] = give_stages(us, n);
    rows.append(d);
  }
  return rows;
}

}  // namespace

void bind_optimizer(nb::module_& m) {
  m.attr("max_horizon") = kMaxHorizon;
  m.def("optimize", &optimize, nb::arg("dt"), nb::arg("x0"), nb::arg("q"), nb::arg("r"), nb::arg("p"),
        nb::arg("xref"), nb::arg("uref"), nb::arg("guess"), nb::arg("tol"), nb::arg("first_method") = 1,
        nb::arg("first_iterations") = 2, nb::arg("method") = 2, nb::arg("max_iterations") = 50,
        nb::arg("bounds") = nb::none(), nb::arg("servo_tau") = nb::none(), nb::arg("y_weight") = nb::none(),
        nb::arg("y_weight_terminal") = nb::none(), nb::arg("substeps") = 1,
        "optimize(dt, x0, q, r, p, xref, uref, guess, tol, first_method, first_iterations, method, max_iterations, "
        "bounds=None, servo_tau=None, y_weight=None, y_weight_terminal=None, substeps=1) -> {start, iterations: [{iteration, method, cost, dcost, trials, converged, "
        "status, barrier_lowered, eps}], status, X, U, violation, done}. p: the terminal weight's diagonal, or "
        "the whole nx x nx matrix; methods: 0 steepest, 1 quasi, 2 newton; "
        "bounds: a dict of umin, umax, speed, accel, eps_start, eps_final, eps_factor, delta_per_eps, margin, path "
        "(0: leave the model's path constraints out; default 1)");
  m.attr("max_substeps") = kMaxSubsteps;
  m.def("vi_interval", &vi_interval, nb::arg("dt"), nb::arg("x"), nb::arg("u"), nb::arg("z"), nb::arg("substeps"),
        "vi_interval(dt, x, u, z, substeps) -> {status, iterations, x_next, A, B, Hxx, Hxu, Huu, w, velocity_free}: "
        "one control interval of substeps VI steps (ModelVi)");
  m.def("dare", &dare, nb::arg("dt"), nb::arg("q"), nb::arg("r"), nb::arg("q_eq"),
        "dare(dt, q, r, q_eq) -> {K, P, A, B} of the LQR at rest at q_eq, or {error}");
  m.def("lq", &lq, "lq(A, B, q, r, Q, S, R, QN) -> (dU, dX); RuntimeError when the LQ has no minimizer");
  m.def("barrier", &barrier, nb::arg("dt"), nb::arg("x"), nb::arg("u"), nb::arg("umin"), nb::arg("umax"),
        nb::arg("speed"), nb::arg("accel"), nb::arg("eps"), nb::arg("delta_per_eps"), nb::arg("margin"),
        "barrier(dt, x, u, umin, umax, speed, accel, eps, delta_per_eps, margin) -> {f, gx, gu, hxx, hxu, huu}");
  m.attr("cost_outputs") = kNyc;
  m.def("output_cost", &stage_output_cost, nb::arg("dt"), nb::arg("x"), nb::arg("u"), nb::arg("xref"),
        nb::arg("uref"), nb::arg("w"), nb::arg("exact"),
        "output_cost(dt, x, u, xref, uref, w, exact) -> {f, gx, gu, hxx, hxu, huu}: one stage's output cost "
        "1/2 |y(x, u) - y(xref, uref)|_diag(w)^2 (exact: with the output's curvature, else Gauss-Newton)");
  m.attr("path_constraints") = kNpc;
  m.def("path_barrier", &path_barrier, nb::arg("dt"), nb::arg("x"), nb::arg("u"), nb::arg("eps"),
        nb::arg("delta_per_eps"), nb::arg("margin"),
        "path_barrier(dt, x, u, eps, delta_per_eps, margin) -> {f, gx, gu, hxx, hxu, huu, c}: the model's path "
        "constraints' barrier; ValueError for a model without");
  m.def("solve_windows", &solve_windows, nb::arg("rate"), nb::arg("n"), nb::arg("tol"), nb::arg("q"),
        nb::arg("r"), nb::arg("p"), nb::arg("t_start"), nb::arg("x_start"), nb::arg("guesses"),
        "solve_windows(rate, n, tol, q, r, p, t_start, x_start, guesses) -> [{us, iterations, cost, dcost, status, "
        "U}]: the solver alone, timed in process, on RHC windows");
}

}  // namespace virhc_py

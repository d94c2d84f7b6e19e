/**
 * @file optimizer_driver.cpp
 * @brief Exposes the C++ optimizer and Riccati code to the Python tests over stdin/stdout.
 *
 * Requests (whitespace-separated numbers, one request per line):
 *   optimize dt N tol first_method first_iters second_method max_iters
 *            x0[8] q[8] r[2] p[8] xref[(N+1)*8] uref[N*2] guess[N*2]
 *     -> "iter i method cost dcost trials converged status lowered eps" lines, then
 *        "X ..." and "U ..." lines, "violation v" and "done <status>"
 *   optimize_bounded (the same numbers, then) min[2] max[2] speed[2] accel[2]
 *            eps_start eps_final eps_factor delta_per_eps margin
 *     -> the same, with the input barriers on (a bound <= 0 / inf is absent)
 *   optimize_servo, optimize_bounded_servo (the numbers of optimize / optimize_bounded, then) tau[2]
 *     -> the same, the model's inputs acting through velocity servos (servo_lag.hpp; with
 *        bounds, the acceleration bound on the servos' velocity)
 *   dare dt q[8] r[2] q_eq[4]   -> "K ..." (row-major 2x8) "P ..." (row-major 8x8) or "error"
 *   lq N A[N*64] B[N*16] q[(N+1)*8] r[N*2] Q[N*64] S[N*16] R[N*4] QN[64]  (column-major)
 *     -> "dU ..." "dX ..." or "error"
 *   barrier dt x[8] u[2] min[2] max[2] speed[2] accel[2] eps delta_per_eps margin
 *     -> "f v" "gx ..." "gu ..." "hxx ..." "hxu ..." "huu ..." (column-major)
 *   core_loop controller rate ticks barriers speed[2] eps_start eps_final margin
 *     -> "loop clamped_flags n counter m max_speed v failed f rms e": the control core
 *        against the VI as plant (tests/cpp/closed_loop.hpp), barriers on or off at run time
 * Methods: 0 steepest, 1 quasi, 2 newton.
 */
#include <cstdio>
#include <cstring>

#include <cmath>

#include "closed_loop.hpp"
#include "optimizer.hpp"
#include "riccati.hpp"

using namespace virhc;

namespace {

bool read(double* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (std::scanf("%lf", &v[i]) != 1) return false;
  }
  return true;
}

template <class M>
bool read_mat(M* m) {
  return read(m->data(), static_cast<int>(m->size()));
}

void print(const char* tag, const double* v, int n) {
  std::printf("%s", tag);
  for (int i = 0; i < n; ++i) std::printf(" %.17g", v[i]);
  std::printf("\n");
}

int optimize(bool bounded, bool servo) {
  double dt, nd, tol, m1, it1, m2, maxit;
  if (!read(&dt, 1) || !read(&nd, 1) || !read(&tol, 1) || !read(&m1, 1) || !read(&it1, 1) || !read(&m2, 1) ||
      !read(&maxit, 1))
    return 1;
  const int n = static_cast<int>(nd);
  Params prm = default_params();
  prm[CRANE_PRM_DT] = dt;
  static ModelVi vi;
  vi.set_params(prm);
  vi.set_servo_tau(Input::Zero());
  static Optimizer opt(&vi);
  State x0;
  CostWeights w;
  if (!read_mat(&x0) || !read_mat(&w.q) || !read_mat(&w.r) || !read_mat(&w.p)) return 1;
  if (opt.set_horizon(n) != Status::Ok) {
    std::printf("done bad-horizon\n");
    return 0;
  }
  opt.set_weights(w);
  opt.set_tolerance(tol);
  for (int k = 0; k <= n; ++k) {
    if (!read_mat(&opt.xref(k))) return 1;
  }
  for (int k = 0; k < n; ++k) {
    if (!read_mat(&opt.uref(k))) return 1;
  }
  static Input guess[kMaxHorizon];
  for (int k = 0; k < n; ++k) {
    if (!read_mat(&guess[k])) return 1;
  }
  InputBounds bounds;
  BarrierSettings barrier;
  barrier.enabled = bounded;
  if (bounded) {
    if (!read_mat(&bounds.min) || !read_mat(&bounds.max) || !read_mat(&bounds.speed) || !read_mat(&bounds.accel) ||
        !read(&barrier.eps_start, 1) || !read(&barrier.eps_final, 1) || !read(&barrier.eps_factor, 1) ||
        !read(&barrier.delta_per_eps, 1) || !read(&barrier.margin, 1))
      return 1;
  }
  if (servo) {
    Input tau;
    if (!read_mat(&tau)) return 1;
    vi.set_servo_tau(tau);
  }
  bounds.accel_gain = vi.accel_gain();
  opt.set_barrier(bounds, barrier);
  Status st = opt.start_rollout(x0, guess);
  if (st != Status::Ok) {
    std::printf("done %s\n", message(st));
    return 0;
  }
  std::printf("start %.17g\n", opt.cost());
  for (int i = 0; i < static_cast<int>(maxit); ++i) {
    const Method m = static_cast<Method>(static_cast<int>(i < it1 ? m1 : m2));
    const IterationReport rep = opt.iterate(m);
    std::printf("iter %d %d %.17g %.17g %d %d %d %d %.17g\n", i, static_cast<int>(rep.method), rep.cost, rep.dcost,
                rep.trials, rep.converged ? 1 : 0, static_cast<int>(rep.status), rep.barrier_lowered ? 1 : 0,
                opt.barrier_eps());
    if (rep.converged || rep.status != Status::Ok) break;
  }
  std::printf("X");
  for (int k = 0; k <= n; ++k)
    for (int i = 0; i < kNx; ++i) std::printf(" %.17g", opt.x(k)[i]);
  std::printf("\nU");
  for (int k = 0; k < n; ++k)
    for (int i = 0; i < kNu; ++i) std::printf(" %.17g", opt.u(k)[i]);
  std::printf("\nviolation %.17g\ndone ok\n", opt.bound_violation());
  return 0;
}

int dare() {
  double dt;
  State q;
  Input r;
  Config q_eq;
  if (!read(&dt, 1) || !read_mat(&q) || !read_mat(&r) || !read_mat(&q_eq)) return 1;
  Params prm = default_params();
  prm[CRANE_PRM_DT] = dt;
  const ModelVi vi(prm);
  State x_eq, x_next;
  StepSolution w;
  Input u_eq = q_eq.tail<kNu>();
  MatA a, p;
  MatB b;
  Gain k;
  if (vi.rest_state(q_eq, &x_eq) != Status::Ok || vi.step(x_eq, u_eq, &x_next, &w) != Status::Ok ||
      vi.linearize(x_eq, u_eq, w, &a, &b) != Status::Ok) {
    std::printf("error linearization\n");
    return 0;
  }
  const Status st = dare_gain(a, b, q.asDiagonal(), r.asDiagonal(), &k, &p);
  if (st != Status::Ok) {
    std::printf("error %s\n", message(st));
    return 0;
  }
  const Eigen::Matrix<double, kNu, kNx, Eigen::RowMajor> kr = k;
  const Eigen::Matrix<double, kNx, kNx, Eigen::RowMajor> pr = p;
  print("K", kr.data(), kNu * kNx);
  print("P", pr.data(), kNx * kNx);
  print("A", Eigen::Matrix<double, kNx, kNx, Eigen::RowMajor>(a).data(), kNx * kNx);
  print("B", Eigen::Matrix<double, kNx, kNu, Eigen::RowMajor>(b).data(), kNx * kNu);
  return 0;
}

int lq() {
  double nd;
  if (!read(&nd, 1)) return 1;
  const int n = static_cast<int>(nd);
  if (n < 1 || n > 64) return 1;
  static MatA a[64], qq[64];
  static MatB b[64], s[64];
  static MatUU rr[64];
  static State q[65];
  static Input r[64];
  MatA qn;
  for (int k = 0; k < n; ++k) read_mat(&a[k]);
  for (int k = 0; k < n; ++k) read_mat(&b[k]);
  for (int k = 0; k <= n; ++k) read_mat(&q[k]);
  for (int k = 0; k < n; ++k) read_mat(&r[k]);
  for (int k = 0; k < n; ++k) read_mat(&qq[k]);
  for (int k = 0; k < n; ++k) read_mat(&s[k]);
  for (int k = 0; k < n; ++k) read_mat(&rr[k]);
  if (!read_mat(&qn)) return 1;
  static Gain kk[64];
  static Input c[64];
  MatA p = qn;
  State bvec = q[n];
  for (int k = n - 1; k >= 0; --k) {
    if (lq_step(a[k], b[k], q[k], r[k], qq[k], s[k], rr[k], &p, &bvec, &kk[k], &c[k]) != Status::Ok) {
      std::printf("error not-positive-definite\n");
      return 0;
    }
  }
  State dx = State::Zero();
  std::printf("dU");
  static State dxs[65];
  dxs[0] = dx;
  for (int k = 0; k < n; ++k) {
    const Input du = -kk[k] * dx - c[k];
    for (int i = 0; i < kNu; ++i) std::printf(" %.17g", du[i]);
    dx = a[k] * dx + b[k] * du;
    dxs[k + 1] = dx;
  }
  std::printf("\ndX");
  for (int k = 0; k <= n; ++k)
    for (int i = 0; i < kNx; ++i) std::printf(" %.17g", dxs[k][i]);
  std::printf("\n");
  return 0;
}

int barrier() {
  double dt, eps;
  State x;
  Input u;
  InputBounds b;
  BarrierSettings s;
  if (!read(&dt, 1) || !read_mat(&x) || !read_mat(&u) || !read_mat(&b.min) || !read_mat(&b.max) ||
      !read_mat(&b.speed) || !read_mat(&b.accel) || !read(&eps, 1) || !read(&s.delta_per_eps, 1) ||
      !read(&s.margin, 1))
    return 1;
  State gx = State::Zero();
  Input gu = Input::Zero();
  MatA hxx = MatA::Zero();
  MatB hxu = MatB::Zero();
  MatUU huu = MatUU::Zero();
  const double f = stage_barrier(b, s, eps, dt, x, u, {&gx, &gu, &hxx, &hxu, &huu});
  std::printf("f %.17g\n", f);
  print("gx", gx.data(), kNx);
  print("gu", gu.data(), kNu);
  print("hxx", hxx.data(), kNx * kNx);
  print("hxu", hxu.data(), kNx * kNu);
  print("huu", huu.data(), kNu * kNu);
  return 0;
}

int core_loop() {
  double kind, rate, ticks, on;
  Input speed;
  BarrierSettings bs;
  if (!read(&kind, 1) || !read(&rate, 1) || !read(&ticks, 1) || !read(&on, 1) || !read_mat(&speed) ||
      !read(&bs.eps_start, 1) || !read(&bs.eps_final, 1) || !read(&bs.margin, 1))
    return 1;
  ControllerConfig cfg = virhc_test::default_config(static_cast<ControllerKind>(static_cast<int>(kind)), rate);
  cfg.limits.speed = speed;
  ControlCore& c = virhc_test::core();
  c.reset();
  bs.enabled = on != 0.0;
  c.set_barrier(bs);
  ConfigError err;
  if (!c.configure(cfg, &err)) {
    std::printf("loop refused %s\n", err.message);
    return 0;
  }
  const std::uint32_t before = c.counters().clamped_commands;
  if (!c.start().ok) {
    std::printf("loop start-failed\n");
    return 0;
  }
  virhc_test::VirtualPlant plant(rate);
  Params prm = default_params();
  prm[0] = 1.0 / rate;
  static ModelVi vi;
  vi.set_params(prm);
  vi.set_servo_tau(Input::Zero());
  static Reference ref(&vi);
  ref.set_builtin(cfg.reference);
  const double dt = 1.0 / rate;
  int clamped = 0, failed = 0;
  double max_speed = 0.0, sq = 0.0;
  for (int k = 0; k < static_cast<int>(ticks); ++k) {
    const double t = k * dt;
    const CommandOut cmd =
        c.on_measurement(static_cast<std::uint32_t>(k), t, true, plant.q(), virhc_test::fake_clock());
    const TelemetryOut tel = c.finish_tick();
    clamped += (cmd.flags & kCmdClamped) != 0;
    failed += tel.solve.status == SolveStatus::Failed;
    max_speed = std::fmax(max_speed, cmd.velocity.cwiseAbs().maxCoeff());
    if (!plant.step(cmd.target)) break;
    sq += (plant.q().head<2>() - ref.configs(t + dt).head<2>()).squaredNorm();
  }
  std::printf("loop clamped_flags %d counter %u max_speed %.17g failed %d rms %.17g\n", clamped,
              c.counters().clamped_commands - before, max_speed, failed, std::sqrt(sq / ticks));
  return 0;
}

}  // namespace

int main() {
  char cmd[32];
  while (std::scanf("%31s", cmd) == 1) {
    int rc = 1;
    if (std::strcmp(cmd, "optimize") == 0) rc = optimize(false, false);
    else if (std::strcmp(cmd, "optimize_bounded") == 0) rc = optimize(true, false);
    else if (std::strcmp(cmd, "optimize_servo") == 0) rc = optimize(false, true);
    else if (std::strcmp(cmd, "optimize_bounded_servo") == 0) rc = optimize(true, true);
    else if (std::strcmp(cmd, "dare") == 0) rc = dare();
    else if (std::strcmp(cmd, "lq") == 0) rc = lq();
    else if (std::strcmp(cmd, "barrier") == 0) rc = barrier();
    else if (std::strcmp(cmd, "core_loop") == 0) rc = core_loop();
    if (rc != 0) {
      std::printf("error bad-request %s\n", cmd);
      return 2;
    }
    std::fflush(stdout);
  }
  return 0;
}

/**
 * @file solver_bench.cpp
 * @brief The C++ solver alone, timed in process, on RHC windows given on stdin.
 *
 * Request: "rate N tol count q[8] r[2] p[8]" then per window: t_start x_start[8] guess[N*2].
 * Each window is solved as the firmware's RHC solves it (reference from the built-in
 * superellipse, Newton from a warm guess as the firmware does, to |dcost| < tol, no budget), from
 * a rollout of the guess. Reply per window: "w us iterations cost dcost status U[N*2]".
 * The timing covers exactly what the firmware's compute_us covers: rollout + iterations.
 */
#include <time.h>

#include <cstdio>

#include "optimizer.hpp"
#include "reference.hpp"

using namespace virhc;

namespace {

std::uint64_t now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000000u + static_cast<std::uint64_t>(ts.tv_nsec);
}

bool read(double* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (std::scanf("%lf", &v[i]) != 1) return false;
  }
  return true;
}

}  // namespace

int main() {
  double rate, nd, tol, count;
  if (!read(&rate, 1) || !read(&nd, 1) || !read(&tol, 1) || !read(&count, 1)) return 2;
  const int n = static_cast<int>(nd);
  CostWeights weights;
  if (!read(weights.q.data(), kNx) || !read(weights.r.data(), kNu) || !read(weights.p.data(), kNx)) return 2;
  Params prm = default_params();
  prm[0] = 1.0 / rate;  // dt
  static ModelVi vi(prm);
  static Optimizer opt(&vi);
  if (opt.set_horizon(n) != Status::Ok) return 2;
  opt.set_weights(weights);
  opt.set_tolerance(tol);
  static Reference ref(&vi);  // the model's built-in reference at its defaults
  const double dt = 1.0 / rate;
  static Input guess[kMaxHorizon];
  for (int w = 0; w < static_cast<int>(count); ++w) {
    double t0;
    State x0;
    if (!read(&t0, 1) || !read(x0.data(), kNx)) return 2;
    for (int k = 0; k < n; ++k) {
      if (!read(guess[k].data(), kNu)) return 2;
    }
    for (int i = 0; i <= n; ++i) {
      opt.xref(i) = ref.state(t0 + i * dt);
      if (i < n) opt.uref(i) = ref.input(t0 + i * dt, dt);
    }
    const std::uint64_t start = now_ns();
    Status st = opt.start_rollout(x0, guess);
    int iterations = 0;
    double dcost = 0.0;
    int status = st == Status::Ok ? 0 : 4;
    while (st == Status::Ok && iterations < 100) {
      const IterationReport rep = opt.iterate(Method::Newton);
      ++iterations;
      dcost = rep.dcost;
      if (rep.converged) {
        status = 1;
        break;
      }
      if (rep.status != Status::Ok) {
        status = 3;
        break;
      }
    }
    const double us = (now_ns() - start) * 1e-3;
    std::printf("w %.3f %d %.17g %.17g %d", us, iterations, opt.cost(), dcost, status);
    for (int k = 0; k < n; ++k) std::printf(" %.17g %.17g", opt.u(k)[0], opt.u(k)[1]);
    std::printf("\n");
  }
  return 0;
}

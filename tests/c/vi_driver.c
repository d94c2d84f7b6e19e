/* Test and benchmark driver for one model's generated VI (C99, no heap).
 *
 * Built once per model with -DVI_MODEL=<name> -DVI_UP=<NAME> and the two header
 * names; reads one request per line on stdin and answers on stdout:
 *
 *   guess     x u prm          -> w0
 *   newton    x u w prm        -> w_next res
 *   state     x u w prm        -> x_next
 *   linearize x u w prm        -> A (column-major) B (column-major)
 *   hessian   x u w z prm      -> Hxx Hxu Huu (column-major)
 *   rest      q prm            -> x at rest at q
 *   step      x u prm          -> "ok <iterations> x_next" or "error <reason> <iterations> <res>"
 *   rollout   n x prm u_1..u_n -> x_1..x_n, or "error <reason> <step>" at the first failed step
 *   bench     calls x u prm    -> microseconds per call of step, linearize, hessian_z
 *
 * Numbers are printed with %.17g so the Python side sees every bit.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include VI_HEADER_H
#include VI_DIMS_H

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define FN(suffix) CAT(VI_MODEL, CAT(_vi_, suffix))
#define DIM(suffix) CAT(VI_UP, CAT(_, suffix))

enum { NX = DIM(NX), NU = DIM(NU), NW = DIM(NW), NPRM = DIM(NPRM), MAX_ROLLOUT = 100000 };

static int read_vec(double *v, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (scanf("%lf", &v[i]) != 1) return 0;
  return 1;
}

static void print_vec(const double *v, int n) {
  int i;
  for (i = 0; i < n; ++i) printf(" %.17g", v[i]);
}

static int all_finite(const double *v, int n) {
  int i;
  for (i = 0; i < n; ++i)
    if (!isfinite(v[i])) return 0;
  return 1;
}

/* The same Newton loop as codegen.api.DiscreteModel.solve. Returns 0 on success,
 * 1 for a non-finite iterate, 2 when the iteration cap is reached. */
static int solve_step(const double *x, const double *u, const double *prm, double *w,
                      int *iterations, double *residual) {
  double w_next[NW], res = HUGE_VAL;
  const double *arg[4];
  double *out[2];
  int it;
  arg[0] = x; arg[1] = u; arg[2] = prm;
  out[0] = w;
  if (FN(guess)(arg, out, 0, 0, 0) != 0) return 1;
  arg[2] = w; arg[3] = prm;
  out[0] = w_next; out[1] = &res;
  for (it = 1; it <= DIM(NEWTON_MAX_ITER); ++it) {
    if (FN(newton)(arg, out, 0, 0, 0) != 0 || !isfinite(res) || !all_finite(w_next, NW)) {
      *iterations = it; *residual = res;
      return 1;
    }
    if (res <= DIM(NEWTON_TOL)) {
      *iterations = it; *residual = res;
      return 0;
    }
    memcpy(w, w_next, sizeof w_next);
  }
  *iterations = DIM(NEWTON_MAX_ITER); *residual = res;
  return 2;
}

static int full_step(const double *x, const double *u, const double *prm, double *x_next,
                     int *iterations, double *residual) {
  double w[NW];
  const double *arg[4];
  double *out[1];
  int status = solve_step(x, u, prm, w, iterations, residual);
  if (status != 0) return status;
  arg[0] = x; arg[1] = u; arg[2] = w; arg[3] = prm;
  out[0] = x_next;
  return FN(state)(arg, out, 0, 0, 0) == 0 ? 0 : 1;
}

static double now_us(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

static void bench(long calls, const double *x, const double *u, const double *prm) {
  double w[NW], x_next[NX], a[NX * NX], b[NX * NU], z[NX], hxx[NX * NX], hxu[NX * NU], huu[NU * NU];
  double res, t0, sink = 0.0;
  const double *arg[5];
  double *out[3];
  int it, i;
  long c;
  for (i = 0; i < NX; ++i) z[i] = 1.0 + 0.1 * i;
  t0 = now_us();
  for (c = 0; c < calls; ++c) {
    full_step(x, u, prm, x_next, &it, &res);
    sink += x_next[0];
  }
  printf("step %.4f %d\n", (now_us() - t0) / calls, it);
  solve_step(x, u, prm, w, &it, &res);
  arg[0] = x; arg[1] = u; arg[2] = w; arg[3] = prm;
  out[0] = a; out[1] = b;
  t0 = now_us();
  for (c = 0; c < calls; ++c) {
    FN(linearize)(arg, out, 0, 0, 0);
    sink += a[0];
  }
  printf("linearize %.4f\n", (now_us() - t0) / calls);
  arg[3] = z; arg[4] = prm;
  out[0] = hxx; out[1] = hxu; out[2] = huu;
  t0 = now_us();
  for (c = 0; c < calls; ++c) {
    FN(hessian_z)(arg, out, 0, 0, 0);
    sink += hxx[0];
  }
  printf("hessian_z %.4f\n", (now_us() - t0) / calls);
  printf("sink %g\n", sink);
}

int main(void) {
  char cmd[32];
  double x[NX], u[NU], w[NW], z[NX], prm[NPRM];
  while (scanf("%31s", cmd) == 1) {
    const double *arg[5];
    double *out[3];
    double o0[NX * NX], o1[NX * NU], o2[NU * NU];
    int ok;
    if (strcmp(cmd, "bench") == 0) {
      long calls;
      if (scanf("%ld", &calls) != 1 || !read_vec(x, NX) || !read_vec(u, NU) || !read_vec(prm, NPRM)) break;
      bench(calls, x, u, prm);
      fflush(stdout);
      continue;
    }
    if (strcmp(cmd, "rollout") == 0) {
      /* Read the whole request before answering: writing while the caller is still
       * writing would fill both pipes and deadlock. */
      static double inputs[MAX_ROLLOUT * NU];
      long n, k;
      int iterations, status = 0;
      double res;
      if (scanf("%ld", &n) != 1 || n < 0 || n > MAX_ROLLOUT || !read_vec(x, NX) || !read_vec(prm, NPRM)) break;
      if (!read_vec(inputs, (int)(n * NU))) break;
      for (k = 0; k < n && status == 0; ++k) {
        status = full_step(x, inputs + k * NU, prm, o0, &iterations, &res);
        if (status != 0) {
          printf("error %s %ld", status == 1 ? "non-finite" : "not-converged", k);
        } else {
          print_vec(o0, NX);
          memcpy(x, o0, sizeof x);
        }
      }
      printf("\n");
      fflush(stdout);
      continue;
    }
    if (strcmp(cmd, "step") == 0) {
      int iterations, status;
      double res;
      if (!read_vec(x, NX) || !read_vec(u, NU) || !read_vec(prm, NPRM)) break;
      status = full_step(x, u, prm, o0, &iterations, &res);
      if (status == 0) {
        printf("ok %d", iterations);
        print_vec(o0, NX);
      } else {
        printf("error %s %d %.17g", status == 1 ? "non-finite" : "not-converged", iterations, res);
      }
      printf("\n");
      fflush(stdout);
      continue;
    }
    if (strcmp(cmd, "rest") == 0) {
      double q[DIM(NQ)];
      if (!read_vec(q, DIM(NQ)) || !read_vec(prm, NPRM)) break;
      arg[0] = q; arg[1] = prm;
      out[0] = o0;
      FN(rest_state)(arg, out, 0, 0, 0);
      print_vec(o0, NX);
      printf("\n");
      fflush(stdout);
      continue;
    }
    ok = read_vec(x, NX) && read_vec(u, NU);
    arg[0] = x; arg[1] = u;
    out[0] = o0; out[1] = o1; out[2] = o2;
    if (strcmp(cmd, "guess") == 0) {
      if (!ok || !read_vec(prm, NPRM)) break;
      arg[2] = prm;
      FN(guess)(arg, out, 0, 0, 0);
      print_vec(o0, NW);
    } else if (strcmp(cmd, "newton") == 0 || strcmp(cmd, "state") == 0 || strcmp(cmd, "linearize") == 0) {
      if (!ok || !read_vec(w, NW) || !read_vec(prm, NPRM)) break;
      arg[2] = w; arg[3] = prm;
      if (cmd[0] == 'n') {
        FN(newton)(arg, out, 0, 0, 0);
        print_vec(o0, NW);
        print_vec(o1, 1);
      } else if (cmd[0] == 's') {
        FN(state)(arg, out, 0, 0, 0);
        print_vec(o0, NX);
      } else {
        FN(linearize)(arg, out, 0, 0, 0);
        print_vec(o0, NX * NX);
        print_vec(o1, NX * NU);
      }
    } else if (strcmp(cmd, "hessian") == 0) {
      if (!ok || !read_vec(w, NW) || !read_vec(z, NX) || !read_vec(prm, NPRM)) break;
      arg[2] = w; arg[3] = z; arg[4] = prm;
      FN(hessian_z)(arg, out, 0, 0, 0);
      print_vec(o0, NX * NX);
      print_vec(o1, NX * NU);
      print_vec(o2, NU * NU);
    } else {
      fprintf(stderr, "unknown request '%s'\n", cmd);
      return 2;
    }
    printf("\n");
    fflush(stdout);
  }
  return 0;
}

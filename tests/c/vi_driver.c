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
 *   output    q prm            -> y
 *   outjac    q prm            -> dy/dq (column-major)
 *   restout   prm              -> y at rest
 *   refguess  y prm            -> z0
 *   refkkt    y z prm          -> R (the reference map's KKT residual)
 *   refnewton y z prm          -> z_next res
 *   refsolve  y prm            -> "ok <iterations> z" or "error <reason> <iterations> <res>"
 *   facts                      -> "label: values ..." for the dims header's controller facts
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

enum { NQ = DIM(NQ), NY = DIM(NY), NREF = DIM(NREF) };

/* The Newton loop the runtime is meant to run on the reference map (the same as
 * codegen.api.DiscreteModel.reference_solve). Returns 0, 1 (non-finite), 2 (cap). */
static int reference_solve(const double *y, const double *prm, double *z, int *iterations,
                           double *residual) {
  double z_next[NREF], res = HUGE_VAL;
  const double *arg[3];
  double *out[2];
  int it;
  arg[0] = y; arg[1] = prm;
  out[0] = z;
  if (FN(reference_guess)(arg, out, 0, 0, 0) != 0) return 1;
  arg[1] = z; arg[2] = prm;
  out[0] = z_next; out[1] = &res;
  for (it = 1; it <= DIM(REFERENCE_MAX_ITER); ++it) {
    if (FN(reference_newton)(arg, out, 0, 0, 0) != 0 || !isfinite(res) || !all_finite(z_next, NREF)) {
      *iterations = it; *residual = res;
      return 1;
    }
    if (res <= DIM(REFERENCE_TOL)) {
      *iterations = it; *residual = res;
      return 0;
    }
    memcpy(z, z_next, sizeof z_next);
  }
  *iterations = DIM(REFERENCE_MAX_ITER); *residual = res;
  return 2;
}

/* A string as one token: spaces become '_', the empty string '-'. */
static void print_word(const char *s) {
  putchar(' ');
  if (!*s) putchar('-');
  for (; *s; ++s) putchar(*s == ' ' ? '_' : *s);
}

static void print_words(const char *label, const char *const *s, int n) {
  int i;
  printf(" %s:", label);
  for (i = 0; i < n; ++i) print_word(s[i]);
}

static void print_reals(const char *label, const double *v, int n) {
  printf(" %s:", label);
  print_vec(v, n);
}

/* One line "label: values... label: values..."; every array is initialized from
 * its macro, so this also proves the macros are valid C initializers. */
static void print_facts(void) {
  static const double kin_min[] = DIM(INPUT_MIN), kin_max[] = DIM(INPUT_MAX);
  static const double kin_speed[] = DIM(INPUT_SPEED_MAX), kin_accel[] = DIM(INPUT_ACCEL_MAX);
  static const int measured[] = DIM(MEASURED);
  static const double meas_std[] = DIM(MEAS_STD_DEFAULT);
  static const double pl_min[] = DIM(PLAUSIBLE_MIN), pl_max[] = DIM(PLAUSIBLE_MAX);
  static const double default_prm[] = DIM(DEFAULT_PRM);
  static const char *const config_names[] = DIM(CONFIG_NAMES), *const config_units[] = DIM(CONFIG_UNITS);
  static const char *const config_meanings[] = DIM(CONFIG_MEANINGS);
  static const char *const output_names[] = DIM(OUTPUT_NAMES);
  static const char *const param_names[] = DIM(PARAM_NAMES), *const param_units[] = DIM(PARAM_UNITS);
  static const char *const param_meanings[] = DIM(PARAM_MEANINGS);
  /* Every array has the size its dimension says (a longer initializer would not compile,
   * a shorter one would silently pad: refuse both). */
  typedef char check_kin[(sizeof kin_min == NU * sizeof(double) && sizeof kin_max == NU * sizeof(double) &&
                          sizeof kin_speed == NU * sizeof(double) && sizeof kin_accel == NU * sizeof(double))
                         ? 1 : -1];
  typedef char check_q[(sizeof measured == NQ * sizeof(int) && sizeof meas_std == NQ * sizeof(double) &&
                        sizeof pl_min == NQ * sizeof(double) && sizeof pl_max == NQ * sizeof(double) &&
                        sizeof config_names == NQ * sizeof(char *) && sizeof config_units == NQ * sizeof(char *) &&
                        sizeof config_meanings == NQ * sizeof(char *)) ? 1 : -1];
  typedef char check_y[(sizeof output_names == NY * sizeof(char *)) ? 1 : -1];
  typedef char check_p[(sizeof param_names == NPRM * sizeof(char *) && sizeof param_units == NPRM * sizeof(char *) &&
                        sizeof param_meanings == NPRM * sizeof(char *) &&
                        sizeof default_prm == NPRM * sizeof(double)) ? 1 : -1];
  int i, sum = 0;
  (void)sizeof(check_kin); (void)sizeof(check_q); (void)sizeof(check_y); (void)sizeof(check_p);
  for (i = 0; i < NQ; ++i) sum += measured[i];
  printf("sizes: %d %d %d %d", NY, NREF, DIM(NMEAS), sum);
  print_reals("kin_min", kin_min, NU);
  print_reals("kin_max", kin_max, NU);
  print_reals("kin_speed", kin_speed, NU);
  print_reals("kin_accel", kin_accel, NU);
  printf(" measured:");
  for (i = 0; i < NQ; ++i) printf(" %d", measured[i]);
  print_reals("meas_std", meas_std, NQ);
  print_reals("plausible_min", pl_min, NQ);
  print_reals("plausible_max", pl_max, NQ);
  print_words("config_names", config_names, NQ);
  print_words("config_units", config_units, NQ);
  print_words("config_meanings", config_meanings, NQ);
  print_words("output_names", output_names, NY);
  print_words("param_names", param_names, NPRM);
  print_words("param_units", param_units, NPRM);
  print_words("param_meanings", param_meanings, NPRM);
  printf(" description:");
  print_word(DIM(MODEL_DESCRIPTION));
  printf("\n");
}

/* The reference-map and output requests; returns 1 if cmd was one of them, -1 on bad input. */
static int reference_request(const char *cmd) {
  double q[NQ], y[NY], z[NREF], prm[NPRM], o0[NREF], o1[NY * NQ], res = HUGE_VAL;
  const double *arg[3];
  double *out[2];
  int iterations = 0, status;
  if (strcmp(cmd, "facts") == 0) {
    print_facts();
    fflush(stdout);
    return 1;
  }
  if (strcmp(cmd, "output") == 0 || strcmp(cmd, "outjac") == 0) {
    if (!read_vec(q, NQ) || !read_vec(prm, NPRM)) return -1;
    arg[0] = q; arg[1] = prm;
    out[0] = o1;
    if (cmd[3] == 'p') {
      FN(output)(arg, out, 0, 0, 0);
      print_vec(o1, NY);
    } else {
      FN(output_jacobian)(arg, out, 0, 0, 0);
      print_vec(o1, NY * NQ);
    }
  } else if (strcmp(cmd, "restout") == 0) {
    if (!read_vec(prm, NPRM)) return -1;
    arg[0] = prm;
    out[0] = y;
    FN(rest_output)(arg, out, 0, 0, 0);
    print_vec(y, NY);
  } else if (strcmp(cmd, "refguess") == 0) {
    if (!read_vec(y, NY) || !read_vec(prm, NPRM)) return -1;
    arg[0] = y; arg[1] = prm;
    out[0] = o0;
    FN(reference_guess)(arg, out, 0, 0, 0);
    print_vec(o0, NREF);
  } else if (strcmp(cmd, "refkkt") == 0 || strcmp(cmd, "refnewton") == 0) {
    if (!read_vec(y, NY) || !read_vec(z, NREF) || !read_vec(prm, NPRM)) return -1;
    arg[0] = y; arg[1] = z; arg[2] = prm;
    out[0] = o0; out[1] = &res;
    if (cmd[3] == 'k') {
      FN(reference_kkt)(arg, out, 0, 0, 0);
      print_vec(o0, NREF);
    } else {
      FN(reference_newton)(arg, out, 0, 0, 0);
      print_vec(o0, NREF);
      print_vec(&res, 1);
    }
  } else if (strcmp(cmd, "refsolve") == 0) {
    if (!read_vec(y, NY) || !read_vec(prm, NPRM)) return -1;
    status = reference_solve(y, prm, z, &iterations, &res);
    if (status == 0) {
      printf("ok %d", iterations);
      print_vec(z, NREF);
    } else {
      printf("error %s %d %.17g", status == 1 ? "non-finite" : "not-converged", iterations, res);
    }
  } else {
    return 0;
  }
  printf("\n");
  fflush(stdout);
  return 1;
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
    ok = reference_request(cmd);
    if (ok < 0) break;
    if (ok > 0) continue;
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
      int iterations = 0, status;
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

/**
 * @file vi_binding.cpp
 * @brief One model's generated VI (the C99 functions, without the C++ core) for Python.
 *
 * Compiled once per model with -DVI_MODEL=<name> -DVI_UP=<NAME> and the two header names,
 * so every size below is the generated header's. The step and reference loops are the same
 * Newton loops as virhc.codegen.api.DiscreteModel.solve / reference_solve, so the tests can hold
 * the compiled C to the CasADi evaluation iteration for iteration. Matrices come back as
 * NumPy matrices (the generated code writes them column-major).
 */
#include <time.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include "arrays.hpp"
#include "vi_binding.hpp"
#include VI_HEADER_H
#include VI_DIMS_H

#define VI_CAT_(a, b) a##b
#define VI_CAT(a, b) VI_CAT_(a, b)
#define FN(suffix) VI_CAT(VI_MODEL, VI_CAT(_vi_, suffix))
#define DIM(suffix) VI_CAT(VI_UP, VI_CAT(_, suffix))
#define VI_STR_(a) #a
#define VI_STR(a) VI_STR_(a)

namespace virhc_py {

namespace {

constexpr int NX = DIM(NX), NU = DIM(NU), NW = DIM(NW), NPRM = DIM(NPRM);
constexpr int NQ = DIM(NQ), NY = DIM(NY), NREF = DIM(NREF), NYC = DIM(NYC);

using Fn = int (*)(const double**, double**, int*, double*, int);

bool all_finite(const double* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

/** Outcome of a Newton loop: the names the text driver printed, which the tests match on. */
const char* outcome(int status) { return status == 0 ? "ok" : status == 1 ? "non-finite" : "not-converged"; }

/** Newton on the step's residual from the generated guess: 0 ok, 1 non-finite, 2 iteration cap. */
int solve_step(const double* x, const double* u, const double* prm, double* w, int* iterations, double* residual) {
  double w_next[NW], res = HUGE_VAL;
  const double* arg[4] = {x, u, prm, nullptr};
  double* out[2] = {w, nullptr};
  if (FN(guess)(arg, out, nullptr, nullptr, 0) != 0) return 1;
  arg[2] = w;
  arg[3] = prm;
  out[0] = w_next;
  out[1] = &res;
  for (int it = 1; it <= DIM(NEWTON_MAX_ITER); ++it) {
    if (FN(newton)(arg, out, nullptr, nullptr, 0) != 0 || !std::isfinite(res) || !all_finite(w_next, NW)) {
      *iterations = it;
      *residual = res;
      return 1;
    }
    if (res <= DIM(NEWTON_TOL)) {
      *iterations = it;
      *residual = res;
      return 0;
    }
    std::memcpy(w, w_next, sizeof w_next);
  }
  *iterations = DIM(NEWTON_MAX_ITER);
  *residual = res;
  return 2;
}

int full_step(const double* x, const double* u, const double* prm, double* x_next, int* iterations,
              double* residual) {
  double w[NW];
  const int status = solve_step(x, u, prm, w, iterations, residual);
  if (status != 0) return status;
  const double* arg[4] = {x, u, w, prm};
  double* out[1] = {x_next};
  return FN(state)(arg, out, nullptr, nullptr, 0) == 0 ? 0 : 1;
}

int reference_solve(const double* y, const double* prm, double* z, int* iterations, double* residual) {
  double z_next[NREF], res = HUGE_VAL;
  const double* arg[3] = {y, prm, nullptr};
  double* out[2] = {z, nullptr};
  if (FN(reference_guess)(arg, out, nullptr, nullptr, 0) != 0) return 1;
  arg[1] = z;
  arg[2] = prm;
  out[0] = z_next;
  out[1] = &res;
  for (int it = 1; it <= DIM(REFERENCE_MAX_ITER); ++it) {
    if (FN(reference_newton)(arg, out, nullptr, nullptr, 0) != 0 || !std::isfinite(res) ||
        !all_finite(z_next, NREF)) {
      *iterations = it;
      *residual = res;
      return 1;
    }
    if (res <= DIM(REFERENCE_TOL)) {
      *iterations = it;
      *residual = res;
      return 0;
    }
    std::memcpy(z, z_next, sizeof z_next);
  }
  *iterations = DIM(REFERENCE_MAX_ITER);
  *residual = res;
  return 2;
}


template <int N>
struct Buf {
  double v[N > 0 ? N : 1];
};

template <int N>
Buf<N> arg(const In& a, const char* what) {
  Buf<N> b;
  take(a, b.v, N, what);
  return b;
}

nb::list strings(const char* const* s, int n) {
  nb::list out;
  for (int i = 0; i < n; ++i) out.append(nb::str(s[i]));
  return out;
}

nb::list reals(const double* v, int n) {
  nb::list out;
  for (int i = 0; i < n; ++i) out.append(v[i]);
  return out;
}

/** The dims header's controller facts; every array initialized from its macro, so this also
 *  proves each macro is a valid initializer of the size its dimension says. */
nb::dict facts() {
  static const double kin_min[] = DIM(INPUT_MIN), kin_max[] = DIM(INPUT_MAX);
  static const double kin_speed[] = DIM(INPUT_SPEED_MAX), kin_accel[] = DIM(INPUT_ACCEL_MAX);
  static const int measured[] = DIM(MEASURED);
  static const double meas_std[] = DIM(MEAS_STD_DEFAULT);
  static const double pl_min[] = DIM(PLAUSIBLE_MIN), pl_max[] = DIM(PLAUSIBLE_MAX);
  static const double default_prm[] = DIM(DEFAULT_PRM);
  static const char* const config_names[] = DIM(CONFIG_NAMES);
  static const char* const config_units[] = DIM(CONFIG_UNITS);
  static const char* const config_meanings[] = DIM(CONFIG_MEANINGS);
  static const char* const output_names[] = DIM(OUTPUT_NAMES);
  static const char* const param_names[] = DIM(PARAM_NAMES);
  static const char* const param_units[] = DIM(PARAM_UNITS);
  static const char* const param_meanings[] = DIM(PARAM_MEANINGS);
  static_assert(sizeof kin_min == NU * sizeof(double) && sizeof kin_max == NU * sizeof(double) &&
                    sizeof kin_speed == NU * sizeof(double) && sizeof kin_accel == NU * sizeof(double),
                "input limits: one per input");
  static_assert(sizeof measured == NQ * sizeof(int) && sizeof meas_std == NQ * sizeof(double) &&
                    sizeof pl_min == NQ * sizeof(double) && sizeof pl_max == NQ * sizeof(double) &&
                    sizeof config_names == NQ * sizeof(char*) && sizeof config_units == NQ * sizeof(char*) &&
                    sizeof config_meanings == NQ * sizeof(char*),
                "per-configuration facts: one per configuration");
  static_assert(sizeof output_names == NY * sizeof(char*), "one name per output");
  static_assert(sizeof param_names == NPRM * sizeof(char*) && sizeof param_units == NPRM * sizeof(char*) &&
                    sizeof param_meanings == NPRM * sizeof(char*) && sizeof default_prm == NPRM * sizeof(double),
                "per-parameter facts: one per parameter");
  int sum = 0;
  nb::list meas;
  for (int i = 0; i < NQ; ++i) {
    sum += measured[i];
    meas.append(measured[i]);
  }
  nb::dict d;
  d["sizes"] = nb::make_tuple(NY, NREF, DIM(NMEAS), sum);
  d["kin_min"] = reals(kin_min, NU);
  d["kin_max"] = reals(kin_max, NU);
  d["kin_speed"] = reals(kin_speed, NU);
  d["kin_accel"] = reals(kin_accel, NU);
  d["measured"] = meas;
  d["meas_std"] = reals(meas_std, NQ);
  d["plausible_min"] = reals(pl_min, NQ);
  d["plausible_max"] = reals(pl_max, NQ);
  d["default_prm"] = reals(default_prm, NPRM);
  d["config_names"] = strings(config_names, NQ);
  d["config_units"] = strings(config_units, NQ);
  d["config_meanings"] = strings(config_meanings, NQ);
  d["output_names"] = strings(output_names, NY);
  d["param_names"] = strings(param_names, NPRM);
  d["param_units"] = strings(param_units, NPRM);
  d["param_meanings"] = strings(param_meanings, NPRM);
  d["description"] = nb::str(DIM(MODEL_DESCRIPTION));
  return d;
}

double now_us() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

/** Microseconds per call of step, linearize and hessian_z, timed here so no Python call is counted. */
nb::dict bench(long calls, const In& xa, const In& ua, const In& pa) {
  if (calls < 1) throw nb::value_error("bench: calls must be >= 1");
  const auto x = arg<NX>(xa, "x");
  const auto u = arg<NU>(ua, "u");
  const auto prm = arg<NPRM>(pa, "prm");
  double w[NW], x_next[NX], a[NX * NX], b[NX * NU], z[NX], hxx[NX * NX], hxu[NX * NU], huu[NU * NU];
  double res = 0.0, sink = 0.0;
  int it = 0;
  for (int i = 0; i < NX; ++i) z[i] = 1.0 + 0.1 * i;
  nb::dict d;
  {
    nb::gil_scoped_release nogil;
    double t0 = now_us();
    for (long c = 0; c < calls; ++c) {
      full_step(x.v, u.v, prm.v, x_next, &it, &res);
      sink += x_next[0];
    }
    const double step_us = (now_us() - t0) / calls;
    solve_step(x.v, u.v, prm.v, w, &it, &res);
    const double* la[4] = {x.v, u.v, w, prm.v};
    double* lo[2] = {a, b};
    t0 = now_us();
    for (long c = 0; c < calls; ++c) {
      FN(linearize)(la, lo, nullptr, nullptr, 0);
      sink += a[0];
    }
    const double lin_us = (now_us() - t0) / calls;
    const double* ha[5] = {x.v, u.v, w, z, prm.v};
    double* ho[3] = {hxx, hxu, huu};
    t0 = now_us();
    for (long c = 0; c < calls; ++c) {
      FN(hessian_z)(ha, ho, nullptr, nullptr, 0);
      sink += hxx[0];
    }
    const double hes_us = (now_us() - t0) / calls;
    nb::gil_scoped_acquire gil;
    d["step_us"] = step_us;
    d["newton_iterations"] = it;
    d["linearize_us"] = lin_us;
    d["hessian_z_us"] = hes_us;
  }
  d["sink"] = sink;  // returned so the timed calls cannot be optimized away
  return d;
}

}  // namespace

void bind_vi(nb::module_& m) {
  m.attr("model") = VI_STR(VI_MODEL);
  m.attr("nx") = NX;
  m.attr("nu") = NU;
  m.attr("nw") = NW;
  m.attr("nq") = NQ;
  m.attr("ny") = NY;
  m.attr("nref") = NREF;
  m.attr("nprm") = NPRM;
  m.attr("nyc") = NYC;
  m.def("cost_output", [](const In& x, const In& u, const In& p) {
    auto xv = arg<NX>(x, "x");
    auto uv = arg<NU>(u, "u");
    auto pv = arg<NPRM>(p, "prm");
    double y[NYC];
    const double* a[3] = {xv.v, uv.v, pv.v};
    double* o[1] = {y};
    FN(cost_output)(a, o, nullptr, nullptr, 0);
    return give(y, {NYC});
  }, "cost_output(x, u, prm) -> y: the cost output the output cost weighs");
  m.def("cost_jacobian", [](const In& x, const In& u, const In& p) {
    auto xv = arg<NX>(x, "x");
    auto uv = arg<NU>(u, "u");
    auto pv = arg<NPRM>(p, "prm");
    double yx[NYC * NX], yu[NYC * NU];
    const double* a[3] = {xv.v, uv.v, pv.v};
    double* o[2] = {yx, yu};
    FN(cost_jacobian)(a, o, nullptr, nullptr, 0);
    return nb::make_tuple(give_colmajor(yx, NYC, NX), give_colmajor(yu, NYC, NU));
  }, "cost_jacobian(x, u, prm) -> (Yx, Yu)");
  m.def("cost_hessian_w", [](const In& x, const In& u, const In& wy, const In& p) {
    auto xv = arg<NX>(x, "x");
    auto uv = arg<NU>(u, "u");
    auto wv = arg<NYC>(wy, "wy");
    auto pv = arg<NPRM>(p, "prm");
    double hxx[NX * NX], hxu[NX * NU], huu[NU * NU];
    const double* a[4] = {xv.v, uv.v, wv.v, pv.v};
    double* o[3] = {hxx, hxu, huu};
    FN(cost_hessian_w)(a, o, nullptr, nullptr, 0);
    return nb::make_tuple(give_colmajor(hxx, NX, NX), give_colmajor(hxu, NX, NU), give_colmajor(huu, NU, NU));
  }, "cost_hessian_w(x, u, wy, prm) -> (Hxx, Hxu, Huu): the second derivatives of wy' y(x, u)");
  m.def("guess", [](const In& x, const In& u, const In& p) {
    auto xv = arg<NX>(x, "x");
    auto uv = arg<NU>(u, "u");
    auto pv = arg<NPRM>(p, "prm");
    double w0[NW];
    const double* a[3] = {xv.v, uv.v, pv.v};
    double* o[1] = {w0};
    FN(guess)(a, o, nullptr, nullptr, 0);
    return give(w0, {NW});
  }, "guess(x, u, prm) -> w0: the generated initial guess of the step's unknowns");
  m.def("newton", [](const In& x, const In& u, const In& w, const In& p) {
    auto xv = arg<NX>(x, "x");
    auto uv = arg<NU>(u, "u");
    auto wv = arg<NW>(w, "w");
    auto pv = arg<NPRM>(p, "prm");
    double wn[NW], res = 0.0;
    const double* a[4] = {xv.v, uv.v, wv.v, pv.v};
    double* o[2] = {wn, &res};
    FN(newton)(a, o, nullptr, nullptr, 0);
    return nb::make_tuple(give(wn, {NW}), res);
  }, "newton(x, u, w, prm) -> (w_next, residual): one Newton step on the step's residual");
  m.def("state", [](const In& x, const In& u, const In& w, const In& p) {
    auto xv = arg<NX>(x, "x");
    auto uv = arg<NU>(u, "u");
    auto wv = arg<NW>(w, "w");
    auto pv = arg<NPRM>(p, "prm");
    double xn[NX];
    const double* a[4] = {xv.v, uv.v, wv.v, pv.v};
    double* o[1] = {xn};
    FN(state)(a, o, nullptr, nullptr, 0);
    return give(xn, {NX});
  }, "state(x, u, w, prm) -> x_next from the step's unknowns");
  m.def("linearize", [](const In& x, const In& u, const In& w, const In& p) {
    auto xv = arg<NX>(x, "x");
    auto uv = arg<NU>(u, "u");
    auto wv = arg<NW>(w, "w");
    auto pv = arg<NPRM>(p, "prm");
    double am[NX * NX], bm[NX * NU];
    const double* a[4] = {xv.v, uv.v, wv.v, pv.v};
    double* o[2] = {am, bm};
    FN(linearize)(a, o, nullptr, nullptr, 0);
    return nb::make_tuple(give_colmajor(am, NX, NX), give_colmajor(bm, NX, NU));
  }, "linearize(x, u, w, prm) -> (A, B)");
  m.def("hessian_z", [](const In& x, const In& u, const In& w, const In& z, const In& p) {
    auto xv = arg<NX>(x, "x");
    auto uv = arg<NU>(u, "u");
    auto wv = arg<NW>(w, "w");
    auto zv = arg<NX>(z, "z");
    auto pv = arg<NPRM>(p, "prm");
    double hxx[NX * NX], hxu[NX * NU], huu[NU * NU];
    const double* a[5] = {xv.v, uv.v, wv.v, zv.v, pv.v};
    double* o[3] = {hxx, hxu, huu};
    FN(hessian_z)(a, o, nullptr, nullptr, 0);
    return nb::make_tuple(give_colmajor(hxx, NX, NX), give_colmajor(hxu, NX, NU), give_colmajor(huu, NU, NU));
  }, "hessian_z(x, u, w, z, prm) -> (Hxx, Hxu, Huu) of z . x_next");
  m.def("rest_state", [](const In& q, const In& p) {
    auto qv = arg<NQ>(q, "q");
    auto pv = arg<NPRM>(p, "prm");
    double x[NX];
    const double* a[2] = {qv.v, pv.v};
    double* o[1] = {x};
    FN(rest_state)(a, o, nullptr, nullptr, 0);
    return give(x, {NX});
  }, "rest_state(q, prm) -> x at rest at q");
  m.def("step", [](const In& x, const In& u, const In& p) {
    auto xv = arg<NX>(x, "x");
    auto uv = arg<NU>(u, "u");
    auto pv = arg<NPRM>(p, "prm");
    double xn[NX];
    int it = 0;
    double res = 0.0;
    const int st = full_step(xv.v, uv.v, pv.v, xn, &it, &res);
    return nb::make_tuple(std::string(outcome(st)), it, st == 0 ? give(xn, {NX}) : nb::none(), res);
  }, "step(x, u, prm) -> (outcome, newton_iterations, x_next or None, residual); outcome is "
     "'ok', 'non-finite' or 'not-converged'");
  m.def("rollout", [](const In& x0, const In& p, const In& us) {
    if (us.size() % NU != 0) throw nb::value_error("rollout: inputs must be n x nu");
    const std::size_t n = us.size() / NU;
    double x[NX];
    take(x0, x, NX, "x0");
    auto pv = arg<NPRM>(p, "prm");
    std::vector<double> xs(n * NX);
    int st = 0, it = 0;
    std::size_t k = 0;
    double res = 0.0;
    for (; k < n; ++k) {
      st = full_step(x, us.data() + k * NU, pv.v, xs.data() + k * NX, &it, &res);
      if (st != 0) break;
      std::memcpy(x, xs.data() + k * NX, sizeof x);
    }
    return nb::make_tuple(std::string(outcome(st)), static_cast<long>(k), give(xs.data(), {k, std::size_t(NX)}));
  }, "rollout(x0, prm, us) -> (outcome, steps_done, xs[steps_done, nx]): stops at the first failed step");
  m.def("bench", &bench, nb::arg("calls"), nb::arg("x"), nb::arg("u"), nb::arg("prm"),
        "bench(calls, x, u, prm) -> {step_us, newton_iterations, linearize_us, hessian_z_us, sink}");
  m.def("output", [](const In& q, const In& p) {
    auto qv = arg<NQ>(q, "q");
    auto pv = arg<NPRM>(p, "prm");
    double y[NY];
    const double* a[2] = {qv.v, pv.v};
    double* o[1] = {y};
    FN(output)(a, o, nullptr, nullptr, 0);
    return give(y, {NY});
  }, "output(q, prm) -> y");
  m.def("output_jacobian", [](const In& q, const In& p) {
    auto qv = arg<NQ>(q, "q");
    auto pv = arg<NPRM>(p, "prm");
    double j[NY * NQ];
    const double* a[2] = {qv.v, pv.v};
    double* o[1] = {j};
    FN(output_jacobian)(a, o, nullptr, nullptr, 0);
    return give_colmajor(j, NY, NQ);
  }, "output_jacobian(q, prm) -> dy/dq");
  m.def("rest_output", [](const In& p) {
    auto pv = arg<NPRM>(p, "prm");
    double y[NY];
    const double* a[1] = {pv.v};
    double* o[1] = {y};
    FN(rest_output)(a, o, nullptr, nullptr, 0);
    return give(y, {NY});
  }, "rest_output(prm) -> y at rest");
  m.def("reference_guess", [](const In& y, const In& p) {
    auto yv = arg<NY>(y, "y");
    auto pv = arg<NPRM>(p, "prm");
    double z[NREF];
    const double* a[2] = {yv.v, pv.v};
    double* o[1] = {z};
    FN(reference_guess)(a, o, nullptr, nullptr, 0);
    return give(z, {NREF});
  }, "reference_guess(y, prm) -> z0");
  m.def("reference_kkt", [](const In& y, const In& z, const In& p) {
    auto yv = arg<NY>(y, "y");
    auto zv = arg<NREF>(z, "z");
    auto pv = arg<NPRM>(p, "prm");
    double r[NREF];
    const double* a[3] = {yv.v, zv.v, pv.v};
    double* o[1] = {r};
    FN(reference_kkt)(a, o, nullptr, nullptr, 0);
    return give(r, {NREF});
  }, "reference_kkt(y, z, prm) -> the reference map's KKT residual");
  m.def("reference_newton", [](const In& y, const In& z, const In& p) {
    auto yv = arg<NY>(y, "y");
    auto zv = arg<NREF>(z, "z");
    auto pv = arg<NPRM>(p, "prm");
    double zn[NREF], res = 0.0;
    const double* a[3] = {yv.v, zv.v, pv.v};
    double* o[2] = {zn, &res};
    FN(reference_newton)(a, o, nullptr, nullptr, 0);
    return nb::make_tuple(give(zn, {NREF}), res);
  }, "reference_newton(y, z, prm) -> (z_next, residual)");
  m.def("reference_solve", [](const In& y, const In& p) {
    auto yv = arg<NY>(y, "y");
    auto pv = arg<NPRM>(p, "prm");
    double z[NREF];
    int it = 0;
    double res = 0.0;
    const int st = reference_solve(yv.v, pv.v, z, &it, &res);
    return nb::make_tuple(std::string(outcome(st)), it, st == 0 ? give(z, {NREF}) : nb::none(), res);
  }, "reference_solve(y, prm) -> (outcome, iterations, z or None, residual)");
  m.def("facts", &facts, "facts() -> the dims header's controller facts as lists (sizes, limits, names, ...)");
}

}  // namespace virhc_py

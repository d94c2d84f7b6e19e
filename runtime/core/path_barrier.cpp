#include "path_barrier.hpp"

#include <cmath>

// A model without path constraints has no generated path functions: nothing to compile.
#if VIRHC_NPC > 0

namespace virhc {

Real stage_path_barrier(const ModelVi& vi, const BarrierSettings& s, Real eps, const State& x, const Input& u,
                        const BarrierDerivatives& out) {
  PathValues c;
  if (vi.path_constraint(x, u, &c) != Status::Ok) return NAN;
  const bool gradient = out.gx || out.gu;
  const bool hessian = out.hxx || out.hxu || out.huu;
  PathJx cx;
  PathJu cu;
  if ((gradient || hessian) && vi.path_jacobian(x, u, &cx, &cu) != Status::Ok) return NAN;
  const PathValues scale = ModelFacts::path_scales();
  const Real delta = s.delta_per_eps * eps;
  PathValues curvature_weight = PathValues::Zero();  // eps beta'(z) dz/dc per constraint
  Real f = 0.0;
  for (int i = 0; i < kNpc; ++i) {
    const Real dz = -1.0 / scale[i];  // dz/dc
    const Real z = c[i] * dz;
    const BarrierTerm t = out.value ? relaxed_log(z - s.margin, delta) : relaxed_log_slope(z - s.margin, delta);
    f += eps * t.f;
    const Real d1 = eps * t.d1 * dz, d2 = eps * t.d2 * dz * dz;  // by c_i
    if (out.gx) *out.gx += d1 * cx.row(i).transpose();
    if (out.gu) *out.gu += d1 * cu.row(i).transpose();
    if (out.hxx) *out.hxx += d2 * cx.row(i).transpose() * cx.row(i);
    if (out.hxu) *out.hxu += d2 * cx.row(i).transpose() * cu.row(i);
    if (out.huu) *out.huu += d2 * cu.row(i).transpose() * cu.row(i);
    curvature_weight[i] = d1;
  }
  if (hessian) {
    MatA hxx;
    MatB hxu;
    MatUU huu;
    if (vi.path_hessian_w(x, u, curvature_weight, &hxx, &hxu, &huu) != Status::Ok) return NAN;
    if (out.hxx) *out.hxx += hxx;
    if (out.hxu) *out.hxu += hxu;
    if (out.huu) *out.huu += huu;
  }
  return f;
}

Real path_violation(const ModelVi& vi, const State& x, const Input& u) {
  PathValues c;
  if (vi.path_constraint(x, u, &c) != Status::Ok) return INFINITY;
  return c.cwiseQuotient(ModelFacts::path_scales()).maxCoeff();
}

}  // namespace virhc

#endif

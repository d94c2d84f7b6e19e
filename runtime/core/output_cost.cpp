#include "output_cost.hpp"

#include <cmath>

namespace virhc {

Real output_cost(const ModelVi& vi, const CostOutput& w, const State& x, const Input& u, const State& xref,
                 const Input& uref, const OutputCostDerivatives& out) {
  CostOutput y, yref;
  if (vi.cost_output(x, u, &y) != Status::Ok || vi.cost_output(xref, uref, &yref) != Status::Ok) return NAN;
  const CostOutput e = y - yref;
  const CostOutput we = w.cwiseProduct(e);
  const bool gradient = out.gx || out.gu;
  const bool hessian = out.hxx || out.hxu || out.huu;
  if (gradient || hessian) {
    CostJx yx;
    CostJu yu;
    if (vi.cost_jacobian(x, u, &yx, &yu) != Status::Ok) return NAN;
    if (out.gx) *out.gx += yx.transpose() * we;
    if (out.gu) *out.gu += yu.transpose() * we;
    const CostJx wyx = w.asDiagonal() * yx;
    const CostJu wyu = w.asDiagonal() * yu;
    if (out.hxx) *out.hxx += yx.transpose() * wyx;
    if (out.hxu) *out.hxu += yx.transpose() * wyu;
    if (out.huu) *out.huu += yu.transpose() * wyu;
  }
  if (hessian && out.exact) {
    MatA hxx;
    MatB hxu;
    MatUU huu;
    if (vi.cost_hessian_w(x, u, we, &hxx, &hxu, &huu) != Status::Ok) return NAN;
    if (out.hxx) *out.hxx += hxx;
    if (out.hxu) *out.hxu += hxu;
    if (out.huu) *out.huu += huu;
  }
  return 0.5 * e.dot(we);
}

}  // namespace virhc

#include "riccati.hpp"

#include <cmath>

namespace virhc {

namespace {
// A' M for symmetric results (M = P A with P symmetric): only the lower triangle is
// computed, 36 dot products instead of 64 (the Riccati recursions spend most of their
// time in this product).
MatA symmetric_at_m(const MatA& a, const MatA& m) {
  MatA out;
  for (int j = 0; j < kNx; ++j) {
    for (int i = j; i < kNx; ++i) {
      out(i, j) = a.col(i).dot(m.col(j));
      out(j, i) = out(i, j);
    }
  }
  return out;
}

// x = G^{-1} rhs, column by column (see file comment in riccati.hpp).
template <class Rhs, class Out>
void solve_columns(const Eigen::LLT<MatUU>& llt, const Rhs& rhs, Out* out) {
  for (int j = 0; j < rhs.cols(); ++j) {
    Input col = rhs.col(j);
    out->col(j) = llt.solve(col);
  }
}
}  // namespace

Status lqr_step(const MatA& a, const MatB& b, const MatA& q, const MatUU& r, MatA* p, Gain* k) {
  const MatB pb = (*p) * b;
  const MatUU g = r + b.transpose() * pb;
  const Eigen::LLT<MatUU> llt(g);
  if (llt.info() != Eigen::Success) return Status::NotPositiveDefinite;
  const Gain h = pb.transpose() * a;
  solve_columns(llt, h, k);
  // Q + A'P(A - BK) = Q + A'PA - H'K with H = B'PA (P symmetric).
  const MatA pa = (*p) * a;
  MatA next = q + symmetric_at_m(a, pa) - h.transpose() * (*k);
  *p = 0.5 * (next + next.transpose());
  return Status::Ok;
}

Status lq_step(const MatA& a, const MatB& b, const State& qlin, const Input& rlin, const MatA& qq, const MatB& s,
               const MatUU& rr, MatA* p, State* bvec, Gain* k, Input* c) {
  const MatB pb = (*p) * b;
  const MatUU g = rr + b.transpose() * pb;
  const Eigen::LLT<MatUU> llt(g);
  if (llt.info() != Eigen::Success) return Status::NotPositiveDefinite;
  const Gain h = s.transpose() + pb.transpose() * a;
  const Input glin = rlin + b.transpose() * (*bvec);
  solve_columns(llt, h, k);
  *c = llt.solve(glin);
  const MatA pa = (*p) * a;
  MatA next = qq + symmetric_at_m(a, pa) - k->transpose() * g * (*k);
  *p = 0.5 * (next + next.transpose());
  *bvec = qlin + a.transpose() * (*bvec) - k->transpose() * glin;
  return Status::Ok;
}

Status dare_gain(const MatA& a, const MatB& b, const MatA& q, const MatUU& r, Gain* k, MatA* p,
                 int max_iterations, Real tol, PreemptFn preempt) {
  *p = q;
  for (int it = 0; it < max_iterations; ++it) {
    if (preempt_due(preempt, it)) return Status::Preempted;
    const MatA before = *p;
    const Status st = lqr_step(a, b, q, r, p, k);
    if (st != Status::Ok) return st;
    const Real change = (*p - before).cwiseAbs().maxCoeff();
    if (!std::isfinite(change)) return Status::NotConverged;
    if (change <= tol * (1.0 + p->cwiseAbs().maxCoeff())) return Status::Ok;
  }
  return Status::NotConverged;
}

}  // namespace virhc

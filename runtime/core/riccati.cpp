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

// The structure the model declares (codegen/emit.py kinematic_rows_separate): rows
// q_kin,i and v_i of A and B are nonzero only in A's columns q_kin,i, v_i and B's column
// i. The other 2 nd rows (q_dyn, p) are dense. With VFree (velocity_columns_zero and no
// servo) A's columns v are zero too. The products below read only the other entries: the
// skipped ones are exact zeros, so only the order of the sums changes.
constexpr bool kSeparate = VIRHC_FACT(KINEMATIC_ROWS_SEPARATE) != 0;
constexpr bool kVelocityColumnsZero = VIRHC_FACT(VELOCITY_COLUMNS_ZERO) != 0;
// Only the servo wrapper fills A's v columns: a build without it (the small boards') has one
// kernel per recursion, not two.
constexpr bool velocity_free(bool vfree) { return kVelocityColumnsZero && (vfree || !kActuatorModelBuilt); }
constexpr int kNdyn = kNx - 2 * kNk;  // q_dyn and p rows
static_assert(!kSeparate || kNdyn > 0, "the structured products assume at least one dynamic configuration");
constexpr int dyn_row(int t) { return t < kNd ? t : kNq + (t - kNd); }
constexpr int q_row(int i) { return kNd + i; }
constexpr int v_row(int i) { return kNq + kNd + i; }
// The kinematic input whose rows may be nonzero in column j of A (IsB false) or B (true).
template <bool IsB>
constexpr int kin_col(int j) {
  if (IsB) return j < kNk ? j : -1;
  if (j >= kNd && j < kNq) return j - kNd;
  if (j >= kNq + kNd) return j - kNq - kNd;
  return -1;
}

#define VIRHC_ALWAYS_INLINE inline __attribute__((always_inline))

// Column i of X = A (IsB false) or B (true) dotted with y: only its structural nonzeros.
template <bool IsB>
VIRHC_ALWAYS_INLINE Real col_dot(const Real* xc, int i, const Real* y) {
  Real s = xc[dyn_row(0)] * y[dyn_row(0)];
#pragma GCC unroll 8
  for (int t = 1; t < kNdyn; ++t) s += xc[dyn_row(t)] * y[dyn_row(t)];
  const int k = kin_col<IsB>(i);
  if (k >= 0) s += xc[q_row(k)] * y[q_row(k)] + xc[v_row(k)] * y[v_row(k)];
  return s;
}

// out = P x for column j of X = A or B (structured): out[r] = sum over x's nonzero rows.
template <bool IsB>
VIRHC_ALWAYS_INLINE void p_col(const Real* p, const Real* xc, int j, Real* out) {
  Real coef[kNdyn];
#pragma GCC unroll 8
  for (int t = 0; t < kNdyn; ++t) coef[t] = xc[dyn_row(t)];
  for (int r = 0; r < kNx; ++r) {
    Real v = p[r + kNx * dyn_row(0)] * coef[0];
#pragma GCC unroll 8
    for (int t = 1; t < kNdyn; ++t) v += p[r + kNx * dyn_row(t)] * coef[t];
    out[r] = v;
  }
  const int i = kin_col<IsB>(j);
  if (i >= 0) {
    const Real cq = xc[q_row(i)], cv = xc[v_row(i)];
    const Real* pq = p + kNx * q_row(i);
    const Real* pv = p + kNx * v_row(i);
    for (int r = 0; r < kNx; ++r) out[r] += pq[r] * cq + pv[r] * cv;
  }
}

// G = L L' for the small G (Eigen's LLT, written out: the same pivot test, G(i, i) - sum
// <= 0 fails), and G^{-1} y by two triangular solves.
struct SmallCholesky {
  Real l[kNu][kNu];
  bool factor(const MatUU& g) {
    for (int j = 0; j < kNu; ++j) {
      Real d = g(j, j);
      for (int e = 0; e < j; ++e) d -= l[j][e] * l[j][e];
      if (d <= 0) return false;
      const Real sq = std::sqrt(d);
      l[j][j] = sq;
      for (int i = j + 1; i < kNu; ++i) {
        Real v = g(i, j);
        for (int e = 0; e < j; ++e) v -= l[i][e] * l[j][e];
        l[i][j] = v / sq;
      }
    }
    return true;
  }
  // In place: y <- G^{-1} y.
  VIRHC_ALWAYS_INLINE void solve(Real* y) const {
    for (int i = 0; i < kNu; ++i) {
      Real v = y[i];
      for (int e = 0; e < i; ++e) v -= l[i][e] * y[e];
      y[i] = v / l[i][i];
    }
    for (int i = kNu - 1; i >= 0; --i) {
      Real v = y[i];
      for (int e = i + 1; e < kNu; ++e) v -= l[e][i] * y[e];
      y[i] = v / l[i][i];
    }
  }
};

// Two columns at once (j0, j1 of X): each load of P serves both.
template <bool IsB>
VIRHC_ALWAYS_INLINE void p_col2(const Real* p, const Real* x, int j0, int j1, Real* out0, Real* out1) {
  const Real* xc0 = x + kNx * j0;
  const Real* xc1 = x + kNx * j1;
  Real c0[kNdyn], c1[kNdyn];
#pragma GCC unroll 8
  for (int t = 0; t < kNdyn; ++t) {
    c0[t] = xc0[dyn_row(t)];
    c1[t] = xc1[dyn_row(t)];
  }
  for (int r = 0; r < kNx; ++r) {
    Real pr = p[r + kNx * dyn_row(0)];
    Real v0 = pr * c0[0], v1 = pr * c1[0];
#pragma GCC unroll 8
    for (int t = 1; t < kNdyn; ++t) {
      pr = p[r + kNx * dyn_row(t)];
      v0 += pr * c0[t];
      v1 += pr * c1[t];
    }
    out0[r] = v0;
    out1[r] = v1;
  }
  for (int h = 0; h < 2; ++h) {
    const int j = h ? j1 : j0;
    const int i = kin_col<IsB>(j);
    if (i < 0) continue;
    const Real* xc = h ? xc1 : xc0;
    Real* out = h ? out1 : out0;
    const Real cq = xc[q_row(i)], cv = xc[v_row(i)];
    const Real* pq = p + kNx * q_row(i);
    const Real* pv = p + kNx * v_row(i);
    for (int r = 0; r < kNx; ++r) out[r] += pq[r] * cq + pv[r] * cv;
  }
}

// The structured step: K = G^{-1} H, G = R + B'PB, H = S' + B'PA, c = G^{-1} g,
// P <- Q + A'PA - H'K (symmetric: lower triangle, mirrored), b <- q + A'b - K'g.
// With VFree only A's first kNq + kNd columns (the v columns are last) are formed.
// Linear false: the LQR step, Q and R diagonal (qd, rd), no S and no linear terms.
// need_p false: only K (and c), P and b left as they are (the recursion's last stage).
template <bool Linear, bool VFree>
Status separate_step(const MatA& a, const MatB& b, const State* qlin, const Input* rlin, const MatA* qq,
                     const MatB* s, const MatUU* rr, const State* qd, const Input* rd, MatA* p, State* bvec,
                     Gain* k, Input* c, bool need_p) {
  constexpr int kNa = VFree ? kNq + kNd : kNx;
  const Real* A = a.data();
  const Real* B = b.data();
  const Real* P = p->data();
  Real pb[kNu][kNx];  // P B, by column
  {
    int j = 0;
    for (; j + 1 < kNu; j += 2) p_col2<true>(P, B, j, j + 1, pb[j], pb[j + 1]);
    if (j < kNu) p_col<true>(P, B + kNx * j, j, pb[j]);
  }
  MatUU g;
  for (int j = 0; j < kNu; ++j) {
    for (int i = j; i < kNu; ++i) {
      Real r0;
      if (Linear) {
        r0 = i == j ? (*rr)(i, i) : Real(0.5) * ((*rr)(i, j) + (*rr)(j, i));
      } else {
        r0 = i == j ? (*rd)[i] : Real(0);
      }
      g(i, j) = r0 + col_dot<true>(B + kNx * i, i, pb[j]);
      g(j, i) = g(i, j);
    }
  }
  SmallCholesky chol;
  if (!chol.factor(g)) return Status::NotPositiveDefinite;
  // H = S' + B'PA: H(i, j) = A(:, j) . (PB)(:, i), P being symmetric; K = G^{-1} H.
  Gain h;
  Real* K = k->data();
  for (int j = 0; j < kNx; ++j) {
    for (int i = 0; i < kNu; ++i) {
      Real v = j < kNa ? col_dot<false>(A + kNx * j, j, pb[i]) : Real(0);
      if (Linear) v += (*s)(j, i);
      h(i, j) = v;
      K[i + kNu * j] = v;
    }
    chol.solve(K + kNu * j);
  }
  Input glin;
  if (Linear) {
    for (int i = 0; i < kNu; ++i) glin[i] = (*rlin)[i] + col_dot<true>(B + kNx * i, i, bvec->data());
    *c = glin;
    chol.solve(c->data());
  }
  if (!need_p) return Status::Ok;
  Real m[kNa][kNx];  // P A, by column (the columns that may be nonzero)
  {
    int j = 0;
    for (; j + 1 < kNa; j += 2) p_col2<false>(P, A, j, j + 1, m[j], m[j + 1]);
    if (j < kNa) p_col<false>(P, A + kNx * j, j, m[j]);
  }
  const Real* H = h.data();
  Real* out = p->data();  // P is read only through m from here on
  for (int j = 0; j < kNx; ++j) {
    for (int i = j; i < kNx; ++i) {
      Real v;
      if (Linear) {
        v = i == j ? (*qq)(i, i) : Real(0.5) * ((*qq)(i, j) + (*qq)(j, i));
      } else {
        v = i == j ? (*qd)[i] : Real(0);
      }
#pragma GCC unroll 4
      for (int e = 0; e < kNu; ++e) v -= K[e + kNu * i] * H[e + kNu * j];
      if (i < kNa && j < kNa) v += col_dot<false>(A + kNx * i, i, m[j]);
      out[i + kNx * j] = v;
    }
  }
  for (int j = 0; j < kNx; ++j) {
    for (int i = 0; i < j; ++i) out[i + kNx * j] = out[j + kNx * i];
  }
  if (Linear) {
    State nb;
    for (int i = 0; i < kNx; ++i) {
      Real v = (*qlin)[i] - k->col(i).dot(glin);
      if (i < kNa) v += col_dot<false>(A + kNx * i, i, bvec->data());
      nb[i] = v;
    }
    *bvec = nb;
  }
  return Status::Ok;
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

Status lqr_step_model(const MatA& a, const MatB& b, const State& qd, const Input& rd, MatA* p, Gain* k, bool vfree,
                      bool need_p) {
  if constexpr (kSeparate && !kActuatorModelBuilt) {
    // The small boards' builds: the LQ kernel with zero linear terms (the same values), one
    // kernel less in flash.
    const MatA qq = qd.asDiagonal();
    const MatUU rr = rd.asDiagonal();
    const MatB s = MatB::Zero();
    const State zx = State::Zero();
    const Input zu = Input::Zero();
    State bvec = State::Zero();
    Input c;
    return lq_step_model(a, b, zx, zu, qq, s, rr, p, &bvec, k, &c, vfree, need_p);
  } else if constexpr (kSeparate) {
    if (velocity_free(vfree)) {
      return separate_step<false, true>(a, b, nullptr, nullptr, nullptr, nullptr, nullptr, &qd, &rd, p, nullptr, k,
                                        nullptr, need_p);
    }
    return separate_step<false, false>(a, b, nullptr, nullptr, nullptr, nullptr, nullptr, &qd, &rd, p, nullptr, k,
                                       nullptr, need_p);
  }
  return lqr_step(a, b, MatA(qd.asDiagonal()), MatUU(rd.asDiagonal()), p, k);
}

Status lq_step_model(const MatA& a, const MatB& b, const State& qlin, const Input& rlin, const MatA& qq,
                     const MatB& s, const MatUU& rr, MatA* p, State* bvec, Gain* k, Input* c, bool vfree,
                     bool need_p) {
  if constexpr (kSeparate) {
    if (velocity_free(vfree)) {
      return separate_step<true, true>(a, b, &qlin, &rlin, &qq, &s, &rr, nullptr, nullptr, p, bvec, k, c, need_p);
    }
    return separate_step<true, false>(a, b, &qlin, &rlin, &qq, &s, &rr, nullptr, nullptr, p, bvec, k, c, need_p);
  }
  return lq_step(a, b, qlin, rlin, qq, s, rr, p, bvec, k, c);
}

State model_at_times(const MatA& a, const State& y) {
  if constexpr (!kSeparate) return a.transpose() * y;
  State out;
  for (int i = 0; i < kNx; ++i) out[i] = col_dot<false>(a.data() + kNx * i, i, y.data());
  return out;
}

Input model_bt_times(const MatB& b, const State& y) {
  if constexpr (!kSeparate) return b.transpose() * y;
  Input out;
  for (int i = 0; i < kNu; ++i) out[i] = col_dot<true>(b.data() + kNx * i, i, y.data());
  return out;
}

State model_apply(const MatA& a, const MatB& b, const State& dx, const Input& du) {
  if constexpr (!kSeparate) return a * dx + b * du;
  State out;
  for (int t = 0; t < kNdyn; ++t) {
    const int r = dyn_row(t);
    out[r] = a.row(r).dot(dx) + b.row(r).dot(du);
  }
  for (int i = 0; i < kNk; ++i) {
    for (const int r : {q_row(i), v_row(i)}) {
      out[r] = a(r, q_row(i)) * dx[q_row(i)] + a(r, v_row(i)) * dx[v_row(i)] + b(r, i) * du[i];
    }
  }
  return out;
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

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

// The stage's quadratic and linear cost terms: Q, S, R and q, r (LQ) or the diagonals of Q
// and R (LQR: S, q and r zero).
struct StageTerms {
  const State* qlin;
  const Input* rlin;
  const MatA* qq;
  const MatB* s;
  const MatUU* rr;
  const State* qd;
  const Input* rd;
};

// A build without the servo wrapper (the small boards') runs the LQR through the LQ kernel,
// one kernel less in flash: then a Linear step may get qq null, meaning Q and R diagonal (qd,
// rd), S zero and zero linear terms, the LQR's values without forming the matrices.
constexpr bool kLqrThroughLq = kSeparate && !kActuatorModelBuilt;
template <bool Linear>
VIRHC_ALWAYS_INLINE bool full_terms(const StageTerms& st) {
  return Linear && (!kLqrThroughLq || st.qq != nullptr);
}

// Q(i, j) (i >= j) of the stage, symmetrized as the dense step does.
template <bool Linear>
VIRHC_ALWAYS_INLINE Real stage_q(const StageTerms& st, int i, int j) {
  if (full_terms<Linear>(st)) return i == j ? (*st.qq)(i, i) : Real(0.5) * ((*st.qq)(i, j) + (*st.qq)(j, i));
  return i == j ? (*st.qd)[i] : Real(0);
}
template <bool Linear>
VIRHC_ALWAYS_INLINE Real stage_r(const StageTerms& st, int i, int j) {
  if (full_terms<Linear>(st)) return i == j ? (*st.rr)(i, i) : Real(0.5) * ((*st.rr)(i, j) + (*st.rr)(j, i));
  return i == j ? (*st.rd)[i] : Real(0);
}

// The structured step with A's v columns not zero (servo lag folded in): K = G^{-1} H,
// G = R + B'PB, H = S' + B'PA, c = G^{-1} g, P <- Q + A'PA - H'K (symmetric: lower triangle,
// mirrored), b <- q + A'b - K'g. Linear false: the LQR step (StageTerms' diagonals).
// need_p false: only K (and c), P and b left as they are (the recursion's last stage).
template <bool Linear>
Status separate_step(const MatA& a, const MatB& b, const StageTerms& st, MatA* p, State* bvec, Gain* k, Input* c,
                     bool need_p) {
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
      g(i, j) = stage_r<Linear>(st, i, j) + col_dot<true>(B + kNx * i, i, pb[j]);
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
      Real v = col_dot<false>(A + kNx * j, j, pb[i]);
      if (Linear) v += (*st.s)(j, i);
      h(i, j) = v;
      K[i + kNu * j] = v;
    }
    chol.solve(K + kNu * j);
  }
  Input glin;
  if (Linear) {
    for (int i = 0; i < kNu; ++i) glin[i] = (*st.rlin)[i] + col_dot<true>(B + kNx * i, i, bvec->data());
    *c = glin;
    chol.solve(c->data());
  }
  if (!need_p) return Status::Ok;
  Real m[kNx][kNx];  // P A, by column
  {
    int j = 0;
    for (; j + 1 < kNx; j += 2) p_col2<false>(P, A, j, j + 1, m[j], m[j + 1]);
    if (j < kNx) p_col<false>(P, A + kNx * j, j, m[j]);
  }
  const Real* H = h.data();
  Real* out = p->data();  // P is read only through m from here on
  for (int j = 0; j < kNx; ++j) {
    for (int i = j; i < kNx; ++i) {
      Real v = stage_q<Linear>(st, i, j);
#pragma GCC unroll 4
      for (int e = 0; e < kNu; ++e) v -= K[e + kNu * i] * H[e + kNu * j];
      v += col_dot<false>(A + kNx * i, i, m[j]);
      out[i + kNx * j] = v;
    }
  }
  for (int j = 0; j < kNx; ++j) {
    for (int i = 0; i < j; ++i) out[i + kNx * j] = out[j + kNx * i];
  }
  if (Linear) {
    State nb;
    for (int i = 0; i < kNx; ++i)
      nb[i] = (*st.qlin)[i] - k->col(i).dot(glin) + col_dot<false>(A + kNx * i, i, bvec->data());
    *bvec = nb;
  }
  return Status::Ok;
}

// ---- The reduced step (A's v columns zero) ----
//
// With A's v columns zero, x_{k+1} = T xi with xi = (x without v, u) and T = [A(:, 0..kNa) B]:
// the cost-to-go's v rows enter only through T's kinematic rows, and P's own v rows at stage k
// come from the stage terms alone (Q_v - S_v K: the weights when S_v = 0). The step forms the
// stage's Hessian in xi, M = T'PT (kNxi = kNa + kNu square, symmetric), once; then
//   G = R + M_uu, H = S' + M_ua, K = G^{-1} H, P <- Q + M_aa - H'K, b <- q + A'b - K'g,
// a Schur complement on the reduced state instead of the products PB, PA, B'PB, B'PA, A'PA
// over all of x. T's columns have ndyn nonzeros (q_dyn, p rows) or, for a kinematic
// configuration or input, two more (its q_kin and v rows): each entry of M is taken from the
// side with the sparser column, and P's kinematic rows are only read where such a column
// meets one. All loops have compile-time trip counts and index tables: unrolled, the step is
// straight-line code (VIRHC_RICCATI_UNROLL 0, the small builds' choice: only the inner loops).
constexpr int kNa = kNq + kNd;    // x without its v entries (the v columns are last)
constexpr int kNxi = kNa + kNu;   // xi = (x_a, u)
constexpr int kKinSlots = kNk > 0 ? kNk : 1;
// The kinematic input whose rows T's column j has (or -1).
constexpr int xi_pair(int j) { return j < kNa ? kin_col<false>(j) : kin_col<true>(j - kNa); }
VIRHC_ALWAYS_INLINE const Real* xi_col(const Real* a, const Real* b, int j) {
  return j < kNa ? a + kNx * j : b + kNx * (j - kNa);
}
// (PT)(q_kin,k and v_k rows, column j) is needed when some i >= j has T's column i in pair
// k as well (and column j is in a pair): M(i, j) then needs T's kinematic rows.
struct KinRowsNeeded {
  bool at[kNxi][kKinSlots];
};
constexpr KinRowsNeeded kin_rows_needed() {
  KinRowsNeeded t{};
  for (int j = 0; j < kNxi; ++j) {
    for (int i = j; i < kNxi; ++i) {
      if (xi_pair(j) >= 0 && xi_pair(i) >= 0) t.at[j][xi_pair(i)] = true;
    }
  }
  return t;
}
constexpr KinRowsNeeded kKinRows = kin_rows_needed();

// The dot products over the dynamic rows and the sums over the inputs (VIRHC_UNROLL_INNER)
// are unrolled in every build; the loops around them only with VIRHC_RICCATI_UNROLL.
#define VIRHC_UNROLL_INNER _Pragma("GCC unroll 16")
#if !defined(VIRHC_RICCATI_UNROLL) || VIRHC_RICCATI_UNROLL
#define VIRHC_UNROLL _Pragma("GCC unroll 64")
constexpr bool kUnrolled = true;
#else
#define VIRHC_UNROLL _Pragma("GCC unroll 1")
constexpr bool kUnrolled = false;
#endif

// Straight-line code lets the compiler keep every entry of P, A and B it loaded for one
// column of T for the next ones, more than there are registers: the spills cost a store and a
// load each, more than loading the entry again. An empty asm that "changes" the pointers
// between columns makes it load again instead (no instruction of its own).
VIRHC_ALWAYS_INLINE void fresh_loads(const Real** a, const Real** b, const Real** p) {
#if defined(__GNUC__)
  __asm__("" : "+r"(*a), "+r"(*b), "+r"(*p));
#else
  (void)a, (void)b, (void)p;
#endif
}

// (P T)(r, j) = P(r, :) . T(:, j) over T's nonzeros: P's row r is its column r (symmetric).
VIRHC_ALWAYS_INLINE Real p_row_t(const Real* p, int r, const Real* tc, int kj) {
  const Real* pr = p + kNx * r;
  Real s = pr[dyn_row(0)] * tc[dyn_row(0)];
  VIRHC_UNROLL_INNER
  for (int t = 1; t < kNdyn; ++t) s += pr[dyn_row(t)] * tc[dyn_row(t)];
  if (kj >= 0) s += pr[q_row(kj)] * tc[q_row(kj)] + pr[v_row(kj)] * tc[v_row(kj)];
  return s;
}

// T(dyn rows, i) . y (y indexed by dynamic row).
VIRHC_ALWAYS_INLINE Real dyn_dot(const Real* tc, const Real* y) {
  Real s = tc[dyn_row(0)] * y[0];
  VIRHC_UNROLL_INNER
  for (int t = 1; t < kNdyn; ++t) s += tc[dyn_row(t)] * y[t];
  return s;
}

// M = T'PT (m[j][i] = M(i, j), i >= j), column by column of T: PT(:, c) on the dynamic rows
// (and on the kinematic rows kKinRows asks), then every entry it serves, each dotted with the
// sparser of its two columns of T: (i, c) for i >= c unless only column i has kinematic rows,
// and (c, j) for j < c when only column c has them.
VIRHC_ALWAYS_INLINE Real hessian_entry(const Real* A, const Real* B, int i, const Real* yd,
                                       const Real (&yk)[kKinSlots][2]) {
  const int ki = xi_pair(i);
  const Real* ti = xi_col(A, B, i);
  Real v = dyn_dot(ti, yd);
  if (ki >= 0) v += ti[q_row(ki)] * yk[ki][0] + ti[v_row(ki)] * yk[ki][1];
  return v;
}
// Whether column c's PT serves M(i, c), i >= c: not when only column i has kinematic rows.
constexpr bool serves_below(int i, int c) { return !(xi_pair(i) >= 0 && xi_pair(c) < 0); }

// Whether column c's PT serves an entry of M's u rows (i >= kNa): M(i, c) does unless only
// column i has kinematic rows, M(c, j) is a u row if c is.
constexpr bool serves_u_rows(int c) {
  for (int i = c > kNa ? c : kNa; i < kNxi; ++i) {
    if (serves_below(i, c)) return true;
  }
  return c >= kNa;
}

// NeedP false (the last stage, whose cost-to-go nobody reads): only M's u rows, its x_a rows
// zero (nothing reads them then, but the compiler cannot tell: it would warn of them).
template <bool NeedP>
VIRHC_ALWAYS_INLINE void stage_hessian(const Real* A, const Real* B, const Real* P, Real (&m)[kNxi][kNxi]) {
  if (!NeedP) {
    VIRHC_UNROLL
    for (int j = 0; j < kNa; ++j) {
      VIRHC_UNROLL
      for (int i = j; i < kNa; ++i) m[j][i] = Real(0);
    }
  }
  VIRHC_UNROLL
  for (int c = 0; c < kNxi; ++c) {
    if (!NeedP && !serves_u_rows(c)) continue;
    fresh_loads(&A, &B, &P);
    const int kc = xi_pair(c);
    const Real* tc = xi_col(A, B, c);
    Real yd[kNdyn];
    VIRHC_UNROLL_INNER
    for (int t = 0; t < kNdyn; ++t) yd[t] = p_row_t(P, dyn_row(t), tc, kc);
    Real yk[kKinSlots][2] = {};  // (the unrolled code keeps only the entries it uses)
    VIRHC_UNROLL_INNER
    for (int e = 0; e < kNk; ++e) {
      if (!kKinRows.at[c][e]) continue;
      yk[e][0] = p_row_t(P, q_row(e), tc, kc);
      yk[e][1] = p_row_t(P, v_row(e), tc, kc);
    }
    VIRHC_UNROLL
    for (int i = NeedP || c > kNa ? c : kNa; i < kNxi; ++i) {
      if (serves_below(i, c)) m[c][i] = hessian_entry(A, B, i, yd, yk);
    }
    if (kc < 0 || (!NeedP && c < kNa)) continue;
    VIRHC_UNROLL
    for (int j = 0; j < c; ++j) {
      if (xi_pair(j) < 0) m[j][c] = dyn_dot(xi_col(A, B, j), yd);
    }
  }
}

// The step on locals (nothing it reads aliases what it writes), the results stored last.
template <bool Linear>
Status reduced_step(const MatA& a, const MatB& b, const StageTerms& st, MatA* p, State* bvec, Gain* k, Input* c,
                    bool need_p) {
  const Real* A = a.data();
  const Real* B = b.data();
  Real m[kNxi][kNxi];
  // The loops' build (VIRHC_RICCATI_UNROLL off) forms all of M at every stage: one copy of it.
  if (need_p || !kUnrolled) {
    stage_hessian<true>(A, B, p->data(), m);
  } else {
    stage_hessian<false>(A, B, p->data(), m);
  }
  MatUU g;
  VIRHC_UNROLL_INNER
  for (int j = 0; j < kNu; ++j) {
    VIRHC_UNROLL_INNER
    for (int i = j; i < kNu; ++i) {
      g(i, j) = stage_r<Linear>(st, i, j) + m[kNa + j][kNa + i];
      g(j, i) = g(i, j);
    }
  }
  SmallCholesky chol;
  if (!chol.factor(g)) return Status::NotPositiveDefinite;
  // H = S' + M_ua (its v columns S_v'), K = G^{-1} H. Without S (LQR) K's v columns are zero.
  Real h[kNx][kNu], kk[kNx][kNu];  // by column of H and K
  VIRHC_UNROLL
  for (int j = 0; j < kNx; ++j) {
    VIRHC_UNROLL_INNER
    for (int e = 0; e < kNu; ++e) {
      Real v = j < kNa ? m[j][kNa + e] : Real(0);
      if (full_terms<Linear>(st)) v += (*st.s)(j, e);
      h[j][e] = v;
      kk[j][e] = v;
    }
    if (Linear || j < kNa) chol.solve(kk[j]);
  }
  Real bl[kNx], glin[kNu];
  if (Linear) {
    VIRHC_UNROLL_INNER
    for (int i = 0; i < kNx; ++i) bl[i] = (*bvec)[i];
    VIRHC_UNROLL_INNER
    for (int e = 0; e < kNu; ++e) glin[e] = (*st.rlin)[e] + col_dot<true>(B + kNx * e, e, bl);
    Real cl[kNu];
    VIRHC_UNROLL_INNER
    for (int e = 0; e < kNu; ++e) cl[e] = glin[e];
    chol.solve(cl);
    VIRHC_UNROLL_INNER
    for (int e = 0; e < kNu; ++e) (*c)[e] = cl[e];
  }
  VIRHC_UNROLL
  for (int j = 0; j < kNx; ++j) {
    VIRHC_UNROLL_INNER
    for (int e = 0; e < kNu; ++e) (*k)(e, j) = kk[j][e];
  }
  if (!need_p) return Status::Ok;
  Real* out = p->data();  // P was read only by stage_hessian
  VIRHC_UNROLL
  for (int j = 0; j < kNx; ++j) {
    VIRHC_UNROLL
    for (int i = j; i < kNx; ++i) {
      Real v = stage_q<Linear>(st, i, j);
      // Without S, K's v columns are zero: P's v rows are Q's.
      if (Linear || i < kNa) {
        VIRHC_UNROLL_INNER
        for (int e = 0; e < kNu; ++e) v -= kk[i][e] * h[j][e];
      }
      if (i < kNa) v += m[j][i];
      out[i + kNx * j] = v;
      out[j + kNx * i] = v;
    }
  }
  if (Linear) {
    VIRHC_UNROLL
    for (int i = 0; i < kNx; ++i) {
      Real kg = kk[i][0] * glin[0];
      VIRHC_UNROLL_INNER
      for (int e = 1; e < kNu; ++e) kg += kk[i][e] * glin[e];
      Real v = (*st.qlin)[i] - kg;
      if (i < kNa) v += col_dot<false>(A + kNx * i, i, bl);
      (*bvec)[i] = v;
    }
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
  if constexpr (kLqrThroughLq && kVelocityColumnsZero) {
    // The small boards' builds: the LQ kernel with diagonal weights and zero linear terms
    // (the same values; kLqrThroughLq).
    (void)vfree;
    const State zx = State::Zero();
    const Input zu = Input::Zero();
    const StageTerms st{&zx, &zu, nullptr, nullptr, nullptr, &qd, &rd};
    State bvec = State::Zero();
    Input c;
    return reduced_step<true>(a, b, st, p, &bvec, k, &c, need_p);
  } else if constexpr (kSeparate) {
    const StageTerms st{nullptr, nullptr, nullptr, nullptr, nullptr, &qd, &rd};
    if (velocity_free(vfree)) return reduced_step<false>(a, b, st, p, nullptr, k, nullptr, need_p);
    return separate_step<false>(a, b, st, p, nullptr, k, nullptr, need_p);
  }
  return lqr_step(a, b, MatA(qd.asDiagonal()), MatUU(rd.asDiagonal()), p, k);
}

Status lq_step_model(const MatA& a, const MatB& b, const State& qlin, const Input& rlin, const MatA& qq,
                     const MatB& s, const MatUU& rr, MatA* p, State* bvec, Gain* k, Input* c, bool vfree,
                     bool need_p) {
  if constexpr (kSeparate) {
    const StageTerms st{&qlin, &rlin, &qq, &s, &rr, nullptr, nullptr};
    if (velocity_free(vfree)) return reduced_step<true>(a, b, st, p, bvec, k, c, need_p);
    return separate_step<true>(a, b, st, p, bvec, k, c, need_p);
  }
  return lq_step(a, b, qlin, rlin, qq, s, rr, p, bvec, k, c);
}

// The products below form their result in a local array and copy it out last: stores to the
// returned vector could alias the operands and would make every operand load again.
State model_at_times(const MatA& a, const State& y, bool vfree) {
  if constexpr (!kSeparate) return a.transpose() * y;
  // A's v columns zero: so are those entries of A'y.
  const int na = velocity_free(vfree) ? kNa : kNx;
  Real o[kNx];
  VIRHC_UNROLL
  for (int i = 0; i < kNx; ++i) o[i] = i < na ? col_dot<false>(a.data() + kNx * i, i, y.data()) : Real(0);
  return Eigen::Map<const State>(o);
}

Input model_bt_times(const MatB& b, const State& y) {
  if constexpr (!kSeparate) return b.transpose() * y;
  Real o[kNu];
  VIRHC_UNROLL
  for (int i = 0; i < kNu; ++i) o[i] = col_dot<true>(b.data() + kNx * i, i, y.data());
  return Eigen::Map<const Input>(o);
}

namespace {
// A dx + B du over the structural nonzeros; VFree: without A's v columns.
template <bool VFree>
State apply_structured(const MatA& a, const MatB& b, const State& dx, const Input& du) {
  constexpr int na = VFree ? kNa : kNx;
  Real o[kNx];
  VIRHC_UNROLL
  for (int t = 0; t < kNdyn; ++t) {
    const int r = dyn_row(t);
    Real v = a(r, 0) * dx[0];
    VIRHC_UNROLL_INNER
    for (int j = 1; j < na; ++j) v += a(r, j) * dx[j];
    VIRHC_UNROLL_INNER
    for (int e = 0; e < kNu; ++e) v += b(r, e) * du[e];
    o[r] = v;
  }
  VIRHC_UNROLL
  for (int i = 0; i < kNk; ++i) {
    for (const int r : {q_row(i), v_row(i)}) {
      Real v = a(r, q_row(i)) * dx[q_row(i)];
      if (!VFree) v += a(r, v_row(i)) * dx[v_row(i)];
      o[r] = v + b(r, i) * du[i];
    }
  }
  return Eigen::Map<const State>(o);
}
}  // namespace

State model_apply(const MatA& a, const MatB& b, const State& dx, const Input& du, bool vfree) {
  if constexpr (!kSeparate) return a * dx + b * du;
  if (velocity_free(vfree)) return apply_structured<true>(a, b, dx, du);
  return apply_structured<false>(a, b, dx, du);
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

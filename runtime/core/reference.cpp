#include "reference.hpp"

#include <cmath>

namespace virhc {

namespace {
constexpr double kPi = 3.14159265358979323846;

double signed_power(double c, double e) {
  const double mag = std::pow(std::fabs(c), e);
  return c > 0 ? mag : (c < 0 ? -mag : 0.0);
}
}  // namespace

bool Reference::push(double t, double xm, double ym, double now, bool* dropped_needed) {
  *dropped_needed = false;
  if (!std::isfinite(t) || !std::isfinite(xm) || !std::isfinite(ym)) return false;
  if (count_ > 0 && !(t > at(count_ - 1).t)) return false;
  if (count_ == kMaxStreamPoints) {
    // The oldest point still counts while it is the left end of the segment around now.
    *dropped_needed = at(1).t > now;
    head_ = (head_ + 1) % kMaxStreamPoints;
    --count_;
  }
  points_[(head_ + count_) % kMaxStreamPoints] = Point{t, xm, ym};
  ++count_;
  return true;
}

void Reference::payload(double t, double* xm, double* ym) const {
  if (streamed_) {
    if (count_ == 0) {  // nothing streamed yet: hang still where the superellipse starts
      *xm = 0.0;
      *ym = h0_ - ellipse_.r0;
      return;
    }
    if (t <= at(0).t) {
      *xm = at(0).xm;
      *ym = at(0).ym;
      return;
    }
    if (t >= at(count_ - 1).t) {  // the future is unknown: hold the newest point
      *xm = at(count_ - 1).xm;
      *ym = at(count_ - 1).ym;
      return;
    }
    int lo = 0, hi = count_ - 1;  // at(lo).t < t < at(hi).t
    while (hi - lo > 1) {
      const int mid = (lo + hi) / 2;
      (at(mid).t <= t ? lo : hi) = mid;
    }
    const Point& a = at(lo);
    const Point& b = at(hi);
    const double s = (t - a.t) / (b.t - a.t);
    *xm = a.xm + s * (b.xm - a.xm);
    *ym = a.ym + s * (b.ym - a.ym);
    return;
  }
  const SuperellipseParams& e = ellipse_;
  const double tt = t < e.tper ? t : e.tper;
  const double th = 2.0 * kPi * tt / e.tper + kPi / 2.0;
  *xm = signed_power(std::cos(th), 2.0 / e.n) * e.rx;
  *ym = signed_power(std::sin(th), 2.0 / e.n) * e.ry + (h0_ - e.r0) - e.ry;
}

Config Reference::configs(double t) const {
  double xm, ym;
  payload(t, &xm, &ym);
  Config q;
  q << xm, ym, xm, h0_ - ym;
  return q;
}

State Reference::state(double t) const {
  State x = State::Zero();
  x.head<kNq>() = configs(t);
  return x;
}

}  // namespace virhc

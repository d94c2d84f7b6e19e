#include "reference.hpp"

namespace virhc {

bool Reference::push(Real t, const Output& y, Real now, bool* dropped_needed) {
  *dropped_needed = false;
  if (!std::isfinite(t) || !y.allFinite()) return false;
  if (count_ > 0 && !(t > at(count_ - 1).t)) return false;
  if (count_ == kMaxStreamPoints) {
    // The oldest point still counts while it is the left end of the segment around now.
    *dropped_needed = at(1).t > now;
    head_ = (head_ + 1) % kMaxStreamPoints;
    --count_;
    changed_below_ = std::fmax(changed_below_, at(0).t);  // before the new oldest point
  }
  // Before the first point the reference was the built-in start; after the newest it held it.
  note_change(count_ == 0 ? -INFINITY : at(count_ - 1).t);
  points_[(head_ + count_) % kMaxStreamPoints] = Point{t, y};
  ++count_;
  return true;
}

void Reference::take_changes(Real* from, Real* below) {
  *from = changed_from_;
  *below = changed_below_;
  changed_from_ = INFINITY;
  changed_below_ = -INFINITY;
}

Output Reference::output(Real t) const {
  if (streamed_ && count_ > 0) {
    if (t <= at(0).t) return Output(at(0).y);
    if (t >= at(count_ - 1).t) return Output(at(count_ - 1).y);  // the future is unknown: hold the newest point
    int lo = 0, hi = count_ - 1;  // at(lo).t < t < at(hi).t
    while (hi - lo > 1) {
      const int mid = (lo + hi) / 2;
      (at(mid).t <= t ? lo : hi) = mid;
    }
    const Point& a = at(lo);
    const Point& b = at(hi);
    const Real s = (t - a.t) / (b.t - a.t);
    return Output(a.y + s * (b.y - a.y));
  }
  // Nothing streamed yet: stand still where the built-in reference starts.
  Output y;
  if (vi_->builtin_reference(streamed_ ? 0.0 : t, builtin_, &y) != Status::Ok) return Output::Constant(NAN);
  return y;
}

Config Reference::configs(Real t) const {
  const Output y = output(t);
  Config q;
  if (!y.allFinite() || vi_->reference_configuration(y, have_warm_ ? &warm_ : nullptr, &q) != Status::Ok)
    return Config::Constant(NAN);
  warm_ = q;
  have_warm_ = true;
  return q;
}

}  // namespace virhc

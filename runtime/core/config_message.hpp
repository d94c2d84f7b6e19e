/**
 * @file config_message.hpp
 * @brief CONFIGURE message <-> ControllerConfig: the wire form and the core's form of a run.
 *
 * The core validates a configuration by its wire form (the generated proto::validate holds
 * every field's range, from the protocol schema) and then the relations between fields, so
 * a caller that never saw a wire message is checked by exactly the same rules.
 */
#pragma once

#include "config.hpp"
#include "messages.hpp"

namespace virhc {

/** @brief A core vector from a wire array: the wire carries doubles whatever the core computes in (Real). */
template <class Vec, std::size_t N>
Vec from_wire(const double (&src)[N]) {
  static_assert(N == Vec::RowsAtCompileTime, "array size differs from the core's vector");
  Vec v;
  for (std::size_t i = 0; i < N; ++i) v[static_cast<Eigen::Index>(i)] = static_cast<Real>(src[i]);
  return v;
}

/** @brief Copy every CONFIGURE field into a ControllerConfig (flags' reserved bits are dropped). */
ControllerConfig from_message(const proto::Configure& m);

/** @brief The CONFIGURE message that carries @p c (from_message(to_message(c)) == c). */
proto::Configure to_message(const ControllerConfig& c);

}  // namespace virhc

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

/** @brief Copy every CONFIGURE field into a ControllerConfig (flags' reserved bits are dropped). */
ControllerConfig from_message(const proto::Configure& m);

/** @brief The CONFIGURE message that carries @p c (from_message(to_message(c)) == c). */
proto::Configure to_message(const ControllerConfig& c);

}  // namespace virhc

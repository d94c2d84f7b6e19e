/**
 * @file configure_message.hpp
 * @brief CONFIGURE message <-> ControllerConfig (the core knows nothing of the wire).
 */
#pragma once

#include "config.hpp"
#include "messages.hpp"

namespace virhc::firmware {

/** @brief Copy every CONFIGURE field into a ControllerConfig (validation is the core's). */
ControllerConfig from_message(const proto::Configure& m);

}  // namespace virhc::firmware

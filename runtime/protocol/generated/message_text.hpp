// GENERATED FILE - DO NOT EDIT. A text form of every message, for tests (not built into firmware).
// Written by `python -m virhc codegen` (generator version 4) from
// virhc/codegen/protocol/catalog.py; `python -m virhc codegen --check` tells if it is stale.

#pragma once

#include <cstddef>

#include "messages.hpp"

namespace virhc::proto {

/**
 * @brief `name=value ...` in wire order into @p out (NUL-terminated, cut at @p cap):
 * integers in decimal, doubles as %.17g, arrays comma-separated, texts as hex bytes.
 * virhc/host/protocol.py message_text() writes the same, so the codecs compare decoded values.
 * @{
 */
void to_text(const Hello& msg, char* out, std::size_t cap);
void to_text(const Configure& msg, char* out, std::size_t cap);
void to_text(const Start& msg, char* out, std::size_t cap);
void to_text(const Stop& msg, char* out, std::size_t cap);
void to_text(const Estop& msg, char* out, std::size_t cap);
void to_text(const GetFaults& msg, char* out, std::size_t cap);
void to_text(const Reset& msg, char* out, std::size_t cap);
void to_text(const Measurement& msg, char* out, std::size_t cap);
void to_text(const ReferencePoint& msg, char* out, std::size_t cap);
void to_text(const Ack& msg, char* out, std::size_t cap);
void to_text(const Info& msg, char* out, std::size_t cap);
void to_text(const Started& msg, char* out, std::size_t cap);
void to_text(const Command& msg, char* out, std::size_t cap);
void to_text(const Telemetry& msg, char* out, std::size_t cap);
void to_text(const Faults& msg, char* out, std::size_t cap);
void to_text(const Log& msg, char* out, std::size_t cap);
void to_text(const Error& msg, char* out, std::size_t cap);
/** @} */

}  // namespace virhc::proto

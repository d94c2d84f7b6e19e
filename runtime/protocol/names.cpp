#include "msg_types.hpp"

namespace virhc::proto {

// Switches without a default: -Wall then flags an enumerator added without a name.
const char* to_string(ErrorCode code) {
  switch (code) {
    case ErrorCode::BadLength: return "bad_length";
    case ErrorCode::UnknownType: return "unknown_type";
    case ErrorCode::BadVersion: return "bad_version";
    case ErrorCode::BadValue: return "bad_value";
    case ErrorCode::BadMode: return "bad_mode";
    case ErrorCode::NotConfigured: return "not_configured";
    case ErrorCode::SolverFailed: return "solver_failed";
    case ErrorCode::OverCapacity: return "over_capacity";
  }
  return "unknown";
}

const char* to_string(MsgType type) {
  switch (type) {
    case MsgType::Hello: return "HELLO";
    case MsgType::Configure: return "CONFIGURE";
    case MsgType::Start: return "START";
    case MsgType::Stop: return "STOP";
    case MsgType::Estop: return "ESTOP";
    case MsgType::GetFaults: return "GET_FAULTS";
    case MsgType::Reset: return "RESET";
    case MsgType::Measurement: return "MEASUREMENT";
    case MsgType::ReferencePoint: return "REFERENCE_POINT";
    case MsgType::Ack: return "ACK";
    case MsgType::Info: return "INFO";
    case MsgType::Started: return "STARTED";
    case MsgType::Command: return "COMMAND";
    case MsgType::Telemetry: return "TELEMETRY";
    case MsgType::Faults: return "FAULTS";
    case MsgType::Log: return "LOG";
    case MsgType::Error: return "ERROR";
  }
  return "UNKNOWN";
}

}  // namespace virhc::proto

/**
 * @file firmware_binding.cpp
 * @brief The firmware loop in process: bytes in, virhc::firmware::poll, bytes out.
 *
 * The firmware is one global instance per module (its control core, decoder and watchdog
 * are static storage, as on a board): firmware_init resets it to power-up, and every
 * exchange drives that one instance. Time is the real monotonic clock (runtime/hal/inproc).
 */
#include <stdexcept>
#include <string>
#include <vector>

#include <nanobind/stl/string.h>

#include "core_binding.hpp"
#include "firmware.hpp"
#include "hal/inproc/hal_inproc.hpp"
#include "protocol_enums.hpp"

namespace virhc_py {

namespace nb = nanobind;

namespace {

bool g_initialized = false;

void firmware_init(int target) {
  if (target < 0 || !virhc::proto::is_target(static_cast<std::uint32_t>(target)))
    throw nb::value_error("firmware_init: unknown target code");
  virhc::inproc::clear();
  virhc::firmware::init(static_cast<virhc::proto::Target>(target));
  g_initialized = true;
}

nb::bytes firmware_exchange(nb::bytes data, std::uint32_t wait_us) {
  if (!g_initialized) throw std::runtime_error("firmware_exchange before firmware_init");
  virhc::inproc::rx_append(reinterpret_cast<const std::uint8_t*>(data.c_str()), data.size());
  {
    // The loop may sleep out wait_us on a quiet line: let other Python threads run meanwhile.
    nb::gil_scoped_release nogil;
    virhc::firmware::poll(wait_us);
  }
  std::vector<std::uint8_t> out(virhc::inproc::tx_size());
  virhc::inproc::take_tx(out.data(), out.size());
  return nb::bytes(reinterpret_cast<const char*>(out.data()), out.size());
}

}  // namespace

void bind_firmware(nb::module_& m) {
  m.def("firmware_init", &firmware_init, nb::arg("target") = static_cast<int>(virhc::proto::Target::Host),
        "firmware_init(target=0) -> None: the module's one firmware instance to power-up (target: INFO's code)");
  m.def("firmware_exchange", &firmware_exchange, nb::arg("data"), nb::arg("wait_us") = 0,
        "firmware_exchange(data, wait_us=0) -> bytes: append data to the firmware's RX, run one poll (waiting "
        "at most wait_us for input when there is none), return what it wrote");
}

}  // namespace virhc_py

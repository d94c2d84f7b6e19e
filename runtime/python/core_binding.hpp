/** @file core_binding.hpp @brief The parts of virhc_core_<model>, each adding its functions to the module. */
#pragma once

#include <nanobind/nanobind.h>

namespace virhc_py {
/** optimize, dare, lq, barrier, solve_windows (optimizer_binding.cpp). */
void bind_optimizer(nanobind::module_& m);
/** firmware_init, firmware_exchange: the firmware over the in-process HAL (firmware_binding.cpp). */
void bind_firmware(nanobind::module_& m);
}  // namespace virhc_py

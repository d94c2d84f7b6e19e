/** @file vi_binding.hpp @brief Adds one model's generated VI functions to a Python module. */
#pragma once

#include <nanobind/nanobind.h>

namespace virhc_py {
/** The functions of the model vi_binding.cpp was compiled for (its VI_MODEL). */
void bind_vi(nanobind::module_& m);
}  // namespace virhc_py

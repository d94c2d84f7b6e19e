/**
 * @file arrays.hpp
 * @brief NumPy arrays in and out of the binding: a checked copy in, an owned copy out.
 *
 * Copies both ways: the core keeps fixed-size storage of its own, and a result must outlive
 * the next call that overwrites that storage.
 */
#pragma once

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <cstddef>
#include <cstring>
#include <initializer_list>
#include <string>

namespace virhc_py {

namespace nb = nanobind;

/** Any float64 array on the CPU, C-contiguous (NumPy converts lists and other dtypes when asked). */
using In = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using Out = nb::ndarray<nb::numpy, double>;

/** @brief Copy @p a into @p dst after checking it holds exactly @p n numbers (any shape). */
inline void take(const In& a, double* dst, std::size_t n, const char* what) {
  if (a.size() != n)
    throw nb::value_error((std::string(what) + ": expected " + std::to_string(n) + " numbers, got " +
                           std::to_string(a.size()))
                              .c_str());
  if (n) std::memcpy(dst, a.data(), n * sizeof(double));
}

/** @brief A new NumPy array of @p shape holding a copy of @p src (row-major). */
inline nb::object give(const double* src, std::initializer_list<std::size_t> shape) {
  std::size_t n = 1;
  for (std::size_t s : shape) n *= s;
  double* data = new double[n ? n : 1];
  if (n) std::memcpy(data, src, n * sizeof(double));
  nb::capsule owner(data, [](void* p) noexcept { delete[] static_cast<double*>(p); });
  return Out(data, shape.size(), shape.begin(), owner).cast();
}

/** @brief A column-major (CasADi / Eigen) rows x cols block as a NumPy matrix. */
inline nb::object give_colmajor(const double* src, std::size_t rows, std::size_t cols) {
  const std::size_t n = rows * cols;
  double* data = new double[n > 0 ? n : 1];
  for (std::size_t i = 0; i < rows; ++i)
    for (std::size_t j = 0; j < cols; ++j) data[i * cols + j] = src[j * rows + i];
  nb::capsule owner(data, [](void* p) noexcept { delete[] static_cast<double*>(p); });
  const std::size_t shape[2] = {rows, cols};
  return Out(data, 2, shape, owner).cast();
}

}  // namespace virhc_py

// Conversions between numpy arrays and the kernel's types for the bindings: every input's size and
// finiteness checked here (std::invalid_argument -> Python ValueError), never trusted.
#pragma once

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <string>
#include <vector>

#include "types.hpp"

namespace rcm::py {

namespace nb = nanobind;
using Array = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using Out = nb::ndarray<nb::numpy, double>;

std::string shape_text(const Array& array);
// The array's values, checked to be finite and to have exactly this shape.
std::vector<double> values(const Array& array, std::initializer_list<size_t> shape, const char* name);
VecQ configuration(const Array& array, const char* name = "configuration");
Vec3 vec3(const Array& array, const char* name);
Mat3 mat3(const double* row_major);
Path path(const Array& array, const char* name = "path");   // (n, 7), n >= 1
size_t rows_of(const Array& array, size_t columns, const char* name);  // (n, columns) or (0,)

Out to_numpy(const std::vector<double>& data, std::initializer_list<size_t> shape);
Out to_numpy(const VecQ& q);
Out to_numpy(const Path& path);

}  // namespace rcm::py

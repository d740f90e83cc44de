#include "arrays.hpp"

#include <cmath>
#include <cstring>
#include <stdexcept>

namespace rcm::py {

std::string shape_text(const Array& array) {
  std::string text = "(";
  for (size_t i = 0; i < array.ndim(); ++i)
    text += std::to_string(array.shape(i)) + (array.ndim() == 1 ? "," : i + 1 < array.ndim() ? ", " : "");
  return text + ")";
}

static void require_finite(const double* data, size_t count, const char* name) {
  for (size_t i = 0; i < count; ++i)
    if (!std::isfinite(data[i])) throw std::invalid_argument(std::string(name) + " must be finite");
}

std::vector<double> values(const Array& array, std::initializer_list<size_t> shape, const char* name) {
  bool same = array.ndim() == shape.size();
  size_t axis = 0;
  for (size_t extent : shape) same = same && array.shape(axis++) == extent;
  if (!same) throw std::invalid_argument(std::string(name) + " has the wrong shape " + shape_text(array));
  require_finite(array.data(), array.size(), name);
  return std::vector<double>(array.data(), array.data() + array.size());
}

VecQ configuration(const Array& array, const char* name) {
  if (array.ndim() != 1 || array.shape(0) != kJoints)
    throw std::invalid_argument("a configuration has 7 joint angles, got shape " + shape_text(array));
  require_finite(array.data(), kJoints, name);
  return Eigen::Map<const VecQ>(array.data());
}

Vec3 vec3(const Array& array, const char* name) {
  const std::vector<double> v = values(array, {3}, name);
  return {v[0], v[1], v[2]};
}

Mat3 mat3(const double* row_major) {
  return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(row_major);
}

size_t rows_of(const Array& array, size_t columns, const char* name) {
  if (array.ndim() == 1 && array.shape(0) == 0) return 0;
  if (array.ndim() != 2 || array.shape(1) != columns)
    throw std::invalid_argument(std::string(name) + " must have shape (n, " + std::to_string(columns) +
                                "), got " + shape_text(array));
  require_finite(array.data(), array.size(), name);
  return array.shape(0);
}

Path path(const Array& array, const char* name) {
  const size_t count = rows_of(array, kJoints, name);
  if (count == 0) throw std::invalid_argument(std::string(name) + " needs at least one configuration");
  Path result(count);
  for (size_t i = 0; i < count; ++i) result[i] = Eigen::Map<const VecQ>(array.data() + i * kJoints);
  return result;
}

Out to_numpy(const std::vector<double>& data, std::initializer_list<size_t> shape) {
  double* buffer = new double[data.size() ? data.size() : 1];
  std::memcpy(buffer, data.data(), data.size() * sizeof(double));
  nb::capsule owner(buffer, [](void* p) noexcept { delete[] static_cast<double*>(p); });
  return Out(buffer, shape.size(), shape.begin(), owner);
}

Out to_numpy(const VecQ& q) { return to_numpy(std::vector<double>(q.data(), q.data() + kJoints), {kJoints}); }

Out to_numpy(const Path& path) {
  std::vector<double> flat;
  flat.reserve(path.size() * kJoints);
  for (const VecQ& q : path) flat.insert(flat.end(), q.data(), q.data() + kJoints);
  return to_numpy(flat, {path.size(), static_cast<size_t>(kJoints)});
}

}  // namespace rcm::py

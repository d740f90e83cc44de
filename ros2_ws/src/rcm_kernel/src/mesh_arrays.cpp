#include "mesh_arrays.hpp"

#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>

namespace rcm::py {

namespace {

// The mesh of these vertices and triangles, shared with every live checker that has the same
// (a checker per port or check set: each would otherwise build its tree and grid again).
std::shared_ptr<const Mesh> shared_mesh(std::vector<Vec3> points, std::vector<std::array<int, 3>> faces) {
  static std::mutex lock;
  static std::map<std::string, std::weak_ptr<const Mesh>> meshes;
  std::string key(points.size() * sizeof(Vec3) + faces.size() * sizeof(faces[0]), '\0');
  std::memcpy(key.data(), points.data(), points.size() * sizeof(Vec3));
  std::memcpy(key.data() + points.size() * sizeof(Vec3), faces.data(), faces.size() * sizeof(faces[0]));
  const std::lock_guard<std::mutex> guard(lock);
  if (auto found = meshes.find(key); found != meshes.end())
    if (std::shared_ptr<const Mesh> mesh = found->second.lock()) return mesh;
  for (auto entry = meshes.begin(); entry != meshes.end();)
    entry = entry->second.expired() ? meshes.erase(entry) : std::next(entry);
  auto mesh = std::make_shared<const Mesh>(std::move(points), std::move(faces));
  meshes[std::move(key)] = mesh;
  return mesh;
}

}  // namespace

std::shared_ptr<const Mesh> make_mesh(const Array& vertices, const Array& triangles) {
  const size_t n = rows_of(vertices, 3, "mesh_vertices"), m = rows_of(triangles, 3, "mesh_triangles");
  std::vector<Vec3> points(n);
  for (size_t i = 0; i < n; ++i) points[i] = Eigen::Map<const Vec3>(vertices.data() + 3 * i);
  std::vector<std::array<int, 3>> faces(m);
  for (size_t i = 0; i < m; ++i)
    for (int k = 0; k < 3; ++k) {
      const double index = triangles.data()[3 * i + k];
      if (index != std::floor(index) || index < 0 || index >= static_cast<double>(n))
        throw std::invalid_argument("mesh_triangles must index the mesh's vertices");
      faces[i][k] = static_cast<int>(index);
    }
  return shared_mesh(std::move(points), std::move(faces));
}

}  // namespace rcm::py

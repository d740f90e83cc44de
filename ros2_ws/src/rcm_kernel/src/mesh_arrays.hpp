// Meshes from the Python side's arrays.
#pragma once

#include <memory>

#include "arrays.hpp"
#include "mesh.hpp"

namespace rcm::py {

// The mesh of (n, 3) base-frame vertices and (m, 3) vertex indices (as floats: exact below 2^53),
// shared with every live checker made from the same arrays. Throws std::invalid_argument when an
// index is not one of the vertices'.
std::shared_ptr<const Mesh> make_mesh(const Array& vertices, const Array& triangles);

}  // namespace rcm::py

// A triangle mesh obstacle in the base frame with a tree of axis-aligned boxes over its triangles: the
// exact distance of a segment from the mesh's surface (the surface only: a segment wholly inside
// a closed mesh is at a positive distance, as with coal's BVH meshes).
#pragma once

#include <array>
#include <limits>
#include <vector>

#include "types.hpp"

namespace rcm {

class Mesh {
 public:
  // vertices in the base frame; triangles index them. Throws std::invalid_argument when empty or
  // an index is out of range.
  Mesh(std::vector<Vec3> vertices, std::vector<std::array<int, 3>> triangles);

  // Distance of the segment a-b from the nearest triangle (0 when it crosses one); with `stop`,
  // the search ends once the distance is known to be at least stop (returning stop then).
  double segment_distance(const Vec3& a, const Vec3& b,
                          double stop = std::numeric_limits<double>::infinity()) const;
  // Signed distance of x from the surface, negative inside: the sign by the angle-weighted
  // pseudo-normal of the nearest feature (face, edge or vertex; Baerentzen and Aanaes), which
  // needs a closed, consistently oriented mesh (a patient body's, checked where it is read).
  double signed_distance(const Vec3& x) const;
  // A value of the signed distance's sign and of no more than its magnitude: from the nearest node
  // of the hint grid (the distance is 1-Lipschitz) where that leaves at least a grid step, the
  // exact one elsewhere (near the surface). Margins taken from it are the exact ones or less.
  double signed_distance_bound(const Vec3& x) const;
  // The smallest fraction t in [0, 1] at which a + t (b - a) crosses a triangle, or a negative
  // number when the segment crosses none; `leaving`: whether it crosses outward there (a was
  // inside: the mesh is closed and wound outward).
  double first_crossing(const Vec3& a, const Vec3& b, bool& leaving) const;
  // A lower bound of the segment's distance from the surface, from the grid's nodes nearest to
  // points along it (a step apart): each node's |signed distance| less how far the segment's
  // points it stands for are from it.
  // About 0.1 us for a 0.2 m segment; no tree search. On the grid within 2.25 steps of the exact.
  double grid_bound(const Vec3& a, const Vec3& b) const;
  double grid_step() const { return hints_.step; }
  // The gap between the segment's box and the mesh's: the cheapest lower bound.
  double box_bound(const Vec3& a, const Vec3& b) const;
  // Largest distance of a vertex from `centre` (the mesh's bounding sphere about it).
  double reach_from(const Vec3& centre) const;
  size_t triangle_count() const { return triangles_.size(); }

 private:
  struct Node {
    Vec3 low, high;     // the box around its triangles
    Vec3 centre;        // and a sphere (about the box's centre)
    double radius;
    int first, count;   // leaves: triangles order_[first, first + count)
    int left, right;    // inner nodes: children (-1 for leaves)
  };
  // Whether the segment a + t d, t in [0, 1], meets the node's box grown by `margin` on every
  // side (inverse: 1 / d per axis); entering: the first such t.
  // A lower bound of the distance of a-b (its box: low, high) from the node's triangles.
  double segment_bound(const Node& node, const Vec3& a, const Vec3& b, const Vec3& low,
                       const Vec3& high) const;
  bool segment_meets(const Node& node, const Vec3& a, const Vec3& d, const Vec3& inverse,
                     double margin, double& entering) const;
  // The nearest triangle to a point, its squared distance, the nearest point and its feature.
  struct Nearest {
    double distance_sq;
    Vec3 point;
    int triangle, feature;
  };
  // A grid over the mesh's box (a cell beyond it on each side) holding each node's nearest
  // triangle: a point's search starts from its nearest node's, within twice the node's distance
  // of the point's own nearest, which prunes most of the tree.
  struct HintGrid {
    Vec3 origin;
    double step = 1.0;
    Eigen::Array3i size = Eigen::Array3i::Zero();
    std::vector<int> nearest;
    std::vector<double> distance;  // the nodes' signed distances
    size_t at(const Vec3& x) const;   // the nearest node's index
    Vec3 node(size_t index) const;
  };
  int build(int first, int count);
  void build_hints();
  Nearest nearest(const Vec3& x, int hint) const;
  double signed_of(const Vec3& x, const Nearest& found) const;
  void set_pseudo_normals();
  double triangle_distance(int triangle, const Vec3& a, const Vec3& b) const;
  Vec3 pseudo_normal(int triangle, int feature) const;

  std::vector<Vec3> vertices_;
  std::vector<std::array<int, 3>> triangles_;
  std::vector<int> order_;
  std::vector<Node> nodes_;
  HintGrid hints_;
  std::vector<Vec3> vertex_normals_;                // angle-weighted
  std::vector<std::array<Vec3, 4>> feature_normals_;  // per triangle: edges 01, 12, 20; face
};

// The point of the triangle a b c nearest to p; feature: 0-2 a vertex (a, b, c), 3-5 an edge
// (ab, bc, ca), 6 the face.
Vec3 nearest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, int& feature);
// The fraction along a-b where the segment crosses the triangle, or a negative number.
double crossing_fraction(const Vec3& a, const Vec3& b, const Vec3& p0, const Vec3& p1,
                         const Vec3& p2);

// Distance of the segment a-b from the triangle p0 p1 p2 (0 when the segment crosses it).
double segment_triangle(const Vec3& a, const Vec3& b, const Vec3& p0, const Vec3& p1,
                        const Vec3& p2);

}  // namespace rcm

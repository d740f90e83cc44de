#include "mesh.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "distances.hpp"

namespace rcm {

// Ericson, Real-Time Collision Detection, 5.1.5: by the Voronoi regions of the vertices, edges
// and face. A degenerate triangle has no face region: its nearest point is on an edge.
Vec3 nearest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, int& feature) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return feature = 0, a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return feature = 1, b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return feature = 3, a + d1 / (d1 - d3) * ab;
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return feature = 2, c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return feature = 5, a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0)
    return feature = 4, b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double sum = va + vb + vc;
  if (!(sum > 0.0)) return feature = 0, a;  // degenerate: the edges' distances decide
  return feature = 6, a + ab * (vb / sum) + ac * (vc / sum);
}

// Moeller-Trumbore with the segment's parameter in [0, 1]. A segment in the triangle's plane
// does not cross it: its distance is an edge's or an end's.
double crossing_fraction(const Vec3& a, const Vec3& b, const Vec3& p0, const Vec3& p1,
                         const Vec3& p2) {
  const Vec3 e1 = p1 - p0, e2 = p2 - p0, d = b - a;
  const Vec3 h = d.cross(e2);
  const double det = e1.dot(h);
  if (std::abs(det) <= 1e-300) return -1.0;
  const double inverse = 1.0 / det;
  const Vec3 s = a - p0;
  const double u = inverse * s.dot(h);
  if (u < 0.0 || u > 1.0) return -1.0;
  const Vec3 q = s.cross(e1);
  const double v = inverse * d.dot(q);
  if (v < 0.0 || u + v > 1.0) return -1.0;
  const double t = inverse * e2.dot(q);
  return t >= 0.0 && t <= 1.0 ? t : -1.0;
}

namespace {

constexpr int kLeafTriangles = 2;

// The corner angle at a of the triangle a b c.
double corner_angle(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 u = b - a, v = c - a;
  return std::atan2(u.cross(v).norm(), u.dot(v));
}

}  // namespace

double segment_triangle(const Vec3& a, const Vec3& b, const Vec3& p0, const Vec3& p1,
                        const Vec3& p2) {
  if (crossing_fraction(a, b, p0, p1, p2) >= 0.0) return 0.0;
  // Not crossing: the nearest pair has an end of the segment or a point of an edge in it.
  double squared = std::min({segment_segment_sq(a, b, p0, p1), segment_segment_sq(a, b, p1, p2),
                             segment_segment_sq(a, b, p2, p0)});
  int feature = 0;
  for (const Vec3* end : {&a, &b})
    squared = std::min(squared, (nearest_on_triangle(*end, p0, p1, p2, feature) - *end).squaredNorm());
  return std::sqrt(squared);
}

Mesh::Mesh(std::vector<Vec3> vertices, std::vector<std::array<int, 3>> triangles)
    : vertices_(std::move(vertices)), triangles_(std::move(triangles)) {
  if (triangles_.empty()) throw std::invalid_argument("a mesh needs at least one triangle");
  const int count = static_cast<int>(vertices_.size());
  for (const auto& triangle : triangles_)
    for (int index : triangle)
      if (index < 0 || index >= count)
        throw std::invalid_argument("a mesh triangle indexes a vertex it does not have");
  order_.resize(triangles_.size());
  for (size_t i = 0; i < order_.size(); ++i) order_[i] = static_cast<int>(i);
  nodes_.reserve(2 * triangles_.size() / kLeafTriangles + 2);
  build(0, static_cast<int>(triangles_.size()));
  set_pseudo_normals();
  build_hints();
}

namespace {
constexpr double kHintNodes = 1 << 15;  // the grid's node count, about (its cost: a search each)
}  // namespace

void Mesh::build_hints() {
  const Vec3 extent = nodes_[0].high - nodes_[0].low;
  const double volume = std::max(extent.prod(), std::pow(extent.maxCoeff(), 3) * 1e-6);
  hints_.step = std::max(std::cbrt(volume / kHintNodes), 1e-9);
  hints_.origin = nodes_[0].low - Vec3::Constant(hints_.step);
  for (int i = 0; i < 3; ++i)
    hints_.size[i] = static_cast<int>(std::ceil(extent[i] / hints_.step)) + 3;
  const size_t count = static_cast<size_t>(hints_.size.prod());
  hints_.nearest.resize(count);
  hints_.distance.resize(count);
  int hint = 0;  // the previous node's (x runs fastest): a neighbour's nearest is near
  for (size_t index = 0; index < count; ++index) {
    const Vec3 node = hints_.node(index);
    const Nearest found = nearest(node, hint);
    hint = hints_.nearest[index] = found.triangle;
    hints_.distance[index] = signed_of(node, found);
  }
}

size_t Mesh::HintGrid::at(const Vec3& x) const {
  const Eigen::Array3d cell = ((x - origin) / step).array().round();
  const Eigen::Array3i index = cell.max(0.0).min((size - 1).cast<double>()).cast<int>();
  return static_cast<size_t>(index[0] + size[0] * (index[1] + size[1] * index[2]));
}

Vec3 Mesh::HintGrid::node(size_t index) const {
  const int x = static_cast<int>(index % size[0]), rest = static_cast<int>(index / size[0]);
  return origin + step * Vec3(x, rest % size[1], rest / size[1]);
}

void Mesh::set_pseudo_normals() {
  // Vertices: face normals weighted by the corner angles; edges: the sum of the two faces'.
  vertex_normals_.assign(vertices_.size(), Vec3::Zero());
  feature_normals_.resize(triangles_.size());
  std::vector<std::pair<std::pair<int, int>, int>> edges;  // (low, high vertex), triangle * 3 + k
  for (size_t t = 0; t < triangles_.size(); ++t) {
    const auto& v = triangles_[t];
    const Vec3 &a = vertices_[v[0]], &b = vertices_[v[1]], &c = vertices_[v[2]];
    const Vec3 cross = (b - a).cross(c - a);
    const Vec3 normal = cross.norm() > 0.0 ? Vec3(cross.normalized()) : Vec3::Zero();
    feature_normals_[t][3] = normal;
    vertex_normals_[v[0]] += corner_angle(a, b, c) * normal;
    vertex_normals_[v[1]] += corner_angle(b, c, a) * normal;
    vertex_normals_[v[2]] += corner_angle(c, a, b) * normal;
    for (int k = 0; k < 3; ++k) {
      const int s = v[k], e = v[(k + 1) % 3];
      edges.push_back({{std::min(s, e), std::max(s, e)}, static_cast<int>(3 * t + k)});
    }
  }
  std::sort(edges.begin(), edges.end());
  for (size_t i = 0; i < edges.size();) {  // the triangles sharing each edge
    size_t j = i;
    Vec3 sum = Vec3::Zero();
    for (; j < edges.size() && edges[j].first == edges[i].first; ++j)
      sum += feature_normals_[edges[j].second / 3][3];
    for (size_t k = i; k < j; ++k) feature_normals_[edges[k].second / 3][edges[k].second % 3] = sum;
    i = j;
  }
}

Vec3 Mesh::pseudo_normal(int triangle, int feature) const {
  if (feature < 3) return vertex_normals_[triangles_[triangle][feature]];
  if (feature < 6) return feature_normals_[triangle][feature - 3];
  return feature_normals_[triangle][3];
}

int Mesh::build(int first, int count) {
  Vec3 low = Vec3::Constant(std::numeric_limits<double>::infinity()), high = -low;
  Vec3 centroid_low = low, centroid_high = high;
  for (int k = first; k < first + count; ++k) {
    Vec3 centroid = Vec3::Zero();
    for (int index : triangles_[order_[k]]) {
      low = low.cwiseMin(vertices_[index]);
      high = high.cwiseMax(vertices_[index]);
      centroid += vertices_[index] / 3.0;
    }
    centroid_low = centroid_low.cwiseMin(centroid);
    centroid_high = centroid_high.cwiseMax(centroid);
  }
  const Vec3 centre = 0.5 * (low + high);
  double radius = 0.0;
  for (int k = first; k < first + count; ++k)
    for (int index : triangles_[order_[k]])
      radius = std::max(radius, (vertices_[index] - centre).norm());
  const int id = static_cast<int>(nodes_.size());
  nodes_.push_back({low, high, centre, radius, first, count, -1, -1});
  if (count <= kLeafTriangles) return id;
  int axis = 0;
  (centroid_high - centroid_low).maxCoeff(&axis);
  const int half = count / 2;
  auto coordinate = [&](int t) {
    const auto& tri = triangles_[t];
    return vertices_[tri[0]][axis] + vertices_[tri[1]][axis] + vertices_[tri[2]][axis];
  };
  std::nth_element(order_.begin() + first, order_.begin() + first + half,
                   order_.begin() + first + count,
                   [&](int s, int t) { return coordinate(s) < coordinate(t); });
  const int left = build(first, half);
  const int right = build(first + half, count - half);
  nodes_[id].left = left;
  nodes_[id].right = right;
  return id;
}

bool Mesh::segment_meets(const Node& node, const Vec3& a, const Vec3& d, const Vec3& inverse,
                         double margin, double& entering) const {
  // Slabs: the segment's parameter range inside each axis's pair of planes, intersected.
  double low = 0.0, high = 1.0;
  for (int i = 0; i < 3; ++i) {
    const double below = node.low[i] - margin, above = node.high[i] + margin;
    if (d[i] == 0.0) {
      if (a[i] < below || a[i] > above) return false;
      continue;
    }
    const double t0 = (below - a[i]) * inverse[i], t1 = (above - a[i]) * inverse[i];
    low = std::max(low, std::min(t0, t1));
    high = std::min(high, std::max(t0, t1));
    if (low > high) return false;
  }
  entering = low;
  return true;
}

namespace {

// Squared distance between the boxes [low, high] and [other_low, other_high] (a point's box: the
// point twice): a lower bound of every distance between what they hold.
double box_gap_sq(const Vec3& low, const Vec3& high, const Vec3& other_low, const Vec3& other_high) {
  return (low - other_high).cwiseMax(other_low - high).cwiseMax(0.0).squaredNorm();
}

struct Pending {
  int node;
  double bound;   // a lower bound of what the node holds (squared for points)
};

}  // namespace

double Mesh::segment_bound(const Node& node, const Vec3& a, const Vec3& b, const Vec3& low,
                           const Vec3& high) const {
  return std::max(point_segment(node.centre, a, b) - node.radius,
                  std::sqrt(box_gap_sq(node.low, node.high, low, high)));
}

double Mesh::triangle_distance(int triangle, const Vec3& a, const Vec3& b) const {
  const auto& t = triangles_[triangle];
  return segment_triangle(a, b, vertices_[t[0]], vertices_[t[1]], vertices_[t[2]]);
}

double Mesh::box_bound(const Vec3& a, const Vec3& b) const {
  return std::sqrt(box_gap_sq(nodes_[0].low, nodes_[0].high, a.cwiseMin(b), a.cwiseMax(b)));
}

double Mesh::grid_bound(const Vec3& a, const Vec3& b) const {
  const Vec3 d = b - a;
  const int pieces = std::max(1, static_cast<int>(std::ceil(d.norm() / hints_.step)));
  const double reach = 0.5 * d.norm() / pieces;  // of a piece's middle: its ends
  double bound = std::numeric_limits<double>::infinity();
  for (int k = 0; k < pieces; ++k) {
    const Vec3 middle = a + (k + 0.5) / pieces * d;
    const size_t index = hints_.at(middle);
    // Off the grid (its nearest node on the border) the mesh's box may bound it better.
    const double near_node = std::abs(hints_.distance[index]) - (middle - hints_.node(index)).norm();
    const double box = std::sqrt(box_gap_sq(nodes_[0].low, nodes_[0].high, middle, middle));
    bound = std::min(bound, std::max(near_node, box) - reach);
  }
  return bound;
}

double Mesh::segment_distance(const Vec3& a, const Vec3& b, double stop) const {
  // Depth first, the nearer child first (by the gap between its box and the segment's); a node
  // whose box, grown by the best distance found (at first `stop`), the segment misses cannot hold
  // a nearer triangle (the grown box holds every point that near to the box).
  const Vec3 d = b - a, inverse = d.cwiseInverse();
  const Vec3 low = a.cwiseMin(b), high = a.cwiseMax(b);
  double best = stop, entering = 0.0;
  Pending stack[128];
  int size = 0;
  stack[size++] = {0, 0.0};
  while (size > 0 && best > 0.0) {
    const Pending top = stack[--size];
    const Node& node = nodes_[top.node];
    if (top.bound >= best || !segment_meets(node, a, d, inverse, best, entering)) continue;
    if (node.left < 0) {
      for (int k = node.first; k < node.first + node.count; ++k)
        best = std::min(best, triangle_distance(order_[k], a, b));
      continue;
    }
    const Node &left = nodes_[node.left], &right = nodes_[node.right];
    const double to_left = segment_bound(left, a, b, low, high);
    const double to_right = segment_bound(right, a, b, low, high);
    const bool left_first = to_left <= to_right;   // pushed last: popped first
    stack[size++] = left_first ? Pending{node.right, to_right} : Pending{node.left, to_left};
    stack[size++] = left_first ? Pending{node.left, to_left} : Pending{node.right, to_right};
  }
  return best;
}

Mesh::Nearest Mesh::nearest(const Vec3& x, int hint) const {
  // Depth first, the nearer box first; boxes no nearer than the best triangle so far (at first
  // the hint) are skipped.
  Nearest best{std::numeric_limits<double>::infinity(), x, hint, 6};
  auto consider = [&](int triangle) {
    const auto& t = triangles_[triangle];
    int feature = 6;
    const Vec3 point = nearest_on_triangle(x, vertices_[t[0]], vertices_[t[1]], vertices_[t[2]], feature);
    const double distance_sq = (point - x).squaredNorm();
    if (distance_sq < best.distance_sq) best = {distance_sq, point, triangle, feature};
  };
  consider(hint);
  Pending stack[128];
  int size = 0;
  stack[size++] = {0, 0.0};
  while (size > 0) {
    const Pending top = stack[--size];
    if (top.bound >= best.distance_sq) continue;
    const Node& node = nodes_[top.node];
    if (node.left < 0) {
      for (int k = node.first; k < node.first + node.count; ++k) consider(order_[k]);
      continue;
    }
    const Node &left = nodes_[node.left], &right = nodes_[node.right];
    const double to_left = box_gap_sq(left.low, left.high, x, x);
    const double to_right = box_gap_sq(right.low, right.high, x, x);
    const bool left_first = to_left <= to_right;
    stack[size++] = left_first ? Pending{node.right, to_right} : Pending{node.left, to_left};
    stack[size++] = left_first ? Pending{node.left, to_left} : Pending{node.right, to_right};
  }
  return best;
}

double Mesh::signed_of(const Vec3& x, const Nearest& found) const {
  const double distance = std::sqrt(found.distance_sq);
  const double side = (x - found.point).dot(pseudo_normal(found.triangle, found.feature));
  return side < 0.0 ? -distance : distance;
}

double Mesh::signed_distance(const Vec3& x) const {
  return signed_of(x, nearest(x, hints_.nearest[hints_.at(x)]));
}

double Mesh::signed_distance_bound(const Vec3& x) const {
  const size_t index = hints_.at(x);
  const double node = hints_.distance[index], away = (x - hints_.node(index)).norm();
  // Only where it leaves a step of margin: nearer the surface its bound would be too small to
  // certify an edge with.
  if (std::abs(node) >= away + hints_.step) return node < 0.0 ? node + away : node - away;
  return signed_of(x, nearest(x, hints_.nearest[index]));
}

double Mesh::first_crossing(const Vec3& a, const Vec3& b, bool& leaving) const {
  // Boxes the segment meets (grown by a hair against rounding at their faces) before the first
  // crossing found.
  constexpr double kHair = 1e-12;
  const Vec3 d = b - a, inverse = d.cwiseInverse();
  double first = std::numeric_limits<double>::infinity(), entering = 0.0;
  int crossed = -1;
  int stack[128];
  int size = 0;
  stack[size++] = 0;
  while (size > 0) {
    const Node& node = nodes_[stack[--size]];
    if (!segment_meets(node, a, d, inverse, kHair, entering) || entering > first) continue;
    if (node.left >= 0) {
      stack[size++] = node.left;
      stack[size++] = node.right;
      continue;
    }
    for (int k = node.first; k < node.first + node.count; ++k) {
      const auto& t = triangles_[order_[k]];
      const double at = crossing_fraction(a, b, vertices_[t[0]], vertices_[t[1]], vertices_[t[2]]);
      if (at >= 0.0 && at < first) first = at, crossed = order_[k];
    }
  }
  if (crossed < 0) return -1.0;
  leaving = (b - a).dot(feature_normals_[crossed][3]) > 0.0;
  return first;
}

double Mesh::reach_from(const Vec3& centre) const {
  double reach = 0.0;
  for (const Vec3& vertex : vertices_) reach = std::max(reach, (vertex - centre).norm());
  return reach;
}

}  // namespace rcm

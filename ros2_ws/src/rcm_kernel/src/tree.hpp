// A search tree in joint space (planners.Tree of the reference): nodes, parents, costs-to-come.
#pragma once

#include <vector>

#include "types.hpp"

namespace rcm {

class Tree {
 public:
  explicit Tree(const VecQ& root) { add(root, -1, 0.0); }

  int add(const VecQ& q, int parent, double cost) {
    q_.push_back(q);
    parent_.push_back(parent);
    cost_.push_back(cost);
    children_.emplace_back();
    if (parent >= 0) children_[parent].push_back(size() - 1);
    return size() - 1;
  }

  int size() const { return static_cast<int>(q_.size()); }
  const VecQ& q(int index) const { return q_[index]; }
  double cost(int index) const { return cost_[index]; }

  int nearest(const VecQ& q) const {  // the first of the nearest, as numpy's argmin
    int best = 0;
    double best_sq = (q_[0] - q).squaredNorm();
    for (int i = 1; i < size(); ++i) {
      const double d = (q_[i] - q).squaredNorm();
      if (d < best_sq) best = i, best_sq = d;
    }
    return best;
  }

  std::vector<int> near(const VecQ& q, double radius) const {
    std::vector<int> found;
    for (int i = 0; i < size(); ++i)
      if ((q_[i] - q).norm() <= radius) found.push_back(i);
    return found;
  }

  // New parent for a node; its whole subtree's cost-to-come moves by the same amount.
  void reparent(int index, int parent, double cost) {
    std::vector<int>& siblings = children_[parent_[index]];
    for (size_t k = 0; k < siblings.size(); ++k)
      if (siblings[k] == index) {
        siblings.erase(siblings.begin() + static_cast<long>(k));
        break;
      }
    parent_[index] = parent;
    children_[parent].push_back(index);
    const double shift = cost - cost_[index];
    std::vector<int> stack{index};
    while (!stack.empty()) {
      const int node = stack.back();
      stack.pop_back();
      cost_[node] += shift;
      stack.insert(stack.end(), children_[node].begin(), children_[node].end());
    }
  }

  Path path_to(int index) const {
    Path path;
    for (; index >= 0; index = parent_[index]) path.push_back(q_[index]);
    return Path(path.rbegin(), path.rend());
  }

 private:
  std::vector<VecQ> q_;
  std::vector<int> parent_;
  std::vector<double> cost_;
  std::vector<std::vector<int>> children_;
};

}  // namespace rcm

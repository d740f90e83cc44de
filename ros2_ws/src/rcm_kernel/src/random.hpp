// The kernel's own random numbers: xoshiro256** seeded by splitmix64 from the request seed
// (0 = from the operating system), deterministic per seed. Mutable state: one per request (a
// request's search and shortcut draw from the same one), never shared between threads.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

#include "types.hpp"

namespace rcm {

class Random {
 public:
  explicit Random(uint64_t seed) {
    uint64_t x = seed != 0 ? seed : (uint64_t{std::random_device{}()} << 32) ^ std::random_device{}();
    for (uint64_t& s : state_) {  // splitmix64
      x += 0x9e3779b97f4a7c15ULL;
      uint64_t z = x;
      z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
      z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
      s = z ^ (z >> 31);
    }
  }

  uint64_t next() {
    const uint64_t result = rotl(state_[1] * 5, 7) * 9, t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = rotl(state_[3], 45);
    return result;
  }

  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double low, double high) { return low + (high - low) * uniform(); }
  size_t index(size_t count) { return static_cast<size_t>(uniform() * static_cast<double>(count)); }

  double normal() {  // Marsaglia's polar method
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      u = 2.0 * uniform() - 1.0;
      v = 2.0 * uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double factor = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * factor;
    has_spare_ = true;
    return u * factor;
  }

  VecQ in_box(const VecQ& lower, const VecQ& upper) {
    VecQ q;
    for (int k = 0; k < kJoints; ++k) q[k] = uniform(lower[k], upper[k]);
    return q;
  }

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t state_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace rcm

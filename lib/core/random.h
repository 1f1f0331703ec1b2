#pragma once

// Deterministic random streams: the generator's sequences, frames and cameras each draw from a
// stream keyed by (seed, indices), and the loader's sample order from the same mixing function,
// so results never depend on thread count, scheduling or the standard library.

#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <utility>
#include <vector>

namespace mvpose::core {

/// SplitMix64: a fast, well-mixed 64-bit generator (Steele et al. 2014), portable across
/// standard libraries (std::normal_distribution is not).
class Random {
 public:
  explicit Random(uint64_t seed) : state_(seed) {}
  /// A stream keyed by a seed and any number of indices.
  static Random keyed(uint64_t seed, std::initializer_list<uint64_t> keys) {
    return keyed(seed, keys.begin(), keys.end());
  }
  static Random keyed(uint64_t seed, const std::vector<uint64_t>& keys) {
    return keyed(seed, keys.data(), keys.data() + keys.size());
  }
  uint64_t next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [lo, hi].
  int64_t integer(int64_t lo, int64_t hi) {
    return lo + static_cast<int64_t>(uniform() * static_cast<double>(hi - lo + 1));
  }
  /// Standard normal (Box-Muller).
  double normal() {
    const double u1 = 1.0 - uniform();
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  double normal(double mean, double sd) { return mean + sd * normal(); }

 private:
  static Random keyed(uint64_t seed, const uint64_t* key, const uint64_t* end) {
    uint64_t state = Random(seed).next();
    for (; key != end; ++key) state = Random(state ^ (*key + 0x9E3779B97F4A7C15ull)).next();
    return Random(state);
  }

  uint64_t state_;
};

/// SplitMix64's output for the state `x`: a fixed, portable mixing of 64 bits.
inline uint64_t splitmix64(uint64_t x) { return Random(x).next(); }

/// Fisher-Yates with SplitMix64 steps from `state`: the same order on every platform
/// (std::shuffle's algorithm is implementation-defined).
template <typename T>
void shuffle(std::vector<T>& items, uint64_t state) {
  for (size_t i = items.size(); i > 1; --i) {
    state = splitmix64(state);
    std::swap(items[i - 1], items[state % i]);
  }
}

}  // namespace mvpose::core

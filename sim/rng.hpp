#pragma once
// Deterministic randomness for the simulator. Every random stream is a std::mt19937_64 seeded
// by derive_seed(scenario seed, purpose, indices...), so a frame's noise does not depend on what
// was generated before it, and the same seed gives byte-identical datasets. Uniform and normal
// variates are computed here (not by std::*_distribution) so output does not depend on the
// standard library's distribution algorithms.

#include <cmath>
#include <cstdint>
#include <random>
#include <string_view>

namespace metaroom::sim {

/// splitmix64 finaliser: a well-mixed 64-bit hash step.
inline std::uint64_t mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// A seed for one purpose ("noise", "schedule", ...) and up to three indices (room, obs, frame).
inline std::uint64_t derive_seed(std::uint64_t seed, std::string_view purpose, std::uint64_t a = 0,
                                 std::uint64_t b = 0, std::uint64_t c = 0) {
  std::uint64_t h = mix64(seed);
  for (char ch : purpose) h = mix64(h ^ static_cast<unsigned char>(ch));
  h = mix64(h ^ a);
  h = mix64(h ^ (b + 0x1234567ull));
  h = mix64(h ^ (c + 0x89ABCDEull));
  return h;
}

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : gen_(seed) {}
  /// Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(gen_() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [lo, hi] (inclusive).
  int integer(int lo, int hi) {
    const auto span = static_cast<std::uint64_t>(hi - lo + 1);
    return lo + static_cast<int>(gen_() % span);
  }
  bool chance(double p) { return uniform() < p; }
  /// Standard normal (Box-Muller; the second variate is kept for the next call).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = uniform();
    if (u1 < 1e-300) u1 = 1e-300;
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(6.283185307179586 * u2);
    has_spare_ = true;
    return r * std::cos(6.283185307179586 * u2);
  }
  double normal(double mean, double sigma) { return mean + sigma * normal(); }
  std::uint64_t bits() { return gen_(); }

 private:
  std::mt19937_64 gen_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace metaroom::sim

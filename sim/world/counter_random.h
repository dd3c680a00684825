#pragma once
// Counter-based random numbers for the simulator: every draw is a pure
// function of (seed, sequence, index, stream), so a frame is the same bit for
// bit whichever thread computes which pixel, and no generator state is shared.

#include <cmath>
#include <cstdint>
#include <numbers>

namespace lenslet::sim {

// The splitmix64 finaliser (Steele, Lea and Flood 2014): a bijective mix of
// 64 bits with good avalanche.
constexpr uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// 64 random bits for one (seed, sequence, index, stream) counter.
constexpr uint64_t counterHash(uint64_t seed, uint64_t sequence, uint64_t index, uint64_t stream) {
  uint64_t h = splitmix64(seed);
  h = splitmix64(h ^ sequence);
  h = splitmix64(h ^ index);
  return splitmix64(h ^ stream);
}

// Uniform in the open interval (0, 1), 53 bits.
constexpr double uniformOpen01(uint64_t bits) {
  return (static_cast<double>(bits >> 11) + 0.5) * 0x1.0p-53;
}

inline double counterUniform(uint64_t seed, uint64_t sequence, uint64_t index, uint64_t stream) {
  return uniformOpen01(counterHash(seed, sequence, index, stream));
}

// Standard normal by Box-Muller from the counter's hash and a re-hash of it.
// Use each stream id for one kind of draw (uniform or Gaussian), not both.
inline double counterGaussian(uint64_t seed, uint64_t sequence, uint64_t index, uint64_t stream) {
  const uint64_t h = counterHash(seed, sequence, index, stream);
  const double u1 = uniformOpen01(h);
  const double u2 = uniformOpen01(splitmix64(h));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace lenslet::sim

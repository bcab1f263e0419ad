// Seeded random numbers, the same on every platform: std::mt19937_64 (fully specified by the
// standard) and variates made here from its raw bits (no std distribution objects, whose output
// the standard leaves open). The workspace grid's sampler is the model's (model/grid_sampling.hpp).
#pragma once
#include <cstdint>
#include <random>
#include <vector>

#include "pdcal/common.hpp"

namespace pdcal {

// splitmix64 (Steele, Lea, Flood 2014): the 64-bit mixer that derives generator seeds.
std::uint64_t splitmix64(std::uint64_t x);

// A seeded std::mt19937_64 with uniform, normal and bounded draws.
class Rng {
 public:
  // Stream `stream` of seed `seed`, seeded splitmix64(seed ^ splitmix64(stream + 0x5EED)).
  explicit Rng(std::uint64_t seed, std::uint64_t stream = 0);
  // The generator seeded with `seed` itself (random_errors, random_grid_poses, plan --method random).
  static Rng unmixed(std::uint64_t seed);
  std::uint64_t bits() { return g_(); }                       // the raw 64 bits
  double uniform();                                           // [0, 1), 53 bits
  double normal();                                            // N(0, 1), Box-Muller
  std::uint64_t below(std::uint64_t n);                       // uniform in [0, n), exact (rejection); n > 0
  std::uint64_t modulo(std::uint64_t n) { return g_() % n; }  // bits() % n (slightly biased); n > 0

 private:
  explicit Rng(std::mt19937_64 g) : g_(g) {}
  std::mt19937_64 g_;
  bool has_spare_ = false;
  double spare_ = 0;
};

// How an index in [0, n) is drawn: Rng::below (exact) or Rng::modulo.
enum class IndexDraw { Exact, Modulo };

// n distinct indices in [0, total) in draw order (a repeated draw is drawn again); n <= total.
std::vector<std::uint64_t> distinct_indices(Rng& rng, int n, std::uint64_t total, IndexDraw draw);

}  // namespace pdcal

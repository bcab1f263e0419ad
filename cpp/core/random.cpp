#include "core/random.hpp"

#include <cmath>
#include <set>
#include <string>

namespace pdcal {

namespace {
constexpr double kTwoToMinus53 = 1.0 / 9007199254740992.0;
}  // namespace

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

Rng::Rng(std::uint64_t seed, std::uint64_t stream) : g_(splitmix64(seed ^ splitmix64(stream + 0x5EED))) {}

Rng Rng::unmixed(std::uint64_t seed) { return Rng(std::mt19937_64(seed)); }

double Rng::uniform() { return static_cast<double>(g_() >> 11) * kTwoToMinus53; }

double Rng::normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  const double u1 = (static_cast<double>(g_() >> 11) + 1.0) * kTwoToMinus53;  // (0, 1]
  const double u2 = uniform();
  const double r = std::sqrt(-2.0 * std::log(u1));
  spare_ = r * std::sin(2 * kPi * u2);
  has_spare_ = true;
  return r * std::cos(2 * kPi * u2);
}

std::uint64_t Rng::below(std::uint64_t n) {
  if (n == 0) return 0;
  const std::uint64_t limit = (~std::uint64_t(0)) - (~std::uint64_t(0)) % n;  // multiple of n
  std::uint64_t x;
  do x = g_();
  while (x >= limit);
  return x % n;
}

std::vector<std::uint64_t> distinct_indices(Rng& rng, int n, std::uint64_t total, IndexDraw draw) {
  std::set<std::uint64_t> used;
  std::vector<std::uint64_t> out;
  out.reserve(static_cast<std::size_t>(std::max(n, 0)));
  while (static_cast<int>(out.size()) < n) {
    const std::uint64_t idx = draw == IndexDraw::Exact ? rng.below(total) : rng.modulo(total);
    if (used.insert(idx).second) out.push_back(idx);
  }
  return out;
}

}  // namespace pdcal

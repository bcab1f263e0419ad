// The workspace grid's sampler (grid_sampling.hpp).
#include "model/grid_sampling.hpp"

#include <string>
#include <vector>

namespace pdcal {

std::uint64_t grid_size(const std::array<GridAxis, 5>& grid) {
  std::uint64_t total = 1;
  for (const GridAxis& a : grid) total *= static_cast<std::uint64_t>(a.count);
  return total;
}

MatrixXdR sample_grid(const Mechanism& m, int n, Rng& rng, IndexDraw draw, int min_n) {
  const auto& grid = m.nominal().grid;
  const std::uint64_t total = grid_size(grid);
  if (n < min_n || static_cast<std::uint64_t>(n) > total)
    throw Error("n: the number of random grid configurations must be in [" + std::to_string(min_n) + ", " +
                std::to_string(total) + "] (the workspace grid's size), got " + std::to_string(n));
  const std::vector<std::uint64_t> idx = distinct_indices(rng, n, total, draw);
  MatrixXdR out(n, 5);
  for (int i = 0; i < n; ++i) {
    std::uint64_t rest = idx[static_cast<std::size_t>(i)];
    for (int a = 4; a >= 0; --a) {  // x slowest, beta fastest (workspace_grid order)
      const auto c = static_cast<std::uint64_t>(grid[a].count);
      out(i, a) = grid[a].value(static_cast<int>(rest % c));
      rest /= c;
    }
  }
  return out;
}

}  // namespace pdcal

// The one sampler of the workspace grid: seeded random configurations of the mechanism's grid,
// the same on every platform (core/random.hpp's generator).
#pragma once
#include <array>
#include <cstdint>

#include "core/random.hpp"
#include "pdcal/mechanism.hpp"

namespace pdcal {

// Number of configurations of a workspace grid.
std::uint64_t grid_size(const std::array<GridAxis, 5>& grid);

// The one grid sampler: n distinct configurations of the mechanism's workspace grid drawn
// from rng (N x 5, mm and rad; grid index i is row i of workspace_grid: x slowest, beta
// fastest). Throws Error unless min_n <= n <= grid size.
MatrixXdR sample_grid(const Mechanism& m, int n, Rng& rng, IndexDraw draw, int min_n = 0);

}  // namespace pdcal

// Benchmark of the batch identification Jacobian: J (6 x 44) for every configuration of the
// 304,920-configuration workspace grid in one call, on all cores; the paper's analytic J
// (Eqs. 4-30) against the exact J (implicit differentiation with Ceres Jets), as a ratio in
// the same process. Also one identifiability analysis of a 60-configuration stack.
//
// usage: bench_jacobian [threads=0] [repeats=3]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "pdcal/errormodel.hpp"
#include "pdcal/identifiability.hpp"

namespace {
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
}  // namespace

int main(int argc, char** argv) {
  const int threads = argc > 1 ? std::atoi(argv[1]) : 0;
  const int repeats = argc > 2 ? std::max(1, std::atoi(argv[2])) : 3;
  const unsigned cores = std::thread::hardware_concurrency();
  pdcal::Mechanism m;
  const pdcal::MatrixXdR grid = pdcal::workspace_grid(m);
  std::printf("grid: %lld configurations, threads %d (0 = all %u cores), best of %d\n",
              static_cast<long long>(grid.rows()), threads, cores, repeats);

  struct Case {
    const char* name;
    pdcal::StructuralModel model;
    pdcal::JacobianMethod method;
    double best = 1e300;
    double checksum = 0;
  };
  Case cases[] = {{"paper model, paper analytic J", pdcal::StructuralModel::Paper, pdcal::JacobianMethod::Paper},
                  {"paper model, exact J (Jets)  ", pdcal::StructuralModel::Paper, pdcal::JacobianMethod::Exact},
                  {"joint-axes,  exact J (Jets)  ", pdcal::StructuralModel::JointAxes, pdcal::JacobianMethod::Exact}};
  for (auto& c : cases) {
    for (int r = 0; r < repeats; ++r) {
      const auto t0 = Clock::now();
      const pdcal::MatrixXdR J = pdcal::identification_jacobians(m, grid, c.model, c.method, {}, threads);
      const double t = seconds_since(t0);
      c.best = std::min(c.best, t);
      c.checksum = J.cwiseAbs().sum();
    }
    std::printf("  %s: %.3f s for %lld Jacobians (%.2f us each), |J| sum %.6e\n", c.name, c.best,
                static_cast<long long>(grid.rows()), 1e6 * c.best / grid.rows(), c.checksum);
  }
  std::printf("ratio exact / paper-analytic (paper model): %.2f\n", cases[1].best / cases[0].best);
  std::printf("ratio exact joint-axes / paper-analytic:    %.2f\n", cases[2].best / cases[0].best);

  const pdcal::MatrixXdR P = pdcal::random_grid_poses(m, 60, 1);
  const pdcal::MatrixXdR H = pdcal::identification_jacobians(m, P, pdcal::StructuralModel::Paper,
                                                             pdcal::JacobianMethod::Paper);
  const auto t0 = Clock::now();
  pdcal::IdentifiabilityResult res;
  for (int r = 0; r < 20; ++r) res = pdcal::analyze_identifiability(H, pdcal::error_names());
  std::printf("identifiability of a 360 x 44 stack: %.3f ms (rank %d)\n", 1e3 * seconds_since(t0) / 20, res.rank);
  return 0;
}

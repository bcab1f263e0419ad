// Benchmark of measurement planning on the real mechanism: the identification Jacobians of
// every workspace-grid configuration (304,920) on the identifiable errors, SFFS for n
// configurations on OT over all of them, the same search by the reference path
// (PlanOptions::exact_search: every candidate's bound each step, no lazy bounds, Hadamard
// below full rank) in the same process (time ratio, same selection), and fast vs naive (a
// full SVD per candidate; for I a Cholesky of M(S + c) per candidate) on a subset of real
// candidates (same selection, speed ratio). Index I: the blocks and weight of
// `pdcal plan --index I` (plan/design_model.hpp).
//
// usage: bench_plan_grid [n=30] [subset=2000] [threads=0] [index=OT] [method=SFFS] [subset_n=n] [reference=1]
// Exits 1 when a selection differs.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>

#include "pdcal/errormodel.hpp"
#include "pdcal/identifiability.hpp"
#include "core/parallel.hpp"
#include "pdcal/planning.hpp"
#include "plan/design_model.hpp"

namespace {
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
double cpu_seconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }
}  // namespace

int main(int argc, char** argv) {
  using namespace pdcal;
  const int n = argc > 1 ? std::atoi(argv[1]) : 30;
  const int subset = argc > 2 ? std::atoi(argv[2]) : 2000;
  const int threads = argc > 3 ? std::atoi(argv[3]) : 0;
  const ObservabilityIndex index = observability_index_from_string(argc > 4 ? argv[4] : "OT");
  const PlanMethod method = plan_method_from_string(argc > 5 ? argv[5] : "SFFS");
  const int subset_n = argc > 6 ? std::atoi(argv[6]) : n;
  const bool reference = argc > 7 ? std::atoi(argv[7]) != 0 : true;
  const Mechanism m;
  std::printf("threads: %d (hardware %d)\n", resolve_threads(threads), resolve_threads(0));

  // The identifiable set (60 seeded grid configurations, the paper's reordering).
  auto t0 = Clock::now();
  ModelIdentifiabilityOptions mio;
  mio.order = paper_reordered_names();
  mio.threads = threads;
  const ModelIdentifiability mi = model_identifiability(m, random_grid_poses(m, 60, 1), mio);
  std::vector<int> cols;
  for (int j : mi.result.identifiable_indices) cols.push_back(mi.order[j]);
  std::sort(cols.begin(), cols.end());
  std::printf("identifiable errors: %zu (%.3f s)\n", cols.size(), seconds_since(t0));

  // All grid Jacobians (index I: the whitened point-level blocks of the design model).
  const MatrixXdR grid = workspace_grid(m);
  const bool by_i = index == ObservabilityIndex::I;
  DesignModel dm;
  dm.threads = threads;
  const std::vector<int> unknowns = by_i ? design_errors(m, random_grid_poses(m, 60, 1), dm) : std::vector<int>{};
  auto jacobians = [&](const MatrixXdR& poses) {
    if (!by_i) return identification_jacobians(m, poses, StructuralModel::Paper, JacobianMethod::Paper, cols, threads);
    KinematicsOptions ko;
    ko.threads = threads;
    return design_blocks(m, poses, Kinematics(m, ErrorVector::Zero(), ko).ik_batch(poses), unknowns, dm);
  };
  t0 = Clock::now();
  double c0 = cpu_seconds();
  const MatrixXdR blocks = jacobians(grid);
  std::printf("jacobians: %lld candidates x 6 x %lld (%.0f MB): %.2f s wall, %.2f s cpu\n",
              static_cast<long long>(grid.rows()), static_cast<long long>(blocks.cols()),
              blocks.size() * 8.0 / 1e6, seconds_since(t0), cpu_seconds() - c0);

  // The search over all of them.
  PlanOptions o;
  o.n = n;
  o.index = index;
  o.method = method;
  o.threads = threads;
  if (by_i) o.weight = design_weights(m, unknowns, dm).total;
  t0 = Clock::now();
  c0 = cpu_seconds();
  const PlanResult full = plan_configurations(blocks, o);
  const double full_wall = seconds_since(t0), full_cpu = cpu_seconds() - c0;
  std::printf("%s n=%d %s over %lld: %s = %.6g, rank %d, %zu cycles, %lld exact, %lld pruned: %.2f s wall, %.2f s cpu\n",
              to_string(method).c_str(), n, to_string(index).c_str(), static_cast<long long>(grid.rows()),
              to_string(index).c_str(), full.index_value, full.rank, full.cycles.size(), full.exact_evaluations,
              full.pruned, full_wall, full_cpu);
  std::printf("  selected:");
  for (int c : full.selected) std::printf(" %d", c);
  std::printf("\n");
  std::printf("  pruned fraction: %.4f\n",
              static_cast<double>(full.pruned) / static_cast<double>(full.pruned + full.exact_evaluations));

  // The reference search (today's exact path) on the same blocks.
  if (reference) {
    PlanOptions ro = o;
    ro.exact_search = true;
    t0 = Clock::now();
    c0 = cpu_seconds();
    const PlanResult ref = plan_configurations(blocks, ro);
    const double ref_wall = seconds_since(t0), ref_cpu = cpu_seconds() - c0;
    std::printf("reference (exact_search) %s = %.6g, %zu cycles, %lld exact, %lld pruned: %.2f s wall, %.2f s cpu\n",
                to_string(index).c_str(), ref.index_value, ref.cycles.size(), ref.exact_evaluations, ref.pruned,
                ref_wall, ref_cpu);
    const bool same = ref.selected == full.selected;
    std::printf("fast vs reference: same selection (same order): %s; time ratio reference/fast %.2fx wall, %.2fx cpu\n",
                same ? "yes" : "NO", ref_wall / full_wall, ref_cpu / full_cpu);
    if (!same) return 1;
  }

  // Fast vs naive on a subset of real candidates.
  if (subset > 0) {
    const MatrixXdR poses = random_grid_poses(m, subset, 2);
    const MatrixXdR sb = jacobians(poses);
    PlanOptions so = o;
    so.n = subset_n;
    t0 = Clock::now();
    const PlanResult fast = plan_configurations(sb, so);
    const double tf = seconds_since(t0);
    t0 = Clock::now();
    const PlanResult naive = plan_configurations_naive(sb, so);
    const double tn = seconds_since(t0);
    std::printf("subset %d, n=%d: fast %.3f s (%s = %.6g), naive %.3f s (%s = %.6g): same selection: %s, ratio %.1fx\n",
                subset, subset_n, tf, to_string(index).c_str(), fast.index_value, tn, to_string(index).c_str(),
                naive.index_value, fast.selected == naive.selected ? "yes" : "NO", tn / tf);
    if (fast.selected != naive.selected) return 1;
  }
  return 0;
}

// Benchmark of measurement configuration planning: the fast pruned SFFS on a full-size
// synthetic candidate set, and fast vs naive (full SVD per candidate) on a subset.
//
// usage: bench_planning [N=304920] [subset=2000] [threads=0] [family=gauss|smooth]
//   gauss:  every block is an independent Gaussian 6 x 35 matrix times a column scaling
//   smooth: blocks are a smooth function of a random 5-D pose (sum of 21 pose features
//           times fixed random 6 x 35 matrices), closer to real identification Jacobians
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <random>
#include <string>

#include "core/parallel.hpp"
#include "pdcal/planning.hpp"

namespace {

using pdcal::MatrixXdR;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

Eigen::VectorXd column_scale(int k, std::mt19937& rng) {
  std::uniform_real_distribution<double> uni(std::log(0.05), 0.0);
  Eigen::VectorXd scale(k);
  for (int j = 0; j < k; ++j) scale(j) = std::exp(uni(rng));
  for (int j = 0; j < k; j += 7) scale(j) = 0.02;
  return scale;
}

// Deterministic whatever the thread count: each candidate has its own seed.
MatrixXdR make_blocks(int n, int k, bool smooth, int threads) {
  std::mt19937 rng(2024);
  const Eigen::VectorXd scale = column_scale(k, rng);
  const int features = 21;
  std::vector<Eigen::MatrixXd> A(features);
  std::normal_distribution<double> g0;
  for (auto& a : A) {
    a.resize(6, k);
    for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = g0(rng);
    a = a * scale.asDiagonal();
  }
  MatrixXdR b(6 * static_cast<Eigen::Index>(n), k);
  pdcal::parallel_for(static_cast<std::size_t>(n), threads, [&](std::size_t c) {
    std::mt19937 r(static_cast<unsigned>(c) * 2654435761u + 12345u);
    std::normal_distribution<double> g;
    auto blk = b.middleRows(6 * static_cast<Eigen::Index>(c), 6);
    if (!smooth) {
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j < k; ++j) blk(i, j) = g(r) * scale(j);
      return;
    }
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    double q[5];
    for (double& x : q) x = u(r);
    double f[21];
    int t = 0;
    f[t++] = 1.0;
    for (int d = 0; d < 5; ++d) f[t++] = std::sin(1.3 * q[d]);
    for (int d = 0; d < 5; ++d) f[t++] = std::cos(0.9 * q[d]) * q[d] * q[d];
    for (int d = 0; d < 5; ++d)
      for (int e = d + 1; e < 5; ++e) f[t++] = q[d] * q[e];
    Eigen::MatrixXd m = Eigen::MatrixXd::Zero(6, k);
    for (int s = 0; s < features; ++s) m += f[s] * A[s];
    blk = m;
  });
  return b;
}

// Process CPU time: with other load on the machine, cpu / threads approximates the
// wall time on an idle machine.
double cpu_seconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

void print_result(const char* label, const pdcal::PlanResult& r, double secs, double cpu) {
  std::printf("%-24s wall %8.3f s  cpu %8.3f s  index %.10g  rank %d  cycles %zu  exact %lld  pruned %lld\n", label,
              secs, cpu, r.index_value, r.rank, r.cycles.size(), r.exact_evaluations, r.pruned);
}

}  // namespace

int main(int argc, char** argv) {
  const int N = argc > 1 ? std::atoi(argv[1]) : 304920;
  const int subset = argc > 2 ? std::atoi(argv[2]) : 2000;
  const int threads = argc > 3 ? std::atoi(argv[3]) : 0;
  const bool smooth = argc > 4 && std::string(argv[4]) == "smooth";
  const int k = 35, n = 30;
  std::printf("bench_planning: N=%d subset=%d k=%d n=%d threads=%d (%d used) family=%s\n", N, subset, k, n, threads,
              pdcal::resolve_threads(threads), smooth ? "smooth" : "gauss");
  try {
    auto t0 = Clock::now();
    const MatrixXdR blocks = make_blocks(N, k, smooth, threads);
    std::printf("generated %d blocks (%.0f MB) in %.2f s\n", N, blocks.size() * 8.0 / 1e6, seconds_since(t0));

    pdcal::PlanOptions opt;
    opt.n = n;
    opt.threads = threads;
    opt.method = pdcal::PlanMethod::SFFS;
    int last_cycle = 0;
    opt.progress = [&](const pdcal::PlanProgress& p) {
      if (p.cycle != last_cycle && p.cycle % 10 == 0) {
        std::printf("  cycle %3d  size %2d  %s  OT %.6g\n", p.cycle, p.set_size, p.action.c_str(), p.index_value);
        std::fflush(stdout);
      }
      last_cycle = p.cycle;
    };
    t0 = Clock::now();
    double c0 = cpu_seconds();
    const pdcal::PlanResult full = pdcal::plan_configurations(blocks, opt);
    print_result("fast SFFS, full N", full, seconds_since(t0), cpu_seconds() - c0);
    opt.progress = nullptr;

    if (subset > 0 && subset <= N) {
      const auto sub = blocks.topRows(6 * static_cast<Eigen::Index>(subset));
      for (auto method : {pdcal::PlanMethod::SFFS, pdcal::PlanMethod::Greedy}) {
        opt.method = method;
        t0 = Clock::now();
        c0 = cpu_seconds();
        const pdcal::PlanResult fast = pdcal::plan_configurations(sub, opt);
        const double tf = seconds_since(t0), cf = cpu_seconds() - c0;
        t0 = Clock::now();
        c0 = cpu_seconds();
        const pdcal::PlanResult naive = pdcal::plan_configurations_naive(sub, opt);
        const double tn = seconds_since(t0), cn = cpu_seconds() - c0;
        const std::string m = pdcal::to_string(method);
        print_result(("fast " + m + ", subset").c_str(), fast, tf, cf);
        print_result(("naive " + m + ", subset").c_str(), naive, tn, cn);
        std::printf("%s subset: same selection: %s, speed ratio naive/fast = %.1f (wall), %.1f (cpu)\n", m.c_str(),
                    fast.selected == naive.selected ? "yes" : "NO", tn / tf, cn / cf);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_planning: %s\n", e.what());
    return 1;
  }
  return 0;
}

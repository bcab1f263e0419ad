// Benchmark of the controller's compensation call (Compensator::compensate): calls per
// second for the model-based and the paper's method, against the closed-form nominal IK in
// the same process (the baseline), and a check that the call allocates nothing (a counting
// global operator new, and malloc through the linker's --wrap: Eigen's dynamic matrices). Also
// reports the accuracy the call reaches on the true machine. Then a described mechanism's
// compensation call (DescribedCompensator::solve on the hexapod with random classic errors): a
// path seeded with the previous solution (the controller's case) and random workspace targets,
// as a ratio against the reference's model-based compensation measured beside it the same way.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <new>

#include <random>

#include "pdcal/compensation.hpp"
#include "pdcal/described_compensation.hpp"
#include "pdcal/described_errors.hpp"
#include "pdcal/simulation.hpp"

namespace {
std::atomic<long long> g_allocations{0};
}

#ifdef PDCAL_BENCH_WRAP_MALLOC
extern "C" void* __real_malloc(std::size_t n);
extern "C" void* __wrap_malloc(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __real_malloc(n);
}
#endif

void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

using namespace pdcal;

namespace {

// Calls per second of `call` over n targets, the best of `passes` passes of 0.3 s; the
// allocations and failures counted over all of them.
template <class Call>
double rate_of(Call&& call, int n, int passes, long long* allocs, int* failures) {
  double best = 0;
  const long long a0 = g_allocations.load();
  for (int p = 0; p < passes; ++p) {
    auto t0 = std::chrono::steady_clock::now();
    int reps = 0;
    do {
      for (int i = 0; i < n; ++i) *failures += !call(i);
      ++reps;
    } while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 0.3);
    best = std::max(best, reps * n / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  *allocs = g_allocations.load() - a0;
  return best;
}

// The reference's model-based compensation (paper model, random errors), measured as the
// described call is (best of 5 passes): the described call's baseline.
double reference_rate_of() {
  Mechanism m;
  const Compensator comp(m, random_errors(1), StructuralModel::Paper);
  const int n = 2000;
  const MatrixXdR targets = nominal_tool_targets(m, StructuralModel::Paper, random_grid_configurations(m, n, 7));
  double q[5], g;
  long long allocs = 0;
  int failures = 0;
  return rate_of([&](int i) { return comp.compensate(targets.row(i).data(), q, &g) == 0; }, n, 5, &allocs, &failures);
}

bool bench_described() {
  const DescribedModel m = load_described("hexapod");
  const auto all = described_errors(m.description());
  Eigen::VectorXd e = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(all.size()));
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  for (int i : described_error_set(m.description(), "classic")) e[i] = u(rng);
  DescribedCompensator comp(m, e);  // allocations happen here, once
  const Eigen::MatrixXd grid = described_workspace_grid(m);
  const int n = 2000;
  // a path: 200 cycles between consecutive grid poses (a controller's servo cycles), and random grid poses
  MatrixXdR path(n, 6), random(n, 6);
  std::uniform_int_distribution<Eigen::Index> pick(0, grid.rows() - 1);
  for (int i = 0; i < n; ++i) {
    const Eigen::Index r = (i / 200) % grid.rows(), r1 = (r + 1) % grid.rows();
    const double f = (i % 200) / 200.0;
    path.row(i) = ((1 - f) * grid.row(r) + f * grid.row(r1));
    random.row(i) = grid.row(pick(rng));
  }
  double a[6];
  bool ok = true;
  std::printf("described mechanism: hexapod, classic errors (+-0.2 mm), DescribedCompensator::solve\n");
  for (int which = 0; which < 2; ++which) {
    const MatrixXdR& T = which == 0 ? path : random;
    long long allocs = 0;
    int failures = 0, iterations = 0, calls = 0;
    comp.reset();
    for (int i = 0; i < n; ++i) {
      DescribedCompensationDetail d;
      comp.solve(T.row(i).data(), a, &d);
      iterations += d.iterations;
      ++calls;
    }
    const double reference_rate = reference_rate_of();
    const double rate = rate_of([&](int i) { return comp.solve(T.row(i).data(), a).ok(); }, n, 5, &allocs, &failures);
    std::printf("  %s: %.0f calls/s (%.1f us/call, %.3f x the reference's model compensation), %.2f Newton "
                "iterations/call, allocations %lld, failures %d\n",
                which == 0 ? "seeded, a path (200 cycles between grid poses)" : "seeded, random grid poses   ", rate,
                1e6 / rate, rate / reference_rate, static_cast<double>(iterations) / calls, allocs, failures);
    ok = ok && allocs == 0 && failures == 0;
  }
  return ok;
}

}  // namespace

int main() {
  Mechanism m;
  const ErrorVector e = random_errors(1);
  const int n = 2000;
  const MatrixXdR targets = nominal_tool_targets(m, StructuralModel::Paper, random_grid_configurations(m, n, 7));
  const MatrixXdR X5 = random_grid_configurations(m, n, 7);
  const Geometry gn = make_geometry(m.nominal(), ErrorVector::Zero());
  Kinematics truth(m, e);

  std::printf("compensation call (controller path), %d targets from the workspace grid\n", n);
  // baseline: the closed-form nominal IK
  double baseline_rate = 0;
  {
    const long long a0 = g_allocations.load();
    auto t0 = std::chrono::steady_clock::now();
    int reps = 0;
    double sink = 0;
    do {
      for (int i = 0; i < n; ++i) {
        IkSolution s;
        ik_solve(gn, X5.row(i).transpose(), StructuralModel::Paper, &s);
        sink += s.q[0];
      }
      ++reps;
    } while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 0.5);
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    baseline_rate = reps * n / dt;
    std::printf("  baseline ik_solve (nominal, closed form): %.0f calls/s, allocations %lld (sink %.1f)\n", baseline_rate,
                g_allocations.load() - a0, sink * 0);
  }
  bool ok = true;
  for (CompensationMethod meth : {CompensationMethod::Model, CompensationMethod::Paper}) {
    for (StructuralModel model : {StructuralModel::Paper, StructuralModel::JointAxes}) {
      CompensationOptions o;
      o.method = meth;
      Compensator comp(m, e, model, o);  // allocations happen here, once
      double t[5], q[5], g;
      int failures = 0;
      const long long a0 = g_allocations.load();
      auto t0 = std::chrono::steady_clock::now();
      int reps = 0;
      do {
        for (int i = 0; i < n; ++i) {
          for (int k = 0; k < 5; ++k) t[k] = targets(i, k);
          failures += comp.compensate(t, q, &g) != 0;
        }
        ++reps;
      } while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 0.5);
      const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const long long allocs = g_allocations.load() - a0;
      const double rate = reps * n / dt;
      // accuracy on the machine the compensator models (true errors; paper model only)
      double worst = 0;
      if (model == StructuralModel::Paper) {
        for (int i = 0; i < 200; ++i) {
          for (int k = 0; k < 5; ++k) t[k] = targets(i, k);
          CompensationDetail d;
          comp.solve(Vec5(t), &d);
          Kinematics::FkResult fr = truth.fk(d.q, &d.X);
          worst = std::max(worst, (truth.tool_pose(fr.X).head<3>() - targets.block<1, 3>(i, 0).transpose()).norm());
        }
      }
      std::printf("  %-5s method, %-10s model: %.0f calls/s (%.1f us/call, %.1fx the nominal IK), allocations %lld, failures %d",
                  to_string(meth).c_str(), to_string(model).c_str(), rate, 1e6 / rate, baseline_rate / rate, allocs,
                  failures);
      if (model == StructuralModel::Paper) std::printf(", max position error on the true machine %.2e mm", worst);
      std::printf("\n");
      ok = ok && allocs == 0 && failures == 0;
    }
  }
  ok = bench_described() && ok;
  std::printf("%s\n", ok ? "OK: no allocation, no failure in the controller call" : "FAILED: allocation or failure");
  return ok ? 0 : 1;
}

// Benchmark of the controller's compensation call (Compensator::compensate): calls per
// second for the model-based and the paper's method, against the closed-form nominal IK in
// the same process (the baseline), and a check that the call allocates nothing (a counting
// global operator new). Also reports the accuracy the call reaches on the true machine.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <new>

#include "pdcal/compensation.hpp"
#include "pdcal/simulation.hpp"

namespace {
std::atomic<long long> g_allocations{0};
}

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
  std::printf("%s\n", ok ? "OK: no allocation, no failure in the controller call" : "FAILED: allocation or failure");
  return ok ? 0 : 1;
}

// Planning on a described mechanism (plan/described_plan.hpp, docs/mechanisms.md): `plan -n 30
// --index I` over the hexapod's workspace grid (3,375 configurations), its stages' times, as a ratio
// against the reference mechanism's plan of the same n and index over its grid (304,920
// configurations, plan_measurements) run in the same process first (this machine's speed varies
// from run to run; the ratio much less). Then the other shipped descriptions for the record.
//
// usage: bench_described_plan [n=30] [index=I] [error_set=full] [baseline=1]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "plan/described_plan.hpp"
#include "plan/plan_measurements.hpp"

namespace {
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
}  // namespace

int main(int argc, char** argv) {
  using namespace pdcal;
  const int n = argc > 1 ? std::atoi(argv[1]) : 30;
  const ObservabilityIndex index = observability_index_from_string(argc > 2 ? argv[2] : "I");
  const std::string set = argc > 3 ? argv[3] : "full";
  const bool baseline = argc > 4 ? std::atoi(argv[4]) != 0 : true;
  double base = 0;
  if (baseline) {
    PlanSetup ps;
    ps.n = n;
    ps.index = index;
    const auto t0 = Clock::now();
    const PlanRun r = plan_measurements(Mechanism(), nullptr, ps);
    base = seconds_since(t0);
    std::printf("baseline: the reference mechanism's plan -n %d --index %s over %d candidates: %.2f s (%s = %.6g, "
                "predicted %.4f mm)\n",
                n, to_string(index).c_str(), r.n_candidates, base, r.index.c_str(), r.result.index_value,
                r.predicted.position_mm);
  }
  for (const char* name : {"hexapod", "ur5", "5bar_linkage"}) {
    const DescribedModel m = load_described(name);
    DescribedPlanSetup s;
    s.index = index;
    s.error_set = std::string(name) == "hexapod" ? set : "full";
    s.n = std::min(n, static_cast<int>(check_described_workspace(m).within_limits));  // the five-bar has 25
    const auto t0 = Clock::now();
    const DescribedPlanRun r = plan_described(m, nullptr, s);
    const double t = seconds_since(t0);
    std::printf("%s (error set %s): plan -n %d --index %s over %d candidates, %zu unknowns: %.2f s", name,
                s.error_set.c_str(), s.n, r.index.c_str(), r.n_candidates, r.design_columns.size(), t);
    if (baseline) std::printf(" (%.3f x the baseline's time)", t / base);
    std::printf("\n  identifiability and weights %.2f s, candidates %.2f s, jacobians %.2f s, search %.2f s, "
                "certificate %.2f s; %s = %.6g, rank %d, predicted %.4f mm / %.5f deg\n",
                r.time_identifiability_s, r.time_candidates_s, r.time_jacobians_s, r.time_search_s,
                r.time_certificate_s, r.index.c_str(), r.result.index_value, r.result.rank, r.predicted.position_mm,
                r.predicted.orientation_deg);
  }
  return 0;
}

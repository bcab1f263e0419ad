// Benchmark of the campaign on a described mechanism: the identification of a 40 x 3 campaign
// (simulated here: 0.2 mm errors on joint centres and offsets, the default anisotropic tracker noise)
// of the hexapod and of the UR5 (one reflector), each against the reference mechanism's bundle on
// a 40 x 3 campaign of its own, in the same run. Target (issue 23): the hexapod's in <= 200 ms.
// Prints the time per call and the ratios.
//
//   bench_described_campaign [repetitions]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "pdcal/described_identification.hpp"
#include "pdcal/described_simulation.hpp"
#include "pdcal/identification.hpp"
#include "pdcal/simulation.hpp"

using namespace pdcal;

namespace {

template <class F>
double seconds_per_call(int reps, F&& f) {
  f();  // warm
  const auto t0 = std::chrono::steady_clock::now();
  for (int r = 0; r < reps; ++r) f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / reps;
}

double described(const std::string& name, const std::string& set, int reps) {
  const DescribedModel m = load_described(name);
  const Eigen::MatrixXd c = random_described_configurations(m, 60, 1);
  DescribedSimulationOptions so;
  const DescribedSimulation s =
      simulate_described(m, random_described_errors(default_described_tolerances(m, set), 1), c.topRows(40), c.bottomRows(20), so);
  DescribedIdentifyOptions o;
  o.error_set = set;
  DescribedCalibration cal;
  const double t = seconds_per_call(reps, [&] { cal = identify_described(m, s.table, o); });
  std::printf("%-8s identify %s, 40 x 3, %zu errors identified: %8.1f ms per call (verify after %.4f mm)\n", name.c_str(),
              set.c_str(), cal.identified_names().size(), 1e3 * t, cal.verify_after.mean_position_mm);
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  const int reps = argc > 1 ? std::atoi(argv[1]) : 5;
  const Mechanism ref;
  const MatrixXdR poses = random_grid_configurations(ref, 60, 1);
  SimulationOptions so;
  const SimulationResult sim = simulate_campaign(ref, random_errors(1), poses.topRows(40), poses.bottomRows(20), so);
  IdentifyOptions io;
  const double t_ref = seconds_per_call(reps, [&] { identify(ref, sim.table, io); });
  std::printf("reference bundle, 40 x 3 (the baseline): %8.1f ms per call\n", 1e3 * t_ref);
  const double t_hex = described("hexapod", "full", reps), t_hexc = described("hexapod", "classic", reps);
  const double t_ur5 = described("ur5", "full", reps);
  std::printf("ratios to the reference bundle: hexapod full %.2f x, hexapod classic %.2f x, ur5 %.2f x (target: hexapod <= 200 ms)\n",
              t_hex / t_ref, t_hexc / t_ref, t_ur5 / t_ref);
  return 0;
}

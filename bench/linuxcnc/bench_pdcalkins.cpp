// Per-call time of the LinuxCNC module's own kinematicsInverse and kinematicsForward
// (pdcalkins.c, linked here with a stub of the few HAL calls it makes), loaded as rtapi_app
// loads it: the calibration path set through the module parameter, then rtapi_app_main.
// The calibration is identified from data/tracker-sim-A. Targets: tool poses of random
// workspace configurations; forward is seeded as motion seeds it (its last solution).
// Reports calls per second, p50, p99 and the maximum of single calls against the 1 ms servo
// period. Then the same module loaded with urdf= (the hexapod, nominal): a path of servo cycles
// through its workspace grid (50 mm/s: 0.05 mm a cycle), inverse then forward of each.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "pdcal/compensation.hpp"
#include "pdcal/described_kinematics.hpp"
#include "pdcal/identification.hpp"
#include "pdcal/measurement.hpp"
#include "pdcal/simulation.hpp"

#include "emcpos.h"  // EmcPose (C++-aware); kinematics.h is C only: its functions are declared here
extern "C" {
typedef unsigned long int KINEMATICS_FORWARD_FLAGS;
typedef unsigned long int KINEMATICS_INVERSE_FLAGS;
int kinematicsForward(const double* joint, EmcPose* world, const KINEMATICS_FORWARD_FLAGS* fflags,
                      KINEMATICS_INVERSE_FLAGS* iflags);
int kinematicsInverse(const EmcPose* world, double* joint, const KINEMATICS_INVERSE_FLAGS* iflags,
                      KINEMATICS_FORWARD_FLAGS* fflags);
int rtapi_app_main(void);
void rtapi_app_exit(void);
extern void* rtapi_info_address_calibration;
extern void* rtapi_info_address_urdf;
}

using namespace pdcal;
using clk = std::chrono::steady_clock;

namespace {
struct Stats {
  double rate, p50, p99, max;
};
Stats stats(std::vector<double> ns, double total_s) {
  std::sort(ns.begin(), ns.end());
  const size_t n = ns.size();
  return {n / total_s, ns[n / 2], ns[std::min(n - 1, (n * 99) / 100)], ns.back()};
}
// The module on the hexapod's description: per-call times of a path of servo cycles.
bool bench_described() {
  static std::string urdf = resolve_mechanism("hexapod"), none;
  *static_cast<char**>(rtapi_info_address_urdf) = const_cast<char*>(urdf.c_str());
  *static_cast<char**>(rtapi_info_address_calibration) = const_cast<char*>(none.c_str());
  if (rtapi_app_main() != 0) return false;
  const Eigen::MatrixXd grid = described_workspace_grid(load_described("hexapod"));
  const int n = 20000, per = 200;  // 200 cycles between consecutive grid poses: about 0.05 mm a cycle
  std::vector<double> ns_inv(n), ns_fwd(n), joints(6);
  KINEMATICS_FORWARD_FLAGS ff = 0;
  KINEMATICS_INVERSE_FLAGS ifl = 0;
  int fails = 0;
  double worst = 0, t_inv = 0, t_fwd = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Index r = (i / per) % grid.rows(), r1 = (r + 1) % grid.rows();
    const Eigen::VectorXd x = ((1 - (i % per) / double(per)) * grid.row(r) + (i % per) / double(per) * grid.row(r1)).transpose();
    EmcPose w{}, back{};
    w.tran.x = x[0];
    w.tran.y = x[1];
    w.tran.z = x[2];
    w.a = x[3] / kDeg;
    w.b = x[4] / kDeg;
    w.c = x[5] / kDeg;
    auto a = clk::now();
    fails += kinematicsInverse(&w, joints.data(), &ifl, &ff) != 0;
    auto b = clk::now();
    fails += kinematicsForward(joints.data(), &back, &ff, &ifl) != 0;
    auto c = clk::now();
    ns_inv[i] = std::chrono::duration<double, std::nano>(b - a).count();
    ns_fwd[i] = std::chrono::duration<double, std::nano>(c - b).count();
    t_inv += ns_inv[i] * 1e-9;
    t_fwd += ns_fwd[i] * 1e-9;
    worst = std::max({worst, std::abs(back.tran.x - w.tran.x), std::abs(back.tran.y - w.tran.y),
                      std::abs(back.tran.z - w.tran.z), std::abs(back.c - w.c) * kDeg * 1000});
  }
  rtapi_app_exit();
  const Stats inv = stats(ns_inv, t_inv), fwd = stats(ns_fwd, t_fwd);
  std::printf("pdcalkins urdf=hexapod (nominal), a path of %d servo cycles through the workspace grid\n", n);
  std::printf("  kinematicsInverse: %9.0f calls/s, p50 %6.2f us, p99 %6.2f us, max %7.2f us\n", inv.rate,
              inv.p50 / 1e3, inv.p99 / 1e3, inv.max / 1e3);
  std::printf("  kinematicsForward: %9.0f calls/s, p50 %6.2f us, p99 %6.2f us, max %7.2f us\n", fwd.rate,
              fwd.p50 / 1e3, fwd.p99 / 1e3, fwd.max / 1e3);
  std::printf("  servo period 1000 us: p99 inverse %.2f%%, forward %.2f%% of it\n", inv.p99 / 1e4, fwd.p99 / 1e4);
  std::printf("  forward(inverse(pose)) - pose: max %.3g (mm; gamma as mrad); failures %d\n", worst, fails);
  return fails == 0 && worst < 1e-9;
}

}  // namespace

int main() {
  const std::string dir = PDCAL_SOURCE_DIR "/data/tracker-sim-A";
  Mechanism m;
  IdentifyOptions io;
  io.method = IdentifyMethod::Bundle;
  const Calibration cal = identify(m, read_measurements(dir + "/measurements.csv"), io);
  const std::string path = std::string(PDCAL_BINARY_DIR) + "/bench_pdcalkins_cal.json";
  write_file_atomic(path, calibration_to_json(cal));
  static std::string param = path;
  *static_cast<char**>(rtapi_info_address_calibration) = const_cast<char*>(param.c_str());
  if (rtapi_app_main() != 0) {
    std::fprintf(stderr, "bench_pdcalkins: rtapi_app_main failed\n");
    return 1;
  }

  const int n = 20000;
  const MatrixXdR tools = nominal_tool_targets(m, cal.model, random_grid_configurations(m, n, 5));
  std::vector<EmcPose> world(n);
  for (int i = 0; i < n; ++i) {
    EmcPose w{};
    w.tran.x = tools(i, 0);
    w.tran.y = tools(i, 1);
    w.tran.z = tools(i, 2);
    w.a = tools(i, 3) / kDeg;
    w.b = tools(i, 4) / kDeg;
    world[i] = w;
  }
  std::vector<double> joints(5 * n);
  std::vector<double> ns(n);
  KINEMATICS_FORWARD_FLAGS ff = 0;
  KINEMATICS_INVERSE_FLAGS ifl = 0;

  // inverse, each pose once
  int fails = 0;
  auto t0 = clk::now();
  for (int i = 0; i < n; ++i) {
    auto a = clk::now();
    fails += kinematicsInverse(&world[i], &joints[5 * i], &ifl, &ff) != 0;
    ns[i] = std::chrono::duration<double, std::nano>(clk::now() - a).count();
  }
  const Stats inv = stats(ns, std::chrono::duration<double>(clk::now() - t0).count());

  // forward from the inverse's joints; the seed is the pose of a neighbouring servo cycle
  // (the target moved by up to 0.05 mm and 0.005 deg: 50 mm/s in 1 ms)
  double worst = 0;
  t0 = clk::now();
  for (int i = 0; i < n; ++i) {
    EmcPose w = world[i];
    w.tran.x += 0.03;
    w.tran.y -= 0.04;
    w.a += 0.005;
    auto a = clk::now();
    fails += kinematicsForward(&joints[5 * i], &w, &ff, &ifl) != 0;
    ns[i] = std::chrono::duration<double, std::nano>(clk::now() - a).count();
    worst = std::max({worst, std::abs(w.tran.x - world[i].tran.x), std::abs(w.tran.y - world[i].tran.y),
                      std::abs(w.tran.z - world[i].tran.z), std::abs(w.a - world[i].a) * kDeg * 1000,
                      std::abs(w.b - world[i].b) * kDeg * 1000});
  }
  const Stats fwd = stats(ns, std::chrono::duration<double>(clk::now() - t0).count());
  rtapi_app_exit();

  std::printf("pdcalkins (LinuxCNC module functions), %d tool poses of the workspace, calibration of %s\n", n,
              dir.c_str());
  std::printf("  kinematicsInverse: %9.0f calls/s, p50 %6.2f us, p99 %6.2f us, max %7.2f us\n", inv.rate,
              inv.p50 / 1e3, inv.p99 / 1e3, inv.max / 1e3);
  std::printf("  kinematicsForward: %9.0f calls/s, p50 %6.2f us, p99 %6.2f us, max %7.2f us\n", fwd.rate,
              fwd.p50 / 1e3, fwd.p99 / 1e3, fwd.max / 1e3);
  std::printf("  servo period 1000 us: p99 inverse %.2f%%, forward %.2f%% of it\n", inv.p99 / 1e4, fwd.p99 / 1e4);
  std::printf("  forward(inverse(pose)) - pose: max %.3g (mm; alpha, beta as mrad); failures %d\n", worst, fails);
  const bool described = bench_described();
  return fails == 0 && worst < 1e-9 && described ? 0 : 1;
}

// Benchmark of the identification: a 30-configuration campaign (90 measurements: 3 repeats)
// identified by each method, on the shared tracker-sim-A data and on a campaign simulated
// here (noise-free and with tracker point noise). Target: the bundle (linear start, the
// identifiability analysis, Ceres, the covariance) in <= 50 ms. Prints the time per call and
// the ratios between the methods (same process); the ratio against scipy's least_squares on
// the same residuals is bench_identification_scipy.py.
//
//   bench_identification [DATA.csv] [repetitions]
#include <algorithm>
#include <cstdlib>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "pdcal/identifiability.hpp"
#include "pdcal/identification.hpp"

using namespace pdcal;

namespace {

MeasurementTable simulate(unsigned seed, double sigma) {
  const Mechanism m;
  const ErrorVector e = random_errors(seed);
  const MatrixXdR poses = random_grid_poses(m, 50, seed);
  const Kinematics nom(m, ErrorVector::Zero());
  const Kinematics truth(m, e);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  // tracker -> base
  T.linear() = rot_xyz(0.3, -0.2, 2.4);
  T.translation() = Vec3(2500, -1800, 900);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  MeasurementTable t;
  t.source = "simulated";
  for (int i = 0; i < 50; ++i) {
    const Vec5 target = poses.row(i).transpose();
    const IkSolution ik = nom.ik(target);
    Vec6 start;
    start << target, ik.gamma;
    const Vec6 tp = truth.tool_pose(truth.fk(ik.q, &start).X);
    const Mat3 R = rot_xyz(tp[3], tp[4], tp[5]);
    for (int r = 0; r < 3; ++r) {
      MeasurementRow row;
      row.set = i < 30 ? "identify" : "verify";
      row.config = i < 30 ? i : i - 30;
      row.repeat = r;
      row.target = target;
      row.q = ik.q;
      for (int k = 0; k < 3; ++k) {
        Vec3 p = T.inverse() * (tp.head<3>() + R * m.nominal().reflectors.col(k));
        if (sigma > 0) p += sigma * Vec3(nd(rng), nd(rng), nd(rng));
        row.points.col(k) = p;
      }
      t.rows.push_back(row);
    }
  }
  return t;
}

double time_ms(const MeasurementTable& t, IdentifyMethod method, int threads, int reps, Calibration* last) {
  const Mechanism m;
  IdentifyOptions o;
  o.method = method;
  o.threads = threads;
  *last = identify(m, t, o);  // warm-up (also fills the structural-rank cache)
  std::vector<double> ms;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    *last = identify(m, t, o);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];  // median
}

}  // namespace

int main(int argc, char** argv) {
  std::string here = __FILE__;  // .../bench/bench_identification.cpp
  here = here.substr(0, here.find_last_of('/') + 1);
  const std::string data = argc > 1 ? argv[1] : here + "../data/tracker-sim-A/measurements.csv";
  const int reps = argc > 2 ? std::max(1, std::atoi(argv[2])) : 15;
  struct Case {
    std::string name;
    MeasurementTable table;
  };
  std::vector<Case> cases;
  try {
    cases.push_back({"tracker-sim-A", read_measurements(data)});
  } catch (const Error& e) {
    std::fprintf(stderr, "skipping %s: %s\n", data.c_str(), e.what());
  }
  cases.push_back({"simulated noise-free", simulate(7, 0.0)});
  cases.push_back({"simulated 16 um", simulate(7, 0.0165)});
  std::printf("30 identification configurations x 3 repeats (90 measurements); median of %d calls\n", reps);
  std::printf("%-22s %-13s %7s %10s %10s %6s %12s %12s\n", "data", "method", "threads", "ms", "x linear", "iter",
              "verify mm", "verify deg");
  for (const Case& c : cases) {
    for (int threads : {1, 0}) {
      Calibration cal;
      const double lin = time_ms(c.table, IdentifyMethod::Linear, threads, reps, &cal);
      for (auto method : {IdentifyMethod::PaperLinear, IdentifyMethod::Linear, IdentifyMethod::Bundle}) {
        const double ms = method == IdentifyMethod::Linear ? lin : time_ms(c.table, method, threads, reps, &cal);
        if (method == IdentifyMethod::Linear) time_ms(c.table, method, threads, 1, &cal);
        const ErrorStats v = error_stats(cal.after, "verify");
        std::printf("%-22s %-13s %7s %10.2f %10.2f %6d %12.6f %12.6f\n", c.name.c_str(), to_string(method).c_str(),
                    threads == 0 ? "all" : "1", ms, ms / lin, cal.summary.iterations, v.mean_position_mm,
                    v.mean_alpha_beta_deg);
      }
    }
  }
  std::printf("target: bundle <= 50 ms (verify columns: measured vs the identified model)\n");
  return 0;
}

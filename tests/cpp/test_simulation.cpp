// Tests of the virtual prototype: random numbers, configurations, the simulated
// measurements (exact without noise, the right noise statistics with), the truth file and
// the `simulate` command.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <sys/wait.h>

#include "app/commands_campaign.hpp"
#include "core/random.hpp"
#include "pdcal/simulation.hpp"
#include "core/table.hpp"
#include "test_util.hpp"

using namespace pdcal;

namespace {

std::string tmp_dir() {
  static const std::string d = pdcal_test::scratch_dir("simulation");
  return d;
}
void write(const std::string& path, const std::string& text) { pdcal_test::write_text(path, text); }
int run_cli(const std::string& args, std::string* err) { return pdcal_test::run_cli(tmp_dir(), args, err); }

SimulationResult small_sim(NoiseKind noise, std::uint64_t seed, int n_id = 6, int n_ve = 4, int repeats = 2) {
  Mechanism m;
  MatrixXdR c = random_grid_configurations(m, n_id + n_ve, seed);
  SimulationOptions o;
  o.noise = noise;
  o.seed = seed;
  o.repeats = repeats;
  return simulate_campaign(m, random_errors(static_cast<unsigned>(seed)), c.topRows(n_id), c.bottomRows(n_ve), o);
}

}  // namespace

TEST(SimulationRng, DeterministicAndDistributed) {
  Rng a(42), b(42), c(43), d(42, 1);
  for (int i = 0; i < 10; ++i) {
    const auto x = a.bits();
    EXPECT_EQ(x, b.bits());
    EXPECT_NE(x, c.bits());
    EXPECT_NE(x, d.bits());
  }
  Rng r(7);
  const int n = 200000;
  double s = 0, s2 = 0, u = 0;
  for (int i = 0; i < n; ++i) {
    double z = r.normal();
    s += z;
    s2 += z * z;
    double v = r.uniform();
    ASSERT_GE(v, 0.0);
    ASSERT_LT(v, 1.0);
    u += v;
    ASSERT_LT(r.below(7), 7u);
  }
  EXPECT_NEAR(s / n, 0.0, 0.01);
  EXPECT_NEAR(s2 / n, 1.0, 0.01);
  EXPECT_NEAR(u / n, 0.5, 0.005);
}

TEST(SimulationConfigurations, DistinctOnTheGridAndSeeded) {
  Mechanism m;
  MatrixXdR a = random_grid_configurations(m, 50, 3), b = random_grid_configurations(m, 50, 3),
            c = random_grid_configurations(m, 50, 4);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  std::set<std::vector<double>> seen;
  const auto& G = m.nominal().grid;
  for (int i = 0; i < a.rows(); ++i) {
    std::vector<double> row(a.row(i).data(), a.row(i).data() + 5);
    EXPECT_TRUE(seen.insert(row).second) << "row " << i << " repeated";
    for (int k = 0; k < 5; ++k) {
      // on the grid: (v - lo) / step is an integer in [0, count)
      const double step = (G[k].hi - G[k].lo) / (G[k].count - 1);
      const double j = (a(i, k) - G[k].lo) / step;
      EXPECT_NEAR(j, std::round(j), 1e-9);
      EXPECT_GE(std::round(j), 0);
      EXPECT_LT(std::round(j), G[k].count);
    }
  }
  EXPECT_THROW(random_grid_configurations(m, 400000, 1), Error);
}

TEST(SimulationCampaign, NoiseFreeReproducesExactKinematics) {
  SimulationResult r = small_sim(NoiseKind::None, 5);
  Mechanism m;
  const Mat3 layout = m.nominal().reflectors;
  const Eigen::Isometry3d T = r.options.tracker_pose_in_base;
  ASSERT_EQ(r.table.rows.size(), 20u);
  ASSERT_EQ(r.poses.size(), 10u);
  Kinematics truth(m, r.errors);
  Kinematics nominal(m, ErrorVector::Zero());
  for (const auto& row : r.table.rows) {
    const TruthPose& tp = r.poses[(row.set == "identify" ? 0 : 6) + row.config];
    ASSERT_EQ(tp.set, row.set);
    // commands are the nominal IK of the target
    IkSolution s = nominal.ik(row.target);
    EXPECT_LT((s.q - row.q).cwiseAbs().maxCoeff(), 1e-12);
    // the reflector triangle is exact
    TriangleCheck tc = check_triangle(row.points, layout, 1e-6);
    EXPECT_LT(tc.max_deviation_mm, 1e-9);
    // the points give the true tool pose through the true tracker pose
    Eigen::Isometry3d tool = T * tool_pose_from_reflectors(row.points, layout);
    EXPECT_LT((tool.translation() - tp.tool.head<3>()).norm(), 1e-9);
    EXPECT_LT((euler_xyz<double>(tool.linear()) - tp.tool.tail<3>()).norm(), 1e-12);
  }
  // the truth is the exact FK of the commands on the machine with errors
  for (const auto& tp : r.poses) {
    Kinematics::FkResult fr = truth.fk(tp.q);
    Vec6 tool = truth.tool_pose(fr.X);
    EXPECT_LT((tool - tp.tool).cwiseAbs().maxCoeff(), 1e-9);
    // and the target tool pose is the nominal one
    Vec6 Xn;
    Xn << tp.target, nominal.ik(tp.target).gamma;
    EXPECT_LT((nominal.tool_pose(Xn) - tp.target_tool).cwiseAbs().maxCoeff(), 1e-12);
  }
  // errors of the paper's size before calibration
  EXPECT_GT(r.before.position_mm.mean(), 0.1);
  EXPECT_LT(r.before.position_mm.mean(), 3.0);
  EXPECT_GT(r.before.orientation_deg.mean(), 0.02);
}

TEST(SimulationCampaign, DeterministicForASeed) {
  const std::string a = format_measurements(small_sim(NoiseKind::Point, 9).table);
  const std::string b = format_measurements(small_sim(NoiseKind::Point, 9).table);
  const std::string c = format_measurements(small_sim(NoiseKind::Point, 10).table);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  // the measurement CSV round-trips exactly
  MeasurementTable t = parse_measurements(a, "sim");
  SimulationResult r = small_sim(NoiseKind::Point, 9);
  ASSERT_EQ(t.rows.size(), r.table.rows.size());
  for (size_t i = 0; i < t.rows.size(); ++i) {
    EXPECT_EQ(t.rows[i].points, r.table.rows[i].points);
    // targets pass through degrees: equal to the last bits
    EXPECT_LT((t.rows[i].target - r.table.rows[i].target).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_EQ(t.rows[i].q, r.table.rows[i].q);
  }
}

TEST(SimulationCampaign, PoseNoiseHasThePapersSigmas) {
  Mechanism m;
  MatrixXdR c = random_grid_configurations(m, 1, 2);
  SimulationOptions o;
  o.noise = NoiseKind::Pose;
  o.repeats = 4000;
  SimulationResult r = simulate_campaign(m, random_errors(2), c, MatrixXdR(0, 5), o);
  const Mat3 layout = m.nominal().reflectors;
  const Vec6 truth = r.poses[0].tool;
  Vec6 s2 = Vec6::Zero();
  for (const auto& row : r.table.rows) {
    Eigen::Isometry3d tool = r.options.tracker_pose_in_base * tool_pose_from_reflectors(row.points, layout);
    Vec6 d;
    d << tool.translation() - truth.head<3>(), euler_xyz<double>(tool.linear()) - truth.tail<3>();
    s2 += d.cwiseAbs2();
    // the triangle stays exact (pose-level noise moves the rigid tool)
    ASSERT_LT(check_triangle(row.points, layout, 1.0).max_deviation_mm, 1e-9);
  }
  Vec6 sd = (s2 / r.table.rows.size()).cwiseSqrt();
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(sd[k], 0.020, 0.002) << k;
  for (int k = 3; k < 6; ++k) EXPECT_NEAR(sd[k] / kDeg, 0.02, 0.002) << k;
}

TEST(SimulationCampaign, PointNoiseHasTheTrackersSigma) {
  Mechanism m;
  MatrixXdR c = random_grid_configurations(m, 1, 2);
  SimulationOptions o;
  o.noise = NoiseKind::Point;
  o.repeats = 3000;
  SimulationResult r = simulate_campaign(m, random_errors(2), c, MatrixXdR(0, 5), o);
  o.noise = NoiseKind::None;
  o.repeats = 1;
  SimulationResult exact = simulate_campaign(m, random_errors(2), c, MatrixXdR(0, 5), o);
  const Mat3 P0 = exact.table.rows[0].points;
  double s2 = 0;
  for (const auto& row : r.table.rows) s2 += (row.points - P0).squaredNorm();
  const double sd = std::sqrt(s2 / (9.0 * r.table.rows.size()));
  const double expected = o.tracker.sigma(P0.col(0).norm());
  EXPECT_GT(P0.col(0).norm(), 2500);  // the tracker is about 3 m away
  EXPECT_NEAR(sd, expected, 0.03 * expected);
}

TEST(SimulationCampaign, BadInputsNameTheConfiguration) {
  Mechanism m;
  MatrixXdR ok = random_grid_configurations(m, 2, 1);
  MatrixXdR bad = ok;
  bad(1, 2) = 5000;  // far out of reach
  SimulationOptions o;
  try {
    simulate_campaign(m, ErrorVector::Zero(), ok, bad, o);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("verify configuration 1"), std::string::npos) << e.what();
  }
  o.repeats = 0;
  EXPECT_THROW(simulate_campaign(m, ErrorVector::Zero(), ok, ok, o), Error);
  EXPECT_THROW(parse_tracker_pose("1,2,3"), Error);
  EXPECT_THROW(parse_tracker_pose("1,2,3,4,5,x"), Error);
  EXPECT_THROW(noise_kind_from_string("gaussian"), Error);
}

TEST(SimulationTruth, FormatMatchesTheSharedData) {
  using nlohmann::json;
  const json shared = json::parse(read_file(PDCAL_SOURCE_DIR "/data/tracker-sim-A/truth.json"));
  SimulationResult r = small_sim(NoiseKind::Point, 11);
  const json ours = json::parse(truth_to_json(r));
  for (auto it = shared.begin(); it != shared.end(); ++it) EXPECT_TRUE(ours.contains(it.key())) << it.key();
  std::set<std::string> ks, ko;
  for (auto it = shared["poses"][0].begin(); it != shared["poses"][0].end(); ++it) ks.insert(it.key());
  for (auto it = ours["poses"][0].begin(); it != ours["poses"][0].end(); ++it) ko.insert(it.key());
  EXPECT_EQ(ks, ko);
  std::set<std::string> es, eo;
  for (auto it = shared["errors"].begin(); it != shared["errors"].end(); ++it) es.insert(it.key());
  for (auto it = ours["errors"].begin(); it != ours["errors"].end(); ++it) eo.insert(it.key());
  EXPECT_EQ(es, eo);
  EXPECT_EQ(ours["poses"].size(), 10u);
  EXPECT_EQ(ours["seed"].get<int>(), 11);
  EXPECT_TRUE(ours["noisy"].get<bool>());
  // the default tracker stands where the shared data's does
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k)
      EXPECT_NEAR(ours["tracker_pose_in_base"][i][k].get<double>(), shared["tracker_pose_in_base"][i][k].get<double>(),
                  1e-12);
  // values: errors in file units, poses in degrees
  EXPECT_DOUBLE_EQ(ours["errors"]["phi1_deg"].get<double>(), r.errors[err::phi1] / kDeg);
  EXPECT_DOUBLE_EQ(ours["poses"][3]["tool_euler_xyz_deg"][1].get<double>(), r.poses[3].tool[4] / kDeg);
}

TEST(SimulationCli, WritesTheFilesAndRejectsBadInput) {
  const std::string d = tmp_dir();
  std::string err;
  ASSERT_EQ(run_cli("simulate --seed 3 --n-identify 5 --n-verify 3 --repeats 2 --noise pose -o '" + d +
                        "/m.csv' --truth '" + d + "/t.json'",
                    &err),
            0)
      << err;
  MeasurementTable t = read_measurements(d + "/m.csv");
  EXPECT_EQ(t.rows.size(), 16u);
  // the same as the engine call
  CommonOptions co;
  SimulateCommand sc;
  sc.seed = 3;
  sc.n_identify = 5;
  sc.n_verify = 3;
  sc.repeats = 2;
  sc.noise = "pose";
  EXPECT_EQ(format_measurements(simulate_from_command(co, sc).table), read_file(d + "/m.csv"));
  auto truth = nlohmann::json::parse(read_file(d + "/t.json"));
  EXPECT_EQ(truth["poses"].size(), 8u);

  // given targets (a plan-like file with extra columns) and errors
  write(d + "/plan.csv", "x_mm,y_mm,z_mm,alpha_deg,beta_deg,g1_mm\n0,550,500,0,0,1\n50,500,480,2,-3,1\n");
  write(d + "/e.json", "{\"errors\": {\"g1_mm\": 0.1, \"phi2_deg\": 0.01}}");
  ASSERT_EQ(run_cli("simulate --identify '" + d + "/plan.csv' --verify '" + d + "/plan.csv' --errors '" + d +
                        "/e.json' --noise none --repeats 1 --tracker-pose 3000,0,500,0,0,180 -o '" + d + "/m2.csv'",
                    &err),
            0)
      << err;
  MeasurementTable t2 = read_measurements(d + "/m2.csv");
  ASSERT_EQ(t2.rows.size(), 4u);
  EXPECT_NEAR(t2.rows[1].target[3], 2 * kDeg, 1e-15);

  // bad inputs: exit 2 and a message naming the problem
  write(d + "/bad.csv", "x_mm,y_mm,z_mm,alpha_rad,beta_deg\n0,550,500,0,0\n");
  EXPECT_EQ(run_cli("simulate --identify '" + d + "/bad.csv' -o '" + d + "/x.csv'", &err), 2);
  EXPECT_NE(err.find("alpha_deg"), std::string::npos) << err;
  write(d + "/far.csv", "x_mm,y_mm,z_mm,alpha_deg,beta_deg\n0,550,500,0,0\n0,550,5000,0,0\n");
  EXPECT_EQ(run_cli("simulate --identify '" + d + "/far.csv' -o '" + d + "/x.csv'", &err), 2);
  EXPECT_NE(err.find("identify configuration 1"), std::string::npos) << err;
  write(d + "/nan.csv", "x_mm,y_mm,z_mm,alpha_deg,beta_deg\n0,550,500,0,abc\n");
  EXPECT_EQ(run_cli("simulate --identify '" + d + "/nan.csv' -o '" + d + "/x.csv'", &err), 2);
  EXPECT_NE(err.find("beta_deg"), std::string::npos) << err;
  EXPECT_EQ(run_cli("simulate --tracker-pose 1,2,3 -o '" + d + "/x.csv'", &err), 2);
  EXPECT_NE(err.find("--tracker-pose"), std::string::npos) << err;
  EXPECT_EQ(run_cli("simulate --noise loud -o '" + d + "/x.csv'", &err), 2);
  EXPECT_EQ(run_cli("simulate --repeats 0 -o '" + d + "/x.csv'", &err), 2);
  EXPECT_NE(err.find("--repeats"), std::string::npos) << err;
  std::ifstream f(d + "/x.csv");
  EXPECT_FALSE(f.good()) << "no output is written on bad input";
}

// Tests of real campaigns (issue 11, first part): reflector cells left empty, fewer repeats,
// the methods on partial observations, gross outliers, and the tracker's anisotropic noise model.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "app/commands_campaign.hpp"
#include "pdcal/identification.hpp"
#include "pdcal/simulation.hpp"
#include "test_util.hpp"

using namespace pdcal;

namespace {

const char* kHeader =
    "set,config,repeat,x_mm,y_mm,z_mm,alpha_deg,beta_deg,g1_mm,g2_mm,g3_mm,g4_mm,g5_mm,"
    "m1x_mm,m1y_mm,m1z_mm,m2x_mm,m2y_mm,m2z_mm,m3x_mm,m3y_mm,m3z_mm\n";

// A simulated campaign (the engine's simulator) with n_identify random configurations.
SimulationResult campaign(std::uint64_t seed, int n_identify, const SimulationOptions& base) {
  const Mechanism m;
  const MatrixXdR all = random_grid_configurations(m, n_identify + 20, seed);
  SimulationOptions o = base;
  o.seed = seed;
  return simulate_campaign(m, random_errors(static_cast<unsigned>(seed)), all.topRows(n_identify),
                           all.bottomRows(20), o);
}

// Mean position error (mm) of the model-compensated verify set on the true machine.
double verification_error(const SimulationResult& sim, const IdentifyOptions& io, Calibration* cal = nullptr) {
  const StudyCaseResult r = run_study_case(Mechanism(), sim, io);
  if (cal) *cal = r.calibration;
  return error_stats(r.after_model, "verify").mean_position_mm;
}

}  // namespace

TEST(Observations, EmptyTripleParsesAndRoundTrips) {
  const std::string text = std::string(kHeader) +
                           "identify,0,0,0,550,500,0,0,1,2,3,4,5,1,2,3,4,5,6,7,8,9\n"
                           "identify,0,1,0,550,500,0,0,1,2,3,4,5,,,,4,5,6,7,8,9\n";
  const MeasurementTable t = parse_measurements(text, "m.csv");
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_TRUE(t.rows[1].points.col(0).array().isNaN().all());
  EXPECT_TRUE(t.rows[1].points.col(1).allFinite());
  const MeasurementTable back = parse_measurements(format_measurements(t), "m.csv");
  EXPECT_TRUE(back.rows[1].points.col(0).array().isNaN().all());
  EXPECT_EQ(back.rows[1].points.col(2), t.rows[1].points.col(2));
}

TEST(Observations, HalfFilledTripleNamesRowAndColumn) {
  const std::string text = std::string(kHeader) + "identify,0,0,0,550,500,0,0,1,2,3,4,5,1,2,3,4,,6,7,8,9\n";
  try {
    parse_measurements(text, "m.csv");
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("m.csv:2:"), std::string::npos) << msg;
    EXPECT_NE(msg.find("column m2y_mm"), std::string::npos) << msg;
  }
}

TEST(Observations, HalfFilledTripleCliExit2NothingWritten) {
  const std::string dir = pdcal_test::scratch_dir("observations");
  pdcal_test::write_text(dir + "/half.csv",
                         std::string(kHeader) + "identify,0,0,0,550,500,0,0,1,2,3,4,5,1,2,3,4,5,6,,8,9\n");
  std::remove((dir + "/half.json").c_str());
  std::string err;
  EXPECT_EQ(pdcal_test::run_cli(dir, "identify '" + dir + "/half.csv' -o '" + dir + "/half.json'", &err), 2);
  EXPECT_NE(err.find("column m3x_mm"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_FALSE(std::ifstream(dir + "/half.json").good());
}

TEST(Observations, BundleWithMissingPointsCloseToComplete) {
  SimulationOptions so;
  const SimulationResult full = campaign(21, 30, so);
  so.missing_fraction = 0.10;
  const SimulationResult part = campaign(21, 30, so);
  EXPECT_GT(part.n_missing, 0);
  IdentifyOptions io;
  Calibration cal;
  const double e_full = verification_error(full, io);
  const double e_part = verification_error(part, io, &cal);
  EXPECT_LT(e_part, 1.3 * e_full + 0.002) << e_full << " " << e_part;
  EXPECT_EQ(cal.observations.points_observed, cal.observations.points_expected - part.n_missing);
  EXPECT_GT(cal.observations.rows_incomplete, 0);
}

TEST(Observations, LinearMethodsSayWhatTheyLeftOut) {
  SimulationOptions so;
  so.missing_fraction = 0.05;
  const SimulationResult part = campaign(22, 30, so);
  for (IdentifyMethod m : {IdentifyMethod::Linear, IdentifyMethod::PaperLinear}) {
    IdentifyOptions io;
    io.method = m;
    const Calibration c = identify(Mechanism(), part.table, io);
    bool said = false;
    for (const auto& n : c.observations.notes) said = said || n.find("left out") != std::string::npos;
    EXPECT_TRUE(said) << to_string(m);
  }
}

TEST(Observations, FewerRepeatsAndPartialRegistration) {
  SimulationOptions so;
  const SimulationResult sim = campaign(23, 30, so);
  MeasurementTable t = sim.table;
  std::vector<MeasurementRow> rows;
  for (const auto& r : t.rows)
    if (!(r.set == "identify" && r.config % 3 == 0 && r.repeat == 2)) rows.push_back(r);  // repeat skipped
  t.rows = rows;
  t.rows[0].points.col(1).setConstant(std::nan(""));  // and a reflector not seen
  IdentifyOptions io;
  io.method = IdentifyMethod::Linear;
  const Calibration c = identify(Mechanism(), t, io);
  EXPECT_LT(c.registration_rms_mm, 2.0);
  EXPECT_LT(error_stats(c.after, "verify").mean_position_mm, 0.1);
}

TEST(Observations, TooLittleLeftIsRefused) {
  SimulationOptions so;
  const SimulationResult sim = campaign(24, 30, so);
  MeasurementTable t = sim.table;
  for (auto& r : t.rows)
    if (r.set == "identify" && r.config >= 2) r.points.col(r.config % 3).setConstant(std::nan(""));
  IdentifyOptions io;
  io.method = IdentifyMethod::Linear;
  EXPECT_THROW(identify(Mechanism(), t, io), Error);
}

TEST(Outliers, ThresholdIsTheChiQuantile) {
  EXPECT_NEAR(outlier_threshold(1e-6), 5.537585, 1e-5);  // scipy.stats.chi.isf(1e-6, 3)
  EXPECT_NEAR(outlier_threshold(0.5), std::sqrt(2.365974), 1e-5);
}

TEST(Outliers, ThreeOneMillimetreOutliersAreRejected) {
  SimulationOptions so;
  const SimulationResult clean = campaign(31, 30, so);
  so.outliers = 3;
  so.outlier_mm = 1.0;
  const SimulationResult dirty = campaign(31, 30, so);
  IdentifyOptions io;
  Calibration c_clean, c_dirty, c_kept;
  const double e_clean = verification_error(clean, io, &c_clean);
  const double e_dirty = verification_error(dirty, io, &c_dirty);
  EXPECT_TRUE(c_clean.outliers.empty());
  ASSERT_EQ(c_dirty.outliers.size(), 3u);
  for (const auto& o : c_dirty.outliers) {
    bool truth = false;
    for (const auto& t : dirty.outliers)
      truth = truth || (t.config == o.config && t.repeat == o.repeat && t.reflector == o.reflector);
    EXPECT_TRUE(truth) << o.config << " " << o.repeat << " " << o.reflector;
    EXPECT_GT(o.sigmas, 10.0);
  }
  EXPECT_LT(e_dirty, 1.10 * e_clean) << e_clean << " " << e_dirty;
  io.reject_outliers = false;
  io.triangle_tolerance_mm = 5.0;  // without the rejection the failed triangle checks would be errors
  const double e_kept = verification_error(dirty, io, &c_kept);
  EXPECT_TRUE(c_kept.outliers.empty());
  EXPECT_GT(e_kept, 1.10 * e_clean);  // the outliers kept spoil the calibration
  std::printf("outliers: verification mean |dp| clean %.5f, 3 x 1 mm rejected %.5f, kept %.5f mm\n", e_clean,
              e_dirty, e_kept);
}

TEST(Outliers, CleanCampaignsRejectNothing) {
  SimulationOptions so;
  for (std::uint64_t seed : {41u, 42u, 43u, 44u}) {
    const Calibration c = identify(Mechanism(), campaign(seed, 30, so).table, IdentifyOptions());
    EXPECT_TRUE(c.outliers.empty()) << seed << ": " << c.outliers.size();
  }
}

TEST(NoiseModel, CovarianceFormula) {
  TrackerNoise n;  // the default: anisotropic spec
  const Vec3 x(3000, 0, 4000);  // 5 m
  const double sr = 0.005 + 0.0005 * 5, st = 0.015 + 0.006 * 5;
  const Vec3 u = x / 5000.0;
  const Mat3 S = sr * sr * u * u.transpose() + st * st * (Mat3::Identity() - u * u.transpose());
  EXPECT_LT((n.covariance(x) - S).norm(), 1e-15);
  EXPECT_LT((n.sqrt_covariance(x) * n.sqrt_covariance(x) - S).norm(), 1e-15);
  EXPECT_LT((n.whitening(x) * S * n.whitening(x) - Mat3::Identity()).norm(), 1e-12);
  n.kind = NoiseModelKind::Isotropic;
  EXPECT_LT((n.covariance(x) - std::pow(n.sigma(5000), 2) * Mat3::Identity()).norm(), 1e-15);
  EXPECT_EQ(noise_model_from_string("isotropic"), NoiseModelKind::Isotropic);
  EXPECT_THROW(noise_model_from_string("round"), Error);
}

TEST(NoiseModel, SimulatedDrawsHaveTheRadialAndTransverseSpread) {
  SimulationOptions so;
  so.repeats = 400;
  const Mechanism m;
  const MatrixXdR one = random_grid_configurations(m, 1, 5);
  const SimulationResult sim = simulate_campaign(m, ErrorVector::Zero(), one, MatrixXdR(0, 5), so);
  Vec3 mean = Vec3::Zero();
  for (const auto& r : sim.table.rows) mean += r.points.col(0);
  mean /= static_cast<double>(sim.table.rows.size());
  const Vec3 u = mean.normalized();
  double ssr = 0, sst = 0;
  for (const auto& r : sim.table.rows) {
    const Vec3 d = r.points.col(0) - mean;
    ssr += std::pow(d.dot(u), 2);
    sst += (d - d.dot(u) * u).squaredNorm() / 2.0;
  }
  const double n = static_cast<double>(sim.table.rows.size());
  const double dist = mean.norm();
  EXPECT_NEAR(std::sqrt(ssr / n), so.tracker.radial_sigma(dist), 0.1 * so.tracker.radial_sigma(dist));
  EXPECT_NEAR(std::sqrt(sst / n), so.tracker.transverse_sigma(dist), 0.1 * so.tracker.transverse_sigma(dist));
}

// The README's Monte Carlo (run with --gtest_also_run_disabled_tests): 20 seeds of campaigns
// with anisotropic point noise, 30 random identify and 20 verify configurations, the bundle
// weighted by the anisotropic model against the isotropic one (15 um + 0.5 um/m).
TEST(NoiseModel, DISABLED_MonteCarloAnisotropicAgainstIsotropicWeighting) {
  const int runs = 20;
  double sum[2][2] = {{0, 0}, {0, 0}}, sq[2] = {0, 0};
  int wins = 0;
  for (int s = 1; s <= runs; ++s) {
    const SimulationResult sim = campaign(static_cast<std::uint64_t>(s), 30, SimulationOptions());
    double dp[2];
    for (int w = 0; w < 2; ++w) {
      IdentifyOptions io;
      if (w == 1) io.noise.kind = NoiseModelKind::Isotropic;
      const StudyCaseResult r = run_study_case(Mechanism(), sim, io);
      const ErrorStats st = error_stats(r.after_model, "verify");
      dp[w] = st.mean_position_mm;
      sum[w][0] += st.mean_position_mm;
      sum[w][1] += st.mean_orientation_deg;
      sq[w] += st.mean_position_mm * st.mean_position_mm;
    }
    wins += dp[0] < dp[1] ? 1 : 0;
    std::printf("seed %d: anisotropic %.5f isotropic %.5f mm\n", s, dp[0], dp[1]);
  }
  for (int w = 0; w < 2; ++w) {
    const double m = sum[w][0] / runs;
    std::printf("| %s | %.2f | %.2f | %.2f | %d of %d |\n", w == 0 ? "anisotropic" : "isotropic", 1000 * m,
                1000 * std::sqrt(std::max(0.0, sq[w] / runs - m * m)), 1000 * sum[w][1] / runs,
                w == 0 ? wins : runs - wins, runs);
  }
}

// Tests of the tracker's noise estimated from the campaign (issue 24; calib/variance.cpp): the
// Helmert step on synthetic residuals, the chi-square quantile, and identify on campaigns
// simulated with isotropic noise, with the datasheet's and with twice the datasheet's: the
// default (estimated) within 5 % of identify given the true model, no good point rejected,
// three real 1 mm outliers found, the global test and the calibration file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "app/commands_campaign.hpp"
#include "app/commands_identify.hpp"
#include "calib/variance.hpp"
#include "pdcal/identification.hpp"
#include "pdcal/simulation.hpp"
#include "test_util.hpp"

using namespace pdcal;

namespace {

// A simulated campaign (the engine's simulator): n_identify random configurations and 20 to verify.
SimulationResult campaign(std::uint64_t seed, int n_identify, const SimulationOptions& base) {
  const Mechanism m;
  const MatrixXdR all = random_grid_configurations(m, n_identify + 20, seed);
  SimulationOptions o = base;
  o.seed = seed;
  return simulate_campaign(m, random_errors(static_cast<unsigned>(seed)), all.topRows(n_identify), all.bottomRows(20), o);
}

// The verification set's mean position error on the true machine (model compensation); *deg: orientation.
double verification_error(const SimulationResult& sim, const IdentifyOptions& io, Calibration* cal, double* deg = nullptr) {
  const StudyCaseResult r = run_study_case(Mechanism(), sim, io);
  *cal = r.calibration;
  if (deg) *deg = error_stats(r.after_model, "verify").mean_orientation_deg;
  return error_stats(r.after_model, "verify").mean_position_mm;
}

TrackerNoise isotropic_15um() {
  TrackerNoise n;
  n.kind = NoiseModelKind::Isotropic;  // 15 um + 0.5 um/m
  return n;
}
TrackerNoise twice_the_datasheet() {
  TrackerNoise n;
  n.radial_a_mm *= 2;
  n.radial_b_mm_per_m *= 2;
  n.transverse_a_mm *= 2;
  n.transverse_b_mm_per_m *= 2;
  return n;
}

struct Case {
  const char* name;
  TrackerNoise truth;
};

}  // namespace

TEST(NoiseEstimation, HelmertStepRecoversConstantAndPerMetreParts) {
  // Squared residuals of a radial 8 um + 3 um/m and transverse 20 um + 10 um/m model over 1..5 m,
  // redundancy 0.9 per direction; the step from the datasheet lands on the truth.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> nd(0, 1);
  std::vector<detail::PointPart> parts;
  for (int i = 0; i < 4000; ++i) {
    detail::PointPart p;
    p.d = 1000 + 4000.0 * i / 3999;
    const double sr = 0.008 + 0.003 * p.d / 1000, st = 0.020 + 0.010 * p.d / 1000;
    p.rr = 0.9;
    p.rt = 1.8;
    p.yr = p.rr * std::pow(sr * nd(rng), 2);
    p.yt = p.rr * (std::pow(st * nd(rng), 2) + std::pow(st * nd(rng), 2));
    parts.push_back(p);
  }
  const TrackerNoise sheet;
  bool per_metre = false;
  TrackerNoise n = sheet;
  for (int it = 0; it < 5; ++it) n = detail::helmert_step(parts, n, sheet, &per_metre);
  EXPECT_TRUE(per_metre);
  EXPECT_NEAR(n.radial_a_mm, 0.008, 0.0015);
  EXPECT_NEAR(n.radial_b_mm_per_m, 0.003, 0.0008);
  EXPECT_NEAR(n.transverse_a_mm, 0.020, 0.003);
  EXPECT_NEAR(n.transverse_b_mm_per_m, 0.010, 0.0015);
  // Distances within a factor 1.5: one scale of the datasheet's shape per component.
  for (auto& p : parts) p.d = 3000 + (p.d - 1000) / 8;
  const TrackerNoise s = detail::helmert_step(parts, sheet, sheet, &per_metre);
  EXPECT_FALSE(per_metre);
  EXPECT_NEAR(s.radial_b_mm_per_m / s.radial_a_mm, sheet.radial_b_mm_per_m / sheet.radial_a_mm, 1e-12);
}

TEST(NoiseEstimation, ChiSquareQuantile) {
  EXPECT_NEAR(detail::chi2_quantile(0.975, 100), 129.561, 0.05);  // scipy.stats.chi2.ppf
  EXPECT_NEAR(detail::chi2_quantile(0.025, 100), 74.222, 0.05);
  EXPECT_NEAR(detail::chi2_quantile(0.975, 800), 880.275, 0.1);
}

// The three campaigns of the issue: the default within 5 % of identify given the truth, no
// good point rejected, the components found, the global test.
TEST(NoiseEstimation, DefaultMatchesTheTrueNoiseModel) {
  const Case cases[] = {{"isotropic 15 um", isotropic_15um()}, {"datasheet", TrackerNoise()},
                        {"2x datasheet", twice_the_datasheet()}};
  for (const Case& c : cases) {
    SimulationOptions so;
    so.tracker = c.truth;
    const SimulationResult sim = campaign(61, 30, so);
    IdentifyOptions truth, fixed, dflt;
    truth.noise = c.truth;
    truth.estimate_noise = false;
    fixed.estimate_noise = false;  // today's behaviour: the datasheet
    Calibration ct, cf, cd;
    double at = 0, af = 0, ad = 0;
    const double et = verification_error(sim, truth, &ct, &at);
    const double ef = verification_error(sim, fixed, &cf, &af);
    const double ed = verification_error(sim, dflt, &cd, &ad);
    std::printf("[ %s ] verification mean error, rejected: true model %.4f mm / %.4f deg, %zu; datasheet fixed "
                "%.4f mm / %.4f deg, %zu; estimated %.4f mm / %.4f deg, %zu; %s\n",
                c.name, et, at, ct.outliers.size(), ef, af, cf.outliers.size(), ed, ad, cd.outliers.size(),
                describe_noise_estimate(cd.noise).c_str());
    EXPECT_LT(ed, 1.05 * et) << c.name;
    EXPECT_TRUE(cd.outliers.empty()) << c.name << ": " << cd.outliers.size();
    ASSERT_TRUE(cd.noise.available && cd.noise.estimated);
    const double d = cd.noise.mean_distance_mm;
    EXPECT_NEAR(cd.noise.radial_mm, c.truth.radial_sigma(d), 0.15 * c.truth.radial_sigma(d)) << c.name;
    EXPECT_NEAR(cd.noise.transverse_mm, c.truth.transverse_sigma(d), 0.10 * c.truth.transverse_sigma(d)) << c.name;
    EXPECT_TRUE(cd.noise.global_test_passed) << c.name;
    EXPECT_NEAR(cd.noise.variance_factor, 1.0, 0.05) << c.name;
    // The repeats' scatter is the tracker's noise (no model in it).
    EXPECT_NEAR(cd.noise.repeat_transverse_mm, c.truth.transverse_sigma(d), 0.15 * c.truth.transverse_sigma(d)) << c.name;
    const bool datasheet_case = std::string(c.name) == "datasheet";
    EXPECT_EQ(cd.noise.datasheet_off, !datasheet_case) << c.name;
    EXPECT_EQ(cd.noise.datasheet_test_passed, datasheet_case) << c.name;
    EXPECT_EQ(cf.noise.global_test_passed, datasheet_case) << c.name;  // the fixed datasheet fails its own test
    EXPECT_EQ(cd.warnings.empty(), datasheet_case) << c.name;
  }
}

TEST(NoiseEstimation, ThreeOneMillimetreOutliersAreFoundAgainstTheEstimatedNoise) {
  SimulationOptions so;
  so.tracker = twice_the_datasheet();
  so.outliers = 3;
  so.outlier_mm = 1.0;
  const SimulationResult sim = campaign(62, 30, so);
  const Calibration c = identify(Mechanism(), sim.table, IdentifyOptions());
  ASSERT_EQ(c.outliers.size(), 3u);
  for (const auto& o : c.outliers) {
    bool truth = false;
    for (const auto& t : sim.outliers)
      truth = truth || (t.config == o.config && t.repeat == o.repeat && t.reflector == o.reflector);
    EXPECT_TRUE(truth) << o.config << " " << o.repeat << " " << o.reflector;
  }
  const double d = c.noise.mean_distance_mm;
  EXPECT_NEAR(c.noise.transverse_mm, so.tracker.transverse_sigma(d), 0.10 * so.tracker.transverse_sigma(d));
}

// Three 1 mm outliers among 10 % missing points (the datasheet's noise): the default finds the
// three and estimates the datasheet's components; with --keep-outliers the three stay in the
// bundle but not in the estimate (which they would inflate tenfold) nor in the global test.
TEST(NoiseEstimation, OutliersAmongMissingPointsDoNotInflateTheEstimate) {
  SimulationOptions so;
  so.outliers = 3;
  so.outlier_mm = 1.0;
  so.missing_fraction = 0.1;
  // The first seed from 65 whose three outliers all fall on observed points (a missing point
  // can also be one drawn as an outlier: nothing to find there).
  auto observed_outliers = [](const SimulationResult& s) {
    int n = 0;
    for (const auto& t : s.outliers)
      for (const auto& row : s.table.rows)
        n += row.set == "identify" && row.config == t.config && row.repeat == t.repeat &&
                     row.points.col(t.reflector - 1).allFinite()
                 ? 1
                 : 0;
    return n;
  };
  std::uint64_t seed = 65;
  SimulationResult sim = campaign(seed, 30, so);
  while (observed_outliers(sim) < 3 && seed < 75) sim = campaign(++seed, 30, so);
  ASSERT_EQ(observed_outliers(sim), 3) << "seed " << seed;
  const IdentifyOptions o;
  const Calibration c = identify(Mechanism(), sim.table, o);
  ASSERT_GT(c.observations.rows_incomplete, 0);
  ASSERT_EQ(c.outliers.size(), 3u);
  for (const auto& p : c.outliers) {
    bool truth = false;
    for (const auto& t : sim.outliers)
      truth = truth || (t.config == p.config && t.repeat == p.repeat && t.reflector == p.reflector);
    EXPECT_TRUE(truth) << p.config << " " << p.repeat << " " << p.reflector;
  }
  const TrackerNoise sheet;
  const double d = c.noise.mean_distance_mm;
  EXPECT_NEAR(c.noise.radial_mm, sheet.radial_sigma(d), 0.15 * sheet.radial_sigma(d));
  EXPECT_NEAR(c.noise.transverse_mm, sheet.transverse_sigma(d), 0.10 * sheet.transverse_sigma(d));
  EXPECT_TRUE(c.noise.global_test_passed);
  EXPECT_TRUE(c.warnings.empty()) << c.warnings.front();
  IdentifyOptions keep = o;
  keep.reject_outliers = false;
  keep.triangle_tolerance_mm = 5.0;  // the outliers' triangles are off by up to 1 mm: kept as asked
  const Calibration k = identify(Mechanism(), sim.table, keep);
  EXPECT_TRUE(k.outliers.empty());
  std::printf("outliers and missing points (seed %d): estimated radial %.1f um, transverse %.1f um (datasheet %.1f, %.1f); "
              "--keep-outliers: %.1f um, %.1f um, variance factor %.3f\n",
              static_cast<int>(seed), c.noise.radial_mm * 1000, c.noise.transverse_mm * 1000, sheet.radial_sigma(d) * 1000,
              sheet.transverse_sigma(d) * 1000, k.noise.radial_mm * 1000, k.noise.transverse_mm * 1000,
              k.noise.variance_factor);
  EXPECT_NEAR(k.noise.radial_mm, sheet.radial_sigma(d), 0.15 * sheet.radial_sigma(d));
  EXPECT_NEAR(k.noise.transverse_mm, sheet.transverse_sigma(d), 0.10 * sheet.transverse_sigma(d));
  EXPECT_FALSE(k.noise.datasheet_off);
  EXPECT_TRUE(k.noise.global_test_passed) << k.noise.variance_factor;
  EXPECT_TRUE(k.warnings.empty()) << k.warnings.front();
  bool noted = false;
  for (const auto& n : k.observations.notes) noted = noted || n.find("kept 3 points beyond the outlier threshold") != std::string::npos;
  EXPECT_TRUE(noted);
}

TEST(NoiseEstimation, CalibrationFileCarriesTheEstimate) {
  SimulationOptions so;
  so.tracker = isotropic_15um();
  const SimulationResult sim = campaign(63, 20, so);
  const Calibration c = identify(Mechanism(), sim.table, IdentifyOptions());
  const Calibration r = calibration_from_json(calibration_to_json(c), "cal.json");
  ASSERT_TRUE(r.noise.available);
  EXPECT_EQ(r.noise.radial_mm, c.noise.radial_mm);
  EXPECT_EQ(r.noise.transverse_a_mm, c.noise.transverse_a_mm);
  EXPECT_EQ(r.noise.variance_factor, c.noise.variance_factor);
  EXPECT_EQ(r.noise.global_test_passed, c.noise.global_test_passed);
  EXPECT_EQ(r.noise.repeat_dof, c.noise.repeat_dof);
  EXPECT_EQ(r.noise_model_json, c.noise_model_json);
  EXPECT_EQ(calibration_to_json(r), calibration_to_json(c));
  // The model used is the estimate: the file's noise_model is anisotropic with the estimated parts.
  const TrackerNoise used = calibration_noise_model(c, "cal.json");
  EXPECT_EQ(used.kind, NoiseModelKind::Anisotropic);
  EXPECT_EQ(used.radial_a_mm, c.noise.radial_a_mm);
  EXPECT_EQ(used.transverse_b_mm_per_m, c.noise.transverse_b_mm_per_m);
  EXPECT_NE(format_calibration_summary(c).find("global test passed"), std::string::npos);
}

// A point's own uncertainty (the sigma columns, a tracker export's U(95)) is added to the
// noise model's covariance at the point: a point off by 0.25 mm is a gross outlier against the
// tracker's noise, and not when its own sigma says 0.2 mm; the columns survive the file.
TEST(NoiseEstimation, PointSigmaWeighsThePointInTheBundle) {
  const SimulationResult sim = campaign(64, 20, SimulationOptions());
  MeasurementTable t = sim.table;
  std::size_t row = 0;
  while (t.rows[row].set != "identify") ++row;
  row += 3;
  t.rows[row].points(0, 1) += 0.25;
  IdentifyOptions o;
  o.compute_covariance = false;
  const Calibration plain = identify(Mechanism(), t, o);
  ASSERT_EQ(plain.outliers.size(), 1u);
  EXPECT_EQ(plain.outliers[0].reflector, 2);
  t.rows[row].sigma.col(1).setConstant(0.2);
  const MeasurementTable back = parse_measurements(format_measurements(t), "meas.csv");
  EXPECT_EQ(back.rows[row].sigma.col(1), t.rows[row].sigma.col(1));
  EXPECT_FALSE(back.rows[row].sigma.col(0).allFinite());
  EXPECT_FALSE(back.rows[0].sigma.allFinite());
  const Calibration weighed = identify(Mechanism(), back, o);
  EXPECT_TRUE(weighed.outliers.empty()) << weighed.outliers.size();
  // The components are the tracker's still (the point's own variance is not theirs).
  const double d = weighed.noise.mean_distance_mm;
  const TrackerNoise sheet;
  EXPECT_NEAR(weighed.noise.transverse_mm, sheet.transverse_sigma(d), 0.1 * sheet.transverse_sigma(d));
  // A sigma that is not positive is an error naming its line and column.
  std::string text = format_measurements(t);
  const std::size_t at = text.find(",0.2,");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 5, ",-0.2,");
  try {
    parse_measurements(text, "meas.csv");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("column m2x_sigma_mm: must be positive"), std::string::npos) << e.what();
  }
}

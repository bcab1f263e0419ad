// The campaign on a described mechanism: the measurement CSV, the simulation, the identification,
// the calibration file's fingerprint and the accuracy study (docs/mechanisms.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>
#include <string>

#include "pdcal/described_calibration.hpp"
#include "pdcal/described_errors.hpp"
#include "pdcal/described_identification.hpp"
#include "pdcal/described_simulation.hpp"
#include "pdcal/described_study.hpp"
#include "plan/described_plan.hpp"
#include "test_util.hpp"

using namespace pdcal;
using pdcal_test::expect_error;

namespace {

const DescribedModel& hexapod() {
  static const DescribedModel m = load_described("hexapod");
  return m;
}
const DescribedModel& ur5() {
  static const DescribedModel m = load_described("ur5");
  return m;
}

DescribedSimulation campaign(const DescribedModel& m, const Eigen::VectorXd& errors, int n_id, int n_ve, NoiseKind noise,
                             std::uint64_t seed = 1) {
  const Eigen::MatrixXd c = random_described_configurations(m, n_id + n_ve, seed);
  DescribedSimulationOptions o;
  o.noise = noise;
  o.seed = seed;
  return simulate_described(m, errors, c.topRows(n_id), c.bottomRows(n_ve), o);
}

}  // namespace

TEST(DescribedMeasurements, RoundTripAndTheFileUnits) {
  const Description& d = hexapod().description();
  const DescribedSimulation s = campaign(hexapod(), Eigen::VectorXd::Zero(described_errors(d).size()), 3, 2, NoiseKind::Point);
  const std::string text = format_described_measurements(d, s.table);
  const DescribedMeasurementTable t = parse_described_measurements(d, text, "m.csv");
  ASSERT_EQ(t.rows.size(), s.table.rows.size());
  EXPECT_EQ(format_described_measurements(d, t), text);
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    EXPECT_EQ((t.rows[i].points - s.table.rows[i].points).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ((t.rows[i].target - s.table.rows[i].target).cwiseAbs().maxCoeff(), 0.0);
  }
  EXPECT_EQ(text.substr(0, text.find('\n')).substr(0, 42), "set,config,repeat,x_mm,y_mm,z_mm,alpha_deg");
}

TEST(DescribedMeasurements, BadFilesNameTheLineAndColumn) {
  const Description& d = hexapod().description();
  const DescribedSimulation s = campaign(hexapod(), Eigen::VectorXd::Zero(described_errors(d).size()), 2, 0, NoiseKind::None);
  const std::string text = format_described_measurements(d, s.table);
  const std::string header = text.substr(0, text.find('\n'));
  std::string wrong_unit = text;
  wrong_unit.replace(wrong_unit.find("x_mm"), 4, "x_m");
  EXPECT_NE(expect_error([&] { parse_described_measurements(d, wrong_unit, "m.csv"); }).find("column x_m: wrong unit, expected x_mm"),
            std::string::npos);
  const std::size_t line2 = text.find('\n') + 1;
  const std::string row = text.substr(line2, text.find('\n', line2) - line2);
  std::vector<std::string> f;  // the row's fields, m3x_mm emptied
  for (std::size_t at = 0;;) {
    const std::size_t c = row.find(',', at);
    f.push_back(row.substr(at, c == std::string::npos ? std::string::npos : c - at));
    if (c == std::string::npos) break;
    at = c + 1;
  }
  const auto cols = described_measurement_columns(d);
  f[std::find(cols.begin(), cols.end(), "m3x_mm") - cols.begin()].clear();
  std::string bad_row;
  for (std::size_t i = 0; i < f.size(); ++i) bad_row += (i ? "," : "") + f[i];
  const std::string one_empty = header + "\n" + bad_row + "\n";
  EXPECT_NE(expect_error([&] { parse_described_measurements(d, one_empty, "m.csv"); }).find("m.csv:2: reflector m3: 1 of its 3 cells empty"),
            std::string::npos);
  std::string bad_set = header + "\n" + "measure" + row.substr(row.find(',')) + "\n";
  EXPECT_NE(expect_error([&] { parse_described_measurements(d, bad_set, "m.csv"); }).find("m.csv:2: column set: 'measure'"),
            std::string::npos);
  const std::string twice = header + "\n" + row + "\n" + row + "\n";
  EXPECT_NE(expect_error([&] { parse_described_measurements(d, twice, "m.csv"); }).find("appears twice (also line 2)"),
            std::string::npos);
  // the UR5's file is not the hexapod's
  EXPECT_NE(expect_error([&] { parse_described_measurements(ur5().description(), text, "m.csv"); }).find("unknown columns"),
            std::string::npos);
}

TEST(DescribedIdentification, NoiseFreeCampaignFindsTheTrueMachine) {
  const Description& d = hexapod().description();
  const Eigen::VectorXd e = random_described_errors(default_described_tolerances(hexapod(), "classic"), 7);
  const DescribedSimulation s = campaign(hexapod(), e, 30, 10, NoiseKind::None, 7);
  DescribedIdentifyOptions o;
  o.error_set = "classic";
  o.estimate_noise = false;
  const DescribedStudyCase c = described_study_case(hexapod(), s, o);
  EXPECT_TRUE(c.calibration.converged);
  EXPECT_EQ(c.calibration.identified_names().size(), 42u);  // 36 and the base's 6 in the minimum-norm gauge
  EXPECT_GT(c.before_mm, 0.05);
  EXPECT_LT(c.verify_mm, 1e-6);  // judged on the true machine through the tracker
  EXPECT_LT(c.calibration.rms_point_residual_mm, 1e-6);
  EXPECT_LT(c.calibration.verify_after.max_position_mm, 1e-6);
  EXPECT_EQ(c.calibration.mechanism.name, "hexapod");
  // the leg offsets are not touched by the gauge: they come back as drawn
  const auto names = described_error_names(d);
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i].find(".offset_mm") != std::string::npos) EXPECT_NEAR(c.calibration.errors[i], e[i], 1e-6) << names[i];
}

TEST(DescribedIdentification, OutliersAreRejectedAndMissingPointsLeftOut) {
  const DescribedModel& m = hexapod();
  const Eigen::VectorXd e = random_described_errors(default_described_tolerances(m, "classic"), 3);
  const Eigen::MatrixXd cfg = random_described_configurations(m, 40, 3);
  DescribedSimulationOptions so;
  so.seed = 3;
  so.outliers = 4;
  so.outlier_mm = 2.0;
  so.missing_fraction = 0.05;
  const DescribedSimulation s = simulate_described(m, e, cfg.topRows(30), cfg.bottomRows(10), so);
  DescribedIdentifyOptions o;
  o.error_set = "classic";
  DescribedIdentifyReport r;
  const DescribedCalibration c = identify_described(m, s.table, o, &r);
  EXPECT_EQ(c.n_points, 30 * 3 * 3 - s.n_missing - static_cast<int>(r.outliers.size()));
  ASSERT_GE(r.outliers.size(), 4u);
  for (const std::string& planted : s.outliers) {
    bool found = false;
    for (const std::string& got : r.outliers) found = found || got.rfind(planted + " ", 0) == 0;
    EXPECT_TRUE(found) << planted;
  }
  EXPECT_LT(c.verify_after.mean_position_mm, 0.05);
  EXPECT_NEAR(r.variance_factor, 1.0, 0.25);
}

TEST(DescribedIdentification, NoIdentifyRowsAndUnreachableReadingsAreErrors) {
  const DescribedModel& m = hexapod();
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(described_errors(m.description()).size());
  DescribedSimulation s = campaign(m, zero, 1, 2, NoiseKind::Point);
  DescribedIdentifyOptions o;
  s.table.rows.erase(s.table.rows.begin(), s.table.rows.begin() + 3);  // verify rows only
  s.table.source = "v.csv";
  EXPECT_NE(expect_error([&] { identify_described(m, s.table, o); }).find("v.csv: no identify rows"), std::string::npos);
  s = campaign(m, zero, 3, 0, NoiseKind::Point);
  for (auto& row : s.table.rows)
    if (row.config == 1) row.actuators[0] += 5000;  // a leg 5 m longer
  s.table.rows[3].line = 5;
  s.table.rows[4].line = 6;
  s.table.rows[5].line = 7;
  s.table.source = "m.csv";
  const std::string msg = expect_error([&] { identify_described(m, s.table, o); });
  EXPECT_NE(msg.find("m.csv:5: identify config 1: the nominal machine's FK does not reach"), std::string::npos) << msg;
}

TEST(DescribedCalibration, FileRoundTripAndTheDescriptionsFingerprint) {
  const DescribedModel& m = ur5();
  const DescribedSimulation s = campaign(m, random_described_errors(default_described_tolerances(m, "full"), 2), 30, 5,
                                         NoiseKind::Point, 2);
  const DescribedCalibration c = identify_described(m, s.table, DescribedIdentifyOptions());
  const std::string text = described_calibration_to_json(c);
  EXPECT_TRUE(is_described_calibration(text));
  const DescribedCalibration r = described_calibration_from_json(text, "cal.json");
  EXPECT_EQ(r.identified, c.identified);
  EXPECT_LT((calibration_errors_for(r, m.description(), "cal.json") - c.errors).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((r.covariance - c.covariance).cwiseAbs().maxCoeff(), 1e-12 * c.covariance.cwiseAbs().maxCoeff());
  EXPECT_LT((r.tracker_to_base.matrix() - c.tracker_to_base.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  const std::string other = expect_error([&] { check_calibration_for(r, hexapod().description(), "cal.json"); });
  EXPECT_NE(other.find("cal.json: a calibration of ur5_robot (urdf sha256"), std::string::npos) << other;
  EXPECT_NE(other.find("not of hexapod"), std::string::npos) << other;
  // the same URDF with another closures file: another description
  const Description d3 = read_description(m.description().urdf_path,
                                          std::string(PDCAL_SOURCE_DIR) + "/data/mechanisms/ur5/ur5_robot_3reflectors.yaml");
  EXPECT_NE(expect_error([&] { check_calibration_for(r, d3, "cal.json"); }).find("another version of its closures YAML"),
            std::string::npos);
  std::string bad = text;
  bad.replace(bad.find("\"tracker_to_base\""), 17, "\"tracker_to_bass\"");
  EXPECT_NE(expect_error([&] { described_calibration_from_json(bad, "cal.json"); }).find("cal.json"), std::string::npos);
}

TEST(DescribedStudy, TheCovariancePredictsTheVerificationErrorWithinFifteenPercent) {
  // 20 seeds of 40 x 3 campaigns, the default anisotropic noise, 0.2 mm on joint centres and offsets
  const DescribedModel u3(read_description(ur5().description().urdf_path,
                                           std::string(PDCAL_SOURCE_DIR) + "/data/mechanisms/ur5/ur5_robot_3reflectors.yaml"));
  for (const DescribedModel* m : {&hexapod(), &ur5(), &u3}) {
    DescribedStudyOptions o;
    const DescribedStudy s = run_described_study(*m, o);
    EXPECT_NEAR(s.ratio, 1.0, 0.15) << m->description().name << " " << m->description().reflectors.size();
    EXPECT_LT(s.mean_verify_mm, 0.1 * s.mean_before_mm);
  }
}

TEST(DescribedStudy, TheIPlanBeatsRandomSetsOfTheSameSize) {
  // 40 configurations planned on the index I against 40 drawn per seed, the same machines and noise
  for (const auto& [m, set] : {std::make_pair(&hexapod(), std::string("classic")), std::make_pair(&ur5(), std::string("full"))}) {
    DescribedPlanSetup ps;
    ps.n = 40;
    ps.index = ObservabilityIndex::I;
    ps.error_set = set;
    ps.certificate = false;
    const DescribedPlanRun plan = plan_described(*m, nullptr, ps);
    DescribedStudyOptions o;
    o.seeds = 8;
    o.error_set = set;
    const DescribedStudy random = run_described_study(*m, o);
    o.identify = plan.poses;
    const DescribedStudy planned = run_described_study(*m, o);
    EXPECT_LT(planned.mean_verify_mm, 0.85 * random.mean_verify_mm) << m->description().name;
    EXPECT_LT(planned.mean_predicted_mm, 0.85 * random.mean_predicted_mm) << m->description().name;
  }
}

TEST(DescribedCompensationCheck, NoiseFreeCalibrationPutsTheTrueToolOnTarget) {
  const DescribedModel& m = hexapod();
  const Eigen::VectorXd e = random_described_errors(default_described_tolerances(m, "classic"), 5);
  const DescribedSimulation s = campaign(m, e, 30, 10, NoiseKind::None, 5);
  DescribedIdentifyOptions o;
  o.error_set = "classic";
  o.estimate_noise = false;
  const DescribedCalibration c = identify_described(m, s.table, o);
  const DescribedCompensationCheck k = described_compensation_check(m, s, c);
  ASSERT_EQ(k.after_mm.size(), 10u);
  EXPECT_GT(k.before.mean_position_mm, 0.05);
  EXPECT_LT(k.after.max_position_mm, 1e-6);  // commanded on the true machine, seen in the calibration's frame
  EXPECT_LT(k.after.max_orientation_deg, 1e-7);
  // the nominal machine's own calibration leaves the errors where they are
  DescribedCalibration nominal = c;
  nominal.errors.setZero();
  EXPECT_NEAR(described_compensation_check(m, s, nominal).after.mean_position_mm, k.before.mean_position_mm,
              0.5 * k.before.mean_position_mm);
}

TEST(DescribedIdentification, TheTrackersDriftIsEstimatedFromTheDriftSetAndRemoved) {
  const DescribedModel& m = hexapod();
  const Eigen::MatrixXd cfg = random_described_configurations(m, 50, 3);
  DescribedSimulationOptions so;
  so.seed = 3;
  so.seconds_per_config = 60;
  so.drift_translation_mm_per_h = Vec3(0.2, -0.1, 0.15);
  so.drift_check_every = 5;
  const DescribedSimulation s = simulate_described(m, random_described_errors(default_described_tolerances(m, "classic"), 3),
                                                   cfg.topRows(40), cfg.bottomRows(10), so);
  // the home configuration measured before configurations 0, 5, ... and after the last
  int drift_rows = 0;
  for (const auto& r : s.table.rows) drift_rows += r.set == "drift";
  EXPECT_EQ(drift_rows, 11 * 3);
  const std::string text = format_described_measurements(m.description(), s.table);
  EXPECT_NE(text.find(",time_s\n"), std::string::npos);
  const DescribedMeasurementTable back = parse_described_measurements(m.description(), text, "d.csv");
  EXPECT_EQ(format_described_measurements(m.description(), back), text);
  DescribedIdentifyOptions o;
  o.error_set = "classic";
  const DescribedCalibration c = identify_described(m, back, o);
  ASSERT_TRUE(c.drift_estimated);
  EXPECT_LT((c.drift_translation_mm_per_h - so.drift_translation_mm_per_h).norm(), 0.04);
  EXPECT_TRUE(c.drift_warning);
  DescribedMeasurementTable without = back;  // the same campaign without its drift set
  without.rows.erase(std::remove_if(without.rows.begin(), without.rows.end(),
                                    [](const DescribedMeasurementRow& r) { return r.set == "drift"; }),
                     without.rows.end());
  const DescribedCalibration w = identify_described(m, without, o);
  EXPECT_FALSE(w.drift_estimated);
  EXPECT_LT(c.verify_after.mean_position_mm, 0.03);
  EXPECT_GT(w.verify_after.mean_position_mm, 3 * c.verify_after.mean_position_mm);
}

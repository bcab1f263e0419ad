// The second compensation stage on a described mechanism (pdcal/described_second_stage.hpp,
// described_second_stage_fit.hpp; docs/mechanisms.md "The second stage on a description").
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

#include "pdcal/described_compensation.hpp"
#include "pdcal/described_errors.hpp"
#include "pdcal/described_identification.hpp"
#include "pdcal/described_second_stage_fit.hpp"
#include "pdcal/described_simulation.hpp"
#include "test_util.hpp"

using namespace pdcal;
using pdcal_test::expect_error;

namespace {

const DescribedModel& hexapod() {
  static const DescribedModel m = load_described("hexapod");
  return m;
}

// Lead errors (300 .. -100 ppm, a 12 um periodic error of 150 .. 200 mm pitch) and 25 um of backlash
// per leg (the legs' stroke over the workspace grid: about 185 mm).
std::vector<DescribedActuatorError> leg_errors() {
  std::vector<DescribedActuatorError> ae(6);
  for (int i = 0; i < 6; ++i) {
    ae[static_cast<std::size_t>(i)].scale_ppm = 300 - 80 * i;
    ae[static_cast<std::size_t>(i)].amplitude = 0.012;
    ae[static_cast<std::size_t>(i)].period = 150 + 10 * i;
    ae[static_cast<std::size_t>(i)].phase_rad = 0.7 * i;
    ae[static_cast<std::size_t>(i)].backlash = 0.025;
  }
  return ae;
}

struct Campaign {
  DescribedSimulation sim;
  DescribedCalibration cal;
  Eigen::MatrixXd verify;  // targets
  Eigen::VectorXd errors;
};

Campaign campaign(const std::vector<DescribedActuatorError>& ae, NoiseKind noise, int n_id) {
  const DescribedModel& m = hexapod();
  Campaign c;
  c.errors = random_described_errors(default_described_tolerances(m, "classic"), 4);
  const Eigen::MatrixXd cfg = random_described_configurations(m, n_id + 25, 4);
  c.verify = cfg.bottomRows(25);
  DescribedSimulationOptions so;
  so.noise = noise;
  so.repeats = 1;
  so.seed = 4;
  so.actuator_errors = ae;
  c.sim = simulate_described(m, c.errors, cfg.topRows(n_id), Eigen::MatrixXd(), so);
  DescribedIdentifyOptions io;
  io.error_set = "classic";
  io.compute_covariance = false;
  c.cal = identify_described(m, c.sim.table, io);
  return c;
}

// Mean |dp| (mm) of the true machine moved to the compensator's commands for the targets.
double verify_error(const Campaign& c, const DescribedCalibration& cal, const std::vector<DescribedActuatorError>& ae,
                    const DescribedCompensationOptions& o = {}) {
  const DescribedModel& m = hexapod();
  DescribedCompensator comp(m, cal, "cal.json", o);
  const MatrixXdR a = comp.compensate_batch(c.verify);
  const DescribedModel truth(apply_described_errors(m.description(), c.errors));
  const Eigen::MatrixXd reached = described_machine_reached(truth, ae, a);
  // true base -> tracker -> the calibration's base (as the study judges)
  const Eigen::Isometry3d to_cal = cal.tracker_to_base * c.sim.options.tracker_pose_in_base.inverse();
  double sum = 0;
  for (Eigen::Index i = 0; i < reached.rows(); ++i)
    sum += (to_cal * Vec3(reached.row(i).head<3>().transpose()) - Vec3(c.verify.row(i).head<3>().transpose())).norm();
  return sum / static_cast<double>(reached.rows());
}

}  // namespace

TEST(DescribedSecondStage, MonomialsAreTheReferencesAndTheFieldEvaluates) {
  const auto m5 = monomials(2);
  const auto g5 = monomials_of(5, 2);
  ASSERT_EQ(m5.size(), g5.size());
  for (std::size_t t = 0; t < m5.size(); ++t)
    for (int k = 0; k < 5; ++k) EXPECT_EQ(m5[t][static_cast<std::size_t>(k)], g5[t][static_cast<std::size_t>(k)]);
  EXPECT_EQ(monomials_of(6, 3).size(), 84u);  // C(9, 3)
  DescribedResidualField f;
  f.degree = 1;
  f.center = Eigen::VectorXd::Zero(2);
  f.scale = Eigen::VectorXd::Constant(2, 2.0);
  f.exponents.resize(3, 2);
  f.exponents << 0, 0, 1, 0, 0, 1;
  f.coefficients.resize(3, 2);
  f.coefficients << 0.1, 0.2, 1, 0, 0, -1;
  const double x[2] = {1, 4};
  double r[2];
  described_field_residual(f, x, r);
  EXPECT_DOUBLE_EQ(r[0], 0.1 + 0.5);
  EXPECT_DOUBLE_EQ(r[1], 0.2 - 2.0);
}

TEST(DescribedSecondStage, CutsTheHexapodsLeadAndBacklashErrors) {
  const std::vector<DescribedActuatorError> ae = leg_errors();
  const Campaign c = campaign(ae, NoiseKind::None, 100);
  const DescribedSecondStageFit f = fit_described_second_stage(hexapod(), c.cal, c.sim.table);
  ASSERT_TRUE(f.stage.has_tables());
  EXPECT_EQ(f.stage.tables.size(), 6u);
  EXPECT_NEAR(f.stage.tables[0].backlash_mm, 0.025, 0.005);
  EXPECT_LT(f.rms_after, 0.3 * f.rms_before);
  DescribedCalibration with = c.cal;
  with.second_stage = f.stage;
  const double geometric = verify_error(c, c.cal, ae), staged = verify_error(c, with, ae);
  DescribedCompensationOptions no_tables;
  no_tables.apply_tables = false;
  no_tables.apply_field = false;
  EXPECT_DOUBLE_EQ(verify_error(c, with, ae, no_tables), geometric);  // the options switch it off
  RecordProperty("geometric_um", static_cast<int>(std::lround(geometric * 1000)));
  RecordProperty("staged_um10", static_cast<int>(std::lround(staged * 10000)));
  RecordProperty("rms_um10", std::to_string(f.rms_before) + " " + std::to_string(f.rms_after_tables) + " " + std::to_string(f.rms_after));
  EXPECT_GT(geometric, 0.008);
  EXPECT_LT(staged, geometric / 2.5) << "geometric " << geometric << " mm, with the stage " << staged << " mm";
}

TEST(DescribedSecondStage, AGeometricMachineGetsNoCorrection) {
  const Campaign c = campaign({}, NoiseKind::Point, 40);
  const DescribedSecondStageFit f = fit_described_second_stage(hexapod(), c.cal, c.sim.table);
  EXPECT_TRUE(f.stage.empty());
  int chosen = 0;
  for (const CvCandidate& k : f.candidates)
    if (k.chosen) {
      ++chosen;
      EXPECT_EQ(k.parameters, 0) << k.form << " " << k.size;
    }
  EXPECT_EQ(chosen, 2);
  DescribedCalibration with = c.cal;
  with.second_stage = f.stage;
  EXPECT_EQ(described_calibration_to_json(with), described_calibration_to_json(c.cal));
  EXPECT_EQ(verify_error(c, with, {}), verify_error(c, c.cal, {}));
}

TEST(DescribedSecondStage, TheFileRoundTripsAndBadKeysAreNamed) {
  const std::vector<DescribedActuatorError> ae = leg_errors();
  const Campaign c = campaign(ae, NoiseKind::None, 60);
  SecondStageOptions o;
  o.max_degree = 1;
  DescribedCalibration with = c.cal;
  with.second_stage = fit_described_second_stage(hexapod(), c.cal, c.sim.table, o).stage;
  ASSERT_TRUE(with.second_stage.has_tables());
  // a field by hand (the fit's may be none)
  DescribedResidualField& f = with.second_stage.field;
  f.degree = 1;
  f.center = Eigen::VectorXd::Zero(6);
  f.scale = Eigen::VectorXd::Ones(6);
  f.exponents = Eigen::MatrixXi::Zero(7, 6);
  for (int k = 0; k < 6; ++k) f.exponents(k + 1, k) = 1;
  f.coefficients = Eigen::MatrixXd::Constant(7, 6, 1e-4);
  with.second_stage.coordinates = {"x_mm", "y_mm", "z_mm", "alpha_deg", "beta_deg", "gamma_deg"};
  const std::string text = described_calibration_to_json(with);
  const DescribedCalibration back = described_calibration_from_json(text, "cal.json");
  EXPECT_EQ(described_calibration_to_json(back), text);
  ASSERT_EQ(back.second_stage.tables.size(), 6u);
  for (std::size_t i = 0; i < 6; ++i) {
    const ActuatorTable &a = with.second_stage.tables[i], &b = back.second_stage.tables[i];
    ASSERT_EQ(a.position_mm.size(), b.position_mm.size());
    EXPECT_NEAR(a.backlash_mm, b.backlash_mm, 1e-15);
    for (double q : {800.0, 850.0, 900.0}) EXPECT_NEAR(table_error(a, q, 1), table_error(b, q, 1), 1e-15);
  }
  const double x[6] = {1, 2, 800, 0.01, 0.02, 0.03};
  double ra[6], rb[6];
  described_field_residual(with.second_stage.field, x, ra);
  described_field_residual(back.second_stage.field, x, rb);
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(ra[k], rb[k], 1e-15);
  EXPECT_NE(ra[3], 0.0);
  const auto bad = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const std::size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    t.replace(at, from.size(), to);
    return expect_error([&] {
      const DescribedCalibration r = described_calibration_from_json(t, "cal.json");
      check_calibration_for(r, hexapod().description(), "cal.json");
    });
  };
  EXPECT_NE(bad("\"backlash\"", "\"lost\"").find("cal.json: key 'second_stage.tables[0].lost': unknown key"), std::string::npos);
  EXPECT_NE(bad("\"leg2_mm\"", "\"leg9_mm\"").find("cal.json: key 'second_stage.tables[1].actuator': expected \"leg2_mm\""),
            std::string::npos);
  EXPECT_NE(bad("\"degree\": 1", "\"degree\": 9").find("cal.json: key 'second_stage.field.degree'"), std::string::npos);
  EXPECT_NE(bad("\"x_mm\"", "\"u_mm\"").find("cal.json: key 'second_stage.field.coordinates'"), std::string::npos);
}

TEST(DescribedSecondStage, ActuatorErrorsFileAndBadOptionsAreErrors) {
  const Description& d = hexapod().description();
  const auto ae = described_actuator_errors_from_json(
      d, R"({"actuators": {"leg3_mm": {"scale_ppm": 100, "amplitude": 0.01, "period": 5, "backlash": 0.02}}})", "ng.json");
  ASSERT_EQ(ae.size(), 6u);
  EXPECT_EQ(ae[2].scale_ppm, 100);
  EXPECT_EQ(ae[0].backlash, 0);
  EXPECT_NEAR(described_actuator_error(ae[2], 1000, 0, 1), 0.1 + 0.01 * std::sin(2 * kPi * 200) - 0.01, 1e-12);
  EXPECT_NE(expect_error([&] { described_actuator_errors_from_json(d, R"({"actuators": {"leg7_mm": {}}})", "ng.json"); })
                .find("ng.json: key 'actuators.leg7_mm'"),
            std::string::npos);
  EXPECT_NE(expect_error([&] {
              described_actuator_errors_from_json(d, R"({"actuators": {"leg1_mm": {"backlash": -1}}})", "ng.json");
            }).find("ng.json: key 'actuators.leg1_mm.backlash'"),
            std::string::npos);
  const Campaign c = campaign({}, NoiseKind::None, 12);
  DescribedMeasurementTable few = c.sim.table;
  few.source = "m.csv";
  few.rows.resize(6);
  EXPECT_NE(expect_error([&] { fit_described_second_stage(hexapod(), c.cal, few); })
                .find("m.csv: the second stage needs at least 10 identification configurations, got 6"),
            std::string::npos);
}

// Tests of the second compensation stage (second_stage.hpp, second_stage_fit.hpp,
// second_stage_study.hpp): evaluation, the file (version 2, version 1 still read), the fit's
// choices by cross-validation (nothing on a purely geometric machine; backlash and a field
// where the machine has them), what it buys on the verification set, the command, and the
// space-filling plan.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "core/table.hpp"
#include "plan/space_filling.hpp"
#include "pdcal/second_stage.hpp"
#include "pdcal/second_stage_fit.hpp"
#include "pdcal/second_stage_study.hpp"
#include "test_util.hpp"

using namespace pdcal;

namespace {

std::string tmp_dir() {
  static const std::string d = pdcal_test::scratch_dir("second_stage");
  return d;
}
int run_cli(const std::string& args, std::string* err) { return pdcal_test::run_cli(tmp_dir(), args, err); }

NonGeometric ng(const std::string& body) {
  return nongeometric_from_json(R"({"format": "pdcal-nongeometric", "version": 1)" + body + "}", "test");
}

// A campaign on a space-filling plan (both directions), seeded, point noise.
SimulationResult campaign(const NonGeometric& n, std::uint64_t seed, int n_config = 60, int n_verify = 20) {
  Mechanism m;
  const SpaceFillingPlan p = plan_space_filling(m, nullptr, n_config, true, StructuralModel::Paper);
  SimulationOptions o;
  o.seed = seed;
  o.nongeometric = n;
  o.identify_approach = p.approach;
  MatrixXdR ve = random_grid_configurations(m, n_verify, seed + 100);
  return simulate_campaign(m, random_errors(static_cast<unsigned>(seed)), p.poses, ve, o);
}

double mean_position(const PoseErrors& e) { return error_stats(e, "verify").mean_position_mm; }

}  // namespace

TEST(SecondStage, TablesInterpolateAndTheirCommandsInvertThem) {
  ActuatorTable t;
  t.position_mm = {100, 200, 400};
  t.error_mm = {0.01, -0.02, 0.04};
  t.backlash_mm = 0.03;
  EXPECT_NEAR(table_error(t, 150, 0), -0.005, 1e-15);
  EXPECT_NEAR(table_error(t, 300, 0), 0.01, 1e-15);
  EXPECT_NEAR(table_error(t, 50, 0), 0.01, 1e-15);   // constant beyond the nodes
  EXPECT_NEAR(table_error(t, 500, 0), 0.04, 1e-15);
  EXPECT_NEAR(table_error(t, 300, 1) - table_error(t, 300, -1), -0.03, 1e-15);
  SecondStage s;
  s.tables[2] = t;
  EXPECT_TRUE(s.has_tables());
  Vec5 q;
  q << 10, 300, 310, 150, 160;
  for (int dir : {1, -1}) {
    const int d[5] = {dir, dir, dir, dir, dir};
    const Vec5 c = table_commands(s, q, d);
    EXPECT_NEAR(c[2] + table_error(t, c[2], dir), q[2], 1e-9);  // the carriage lands on q
    EXPECT_EQ(c[0], q[0]);
  }
}

TEST(SecondStage, FieldMonomialsAndEvaluation) {
  EXPECT_EQ(monomials(0).size(), 1u);
  EXPECT_EQ(monomials(1).size(), 6u);
  EXPECT_EQ(monomials(2).size(), 21u);
  EXPECT_EQ(monomials(3).size(), 56u);
  ResidualField f;
  f.degree = 2;
  f.exponents = monomials(2);
  f.center << 0, 550, 500, 0, 0;
  f.scale << 100, 100, 80, 0.1, 0.1;
  f.coefficients = Eigen::MatrixXd::Zero(21, 5);
  f.coefficients(0, 0) = 0.01;  // constant in x
  f.coefficients(1, 2) = 0.02;  // u1 in z
  // u1^2 (exponents 2,0,0,0,0) in alpha
  for (std::size_t t = 0; t < f.exponents.size(); ++t)
    if (f.exponents[t] == std::array<int, 5>{2, 0, 0, 0, 0}) f.coefficients(static_cast<Eigen::Index>(t), 3) = 1e-4;
  Vec5 T;
  T << 50, 550, 500, 0, 0;
  const Vec5 r = field_residual(f, T);
  EXPECT_NEAR(r[0], 0.01, 1e-15);
  EXPECT_NEAR(r[2], 0.02 * 0.5, 1e-15);
  EXPECT_NEAR(r[3], 1e-4 * 0.25, 1e-18);
  EXPECT_EQ(field_residual(ResidualField{}, T), Vec5::Zero());
}

TEST(SecondStage, CalibrationFileVersion2AndVersion1) {
  const SimulationResult sim = campaign(ng(R"(, "backlash": {"lost_motion_mm": 0.08}, "gravity": {"mass_kg": 60, "com_mm": [0, 0, 80], "compliance_mm_per_N": 5e-4})"), 3);
  Mechanism m;
  IdentifyOptions io;
  io.method = IdentifyMethod::Linear;
  Calibration cal = identify(m, sim.table, io);
  EXPECT_EQ(nlohmann::json::parse(calibration_to_json(cal))["version"], 1);
  const SecondStageFit f = fit_second_stage(m, cal, sim.table);
  ASSERT_FALSE(f.stage.empty());
  cal.second_stage = f.stage;
  const std::string text = calibration_to_json(cal);
  auto j = nlohmann::ordered_json::parse(text);
  EXPECT_EQ(j["version"], 2);
  const Calibration back = calibration_from_json(text, "cal.json");
  EXPECT_EQ(back.second_stage.fit_json, f.stage.fit_json);
  ASSERT_EQ(back.second_stage.field.exponents, f.stage.field.exponents);
  EXPECT_TRUE(back.second_stage.field.coefficients.isApprox(f.stage.field.coefficients, 1e-14));
  EXPECT_TRUE(back.second_stage.field.center.isApprox(f.stage.field.center, 1e-14));
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(back.second_stage.tables[i].position_mm, f.stage.tables[i].position_mm);
    EXPECT_NEAR(back.second_stage.tables[i].backlash_mm, f.stage.tables[i].backlash_mm, 1e-15);
  }
  EXPECT_EQ(back.second_stage.field.degree, f.stage.field.degree);
  // bad files name the key
  auto expect_key = [&](nlohmann::ordered_json bad, const std::string& key) {
    try {
      calibration_from_json(bad.dump(), "cal.json");
      ADD_FAILURE() << "no error for " << key;
    } catch (const Error& ex) {
      EXPECT_NE(std::string(ex.what()).find("cal.json: key '" + key), std::string::npos) << ex.what();
    }
  };
  auto b1 = j;
  b1["second_stage"]["tables"][1]["position_mm"] = {3, 2, 1};
  b1["second_stage"]["tables"][1]["error_mm"] = {0, 0, 0};
  expect_key(b1, "second_stage.tables[1].position_mm");
  auto b2 = j;
  b2["second_stage"]["tables"][0]["lost"] = 1;
  expect_key(b2, "second_stage.tables[0].lost");
  auto b3 = j;
  b3["version"] = 1;
  expect_key(b3, "second_stage");
  auto b4 = j;
  b4["second_stage"]["tables"].erase(4);
  expect_key(b4, "second_stage.tables");
}

TEST(SecondStage, PurelyGeometricMachinePicksNothingAndChangesNothing) {
  Mechanism m;
  int nonempty = 0;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const SimulationResult sim = campaign(NonGeometric{}, seed);
    const SecondStageCase c = run_second_stage_case(m, sim, IdentifyOptions{});
    if (!c.both_fit.stage.empty()) ++nonempty;
    // whatever it picks, nothing measurable changes on the verification set
    EXPECT_NEAR(mean_position(c.both), mean_position(c.geometric), 0.002) << seed;
    EXPECT_LT(mean_position(c.geometric), 0.02) << seed;
  }
  EXPECT_LE(nonempty, 1);  // the one-standard-error rule: no terms, but for an unlucky seed
}

TEST(SecondStage, BacklashIsFoundAndCompensated) {
  Mechanism m;
  const SimulationResult sim = campaign(ng(R"(, "backlash": {"lost_motion_mm": [0.06, 0.08, 0.1, 0.06, 0.08]})"), 5, 80);
  const SecondStageCase c = run_second_stage_case(m, sim, IdentifyOptions{});
  const SecondStage& s = c.tables_fit.stage;
  ASSERT_TRUE(s.has_tables());
  const double truth[5] = {0.06, 0.08, 0.1, 0.06, 0.08};
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(s.tables[i].backlash_mm, truth[i], 0.3 * truth[i]) << i;
  EXPECT_LT(mean_position(c.tables), 0.6 * mean_position(c.geometric));
}

TEST(SecondStage, GravityIsTakenByTheField) {
  Mechanism m;
  const SimulationResult sim =
      campaign(ng(R"(, "gravity": {"mass_kg": 60, "com_mm": [0, 0, 80], "compliance_mm_per_N": [4e-4, 3e-4, 3e-4, 5e-4, 5e-4]})"), 6, 100);
  const SecondStageCase c = run_second_stage_case(m, sim, IdentifyOptions{});
  EXPECT_GE(c.field_fit.stage.field.degree, 1);
  EXPECT_LT(mean_position(c.field), 0.5 * mean_position(c.geometric));
  EXPECT_LT(mean_position(c.both), 0.5 * mean_position(c.geometric));
  // deterministic for a seed
  const SecondStageCase d = run_second_stage_case(m, campaign(sim.options.nongeometric, 6, 100), IdentifyOptions{});
  EXPECT_EQ(second_stage_to_json(c.both_fit.stage), second_stage_to_json(d.both_fit.stage));
}

// The study's seed 13 (python/pdcal/second_stage.py): the gravity machine of the preset as it
// was (scale 4.4 geometric errors, 60 kg at 80 mm on 0.15-0.25 um/N) on the space-filling
// campaign. The first Gauss-Newton step of the iterated linear start from the nominal machine
// overshoots to a machine whose forward kinematics does not converge at configuration 30;
// the identification stopped there. Now the step is halved until the machine assembles.
TEST(SecondStage, IdentificationSurvivesAnOvershootingLinearStep) {
  Mechanism m;
  NonGeometric n = ng(R"(, "geometric_error_scale": 4.4,
      "gravity": {"mass_kg": 60, "com_mm": [0, 0, 80], "compliance_mm_per_N": [2e-4, 1.5e-4, 1.5e-4, 2.5e-4, 2.5e-4]})");
  const SpaceFillingPlan p = plan_space_filling(m, nullptr, 100, true, StructuralModel::Paper);
  SimulationOptions o;
  o.seed = 13;
  o.nongeometric = n;
  o.identify_approach = p.approach;
  const MatrixXdR rnd = random_grid_configurations(m, 50, 13);
  const SimulationResult sim = simulate_campaign(m, scaled_random_errors(n, 13), p.poses, rnd.bottomRows(20), o);
  IdentifyOptions lin;
  lin.method = IdentifyMethod::Linear;
  const Calibration cl = identify(m, sim.table, lin);
  EXPECT_NE(cl.summary.termination.find("step halved"), std::string::npos) << cl.summary.termination;  // the case is the one
  EXPECT_TRUE(cl.summary.converged) << cl.summary.termination;
  const SecondStageCase c = run_second_stage_case(m, sim, IdentifyOptions{});  // the bundle, from that start
  EXPECT_TRUE(c.calibration.summary.converged) << c.calibration.summary.termination;
  EXPECT_LT(mean_position(c.geometric), 0.1);  // the gravity row of the study: 0.03-0.05 mm; this seed 0.046
  EXPECT_GT(mean_position(sim.before), 1.0);   // from 1.8 mm before calibration
  // (What the second stage does here is not asserted: on this seed it makes the verification
  // worse, 0.046 -> 0.156 mm; docs/nongeometric.md, "Failures".)
}

TEST(SecondStage, FitNeedsEnoughConfigurations) {
  Mechanism m;
  const SimulationResult sim = campaign(NonGeometric{}, 1, 30);
  const Calibration cal = identify(m, sim.table, IdentifyOptions{});
  MeasurementTable few = sim.table;
  few.rows.clear();
  for (const auto& r : sim.table.rows)
    if (r.set == "verify" || r.config < 8) few.rows.push_back(r);
  try {
    fit_second_stage(m, cal, few);
    ADD_FAILURE() << "no error for 8 configurations";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("at least 10 identification configurations, got 8"), std::string::npos) << e.what();
  }
  SecondStageOptions o;
  o.folds = 1;
  EXPECT_THROW(fit_second_stage(m, cal, sim.table, o), Error);
}

// A point the tracker missed (NaN in the file, as import-points writes it) takes its repeat out;
// a configuration with no whole repeat is left out of the fit, not an error.
TEST(SecondStage, MissingPointsTakeTheirRepeatOut) {
  Mechanism m;
  const SimulationResult sim = campaign(NonGeometric{}, 1, 30);
  const Calibration cal = identify(m, sim.table, IdentifyOptions{});
  MeasurementTable holes = sim.table;
  for (auto& r : holes.rows) {
    if (r.set != "identify") continue;
    if (r.config == 5) r.points(0, 1) = std::nan("");                   // every repeat of config 5
    if (r.config == 3 && r.repeat == 0) r.points(2, 2) = std::nan("");  // one repeat of config 3
  }
  const StageData whole = second_stage_data(m, cal, sim.table);
  const StageData d = second_stage_data(m, cal, holes);
  ASSERT_EQ(d.residual.rows(), whole.residual.rows() - 1);
  EXPECT_TRUE(d.residual.allFinite());
  EXPECT_NO_THROW(fit_second_stage(m, cal, holes));
}

TEST(SecondStage, CommandLine) {
  const std::string d = tmp_dir();
  std::string err;
  ASSERT_EQ(run_cli("plan --method maximin -n 40 --both-directions -o '" + d + "/sf.csv'", &err), 0) << err;
  ASSERT_EQ(run_cli("simulate --identify '" + d + "/sf.csv' --n-verify 10 --seed 4 --nongeometric paper-experiment -o '" +
                        d + "/m.csv'",
                    &err),
            0)
      << err;
  ASSERT_EQ(run_cli("identify '" + d + "/m.csv' -o '" + d + "/c.json'", &err), 0) << err;
  EXPECT_EQ(run_cli("second-stage '" + d + "/m.csv' --calibration '" + d + "/c.json' -o '" + d + "/c2.json' --forms tablez",
                    &err),
            2);
  EXPECT_NE(err.find("--forms: unknown form 'tablez'"), std::string::npos) << err;
  ASSERT_EQ(run_cli("second-stage '" + d + "/m.csv' --calibration '" + d + "/c.json' -o '" + d + "/c2.json'", &err), 0) << err;
  const Calibration c2 = read_calibration(d + "/c2.json");
  EXPECT_FALSE(c2.second_stage.empty());
  // compensate applies it: the commands differ from the geometric calibration's
  pdcal_test::write_text(d + "/t.csv", "tool_x_mm,tool_y_mm,tool_z_mm,alpha_deg,beta_deg\n0,550,580,0,0\n40,500,560,2,-1\n");
  ASSERT_EQ(run_cli("compensate --calibration '" + d + "/c.json' --targets '" + d + "/t.csv' -o '" + d + "/q1.csv'", &err), 0);
  ASSERT_EQ(run_cli("compensate --calibration '" + d + "/c2.json' --targets '" + d + "/t.csv' -o '" + d + "/q2.csv'", &err), 0);
  const MatrixXdR q1 = table_columns(read_table(d + "/q1.csv"), q_columns());
  const MatrixXdR q2 = table_columns(read_table(d + "/q2.csv"), q_columns());
  EXPECT_GT((q1 - q2).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_LT((q1 - q2).cwiseAbs().maxCoeff(), 2.0);
}

TEST(SpaceFilling, MaximinSpreadsTheConfigurationsAndPairsTheDirections) {
  Mechanism m;
  const SpaceFillingPlan p = plan_space_filling(m, nullptr, 50, true, StructuralModel::Paper);
  ASSERT_EQ(p.poses.rows(), 100);
  for (Eigen::Index i = 0; i < 100; i += 2) {
    EXPECT_EQ(p.poses.row(i), p.poses.row(i + 1));
    EXPECT_EQ(p.approach[static_cast<std::size_t>(i)], 1);
    EXPECT_EQ(p.approach[static_cast<std::size_t>(i + 1)], -1);
  }
  // better spread than random sets of the same size
  double best_random = 0;
  for (std::uint64_t s = 1; s <= 5; ++s)
    best_random = std::max(best_random, min_scaled_distance(m, random_grid_configurations(m, 50, s)));
  EXPECT_GT(p.min_distance, 2 * best_random);
  const SpaceFillingPlan q = plan_space_filling(m, nullptr, 50, false, StructuralModel::Paper);
  EXPECT_EQ(q.poses.rows(), 50);
  for (int a : q.approach) EXPECT_EQ(a, 0);
  EXPECT_THROW(plan_space_filling(m, nullptr, 0, false, StructuralModel::Paper), Error);
  // the plan's approach column is read back by simulate's targets reader
  Table t = parse_table(space_filling_to_csv(p), "plan.csv");
  EXPECT_EQ(read_plan_approach(t), p.approach);
  t.data(3, t.column("approach")) = 2;
  EXPECT_THROW(read_plan_approach(t), Error);
}

TEST(SpaceFilling, CommandLineErrors) {
  const std::string d = tmp_dir();
  std::string err;
  EXPECT_EQ(run_cli("plan --method MaxiMin -n 10 -o '" + d + "/p.csv' --plots '" + d + "/plots'", &err), 2);
  EXPECT_NE(err.find("--plots: a maximin plan has no search to plot"), std::string::npos) << err;
  EXPECT_EQ(run_cli("plan --method maximin -n 0 -o '" + d + "/p.csv'", &err), 2);
  EXPECT_NE(err.find("n: must be positive"), std::string::npos) << err;
  ASSERT_EQ(run_cli("plan --method maximin -n 8 -o '" + d + "/p.csv'", &err), 0) << err;
  const Table t = read_table(d + "/p.csv");
  EXPECT_EQ(t.data.rows(), 8);
  for (int a : read_plan_approach(t)) EXPECT_EQ(a, 0);
  // a bad approach in a plan given to simulate names the file and row
  std::string text = read_file(d + "/p.csv");
  text.replace(text.rfind(",0\n"), 3, ",5\n");
  pdcal_test::write_text(d + "/bad.csv", text);
  EXPECT_EQ(run_cli("simulate --identify '" + d + "/bad.csv' --n-verify 2 -o '" + d + "/m.csv'", &err), 2);
  EXPECT_NE(err.find("bad.csv: data row 8: column approach"), std::string::npos) << err;
}

#include <gtest/gtest.h>

#include <cstdlib>
#include <nlohmann/json.hpp>

#include "app/commands_model.hpp"
#include "core/table.hpp"
#include "pdcal/validation.hpp"

using namespace pdcal;

namespace {
pdcal::ValidateModelArgs validate_args(const std::string& dir) {
  pdcal::ValidateModelArgs a;
  a.seed = 1;
  a.out = dir;
  return a;
}
}  // namespace

TEST(Validation, TwentyPositionsTimesThePapersThreeOrientations) {
  Mechanism m;
  const auto pos = validation_positions(m);
  ASSERT_EQ(pos.size(), 20u);
  const auto& g = m.nominal().grid;
  for (const auto& p : pos) {
    EXPECT_GE(p[0], g[0].lo);
    EXPECT_LE(p[0], g[0].hi);
    EXPECT_GE(p[1], g[1].lo);
    EXPECT_LE(p[1], g[1].hi);
    EXPECT_GE(p[2], g[2].lo);
    EXPECT_LE(p[2], g[2].hi);
  }
  const ValidationResult r = validate_model(m);
  ASSERT_EQ(r.cases.size(), 2u);
  const ValidationCase& c = r.cases[0];
  EXPECT_EQ(c.name, "paper");
  ASSERT_EQ(c.rows.size(), 60u);
  ASSERT_EQ(c.per_pose.size(), 3u);
  EXPECT_NEAR(c.per_pose[1].alpha, 5 * kDeg, 1e-15);
  EXPECT_NEAR(c.per_pose[1].beta, -5 * kDeg, 1e-15);
  EXPECT_NEAR(c.per_pose[2].alpha, -5 * kDeg, 1e-15);
  EXPECT_EQ((r.errors - random_errors(1)).norm(), 0.0);
  for (const auto& row : c.rows) {
    // Errors of the paper's size give tool-pose errors of tenths of a mm and of a degree.
    EXPECT_GT(row.dp_exact, 0.05);
    EXPECT_LT(row.dp_exact, 3.0);
    EXPECT_GT(row.dOmega_exact, 0.005 * kDeg);
    EXPECT_NEAR(row.dp_percent, 100 * std::abs(row.dp_exact - row.dp_linear) / row.dp_exact, 1e-12);
    EXPECT_LE(row.dp_deviation, row.dp_vector_deviation + 1e-15);  // | |a| - |b| | <= |a - b|
  }
}

TEST(Validation, PaperModelMeetsThePapers06PercentWhereItsModelIsExact) {
  // Seed 1, the paper model. The paper's analytic J: the position deviation is below the
  // paper's 0.6 % at all three poses; the orientation deviation is below it at Pose 1
  // (alpha = beta = 0, where Eq. (29) is exact) and above it at Poses 2 and 3, where the
  // Euler-angle base errors of Eq. (29) are first-order wrong. With the exact J of the same
  // model (nonlinearity only) all deviations are below 0.6 %.
  const ValidationResult r = validate_model(Mechanism());
  const ValidationCase& paper = r.cases[0];
  const ValidationCase& exact = r.cases[1];
  EXPECT_EQ(exact.name, "paper-exact-J");
  EXPECT_LT(paper.max_dp_percent, 0.6);
  EXPECT_LT(paper.per_pose[0].dOmega_percent, 0.6);
  EXPECT_GT(paper.per_pose[1].dOmega_percent, 0.6);
  EXPECT_LT(exact.max_dp_percent, 0.6);
  EXPECT_LT(exact.max_dOmega_percent, 0.6);
  // Pose 1: both linear models are the same.
  for (int i = 0; i < 20; ++i) EXPECT_LT((paper.rows[i].linear - exact.rows[i].linear).norm(), 1e-10);
  // The absolute deviations: a few micrometres and thousandths of a degree (paper: ~0.002).
  for (const auto& p : exact.per_pose) {
    EXPECT_LT(p.dp_vector_deviation, 0.01);
    EXPECT_LT(p.dOmega_vector_deviation, 0.005 * kDeg);
  }
}

TEST(Validation, DeviationIsSecondOrderInTheErrors) {
  // Halving the error ranges quarters the exact-J deviation (the nonlinearity), while the
  // paper-J orientation excess at Pose 2 (Eq. 29) only halves: it is a first-order model error.
  ValidationOptions o;
  const ValidationResult full = validate_model(Mechanism(), o);
  o.length_mm = 0.1;
  o.angle_deg = 0.01;
  const ValidationResult half = validate_model(Mechanism(), o);
  const double rp = half.cases[1].per_pose[0].dp_vector_deviation / full.cases[1].per_pose[0].dp_vector_deviation;
  EXPECT_NEAR(rp, 0.25, 0.03);
  const double ro = half.cases[0].per_pose[1].dOmega_vector_deviation / full.cases[0].per_pose[1].dOmega_vector_deviation;
  EXPECT_GT(ro, 0.35);
  EXPECT_LT(ro, 0.6);
}

TEST(Validation, JointAxesMachineAgainstBothLinearModels) {
  ValidationOptions o;
  o.model = StructuralModel::JointAxes;
  const ValidationResult r = validate_model(Mechanism(), o);
  ASSERT_EQ(r.cases.size(), 2u);
  EXPECT_EQ(r.cases[0].name, "joint-axes");
  EXPECT_EQ(r.cases[1].name, "joint-axes-vs-paper-model");
  // Its own exact linear model: the nonlinearity only, like the paper model's.
  EXPECT_LT(r.cases[0].max_dp_percent, 0.6);
  EXPECT_LT(r.cases[0].max_dOmega_percent, 0.6);
  // The paper's linear model misses what the joint axes add (errors of the PUU limb's
  // joint axes change gamma): clearly larger deviations.
  EXPECT_GT(r.cases[1].max_dp_percent, 2 * r.cases[0].max_dp_percent);
  EXPECT_GT(r.cases[1].max_dOmega_percent, 2 * r.cases[0].max_dOmega_percent);
}

TEST(Validation, CsvAndJsonFiles) {
  const std::string dir = testing::TempDir() + "pdcal_validation_out";
  CommonOptions co;
  const std::string text = command_validate_model(co, validate_args(dir));
  EXPECT_NE(text.find("max deviation"), std::string::npos);
  const Table t = read_table(dir + "/validation_paper.csv");
  EXPECT_EQ(t.data.rows(), 60);
  const int c = t.column("dp_deviation_percent");
  ASSERT_GE(c, 0);
  const ValidationResult r = validate_model(Mechanism());
  EXPECT_NEAR(t.data.col(c).maxCoeff(), r.cases[0].max_dp_percent, 1e-12);
  const auto j = nlohmann::json::parse(read_file(dir + "/validation.json"));
  EXPECT_EQ(j["model"], "paper");
  EXPECT_EQ(j["cases"].size(), 2u);
  EXPECT_EQ(j["cases"][0]["per_pose"].size(), 3u);
  EXPECT_DOUBLE_EQ(j["cases"][0]["max_dp_deviation_percent"].get<double>(), r.cases[0].max_dp_percent);
  const int rc = std::system((std::string(PDCAL_CLI) + " validate-model --model joint-axes --seed 2 --out " + dir +
                              "/ja > /dev/null 2>&1").c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 0);
  EXPECT_EQ(read_table(dir + "/ja/validation_joint-axes-vs-paper-model.csv").data.rows(), 60);
  const int bad = std::system((std::string(PDCAL_CLI) + " validate-model --model nonsense > /dev/null 2>&1").c_str());
  EXPECT_EQ(WEXITSTATUS(bad), 2);
}

// Planning on a described mechanism (plan/described_plan.hpp): the index of the chosen set against
// a full SVD of its blocks, the I and OT plans against random sets, the plan file (its columns, every
// row reachable), the UR5 and the five-bar, the CLI and its bad inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "app/commands_plan.hpp"
#include "core/table.hpp"
#include "pdcal/design.hpp"
#include "plan/described_plan.hpp"
#include "test_util.hpp"

using namespace pdcal;

namespace {

// Every k-th configuration of the workspace grid (a quick candidate set; k prime to the axes' counts,
// so that every coordinate varies).
Eigen::MatrixXd grid_subset(const DescribedModel& m, int k) {
  const Eigen::MatrixXd g = described_workspace_grid(m);
  Eigen::MatrixXd s((g.rows() + k - 1) / k, g.cols());
  for (Eigen::Index i = 0; i < s.rows(); ++i) s.row(i) = g.row(i * k);
  return s;
}

DescribedPlanSetup quick_setup(int n, ObservabilityIndex index, const std::string& set = "full") {
  DescribedPlanSetup s;
  s.n = n;
  s.index = index;
  s.error_set = set;
  s.design.workspace_n = 100;
  s.candidates_source = "candidates";
  return s;
}

// Each row's pose solved by IK from home gives the row's actuators.
void expect_rows_reachable(const DescribedModel& m, const std::string& csv, int n) {
  const Table t = parse_table(csv, "plan");
  std::vector<std::string> expect{"step", "selection_order", "candidate"};
  std::vector<std::string> pose, act;
  for (int c : m.description().commanded) pose.push_back(pose_column(c));
  for (int a = 0; a < m.num_actuators(); ++a) act.push_back(actuator_column(m.description(), a));
  expect.insert(expect.end(), pose.begin(), pose.end());
  expect.insert(expect.end(), act.begin(), act.end());
  EXPECT_EQ(t.columns, expect);
  ASSERT_EQ(t.data.rows(), n);
  const DescribedBatch b = described_ik(m, table_columns(t, pose));
  const MatrixXdR a = table_columns(t, act);
  for (int i = 0; i < n; ++i) {
    EXPECT_TRUE(b.converged[i]) << "row " << i + 1;
    EXPECT_LT((b.actuators.row(i) - a.row(i)).cwiseAbs().maxCoeff(), 1e-6) << "row " << i + 1;
    EXPECT_EQ(t.data(i, 0), i + 1);
  }
}

}  // namespace

TEST(DescribedPlan, HexapodIndexIsTheFullSvdOfTheChosenBlocks) {
  const DescribedModel m = load_described("hexapod");
  const Eigen::MatrixXd cand = grid_subset(m, 7);
  for (ObservabilityIndex ix : {ObservabilityIndex::OT, ObservabilityIndex::I}) {
    const DescribedPlanSetup s = quick_setup(10, ix, "classic");
    const DescribedPlanRun r = plan_described(m, &cand, s);
    EXPECT_EQ(r.errors.size(), 36u);  // the textbook count: 42 less the base frame's 6
    EXPECT_EQ(r.n_candidates, cand.rows());
    const DescribedCandidates c = described_plan_candidates(m, &cand, "candidates", 0);
    if (ix == ObservabilityIndex::OT) {
      const MatrixXdR blocks = described_tool_blocks(m, c, r.errors, 0);
      const SetScore sc = set_score_svd(blocks, r.result.selected, ix);
      EXPECT_EQ(sc.rank, 36);
      EXPECT_EQ(r.result.rank, 36);
      EXPECT_NEAR(r.result.index_value, sc.value, 1e-9 * sc.value);
    } else {
      DesignModel d = s.design;
      const MatrixXdR blocks = described_design_blocks(m, c, r.errors, d);
      const DesignWeights w = described_design_weights(m, r.errors, d);
      EXPECT_EQ(blocks.cols(), 42);
      EXPECT_EQ(set_score_svd(blocks, r.result.selected, ObservabilityIndex::O1).rank, 42);
      const double i = i_index(blocks, w.total, r.result.selected);
      EXPECT_NEAR(r.result.index_value, i, 1e-9 * i);
      EXPECT_NEAR(r.predicted.position_mm, std::sqrt(i_index(blocks, w.position, r.result.selected)), 1e-9);
      EXPECT_GT(r.predicted.position_mm, 1e-4);  // microns, not zero: the tracker's noise over 3 repeats
      EXPECT_LT(r.predicted.position_mm, 0.1);
      ASSERT_TRUE(r.certificate.done);
      EXPECT_GT(r.certificate.efficiency.upper, 0.3);  // 10 configurations for 42 unknowns
      EXPECT_LE(r.certificate.efficiency.upper, 1.0 + 1e-9);
    }
  }
}

TEST(DescribedPlan, HexapodIAndOtPlansBeatRandomSets) {
  const DescribedModel m = load_described("hexapod");
  const Eigen::MatrixXd cand = grid_subset(m, 4);
  const DescribedPlanSetup s = quick_setup(12, ObservabilityIndex::I, "classic");
  const std::vector<int> errors = described_plan_errors(m, s);
  const DescribedCandidates c = described_plan_candidates(m, &cand, "candidates", 0);
  const MatrixXdR design = described_design_blocks(m, c, errors, s.design);
  const MatrixXdR tool = described_tool_blocks(m, c, errors, 0);
  const DesignWeights w = described_design_weights(m, errors, s.design);
  PlanOptions po;
  po.n = s.n;
  po.index = ObservabilityIndex::I;
  po.weight = w.total;
  const double i_plan = plan_configurations(design, po).index_value;
  po.index = ObservabilityIndex::OT;
  const double ot_plan = plan_configurations(tool, po).index_value;
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const double i_random = random_plan(design, ObservabilityIndex::I, w.total, s.n, seed).index_value;
    const double ot_random = random_plan(tool, ObservabilityIndex::OT, {}, s.n, seed).index_value;
    EXPECT_LT(i_plan, 0.8 * i_random) << "seed " << seed;  // I and OT are minimised
    EXPECT_LT(ot_plan, 0.8 * ot_random) << "seed " << seed;
  }
}

TEST(DescribedPlan, HexapodPlanFileIsRunnable) {
  const DescribedModel m = load_described("hexapod");
  const Eigen::MatrixXd cand = grid_subset(m, 11);
  DescribedPlanSetup s = quick_setup(8, ObservabilityIndex::O1, "classic");
  s.random = true;
  const DescribedPlanRun r = plan_described(m, &cand, s);
  EXPECT_EQ(r.method, "Random");
  expect_rows_reachable(m, described_plan_to_csv(r), 8);
  // the run order is a permutation of the selection, and the tour does not lengthen the path
  std::vector<int> order = r.run_order;
  std::sort(order.begin(), order.end());
  for (int i = 0; i < 8; ++i) EXPECT_EQ(order[i], i);
  EXPECT_LE(r.travel_run_order_mm, r.travel_selection_order_mm + 1e-9);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(r.candidate[i], r.result.selected[r.run_order[i]]);
}

TEST(DescribedPlan, Ur5AndFiveBarPlan) {
  const DescribedModel ur5 = load_described("ur5");
  const Eigen::MatrixXd cand = grid_subset(ur5, 7);
  const DescribedPlanRun u = plan_described(ur5, &cand, quick_setup(6, ObservabilityIndex::O1));
  EXPECT_EQ(u.errors.size(), 19u);  // one reflector: docs/mechanisms.md
  EXPECT_EQ(u.result.rank, 19);
  expect_rows_reachable(ur5, described_plan_to_csv(u), 6);
  const DescribedModel five = load_described("5bar_linkage");
  DescribedPlanSetup s = quick_setup(8, ObservabilityIndex::I);  // one reflector: 3 equations each
  s.candidates_source = "workspace grid";
  const DescribedPlanRun f = plan_described(five, nullptr, s);  // the grid's 25
  EXPECT_EQ(f.n_candidates, 25);
  EXPECT_EQ(f.errors.size(), 9u);
  EXPECT_EQ(f.result.rank, 15);  // the tracker pose's 6 and the 9 errors
  EXPECT_TRUE(std::isfinite(f.predicted.position_mm));
  expect_rows_reachable(five, described_plan_to_csv(f), 8);
}

TEST(DescribedPlan, BadInputIsAnErrorNamingIt) {
  const DescribedModel five = load_described("5bar_linkage");
  DescribedPlanSetup s = quick_setup(30, ObservabilityIndex::OT);
  s.candidates_source = "workspace grid";
  try {
    plan_described(five, nullptr, s);
    FAIL() << "n > candidates";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("n = 30 is larger than the number of candidates (25"), std::string::npos)
        << e.what();
  }
  const DescribedModel hex = load_described("hexapod");
  Eigen::MatrixXd cand = grid_subset(hex, 401);
  cand(1, 2) = 5000;  // z: legs of 4 m, beyond their +-150 mm
  try {
    plan_described(hex, &cand, quick_setup(2, ObservabilityIndex::OT, "classic"));
    FAIL() << "a row outside the limits";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("candidates: row 2: leg1_mm = 41"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("is outside its limits [-150, 150]"), std::string::npos) << e.what();
  }
  s.error_set = "nonsense";
  EXPECT_THROW(plan_described(hex, &cand, s), Error);
}

TEST(DescribedPlan, CliWritesTheEngineFilesAndRefusesTheReferenceOptions) {
  const std::string dir = pdcal_test::scratch_dir("described_plan");
  const DescribedModel m = load_described("5bar_linkage");
  std::string err;
  ASSERT_EQ(pdcal_test::run_cli(dir, "plan --mechanism 5bar_linkage -n 8 --index I --workspace-n 50 -o " + dir +
                                         "/plan.csv",
                                &err),
            0)
      << err;
  CommonOptions o;
  o.mechanism = "5bar_linkage";
  PlanArgs a;
  a.n = 8;
  a.index = "I";
  a.design.workspace_n = 50;
  const DescribedPlanRun r = plan_described(m, nullptr, described_plan_setup(o, a));
  EXPECT_EQ(read_file(dir + "/plan.csv"), described_plan_to_csv(r));
  const std::string json = read_file(dir + "/plan.json");
  EXPECT_NE(json.find("\"mechanism\": \"" + m.description().name + "\""), std::string::npos) << json.substr(0, 80);
  EXPECT_NE(json.find("\"predicted_error\""), std::string::npos);
  for (const std::string bad : {"--jacobian paper", "--model joint-axes", "--scaling rms", "--method maximin"}) {
    EXPECT_EQ(pdcal_test::run_cli(dir, "plan --mechanism 5bar_linkage -n 4 " + bad + " -o " + dir + "/bad.csv", &err), 2)
        << bad;
    EXPECT_NE(err.find(bad.substr(0, bad.find(' '))), std::string::npos) << err;
    EXPECT_NE(err.find("a described mechanism's plan does not take it"), std::string::npos) << err;
  }
  EXPECT_EQ(pdcal_test::run_cli(dir, "plan --error-set classic -n 4 -o " + dir + "/bad.csv", &err), 2);
  EXPECT_NE(err.find("--error-set classic: error sets belong to a described mechanism"), std::string::npos) << err;
}

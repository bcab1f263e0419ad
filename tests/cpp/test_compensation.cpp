// Tests of compensation: the exact model-based tool IK lands the machine on its target,
// the paper's linear method reduces the error less exactly, the controller call agrees with
// the batch and the file command and reports failures by status, and the CLI.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <string>
#include <sys/wait.h>

#include "app/commands_campaign.hpp"
#include "pdcal/compensation.hpp"
#include "pdcal/simulation.hpp"
#include "core/table.hpp"
#include "test_util.hpp"

using namespace pdcal;

namespace {

std::string tmp_dir() {
  static const std::string d = pdcal_test::scratch_dir("compensation");
  return d;
}
void write(const std::string& path, const std::string& text) { pdcal_test::write_text(path, text); }
int run_cli(const std::string& args, std::string* err) { return pdcal_test::run_cli(tmp_dir(), args, err); }

// Tool pose reached by commands q on the machine with errors e (base frame).
Vec6 reached(const Kinematics& k, const Vec5& q, const Vec6& start) {
  Kinematics::FkResult fr = k.fk(q, &start);
  return k.tool_pose(fr.X);
}

struct Case {
  Mechanism m;
  ErrorVector e;
  MatrixXdR targets;  // N x 6 nominal tool targets
};
Case make_case(unsigned seed, int n) {
  Case c;
  c.e = random_errors(seed);
  c.targets = nominal_tool_targets(c.m, StructuralModel::Paper, random_grid_configurations(c.m, n, seed));
  return c;
}

}  // namespace

TEST(Compensation, ModelBasedLandsTheTrueMachineOnTheTarget) {
  for (StructuralModel model : {StructuralModel::Paper, StructuralModel::JointAxes}) {
    Case c = make_case(21, 25);
    KinematicsOptions ko;
    ko.model = model;
    Kinematics truth(c.m, c.e, ko);
    Compensator comp(c.m, c.e, model);
    double worst_p = 0, worst_a = 0;
    for (int i = 0; i < c.targets.rows(); ++i) {
      CompensationDetail d;
      KinStatus st = comp.solve(c.targets.block<1, 5>(i, 0).transpose(), &d);
      ASSERT_TRUE(st.ok()) << st.message();
      EXPECT_LE(d.iterations, 8);
      Vec6 t = reached(truth, d.q, d.X);
      worst_p = std::max(worst_p, (t.head<3>() - c.targets.block<1, 3>(i, 0).transpose()).cwiseAbs().maxCoeff());
      worst_a = std::max(worst_a, std::abs(t[3] - c.targets(i, 3)));
      worst_a = std::max(worst_a, std::abs(t[4] - c.targets(i, 4)));
      // the predicted gamma is the one the machine reaches
      EXPECT_NEAR(t[5], d.gamma, 1e-10);
    }
    EXPECT_LT(worst_p, 1e-9) << to_string(model);
    EXPECT_LT(worst_a, 1e-9) << to_string(model);
  }
}

TEST(Compensation, ZeroErrorsIsTheNominalInverseKinematics) {
  Mechanism m;
  MatrixXdR X5 = random_grid_configurations(m, 10, 4);
  MatrixXdR T = nominal_tool_targets(m, StructuralModel::Paper, X5);
  Compensator comp(m, ErrorVector::Zero(), StructuralModel::Paper);
  Kinematics nominal(m, ErrorVector::Zero());
  MatrixXdR q = comp.compensate_batch(T.leftCols(5));
  for (int i = 0; i < X5.rows(); ++i) {
    IkSolution s = nominal.ik(X5.row(i).transpose());
    EXPECT_LT((q.block<1, 5>(i, 0).transpose() - s.q).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_NEAR(q(i, 5), T(i, 5), 1e-12);
  }
}

TEST(Compensation, PaperMethodReducesTheErrorButLessExactly) {
  Case c = make_case(8, 30);
  Kinematics truth(c.m, c.e);
  Kinematics nominal(c.m, ErrorVector::Zero());
  CompensationOptions po;
  po.method = CompensationMethod::Paper;
  Compensator paper(c.m, c.e, StructuralModel::Paper, po);
  Compensator model(c.m, c.e, StructuralModel::Paper);
  double before = 0, after_paper = 0, after_model = 0;
  for (int i = 0; i < c.targets.rows(); ++i) {
    const Vec5 t5 = c.targets.block<1, 5>(i, 0).transpose();
    const Vec3 P = t5.head<3>();
    // before: the nominal IK of the target
    CompensationDetail dn;
    ASSERT_TRUE(tool_ik_solve(nominal.geometry(), StructuralModel::Paper, t5, {}, nullptr, nullptr, &dn).ok());
    before += (reached(truth, dn.q, dn.X).head<3>() - P).norm();
    CompensationDetail dp, dm;
    ASSERT_TRUE(paper.solve(t5, &dp).ok());
    ASSERT_TRUE(model.solve(t5, &dm).ok());
    after_paper += (reached(truth, dp.q, dp.X).head<3>() - P).norm();
    after_model += (reached(truth, dm.q, dm.X).head<3>() - P).norm();
  }
  before /= c.targets.rows();
  after_paper /= c.targets.rows();
  after_model /= c.targets.rows();
  EXPECT_GT(before, 0.1);
  EXPECT_LT(after_paper, 0.05 * before);  // the linear prediction removes most of it
  EXPECT_GT(after_paper, 1e-6);           // but not all (second-order terms remain)
  EXPECT_LT(after_model, 1e-9);
}

TEST(Compensation, ControllerCallMatchesBatchAndReportsFailures) {
  Case c = make_case(3, 8);
  for (CompensationMethod meth : {CompensationMethod::Model, CompensationMethod::Paper}) {
    CompensationOptions o;
    o.method = meth;
    Compensator comp(c.m, c.e, StructuralModel::Paper, o);
    MatrixXdR batch = comp.compensate_batch(c.targets.leftCols(5));
    for (int i = 0; i < c.targets.rows(); ++i) {
      double t[5], q[5], g = 0;
      for (int k = 0; k < 5; ++k) t[k] = c.targets(i, k);
      ASSERT_EQ(comp.compensate(t, q, &g), 0);
      for (int k = 0; k < 5; ++k) EXPECT_EQ(q[k], batch(i, k));
      EXPECT_EQ(g, batch(i, 5));
    }
    // unreachable, NaN and out-of-stroke targets: a status, outputs untouched, no throw
    double q[5] = {1, 2, 3, 4, 5}, g = 7;
    double far[5] = {0, 550, 5000, 0, 0};
    int rc = comp.compensate(far, q, &g);
    EXPECT_NE(rc, 0);
    EXPECT_TRUE(rc == static_cast<int>(KinCode::Unreachable) || rc == static_cast<int>(KinCode::SubloopOpen) ||
                rc == static_cast<int>(KinCode::NotConverged))
        << rc;
    EXPECT_EQ(q[0], 1);
    EXPECT_EQ(g, 7);
    double nan[5] = {0, 550, std::numeric_limits<double>::quiet_NaN(), 0, 0};
    EXPECT_EQ(comp.compensate(nan, q, &g), static_cast<int>(KinCode::InvalidInput));
    double high[5] = {0, 620, 730, 0, 0};  // reachable, but g1 beyond its stroke
    EXPECT_EQ(comp.compensate(high, q, &g), static_cast<int>(KinCode::ActuatorLimit));
    EXPECT_EQ(comp.compensate(nullptr, q, &g), static_cast<int>(KinCode::InvalidInput));
    EXPECT_EQ(q[0], 1);
  }
  EXPECT_THROW(Compensator(c.m, c.e, StructuralModel::Paper).compensate_batch(MatrixXdR::Zero(1, 5)), Error);
}

TEST(Compensation, CheckThroughTheTrackerIsExactWithTheTrueMachine) {
  Case c = make_case(5, 6);
  TrueMachine tm;
  tm.errors = c.e;
  tm.tracker_pose_in_base = default_tracker_pose();
  Compensator comp(c.m, c.e, StructuralModel::Paper);
  std::vector<std::string> set(6, "verify");
  std::vector<int> cfg{0, 1, 2, 3, 4, 5};
  // the calibration's tracker pose equals the true one: exact
  CompensationCheck ck = check_compensation(c.m, tm, comp, tm.tracker_pose_in_base, c.targets, set, cfg);
  EXPECT_LT(ck.errors.position_mm.maxCoeff(), 1e-9);
  EXPECT_LT(ck.errors.alpha_beta_deg.maxCoeff(), 1e-9);
  // a calibration frame shifted by 0.1 mm is seen as a 0.1 mm error
  Eigen::Isometry3d shifted = tm.tracker_pose_in_base;
  shifted.translation() += Vec3(0.1, 0, 0);
  ck = check_compensation(c.m, tm, comp, shifted, c.targets, set, cfg);
  EXPECT_NEAR(ck.errors.position_mm.mean(), 0.1, 1e-9);
}

TEST(CompensationCli, FileCommandRoundTripAndBadInput) {
  const std::string d = tmp_dir();
  Case c = make_case(12, 4);
  Calibration cal;
  cal.model = StructuralModel::Paper;
  cal.method = "test";
  cal.errors = c.e;
  write(d + "/cal.json", calibration_to_json(cal));
  Table t;
  t.source = "targets";
  set_table_columns(&t, tool_target_columns(), MatrixXdR(c.targets.leftCols(5)));
  write_table(d + "/targets.csv", t);
  std::string err;
  for (std::string meth : {"model", "paper"}) {
    ASSERT_EQ(run_cli("compensate --calibration '" + d + "/cal.json' --targets '" + d + "/targets.csv' --method " + meth +
                          " -o '" + d + "/cmd.csv'",
                      &err),
              0)
        << err;
    Table out = read_table(d + "/cmd.csv");
    std::vector<std::string> cols = tool_target_columns();
    for (auto& q : q_columns()) cols.push_back(q);
    cols.push_back("gamma_deg");
    EXPECT_EQ(out.columns, cols);
    CompensationOptions o;
    o.method = compensation_method_from_string(meth);
    // the file's targets went through degrees: compensate what the file says
    MatrixXdR T = table_columns(read_table(d + "/targets.csv"), tool_target_columns());
    MatrixXdR ref = Compensator(c.m, cal, o).compensate_batch(T);
    MatrixXdR got = table_columns(out, std::vector<std::string>(cols.begin() + 5, cols.end()));
    EXPECT_LT((got - ref).cwiseAbs().maxCoeff(), 1e-12) << meth;
    EXPECT_LT((table_columns(out, tool_target_columns()) - T).cwiseAbs().maxCoeff(), 1e-15);
    // the controller call gives the same numbers
    Compensator comp(c.m, cal, o);
    double tt[5], q[5], g;
    for (int k = 0; k < 5; ++k) tt[k] = T(2, k);
    ASSERT_EQ(comp.compensate(tt, q, &g), 0);
    for (int k = 0; k < 5; ++k) EXPECT_NEAR(q[k], got(2, k), 1e-12);
  }
  // the engine command writes the same file
  CommonOptions co;
  CompensateCommand cc;
  cc.calibration = d + "/cal.json";
  cc.targets = d + "/targets.csv";
  cc.output = d + "/cmd2.csv";
  cc.method = "paper";
  command_compensate(co, cc);
  EXPECT_EQ(read_file(d + "/cmd2.csv"), read_file(d + "/cmd.csv"));

  // bad inputs: exit 2, a message naming the row or column
  write(d + "/bad1.csv", "tool_x_mm,tool_y_mm,tool_z_mm,alpha_rad,beta_deg\n0,550,580,0,0\n");
  EXPECT_EQ(run_cli("compensate --calibration '" + d + "/cal.json' --targets '" + d + "/bad1.csv' -o '" + d + "/x.csv'", &err), 2);
  EXPECT_NE(err.find("alpha_deg"), std::string::npos) << err;
  write(d + "/bad2.csv", "tool_x_mm,tool_y_mm,tool_z_mm,alpha_deg,beta_deg\n0,550,580,0,0\n0,550,5000,0,0\n");
  EXPECT_EQ(run_cli("compensate --calibration '" + d + "/cal.json' --targets '" + d + "/bad2.csv' -o '" + d + "/x.csv'", &err), 2);
  EXPECT_NE(err.find("data row 2"), std::string::npos) << err;
  write(d + "/bad3.csv", "tool_x_mm,tool_y_mm,tool_z_mm,alpha_deg,beta_deg\n0,550,580,0,nan\n");
  EXPECT_EQ(run_cli("compensate --calibration '" + d + "/cal.json' --targets '" + d + "/bad3.csv' -o '" + d + "/x.csv'", &err), 2);
  EXPECT_NE(err.find("beta_deg"), std::string::npos) << err;
  write(d + "/badcal.json", "{\"format\": \"something\"}");
  EXPECT_EQ(run_cli("compensate --calibration '" + d + "/badcal.json' --targets '" + d + "/targets.csv' -o '" + d + "/x.csv'", &err), 2);
  EXPECT_NE(err.find("format"), std::string::npos) << err;
  EXPECT_EQ(run_cli("compensate --calibration '" + d + "/cal.json' --targets '" + d + "/targets.csv' --method exact -o '" + d + "/x.csv'", &err), 2);
  std::ifstream f(d + "/x.csv");
  EXPECT_FALSE(f.good());
}

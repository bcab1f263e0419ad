// Tests of the compensation of a described mechanism (pdcal/described_compensation.hpp): on a
// machine with errors the compensated readings bring the true machine's tool to the target; the
// nominal readings miss by the errors' size; a calibration of another description is refused;
// failures leave the outputs unchanged; the seeded per-move call takes fewer iterations.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "pdcal/calibration.hpp"
#include "pdcal/described_compensation.hpp"
#include "pdcal/described_errors.hpp"

using namespace pdcal;

namespace {

// The classic errors of the hexapod (or every error of `set`) uniform in +-0.2 mm / +-0.2 mrad, seeded.
Eigen::VectorXd random_errors(const DescribedModel& m, const std::string& set, unsigned seed) {
  const auto all = described_errors(m.description());
  Eigen::VectorXd e = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(all.size()));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  for (int i : described_error_set(m.description(), set)) e[i] = all[i].angular ? 1e-3 * u(rng) : u(rng);
  return e;
}

// The commanded coordinates of the tool of `model` at readings a (FK from home); NaN if it fails.
Eigen::VectorXd tool_at(const DescribedModel& model, const Eigen::VectorXd& a) {
  DescribedData data = model.make_data();
  Eigen::VectorXd q = model.home();
  Eigen::VectorXd x(model.num_commanded());
  if (!model.fk(a, q, data).converged) return x.setConstant(std::numeric_limits<double>::quiet_NaN());
  const Vec6 pose = model.tool_pose(data);
  for (int i = 0; i < model.num_commanded(); ++i) x[i] = pose[model.description().commanded[i]];
  return x;
}

double position_miss(const Eigen::VectorXd& x, const Eigen::VectorXd& target, const DescribedModel& m) {
  double worst = 0;
  for (int i = 0; i < m.num_commanded(); ++i)
    if (m.description().commanded[i] < 3) worst = std::max(worst, std::abs(x[i] - target[i]));
  return std::isfinite(x.sum()) ? worst : std::numeric_limits<double>::infinity();
}

}  // namespace

TEST(DescribedCompensation, TrueMachineReachesTheTargetsNominalMissesByTheErrors) {
  for (const char* name : {"hexapod", "ur5", "5bar_linkage"}) {
    const DescribedModel m = load_described(name);
    const bool hexapod = std::string(name) == "hexapod";
    const Eigen::VectorXd e = random_errors(m, hexapod ? "classic" : "full", 7);
    // the five-bar's out-of-plane errors break its loop: only its in-plane ones
    Eigen::VectorXd ee = e;
    if (std::string(name) == "5bar_linkage") {
      DescribedData data = m.make_data();
      for (int i : described_error_jacobian(m, m.home(), data).breaks_closure) ee[i] = 0;
    }
    const DescribedModel truth(apply_described_errors(m.description(), ee));
    DescribedCompensator calibrated(m, ee), nominal(m, Eigen::VectorXd());
    const Eigen::MatrixXd grid = described_workspace_grid(m);
    double worst_cal = 0, least_nom = 1e9;
    Eigen::VectorXd a(m.num_actuators()), an(m.num_actuators());
    int n = 0;
    for (Eigen::Index r = 0; r < grid.rows(); r += std::max<Eigen::Index>(1, grid.rows() / 12), ++n) {
      const Eigen::VectorXd target = grid.row(r).transpose();
      ASSERT_TRUE(calibrated.solve(target.data(), a.data()).ok()) << name << " row " << r;
      ASSERT_TRUE(nominal.solve(target.data(), an.data()).ok()) << name << " row " << r;
      worst_cal = std::max(worst_cal, position_miss(tool_at(truth, a), target, m));
      least_nom = std::min(least_nom, position_miss(tool_at(truth, an), target, m));
    }
    EXPECT_GE(n, 10) << name;
    EXPECT_LT(worst_cal, 1e-8) << name;  // mm
    EXPECT_GT(least_nom, 0.01) << name;  // the errors are +-0.2 mm
  }
}

TEST(DescribedCompensation, ACalibrationFileGivesTheSameReadingsAnotherDescriptionsIsRefused) {
  const DescribedModel hexapod = load_described("hexapod");
  const Eigen::VectorXd e = random_errors(hexapod, "classic", 3);
  DescribedCalibration c;
  c.mechanism = description_fingerprint(hexapod.description());
  c.error_set = "classic";
  c.error_names = described_error_names(hexapod.description());
  c.errors = e;
  c.identified.assign(c.error_names.size(), 0);
  for (int i : described_error_set(hexapod.description(), "classic")) c.identified[i] = 1;
  c.stddev.setZero(e.size());
  const DescribedCalibration back = described_calibration_from_json(described_calibration_to_json(c), "cal.json");
  DescribedCompensator from_file(hexapod, back, "cal.json"), from_errors(hexapod, e);
  const Eigen::VectorXd x = from_errors.home_commanded() + Eigen::VectorXd::Constant(6, 0.01);
  Eigen::VectorXd a1(6), a2(6);
  ASSERT_TRUE(from_file.solve(x.data(), a1.data()).ok());
  ASSERT_TRUE(from_errors.solve(x.data(), a2.data()).ok());
  EXPECT_LT((a1 - a2).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT((a1 - from_errors.home_actuators()).cwiseAbs().maxCoeff(), 1e-3);

  // the files: this one read for the hexapod; a reference mechanism's calibration refused by name
  const std::string dir = ::testing::TempDir();
  write_file_atomic(dir + "/dcal.json", described_calibration_to_json(c));
  write_file_atomic(dir + "/refcal.json", calibration_to_json(Calibration()));
  EXPECT_EQ(read_calibration_for(hexapod, dir + "/dcal.json").errors, e);
  try {
    read_calibration_for(hexapod, dir + "/refcal.json");
    FAIL() << "a reference calibration was read for the hexapod";
  } catch (const Error& err) {
    EXPECT_NE(std::string(err.what()).find("refcal.json: not a calibration of a described mechanism"), std::string::npos)
        << err.what();
  }

  const DescribedModel ur5 = load_described("ur5");
  try {
    DescribedCompensator wrong(ur5, back, "cal.json");
    FAIL() << "a calibration of the hexapod compensated the UR5";
  } catch (const Error& err) {
    const std::string msg = err.what();
    EXPECT_NE(msg.find("cal.json"), std::string::npos) << msg;
    EXPECT_NE(msg.find("hexapod"), std::string::npos) << msg;
    EXPECT_NE(msg.find("ur5"), std::string::npos) << msg;
  }
}

TEST(DescribedCompensation, FailuresLeaveTheOutputsUnchangedAndTheSeedHelps) {
  const DescribedModel m = load_described("hexapod");
  DescribedCompensator c(m, random_errors(m, "classic", 5));
  std::vector<double> x(c.home_commanded().data(), c.home_commanded().data() + 6), a(6, 42.0), back(6, 7.0);
  x[0] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(c.compensate(x.data(), a.data()), static_cast<int>(KinCode::InvalidInput));
  x[0] = 0;
  x[2] += 300;  // reachable, the legs beyond their +-150 mm
  const KinStatus lim = c.solve(x.data(), a.data());
  EXPECT_EQ(lim.code, KinCode::ActuatorLimit);
  EXPECT_GE(lim.actuator, 1);
  EXPECT_GT(lim.value, 150.0);
  for (double v : a) EXPECT_EQ(v, 42.0);
  back[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(c.forward(back.data(), a.data()).code, KinCode::InvalidInput);
  for (double v : a) EXPECT_EQ(v, 42.0);

  // out of the UR5's reach (5 m away): no convergence, the outputs untouched
  const DescribedModel ur5 = load_described("ur5");
  DescribedCompensator u(ur5, Eigen::VectorXd());
  std::vector<double> xu(u.home_commanded().data(), u.home_commanded().data() + 6);
  xu[0] += 5000;
  const KinStatus far = u.solve(xu.data(), a.data());
  EXPECT_EQ(far.code, KinCode::NotConverged);
  EXPECT_GT(far.value, 1.0);
  for (double v : a) EXPECT_EQ(v, 42.0);

  // a path of 1 mm / 1 mrad steps: the previous solution's seed takes fewer iterations than home
  x.assign(c.home_commanded().data(), c.home_commanded().data() + 6);
  int seeded = 0, from_home = 0;
  DescribedCompensationOptions o;
  o.seed_previous = false;
  DescribedCompensator h(m, c.errors(), o);
  std::vector<double> ah(6);
  for (int k = 0; k < 30; ++k) {
    x[0] += 1.0;
    x[3] += 1e-3;
    DescribedCompensationDetail d1, d2;
    ASSERT_TRUE(c.solve(x.data(), a.data(), &d1).ok());
    ASSERT_TRUE(h.solve(x.data(), ah.data(), &d2).ok());
    EXPECT_EQ(d1.from_home, k == 0);  // no solution yet before the first: home is its seed
    EXPECT_TRUE(d2.from_home);
    seeded += d1.iterations;
    from_home += d2.iterations;
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(a[i], ah[i], 1e-9);
    ASSERT_TRUE(c.forward(a.data(), back.data()).ok());
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(back[i], x[i], 1e-9);
  }
  EXPECT_LT(seeded, from_home);
}

TEST(DescribedCompensation, BatchNamesTheRowThatCannotBeCompensated) {
  const DescribedModel m = load_described("hexapod");
  DescribedCompensator c(m, Eigen::VectorXd());
  MatrixXdR T(3, 6);
  T.row(0) = c.home_commanded().transpose();
  T.row(1) = T.row(0);
  T.row(2) = T.row(0);
  T(2, 2) += 5000;
  try {
    c.compensate_batch(T, "T.csv");
    FAIL() << "an unreachable row was compensated";
  } catch (const Error& err) {
    EXPECT_NE(std::string(err.what()).find("T.csv: row 3"), std::string::npos) << err.what();
  }
  const MatrixXdR A = c.compensate_batch(T.topRows(2), "T.csv");
  EXPECT_LT((A.row(0).transpose() - c.home_actuators()).cwiseAbs().maxCoeff(), 1e-9);
}

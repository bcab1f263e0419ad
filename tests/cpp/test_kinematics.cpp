#include <gtest/gtest.h>
#include <ceres/jet.h>

#include <random>

#include "app/commands.hpp"
#include "pdcal/kinematics.hpp"
#include "test_util.hpp"

using namespace pdcal;

namespace {
Vec5 pose(double x, double y, double z, double a_deg, double b_deg) {
  Vec5 p;
  p << x, y, z, a_deg * kDeg, b_deg * kDeg;
  return p;
}
std::string reference_json() { return Mechanism::reference().to_json(); }
std::string replace(std::string s, const std::string& from, const std::string& to) {
  auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}
void expect_error(const std::string& json, const std::string& fragment) {
  try {
    Mechanism::from_json(json, "mech.json");
    ADD_FAILURE() << "no error for " << fragment;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(Kinematics, HomePoseMatchesReference) {
  Kinematics k(Mechanism::reference(), ErrorVector::Zero());
  IkSolution s = k.ik(pose(0, 550, 500, 0, 0));
  const double q[5] = {202.786405, 459.619408, 459.619408, 237.286971, 237.286971};
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(s.q[i], q[i], 1e-6) << i;
  EXPECT_NEAR(s.gamma, 0.0, 1e-15);
}

TEST(Kinematics, SecondPoseMatchesReference) {
  for (auto model : {StructuralModel::Paper, StructuralModel::JointAxes}) {
    KinematicsOptions o;
    o.model = model;
    Kinematics k(Mechanism::reference(), ErrorVector::Zero(), o);
    IkSolution s = k.ik(pose(60, 480, 450, 3, -4));
    const double q[5] = {100.215622, 450.664305, 369.156233, 262.877401, 255.736353};
    for (int i = 0; i < 5; ++i) EXPECT_NEAR(s.q[i], q[i], 1e-6) << i;
    EXPECT_NEAR(s.gamma / kDeg, -0.521535, 1e-6);
  }
}

TEST(Kinematics, FkInvertsIkOnTheGridWithRandomErrors) {
  Mechanism m;
  MatrixXdR grid = workspace_grid(m);
  ASSERT_EQ(grid.rows(), 304920);
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(grid.rows()) - 1);
  for (auto model : {StructuralModel::Paper, StructuralModel::JointAxes}) {
    for (int trial = 0; trial < 4; ++trial) {
      KinematicsOptions o;
      o.model = model;
      Kinematics k(m, random_errors(100 + trial), o);
      for (int s = 0; s < 100; ++s) {
        Vec5 p = grid.row(pick(rng)).transpose();
        IkSolution ik = k.ik(p);
        auto fk = k.fk(ik.q);
        EXPECT_LT((fk.X.head<3>() - p.head<3>()).cwiseAbs().maxCoeff(), 1e-9);
        EXPECT_LT((fk.X.segment<2>(3) - p.tail<2>()).cwiseAbs().maxCoeff(), 1e-9);
        EXPECT_LT(std::fabs(fk.X[5] - ik.gamma), 1e-9);
        EXPECT_LE(fk.iterations, 8);
      }
    }
  }
}

TEST(Kinematics, ConstraintJacobianMatchesJetsAndFiniteDifferences) {
  Mechanism m;
  using J6 = ceres::Jet<double, 6>;
  for (auto model : {StructuralModel::Paper, StructuralModel::JointAxes}) {
    ErrorVector e = random_errors(5);
    Geometry g = make_geometry(m.nominal(), e);
    GeometryT<J6> gj = make_geometry_t<J6>(m.nominal(), [&] {
      std::array<J6, kNumErrors> a;
      for (int i = 0; i < kNumErrors; ++i) a[i] = J6(e[i]);
      return a;
    }().data());
    Vec6 X;
    X << 20, 520, 480, 2 * kDeg, -3 * kDeg, 0.3 * kDeg;
    const double q[5] = {150, 430, 420, 230, 240};
    Vec6 F;
    Mat6 J = constraint_jacobian(g, X, q, model, &F);
    J6 Xj[6], Fj[6];
    for (int i = 0; i < 6; ++i) Xj[i] = J6(X[i], i);
    constraint_residuals(gj, Xj, q, model, Fj);
    double Fd[6];
    constraint_residuals(g, X.data(), q, model, Fd);
    for (int r = 0; r < 6; ++r) {
      EXPECT_NEAR(F[r], Fj[r].a, 1e-10);
      EXPECT_NEAR(F[r], Fd[r], 1e-12);
      for (int c = 0; c < 6; ++c) EXPECT_NEAR(J(r, c), Fj[r].v[c], 1e-9 * std::max(1.0, std::fabs(J(r, c)))) << r << "," << c;
    }
    // central differences of the residuals
    Eigen::VectorXd h(6);
    h << 1e-5, 1e-5, 1e-5, 1e-7, 1e-7, 1e-7;
    const Eigen::MatrixXd fd = pdcal_test::numeric_jacobian(
        [&](const Eigen::VectorXd& x) {
          Vec6 Fx;
          constraint_residuals(g, x.data(), q, model, Fx.data());
          return Fx;
        },
        Eigen::VectorXd(X), h);
    for (int c = 0; c < 6; ++c)
      for (int r = 0; r < 6; ++r) EXPECT_NEAR(J(r, c), fd(r, c), 1e-6 * std::max(1.0, std::fabs(J(r, c))));
  }
}

TEST(Kinematics, SubloopEquationAndItsInverse) {
  double L = subloop_length(242.0, 245.0, 100.0, 200.0, 237.286971);
  double g;
  ASSERT_TRUE(subloop_actuator(242, 245, 100, 200, L, &g));
  EXPECT_NEAR(g, 237.286971, 1e-9);
  // gradient against central differences
  Vec5 grad = subloop_length_gradient(242, 245, 100, 200, 237.3);
  double a[5] = {242, 245, 100, 200, 237.3};
  const Eigen::MatrixXd fd = pdcal_test::numeric_jacobian(
      [](const Eigen::VectorXd& v) {
        return Eigen::Matrix<double, 1, 1>(subloop_length(v[0], v[1], v[2], v[3], v[4]));
      },
      Eigen::Map<const Eigen::VectorXd>(a, 5), 1e-5);
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(grad[k], fd(0, k), 1e-7);
  double ang;
  EXPECT_FALSE(subloop_angle(100, 200, 301, &ang));  // longer than l4 + l5: the triangle cannot close
  EXPECT_FALSE(subloop_angle(100, 200, 99, &ang));   // shorter than |l4 - l5|
  EXPECT_TRUE(subloop_angle(100, 200, 237.286971, &ang));
  EXPECT_FALSE(subloop_actuator(242, 245, 100, 200, 10.0, &g));  // B-C-D triangle cannot close
}

TEST(Kinematics, PaperGammaGradientMatchesDifferences) {
  const double x = 60, z = 450, a = 3 * kDeg, b = -4 * kDeg, h = 100;
  Vec5 gr = paper_gamma_gradient(x, z, a, b, h);
  double v[5] = {x, 0, z, a, b};
  for (int k = 0; k < 5; ++k) {
    double vp[5], vm[5];
    std::copy(v, v + 5, vp);
    std::copy(v, v + 5, vm);
    vp[k] += 1e-6;
    vm[k] -= 1e-6;
    double fd = (paper_gamma(vp[0], vp[2], vp[3], vp[4], h) - paper_gamma(vm[0], vm[2], vm[3], vm[4], h)) / 2e-6;
    EXPECT_NEAR(gr[k], fd, 1e-8);
  }
}

TEST(Kinematics, FailuresAreStatusCodesOrErrorsNamingTheLimb) {
  Geometry g = make_geometry(Mechanism::reference().nominal(), ErrorVector::Zero());
  IkSolution s;
  EXPECT_EQ(ik_solve(g, pose(0, 550, 2000, 0, 0), StructuralModel::Paper, &s).code, KinCode::Unreachable);
  Vec5 nan = pose(0, 550, 500, 0, 0);
  nan[2] = std::nan("");
  EXPECT_EQ(ik_solve(g, nan, StructuralModel::Paper, &s).code, KinCode::InvalidInput);
  Kinematics k(Mechanism::reference(), ErrorVector::Zero());
  try {
    k.ik(pose(0, 550, 2000, 0, 0), "pose 7");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("pose 7"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("limb"), std::string::npos) << e.what();
  }
  // forward kinematics: a sub-loop that cannot close, a stroke violated, no convergence
  Vec5 q;
  q << 202.786405, 459.619408, 459.619408, 237.286971, 237.286971;
  KinematicsOptions nolim;
  nolim.check_limits = false;
  Kinematics kn(Mechanism::reference(), ErrorVector::Zero(), nolim);
  Vec5 bad = q;
  bad[3] = 305;
  Kinematics::FkResult r;
  KinStatus st = kn.fk_solve(bad, nullptr, &r);
  EXPECT_EQ(st.code, KinCode::SubloopOpen);
  EXPECT_EQ(st.limb, 2);
  bad = q;
  bad[0] = 470;
  EXPECT_EQ(k.fk_solve(bad, nullptr, &r).code, KinCode::ActuatorLimit);
  EXPECT_THROW(k.fk(bad), Error);
  MatrixXdR batch(3, 5);
  batch.row(0) = q.transpose();
  batch.row(1) = q.transpose();
  batch.row(2) = bad.transpose();
  try {
    k.fk_batch(batch);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("configuration 2"), std::string::npos) << e.what();
  }
}

TEST(Kinematics, ToolPoseUsesTheBaseErrorConvention) {
  ErrorVector e = ErrorVector::Zero();
  e[err::x0] = 1.0;
  e[err::c0] = 0.01;
  e[err::tz] = 0.5;
  Kinematics k(Mechanism::reference(), e);
  Vec6 X;
  X << 0, 550, 500, 0, 0, 0;
  Vec6 t = k.tool_pose(X);
  Mat3 R0 = rot_xyz(0.0, 0.0, 0.01);
  Vec3 P = R0.transpose() * (Vec3(0, 550, 580.5) - Vec3(1, 0, 0));
  EXPECT_LT((t.head<3>() - P).norm(), 1e-12);
  EXPECT_NEAR(t[5], -0.01, 1e-12);
}

TEST(Kinematics, WorkspaceCheckOfTheReferenceGrid) {
  WorkspaceCheck wc = check_workspace(Mechanism::reference(), StructuralModel::Paper);
  const auto& s = wc.summary;
  EXPECT_EQ(s.n, 304920);
  EXPECT_EQ(s.within_limits, 304920);
  EXPECT_NEAR(s.q_min[0], 36.7, 0.05);
  EXPECT_NEAR(s.q_max[0], 417.0, 0.05);
  EXPECT_NEAR(s.q_min[1], 313.1, 0.05);
  EXPECT_NEAR(s.q_max[2], 605.5, 0.05);
  EXPECT_NEAR(s.q_min[3], 153.3, 0.05);
  EXPECT_NEAR(s.q_max[4], 279.7, 0.05);
  EXPECT_GT(s.subloop_angle_min[0] / kDeg, 48.0);
  EXPECT_LT(s.subloop_angle_max[1] / kDeg, 135.0);
  EXPECT_GT(s.cond_min, 1.0);
}

TEST(Mechanism, FileRoundTripAndErrorsNameTheKey) {
  Mechanism m = Mechanism::from_json(reference_json(), "mech.json");
  EXPECT_EQ(m.to_json(), reference_json());
  expect_error("{ not json", "malformed JSON");
  expect_error(replace(reference_json(), "\"d_mm\"", "\"dd_mm\""), "geometry.dd_mm");
  expect_error(replace(reference_json(), "\"l3_mm\": 245.0", "\"l3_mm\": -245.0"), "geometry.l3_mm");
  expect_error(replace(reference_json(), "\"l1_mm\": 600.0", "\"l1_mm\": \"600\""), "geometry.l1_mm");
  expect_error(replace(reference_json(), "\"l1_mm\": 600.0,", ""), "missing key 'geometry.l1_mm'");
  expect_error(replace(reference_json(), "\"l5_mm\": 200.0", "\"l5_mm\": 30.0"), "sub-loop cannot close");
  expect_error(replace(reference_json(), "\"l1_mm\": 600.0", "\"l1_mm\": 100.0"), "home pose");
  expect_error(replace(reference_json(), "\"g1\": [\n      0.0,\n      460.0\n    ]", "\"g1\": [460.0, 0.0]"), "actuator_limits_mm.g1");
}

TEST(Mechanism, ErrorsFile) {
  ErrorVector e = errors_from_json(R"({"errors": {"g1_mm": 0.1, "phi1_deg": 0.01}})", "e.json");
  EXPECT_DOUBLE_EQ(e[err::g1], 0.1);
  EXPECT_DOUBLE_EQ(e[err::phi1], 0.01 * kDeg);
  EXPECT_EQ(e.cwiseAbs().sum(), e[err::g1] + e[err::phi1]);
  EXPECT_EQ((errors_from_json(errors_to_json(e), "x") - e).norm(), 0.0);
  for (auto [text, frag] : std::vector<std::pair<std::string, std::string>>{
           {R"({"errors": {"g9_mm": 0.1}})", "unknown geometric error 'g9'"},
           {R"({"errors": {"g1_deg": 0.1}})", "g1 is a length"},
           {R"({"errors": {"phi1_mm": 0.1}})", "phi1 is an angle"},
           {R"({"errors": {"g1_mm": "x"}})", "finite number"},
           {R"({"err": {}})", "missing key 'errors'"}}) {
    try {
      errors_from_json(text, "e.json");
      ADD_FAILURE() << text;
    } catch (const Error& ex) {
      EXPECT_NE(std::string(ex.what()).find(frag), std::string::npos) << ex.what();
    }
  }
  // the shared truth file's errors object parses
  ErrorVector t = read_errors(std::string(PDCAL_SOURCE_DIR) + "/data/tracker-sim-A/truth.json");
  EXPECT_NEAR(t[err::g1], -0.14857191889232016, 1e-15);
}

TEST(Kinematics, CsvCommandsRoundTrip) {
  std::string dir = ::testing::TempDir();
  write_file_atomic(dir + "/poses.csv", "x_mm,y_mm,z_mm,alpha_deg,beta_deg\n0,550,500,0,0\n60,480,450,3,-4\n");
  CommonOptions o;
  command_ik(o, dir + "/poses.csv", dir + "/q.csv");
  command_fk(o, dir + "/q.csv", dir + "/x.csv");
  std::string x = read_file(dir + "/x.csv");
  EXPECT_NE(x.find("100.21562183002"), std::string::npos);
  write_file_atomic(dir + "/bad.csv", "x_m,y_mm,z_mm,alpha_deg,beta_deg\n0,550,500,0,0\n");
  try {
    command_ik(o, dir + "/bad.csv", dir + "/out.csv");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("the unit must be mm"), std::string::npos) << e.what();
  }
  write_file_atomic(dir + "/bad2.csv", "x_mm,y_mm,z_mm,alpha_deg,beta_deg\n0,550,500,0,0\n0,550,nan,0,0\n");
  try {
    command_ik(o, dir + "/bad2.csv", dir + "/out.csv");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad2.csv:3: column z_mm"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_file(dir + "/out.csv"), Error);  // nothing written on failure
}

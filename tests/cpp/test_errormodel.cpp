#include <gtest/gtest.h>

#include <random>

#include "pdcal/errormodel.hpp"
#include "test_util.hpp"

using namespace pdcal;

namespace {
Vec5 random_pose(std::mt19937& rng) {
  std::uniform_real_distribution<double> ux(-100, 100), uy(450, 650), uz(420, 580), ua(-5 * kDeg, 5 * kDeg);
  Vec5 p;
  p << ux(rng), uy(rng), uz(rng), ua(rng), ua(rng);
  return p;
}
}  // namespace

TEST(ErrorModel, PaperJacobianEqualsExactExceptBaseOrientation) {
  Mechanism m;
  Geometry g = make_geometry(m.nominal(), ErrorVector::Zero());
  std::mt19937 rng(3);
  double worst_base = 0;
  for (int t = 0; t < 50; ++t) {
    Vec5 pose = random_pose(rng);
    IkSolution s;
    ASSERT_TRUE(ik_solve(g, pose, StructuralModel::Paper, &s).ok());
    Vec6 X;
    X << pose, s.gamma;
    IdJacobian Hp = paper_identification_jacobian(g, X, s.q);
    ExactSensitivity ex = exact_sensitivity(m.nominal(), ErrorVector::Zero(), X, s.q, StructuralModel::Paper);
    for (int c = 0; c < kNumErrors; ++c) {
      double scale = std::max(1e-12, ex.dtool.col(c).norm());
      double diff = (Hp.col(c) - ex.dtool.col(c)).norm() / scale;
      if (c >= err::a0) {
        worst_base = std::max(worst_base, diff);
        // The exact orientation rows are -J(alpha,beta)^-1 (Eq. 29 exact form).
        Mat3 Jinv = euler_rate_matrix(X[3], X[4]).inverse();
        const double rot_diff = (ex.dtool.block<3, 3>(3, err::a0) + Jinv).norm();
        EXPECT_LT(rot_diff, 1e-9);
        const double pos_diff = (Hp.block<3, 3>(0, err::a0) - ex.dtool.block<3, 3>(0, err::a0)).norm();
        const double pos_norm = ex.dtool.block<3, 3>(0, err::a0).norm();
        EXPECT_LT(pos_diff, 1e-8 * pos_norm);
      } else {
        EXPECT_LT(diff, 1e-8) << "column " << error_key(c);
      }
    }
  }
  EXPECT_GT(worst_base, 1e-4);  // Eq. (29) is only first-order in alpha, beta
}

TEST(ErrorModel, ExactJacobianMatchesFiniteDifferencesOfFk) {
  Mechanism m;
  std::mt19937 rng(5);
  for (StructuralModel model : {StructuralModel::Paper, StructuralModel::JointAxes}) {
    KinematicsOptions ko;
    ko.model = model;
    ko.check_limits = false;
    ErrorVector e = random_errors(7);
    Kinematics k0(m, e, ko);
    for (int t = 0; t < 5; ++t) {
      Vec5 pose = random_pose(rng);
      IkSolution s = k0.ik(pose);
      Vec6 X;
      X << pose, s.gamma;
      ExactSensitivity ex = exact_sensitivity(m.nominal(), e, X, s.q, model);
      Eigen::VectorXd h(kNumErrors);
      for (int c = 0; c < kNumErrors; ++c) h[c] = error_table()[c].angle ? 1e-6 : 1e-4;
      const Eigen::MatrixXd fd = pdcal_test::numeric_jacobian(
          [&](const Eigen::VectorXd& ev) {
            Kinematics kk(m, ErrorVector(ev), ko);
            return Vec6(kk.tool_pose(kk.fk(s.q, &X).X));
          },
          Eigen::VectorXd(e), h);
      for (int c = 0; c < kNumErrors; ++c)
        EXPECT_LT((fd.col(c) - ex.dtool.col(c)).norm(), 1e-6 * std::max(1.0, fd.col(c).norm()))
            << to_string(model) << " " << error_key(c);
    }
  }
}

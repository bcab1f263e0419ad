// Property tests of the rotation module (pdcal/rotation.hpp), in the manner of Sophus: exp and
// log are inverse on random rotations (near the identity and near pi too), the X-Y-Z Euler
// angles round-trip away from gimbal lock, and the Euler rate matrix and the quaternion
// rotation Jacobian agree with finite differences.
#include <gtest/gtest.h>

#include <random>

#include "pdcal/rotation.hpp"
#include "test_util.hpp"

using namespace pdcal;
using pdcal_test::numeric_jacobian;

namespace {

// Random unit axis times an angle drawn from [lo, hi].
Vec3 random_rotation_vector(std::mt19937_64& rng, double lo, double hi) {
  std::normal_distribution<double> nd(0.0, 1.0);
  std::uniform_real_distribution<double> ud(lo, hi);
  Vec3 axis(nd(rng), nd(rng), nd(rng));
  return ud(rng) * axis.normalized();
}

// Angle of the rotation A^T B.
double angle_between(const Mat3& A, const Mat3& B) { return Eigen::AngleAxisd(A.transpose() * B).angle(); }

}  // namespace

TEST(Rotation, ExpIsARotation) {
  std::mt19937_64 rng(1);
  for (int i = 0; i < 200; ++i) {
    const Mat3 R = so3_exp(random_rotation_vector(rng, 0.0, kPi));
    EXPECT_LT((R.transpose() * R - Mat3::Identity()).norm(), 1e-14);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
  }
  EXPECT_EQ(so3_exp(Vec3::Zero()), Mat3::Identity());
}

TEST(Rotation, LogOfExpIsTheRotationVector) {
  std::mt19937_64 rng(2);
  const std::pair<double, double> ranges[] = {{1e-9, 1e-6}, {1e-6, 1e-2}, {1e-2, kPi - 1e-2}, {kPi - 1e-2, kPi - 1e-6}};
  for (const auto& [lo, hi] : ranges)
    for (int i = 0; i < 200; ++i) {
      const Vec3 w = random_rotation_vector(rng, lo, hi);
      SCOPED_TRACE(w.norm());
      EXPECT_LT((so3_log(so3_exp(w)) - w).norm(), 1e-12);
    }
  EXPECT_EQ(so3_log(Mat3::Identity()), Vec3::Zero());
}

TEST(Rotation, ExpOfLogIsTheRotation) {
  std::mt19937_64 rng(3);
  for (double hi : {1e-6, 1.0, kPi - 1e-9}) {
    for (int i = 0; i < 200; ++i) {
      const Mat3 R = so3_exp(random_rotation_vector(rng, 0.0, hi));
      EXPECT_LT((so3_exp(so3_log(R)) - R).norm(), 1e-12);
    }
  }
  // A half turn: log picks one of the two vectors of length pi; exp gives the rotation back.
  const Mat3 half = rot_xyz(kPi, 0.0, 0.0);
  EXPECT_NEAR(so3_log(half).norm(), kPi, 1e-12);
  EXPECT_LT((so3_exp(so3_log(half)) - half).norm(), 1e-12);
}

TEST(Rotation, EulerAnglesRoundTrip) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> full(-kPi + 1e-6, kPi - 1e-6), half(-kPi / 2 + 1e-3, kPi / 2 - 1e-3);
  for (int i = 0; i < 500; ++i) {
    const Vec3 abc(full(rng), half(rng), full(rng));
    EXPECT_LT((euler_xyz<double>(rot_xyz(abc[0], abc[1], abc[2])) - abc).norm(), 1e-9) << abc.transpose();
  }
}

TEST(Rotation, RotXyzIsTheProductOfAxisRotations) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  for (int i = 0; i < 100; ++i) {
    const double a = u(rng), b = u(rng), c = u(rng);
    const Mat3 R = so3_exp(a * Vec3::UnitX()) * so3_exp(b * Vec3::UnitY()) * so3_exp(c * Vec3::UnitZ());
    EXPECT_LT(angle_between(rot_xyz(a, b, c), R), 1e-12);
  }
}

TEST(Rotation, SkewIsTheCrossProduct) {
  std::mt19937_64 rng(6);
  for (int i = 0; i < 50; ++i) {
    const Vec3 v = random_rotation_vector(rng, 0.1, 10.0), u = random_rotation_vector(rng, 0.1, 10.0);
    EXPECT_LT((skew<double>(v) * u - v.cross(u)).norm(), 1e-12);
  }
}

// omega = J(a, b) dEuler: the angular velocity (outer frame) of R(Euler + t dEuler) at t = 0,
// omega = log(R(Euler + h dEuler) R(Euler)^T) / h, is linear in dEuler with Jacobian J.
TEST(Rotation, EulerRateMatrixMatchesFiniteDifferences) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> full(-kPi, kPi), half(-1.4, 1.4);
  for (int i = 0; i < 100; ++i) {
    const Vec3 abc(full(rng), half(rng), full(rng));
    const Mat3 R0 = rot_xyz(abc[0], abc[1], abc[2]);
    auto omega = [&](const Eigen::VectorXd& x) -> Eigen::VectorXd {
      const Vec3 e = abc + x;
      return so3_log(rot_xyz(e[0], e[1], e[2]) * R0.transpose());
    };
    const Eigen::MatrixXd Jn = numeric_jacobian(omega, Eigen::VectorXd::Zero(3), 1e-6);
    EXPECT_LT((Jn - euler_rate_matrix(abc[0], abc[1])).norm(), 1e-8) << abc.transpose();
  }
}

TEST(Rotation, QuaternionRotationJacobianMatchesFiniteDifferences) {
  std::mt19937_64 rng(8);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Quaterniond q(so3_exp(random_rotation_vector(rng, 0.0, kPi)));
    const Vec3 v = random_rotation_vector(rng, 1.0, 1000.0);
    const Eigen::Vector4d q0(q.x(), q.y(), q.z(), q.w());
    // R(q) v = v + 2w u x v + 2 u x (u x v), as a polynomial in the four coefficients.
    auto rotate = [&](const Eigen::VectorXd& c) -> Eigen::VectorXd {
      const Vec3 u = c.head<3>();
      return v + 2.0 * c[3] * u.cross(v) + 2.0 * u.cross(u.cross(v));
    };
    const Eigen::MatrixXd Jn = numeric_jacobian(rotate, q0, 1e-6);
    EXPECT_LT((Jn - quaternion_rotation_jacobian(q0.data(), v)).norm(), 1e-6 * v.norm());
    EXPECT_LT((rotate(q0) - q.toRotationMatrix() * v).norm(), 1e-11 * v.norm());
  }
}

// SO(3) exp/log and the quaternion rotation Jacobian (pdcal/rotation.hpp).
#include "pdcal/rotation.hpp"

namespace pdcal {

Mat3 so3_exp(const Vec3& w) {
  const double angle = w.norm();
  if (!(angle > 0)) return Mat3::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

Vec3 so3_log(const Mat3& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Matrix<double, 3, 4> quaternion_rotation_jacobian(const double* q_xyzw, const Vec3& v) {
  // R v = v + 2w u x v + 2 u x (u x v) for q = (u, w).
  const Vec3 u(q_xyzw[0], q_xyzw[1], q_xyzw[2]);
  const double w = q_xyzw[3];
  Eigen::Matrix<double, 3, 4> J;
  J.leftCols<3>() = -2.0 * w * skew<double>(v) +
                    2.0 * (u.dot(v) * Mat3::Identity() + u * v.transpose() - 2.0 * v * u.transpose());
  J.col(3) = 2.0 * u.cross(v);
  return J;
}

}  // namespace pdcal

// Rotations in one place: X-Y-Z Euler angles (R = Rot(x,a) Rot(y,b) Rot(z,c)), their rate
// matrix, the cross-product matrix and SO(3) exp/log (rotation vectors). The Euler and skew
// helpers are templated on the scalar so that Ceres Jets go through them.
#pragma once
#include <cmath>
#include "pdcal/common.hpp"

namespace pdcal {

// Rot(x,a) Rot(y,b) Rot(z,c).
template <class T>
Eigen::Matrix<T, 3, 3> rot_xyz(const T& a, const T& b, const T& c) {
  using std::cos;
  using std::sin;
  T ca = cos(a), sa = sin(a), cb = cos(b), sb = sin(b), cc = cos(c), sc = sin(c);
  Eigen::Matrix<T, 3, 3> R;
  R << cb * cc, -cb * sc, sb,
       ca * sc + sa * sb * cc, ca * cc - sa * sb * sc, -cb * sa,
       sa * sc - ca * sb * cc, sa * cc + ca * sb * sc, ca * cb;
  return R;
}

// X-Y-Z Euler angles (a, b, c) of R = rot_xyz(a, b, c), b in [-90, 90] degrees.
template <class T>
Eigen::Matrix<T, 3, 1> euler_xyz(const Eigen::Matrix<T, 3, 3>& R) {
  using std::asin;
  using std::atan2;
  T s = R(0, 2);
  if (s > T(1)) s = T(1);
  if (s < T(-1)) s = T(-1);
  return Eigen::Matrix<T, 3, 1>(atan2(-R(1, 2), R(2, 2)), asin(s), atan2(-R(0, 1), R(0, 0)));
}

// J(a, b) with omega = J d(a, b, c)/dt for R = rot_xyz(a, b, c), omega in the outer frame (paper Eq. 4).
template <class T>
Eigen::Matrix<T, 3, 3> euler_rate_matrix(const T& a, const T& b) {
  using std::cos;
  using std::sin;
  Eigen::Matrix<T, 3, 3> J;
  J << T(1), T(0), sin(b), T(0), cos(a), -sin(a) * cos(b), T(0), sin(a), cos(a) * cos(b);
  return J;
}

// [v]x: skew(v) * u = v x u.
template <class T>
Eigen::Matrix<T, 3, 3> skew(const Eigen::Matrix<T, 3, 1>& v) {
  Eigen::Matrix<T, 3, 3> S;
  S << T(0), -v[2], v[1], v[2], T(0), -v[0], -v[1], v[0], T(0);
  return S;
}

// SO(3) exp: the rotation by |w| about w / |w| (identity for w = 0).
// An angle difference wrapped into (-pi, pi] (rad).
inline double wrap_angle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

Mat3 so3_exp(const Vec3& w);

// SO(3) log: the rotation vector w, |w| in [0, pi], with so3_exp(w) = R.
Vec3 so3_log(const Mat3& R);

// d(R(q) v)/dq (3 x 4) for the unit quaternion q = [x y z w] (Eigen's coefficient order).
Eigen::Matrix<double, 3, 4> quaternion_rotation_jacobian(const double* q_xyzw, const Vec3& v);

}  // namespace pdcal

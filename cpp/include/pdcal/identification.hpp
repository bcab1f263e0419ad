// Identification of the geometric errors from laser-tracker measurements (paper Section 5,
// and past it): the paper's linear least squares (Eq. 36), iterated Gauss-Newton on the
// exact model, and a nonlinear bundle-style calibration on Ceres on the raw reflector points.
//
// CONTRACT written by the integrator before the implementation; the implementer may add
// members and functions but keeps these names and meanings (other areas code against them).
#pragma once
#include <array>
#include <string>
#include <vector>

#include "pdcal/calibration.hpp"
#include "pdcal/errormodel.hpp"
#include "pdcal/measurement.hpp"

namespace pdcal {

enum class IdentifyMethod {
  PaperLinear,  // one step of Eq. (36) with the paper's analytic Jacobian (the paper's method)
  Linear,       // weighted linear least squares iterated (Gauss-Newton on the exact model)
  Bundle,       // Ceres, reflector points, tracker pose as an SE(3) block (starts from Linear)
};
std::string to_string(IdentifyMethod m);
IdentifyMethod identify_method_from_string(const std::string& s);  // "paper-linear" | "linear" | "bundle"

// The laser tracker's point noise, one sigma on each coordinate: a + b * distance.
struct TrackerNoise {
  double a_mm = 0.015;         // 15 um
  double b_mm_per_m = 0.0005;  // 0.5 um/m
  double sigma(double distance_mm) const { return a_mm + b_mm_per_m * distance_mm / 1000.0; }
};

struct IdentifyOptions {
  StructuralModel model = StructuralModel::Paper;
  IdentifyMethod method = IdentifyMethod::Bundle;
  TrackerNoise noise;
  std::string robust_loss = "none";  // "none" | "huber" | "cauchy"
  double robust_scale = 3.0;         // in units of sigma
  double triangle_tolerance_mm = 0.5;
  bool drop_bad_triangles = false;
  int max_iterations = 50;
  double step_tolerance = 1e-10;  // Gauss-Newton: stop when the scaled step is below this
  // Identifiable set: by default from the QR analysis of the problem as posed; or the names
  // given here (the rest fixed at zero).
  std::vector<std::string> identify_only;
  int threads = 0;
};

// Identifies from a measurement table (rows of set "identify" only are used to identify;
// rows of set "verify" only to report the verification errors).
Calibration identify(const Mechanism& m, const MeasurementTable& table, const IdentifyOptions& o);


// ---- added by the implementation ------------------------------------------------------

// SHA-256 of bytes, as 64 lower-case hex digits (FIPS 180-4; no dependency).
std::string sha256_hex(const std::string& bytes);

// The column order in which plain QR finds the paper's redundant set (b1y, b2y, l2, l3,
// b3y, l6, l7, ty, y0): the paper's order with l4, l5 before l2, l3 and l8, l9 before l6, l7.
std::vector<int> paper_qr_order();

// The identification Jacobian of the problem as the bundle poses it, at one configuration:
// the 9 coordinates of the reflector points M1..M3 in the tracker frame
// (x_t = R_bt (P + R M_k) + t_bt, base_to_tracker = [R_bt, t_bt]) with respect to
// [rotation of base_to_tracker (left perturbation, 3), its translation (3), the 44 errors].
Eigen::Matrix<double, 9, 6 + kNumErrors> point_jacobian(const ExactSensitivity& s, const Mat3& layout,
                                                        const Eigen::Isometry3d& base_to_tracker);

// Angular sigma (rad, each axis) of the tool orientation from a reflector triangle with point
// sigma `sigma_mm` on each coordinate: sigma * sqrt(2) / |M2 - M3| (see identification.cpp).
double triangle_angle_sigma(const Mat3& layout, double sigma_mm);

namespace detail {
// The Ceres bundle adjustment (bundle.cpp), called by identify(); inputs validated there.
struct BundleConfig {
  Vec5 q = Vec5::Zero();
  Vec6 X0 = Vec6::Zero();          // start of forward kinematics
  std::vector<Mat3> repeats;       // raw reflector points (tracker frame) of the used repeats
};
struct BundleInput {
  const Mechanism* mechanism = nullptr;
  StructuralModel model = StructuralModel::Paper;
  Mat3 layout = Mat3::Zero();
  IdentifyOptions options;
  std::vector<BundleConfig> configs;  // identify set
  ErrorVector e0 = ErrorVector::Zero();  // start; entries not free are held at these values
  std::vector<int> free;                 // indices of the errors solved for
  Eigen::Isometry3d base_to_tracker0 = Eigen::Isometry3d::Identity();
};
struct BundleOutput {
  ErrorVector e = ErrorVector::Zero();
  Eigen::Isometry3d base_to_tracker = Eigen::Isometry3d::Identity();
  Eigen::MatrixXd covariance;    // over `free`, engine units
  Eigen::Matrix<double, 6, 6> pose_covariance = Eigen::Matrix<double, 6, 6>::Zero();  // tangent (rot, trans)
  Eigen::MatrixXd joint_covariance;  // [free errors, pose tangent (left rotation, translation)]
  SolverSummary summary;
};
BundleOutput run_bundle(const BundleInput& in);
}  // namespace detail

}  // namespace pdcal

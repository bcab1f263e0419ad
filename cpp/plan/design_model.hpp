// The measurement model behind the I index of `pdcal plan` (pdcal/design.hpp): the unknowns
// of the identification as the bundle poses it (the tracker pose and the errors it can tell
// apart), each candidate's whitened information from the tracker's noise model and the
// repeats, and the workspace weight that turns the covariance into the mean squared tool-pose
// error after calibration.
#pragma once
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/QR>
#include <cmath>

#include "pdcal/identification.hpp"
#include "pdcal/kinematics.hpp"
#include "pdcal/measurement.hpp"

namespace pdcal {

// How the campaign will be measured and what the error is averaged over.
struct DesignModel {
  StructuralModel model = StructuralModel::Paper;
  TrackerNoise noise;                      // sigma = a + b * distance, each coordinate
  int repeats = kDefaultRepeats;           // measurements per configuration (divide the covariance)
  Eigen::Isometry3d tracker_pose_in_base = default_tracker_pose();  // x_base = T x_tracker
  double lever_mm = 100.0;                 // orientation weighted into mm by this lever
  int workspace_n = 2000;                  // grid configurations the error is averaged over
  unsigned workspace_seed = 2;             // their seed
  int threads = 0;
};

// The unknowns: the 6 tracker-pose coordinates (rotation, translation; always first) and the
// errors (0-based, 44-error order) that are identifiable beside them, by plain QR of the
// point-level Jacobian of `poses` in the order [tracker pose, paper_reordered_names()].
std::vector<int> design_errors(const Mechanism& m, const MatrixXdR& poses, const DesignModel& d);
// Names of the p = 6 + errors.size() columns: tracker_rx, .._ry, .._rz, _tx, _ty, _tz, then error keys.
std::vector<std::string> design_column_names(const std::vector<int>& errors);

// Per candidate (poses N x 5 with their nominal IK rows [gamma, q] in `ik`), the 6 x p block J_c
// with J_c^T J_c = repeats * J9^T Sigma^-1 J9, J9 the Jacobian of the 9 reflector coordinates in
// the tracker frame (point_jacobian) with respect to the unknowns: a row-major (6N x p) matrix.
MatrixXdR design_blocks(const Mechanism& m, const MatrixXdR& poses, const MatrixXdR& ik,
                        const std::vector<int>& errors, const DesignModel& d);

// The workspace weights (p x p): the mean over d.workspace_n seeded grid configurations of
// Jp^T Jp and Jr^T Jr, [Jp; Jr] the first-order error of the tool pose (position mm, rotation
// vector rad) in the calibration's base frame, the frame the verification measures in: the
// errors through d tool / d e, the tracker pose through the registration it defines
// (x_cal = T_identified T_true^-1 x). W = position + lever^2 * orientation.
struct DesignWeights {
  Eigen::MatrixXd position, orientation, total;
};
DesignWeights design_weights(const Mechanism& m, const std::vector<int>& errors, const DesignModel& d);

// The parts of the design model that any mechanism shares (the reference's above, a described
// mechanism's in plan/described_plan.hpp):
// - the 6-row information block of one configuration: J (r x p, the whitened point Jacobian in the
//   unknowns, tracker pose first) times sqrt(repeats), compressed to R (6 x p) with R^T R = repeats
//   J^T J: r <= 6 rows are copied (zero-padded); more rows have rank 6 at most (a rigid body), and
//   the tracker pose's 6 columns, first, span their range, so R is the top of J's Householder QR.
//   (A template: the reference's 9-row J keeps its fixed-size QR.)
template <class Derived>
void information_block(const Eigen::MatrixBase<Derived>& J, int repeats, Eigen::Ref<MatrixXdR> block) {
  const double root_repeats = std::sqrt(static_cast<double>(repeats));
  block.setZero();
  if (J.rows() <= 6) {
    block.topRows(J.rows()) = J * root_repeats;
    return;
  }
  // J = Q [R6; 0] (Householder QR, the rows of R below the 6th zero to rounding), so R6^T R6 = J^T J.
  const Eigen::HouseholderQR<typename Derived::PlainObject> qr(J * root_repeats);
  block = qr.matrixQR().topRows(6).template triangularView<Eigen::Upper>();
}
// - the tracker pose's 6 columns (rotation, translation) of the tool's first-order position and
//   rotation-vector error in the calibration's base frame, at the tool position P (mm);
//   Rt = tracker_pose_in_base.linear().
Eigen::Matrix<double, 6, 6> tracker_pose_tool_columns(const Mat3& Rt, const Vec3& P);
// - the weights from the tool-error Jacobians of the workspace sample (each 6 x p: position rows,
//   rotation rows), summed in order (independent of the threads).
DesignWeights weights_from_tool_jacobians(const std::vector<Eigen::Matrix<double, 6, Eigen::Dynamic>>& jt,
                                          double lever_mm);

// The predicted mean error after calibration of a set (root of the workspace mean squared
// position error, mm, and orientation error, deg); NaN when the set does not determine the unknowns.
struct PredictedError {
  double position_mm = 0, orientation_deg = 0;
};
PredictedError predicted_error(const Eigen::Ref<const MatrixXdR>& blocks, const DesignWeights& w,
                               const std::vector<int>& set);

}  // namespace pdcal

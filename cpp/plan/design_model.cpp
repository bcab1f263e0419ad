#include "plan/design_model.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>

#include "calib/bundle.hpp"
#include "core/parallel.hpp"
#include "model/grid_sampling.hpp"
#include "pdcal/design.hpp"
#include "pdcal/identifiability.hpp"
#include "core/decompositions.hpp"

namespace pdcal {

namespace {

// The 9 x (6 + 44) point Jacobian of one configuration at the nominal machine, its rows
// whitened by each reflector's noise (TrackerNoise::whitening at its place in the tracker frame).
Eigen::Matrix<double, 9, 6 + kNumErrors> whitened_points(const Mechanism& m, const SensitivityModel& sens,
                                                         const Vec5& pose, const Vec6& ik_row, const DesignModel& d) {
  Vec6 X;
  X << pose, ik_row(0);
  const Vec5 q = ik_row.tail<5>();
  const ExactSensitivity s = sens(X, q);
  const Eigen::Isometry3d bt = d.tracker_pose_in_base.inverse();
  Eigen::Matrix<double, 9, 6 + kNumErrors> J = detail::point_jacobian(s, m.nominal().reflectors, bt);
  for (int k = 0; k < 3; ++k) {
    const Vec3 xt = bt * (s.P + s.R * m.nominal().reflectors.col(k));
    J.middleRows<3>(3 * k) = d.noise.whitening(xt) * J.middleRows<3>(3 * k);
  }
  return J;
}

// Columns [tracker pose, errors] of the 50-column point Jacobian.
std::vector<int> point_columns(const std::vector<int>& errors) {
  std::vector<int> cols{0, 1, 2, 3, 4, 5};
  for (int e : errors) cols.push_back(6 + e);
  return cols;
}

}  // namespace

std::vector<int> design_errors(const Mechanism& m, const MatrixXdR& poses, const DesignModel& d) {
  KinematicsOptions ko;
  ko.model = d.model;
  const MatrixXdR ik = Kinematics(m, ErrorVector::Zero(), ko).ik_batch(poses);
  std::vector<int> order{0, 1, 2, 3, 4, 5};
  std::vector<std::string> names{"tracker_rx", "tracker_ry", "tracker_rz", "tracker_tx", "tracker_ty", "tracker_tz"};
  const std::vector<std::string> all = error_names();
  for (int e : column_order_from_names(paper_reordered_names(), all)) {
    order.push_back(6 + e);
    names.push_back(all[e]);
  }
  Eigen::MatrixXd H(9 * poses.rows(), static_cast<Eigen::Index>(order.size()));
  const SensitivityModel sens(m.nominal(), ErrorVector::Zero(), d.model);
  for (Eigen::Index i = 0; i < poses.rows(); ++i) {
    const auto J = whitened_points(m, sens, poses.row(i).transpose(), ik.row(i).transpose(), d);
    for (std::size_t c = 0; c < order.size(); ++c) H.block(9 * i, static_cast<Eigen::Index>(c), 9, 1) = J.col(order[c]);
  }
  IdentifiabilityOptions io;
  io.scaling = ColumnScaling::Unit;
  const IdentifiabilityResult r = analyze_identifiability(H, names, io);
  std::vector<int> errors;
  for (int j : r.identifiable_indices)
    if (order[j] >= 6) errors.push_back(order[j] - 6);
  for (int j : r.redundant_indices)
    if (order[j] < 6) throw Error("plan: the tracker pose is not determined by the identifiability configurations");
  std::sort(errors.begin(), errors.end());
  return errors;
}

std::vector<std::string> design_column_names(const std::vector<int>& errors) {
  std::vector<std::string> n{"tracker_rx", "tracker_ry", "tracker_rz", "tracker_tx_mm", "tracker_ty_mm", "tracker_tz_mm"};
  for (int e : errors) n.push_back(error_key(e));
  return n;
}

MatrixXdR design_blocks(const Mechanism& m, const MatrixXdR& poses, const MatrixXdR& ik, const std::vector<int>& errors,
                        const DesignModel& d) {
  const std::vector<int> cols = point_columns(errors);
  const int p = static_cast<int>(cols.size());
  MatrixXdR blocks(6 * poses.rows(), p);
  const SensitivityModel sens(m.nominal(), ErrorVector::Zero(), d.model);
  parallel_for(static_cast<std::size_t>(poses.rows()), d.threads, [&](std::size_t i) {
    const auto Jall = whitened_points(m, sens, poses.row(i).transpose(), ik.row(i).transpose(), d);
    Eigen::Matrix<double, 9, Eigen::Dynamic> J9(9, p);
    for (int c = 0; c < p; ++c) J9.col(c) = Jall.col(cols[c]);
    information_block(J9, d.repeats, blocks.middleRows(6 * static_cast<Eigen::Index>(i), 6));
  });
  return blocks;
}

Eigen::Matrix<double, 6, 6> tracker_pose_tool_columns(const Mat3& Rt, const Vec3& P) {
  Eigen::Matrix<double, 6, 6> J = Eigen::Matrix<double, 6, 6>::Zero();
  J.block<3, 3>(0, 0) = -skew<double>(P) * Rt;
  J.block<3, 3>(0, 3) = Rt;
  J.block<3, 3>(3, 0) = Rt;
  return J;
}

DesignWeights weights_from_tool_jacobians(const std::vector<Eigen::Matrix<double, 6, Eigen::Dynamic>>& jt,
                                          double lever_mm) {
  const Eigen::Index p = jt.empty() ? 0 : jt.front().cols();
  DesignWeights w;
  w.position = Eigen::MatrixXd::Zero(p, p);
  w.orientation = Eigen::MatrixXd::Zero(p, p);
  for (const auto& J : jt) {  // in order: the sums do not depend on the threads
    w.position += J.topRows<3>().transpose() * J.topRows<3>();
    w.orientation += J.bottomRows<3>().transpose() * J.bottomRows<3>();
  }
  const double n = static_cast<double>(std::max<std::size_t>(jt.size(), 1));
  w.position /= n;
  w.orientation /= n;
  w.total = w.position + lever_mm * lever_mm * w.orientation;
  return w;
}

DesignWeights design_weights(const Mechanism& m, const std::vector<int>& errors, const DesignModel& d) {
  const int n_ws = static_cast<int>(std::min<std::uint64_t>(d.workspace_n, grid_size(m.nominal().grid)));
  const MatrixXdR poses = random_grid_poses(m, n_ws, d.workspace_seed);
  KinematicsOptions ko;
  ko.model = d.model;
  const MatrixXdR ik = Kinematics(m, ErrorVector::Zero(), ko).ik_batch(poses);
  const int k = static_cast<int>(errors.size()), p = 6 + k;
  const Mat3 Rt = d.tracker_pose_in_base.linear();  // R_bt^T
  std::vector<Eigen::Matrix<double, 6, Eigen::Dynamic>> jt(n_ws);
  const SensitivityModel sens(m.nominal(), ErrorVector::Zero(), d.model);
  parallel_for(static_cast<std::size_t>(n_ws), d.threads, [&](std::size_t i) {
    Vec6 X;
    X << poses.row(i).transpose(), ik(i, 0);
    const Vec5 q = ik.row(i).tail<5>().transpose();
    const ExactSensitivity s = sens(X, q);
    Eigen::Matrix<double, 6, Eigen::Dynamic>& J = jt[i];
    J.setZero(6, p);
    J.leftCols<6>() = tracker_pose_tool_columns(Rt, s.P);
    for (int c = 0; c < k; ++c) {
      J.block<3, 1>(0, 6 + c) = s.dtool.block<3, 1>(0, errors[c]);
      J.block<3, 1>(3, 6 + c) = s.dTheta.col(errors[c]);
    }
  });
  return weights_from_tool_jacobians(jt, d.lever_mm);
}

PredictedError predicted_error(const Eigen::Ref<const MatrixXdR>& blocks, const DesignWeights& w,
                               const std::vector<int>& set) {
  PredictedError e;
  e.position_mm = std::sqrt(i_index(blocks, w.position, set));
  e.orientation_deg = std::sqrt(i_index(blocks, w.orientation, set)) / kDeg;
  return e;
}

}  // namespace pdcal

// The residual statistics of a calibration (calib/residuals.hpp).
#include "calib/residuals.hpp"

#include <cmath>

namespace pdcal {
namespace detail {

void residuals_before(const Prepared& p, Calibration* cal) {
  const std::size_t N = p.cm.size();
  cal->before = make_pose_errors(p);
  cal->repeat_spread_mm.resize(N);
  for (std::size_t i = 0; i < N; ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    pose_error(measured_in_base(p.cm[i], p.T), p.nominal_tool[i], &cal->before.position_mm[k],
               &cal->before.orientation_deg[k], &cal->before.alpha_beta_deg[k]);
    cal->repeat_spread_mm[k] = p.cm[i].spread_mm;
  }
}

void residuals_after(const Prepared& p, const MethodResult& r, const MachineEval& fin, Calibration* cal) {
  const Mechanism& m = *p.mechanism;
  const Mat3& layout = m.nominal().reflectors;
  const int nid = p.nid();
  cal->after = make_pose_errors(p);
  for (std::size_t i = 0; i < p.cm.size(); ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    const Pose mp = model_pose(m, r.e, fin.X[i]);
    pose_error(measured_in_base(p.cm[i], r.T), mp, &cal->after.position_mm[k], &cal->after.orientation_deg[k],
               &cal->after.alpha_beta_deg[k]);
  }
  cal->point_residuals_mm.resize(3 * nid, 3);
  const Eigen::Isometry3d Tbt = r.T.inverse();
  double ss = 0;
  int np = 0;
  for (int j = 0; j < nid; ++j) {
    const int i = p.id[j];
    const Pose mp = model_pose(m, r.e, fin.X[i]);
    for (int c = 0; c < 3; ++c) {
      const Vec3 pred = Tbt * (mp.P + mp.R * layout.col(c));
      const Vec3 d = pred - p.cm[i].mean_points.col(c);
      cal->point_residuals_mm.row(3 * j + c) = d.transpose();
    }
    for (const Mat3& rep : p.repeats[i])
      for (int c = 0; c < 3; ++c) {
        if (!rep.col(c).allFinite()) continue;  // not observed
        ss += (Tbt * (mp.P + mp.R * layout.col(c)) - rep.col(c)).squaredNorm() / 3.0;
        ++np;
      }
  }
  cal->rms_point_residual_mm = np > 0 ? std::sqrt(ss / np) : 0.0;
}

}  // namespace detail
}  // namespace pdcal

// Gross outliers of the bundle (calib/bundle.hpp): normalised point residuals, and the solve
// that rejects the points beyond the chi (3 dof) threshold after a robust (Cauchy) solve.
#include <cmath>
#include <string>
#include <vector>

#include "calib/bundle.hpp"

namespace pdcal {
namespace detail {

std::vector<std::vector<Vec3>> normalised_residuals(const BundleInput& in, const BundleOutput& out) {
  KinematicsOptions ko;
  ko.model = in.model;
  ko.check_limits = false;
  const Kinematics kin(*in.mechanism, out.e, ko);
  std::vector<std::vector<Vec3>> res(in.configs.size());
  for (std::size_t j = 0; j < in.configs.size(); ++j) {
    const BundleConfig& c = in.configs[j];
    Kinematics::FkResult fk;
    const KinStatus st = kin.fk_solve(c.q, &c.X0, &fk);
    if (!st.ok()) throw Error("identify config " + std::to_string(c.config) + ": forward kinematics failed: " + st.message());
    Vec3 P;
    Mat3 R;
    tool_pose_in_base(kin.geometry(), fk.X.data(), &P, &R);
    for (std::size_t i = 0; i < c.repeats.size(); ++i) {
      const Mat3& rep = c.repeats[i];
      Vec3 r = Vec3::Constant(std::nan(""));
      for (int k = 0; k < 3; ++k) {
        if (!rep.col(k).allFinite()) continue;
        const Vec3 pred = out.base_to_tracker * (P + R * in.layout.col(k));
        r[k] = (point_whitening(in.options.noise, rep.col(k), c.sigma(i, k)) * (pred - rep.col(k))).norm();
      }
      res[j].push_back(r);
    }
  }
  return res;
}

namespace {

// Marks the points of *in beyond thr at `out` as not observed and lists them; returns how many.
int reject_beyond(const BundleOutput& out, double thr, BundleInput* in, std::vector<OutlierPoint>* outliers) {
  const std::vector<std::vector<Vec3>> res = normalised_residuals(*in, out);
  int n = 0;
  for (std::size_t j = 0; j < res.size(); ++j)
    for (std::size_t r = 0; r < res[j].size(); ++r)
      for (int k = 0; k < 3; ++k) {
        if (!(res[j][r][k] > thr)) continue;
        BundleConfig& c = in->configs[j];
        c.repeats[r].col(k).setConstant(std::nan(""));
        OutlierPoint o;
        o.config = c.config;
        o.repeat = r < c.repeat_ids.size() ? c.repeat_ids[r] : static_cast<int>(r);
        o.line = r < c.lines.size() ? c.lines[r] : 0;
        o.reflector = k + 1;
        o.sigmas = res[j][r][k];
        outliers->push_back(o);
        ++n;
      }
  return n;
}

double max_residual(const BundleInput& in, const BundleOutput& out) {
  double m = 0;
  for (const auto& cfg : normalised_residuals(in, out))
    for (const Vec3& r : cfg)
      for (int k = 0; k < 3; ++k)
        if (std::isfinite(r[k])) m = std::max(m, r[k]);
  return m;
}

}  // namespace

BundleOutput run_bundle_rejecting(BundleInput* in, std::vector<OutlierPoint>* outliers) {
  const double thr = outlier_threshold(in->options.outlier_p);
  BundleOutput out = run_bundle(*in);
  if (max_residual(*in, out) <= thr) return out;  // clean: the plain solution stands
  BundleInput robust = *in;
  robust.options.robust_loss = "cauchy";
  robust.options.robust_scale = 1.0;  // sigmas: a point at the threshold weighs 1/(1 + 5.5^2) of an inlier
  const BundleOutput rob = run_bundle(robust);
  reject_beyond(rob, thr, in, outliers);
  out = run_bundle(*in);
  if (reject_beyond(out, thr, in, outliers) > 0) out = run_bundle(*in);  // once more for new ones
  return out;
}

}  // namespace detail
}  // namespace pdcal

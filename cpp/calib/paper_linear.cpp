// The paper's method: one step of Eq. (36), dE = (J^T J)^-1 J^T dX, with the paper's Jacobian
// at nominal (joint-axes model: the exact Jacobian at nominal) and Euler-angle differences.
#include <vector>

#include "calib/covariance.hpp"
#include "calib/gauge.hpp"
#include "calib/methods.hpp"
#include "core/parallel.hpp"

namespace pdcal {
namespace detail {

namespace {

// The stacked rows at nominal: Jacobian H, residual r (measured - nominal) and sigma sd.
struct Rows {
  Eigen::MatrixXd H;
  Eigen::VectorXd r, sd;
};
Rows nominal_rows(const Prepared& p, bool paper_jac) {
  const IdentifyOptions& o = *p.options;
  const Nominal& n = p.mechanism->nominal();
  const int nid = p.nid();
  const Geometry g0 = make_geometry(n, ErrorVector::Zero());
  Rows w{Eigen::MatrixXd(6 * nid, kNumErrors), Eigen::VectorXd(6 * nid), Eigen::VectorXd(6 * nid)};
  std::vector<ExactSensitivity> sens(paper_jac ? 0 : nid);
  parallel_for(static_cast<std::size_t>(nid), o.threads, [&](std::size_t j) {
    if (!paper_jac) sens[j] = exact_sensitivity(n, ErrorVector::Zero(), p.Xid[j], p.cm[p.id[j]].q, o.model);
  });
  for (int j = 0; j < nid; ++j) {
    const ConfigMeasurement& c = p.cm[p.id[j]];
    w.H.block(6 * j, 0, 6, kNumErrors) =
        paper_jac ? Eigen::MatrixXd(paper_identification_jacobian(g0, p.Xid[j], c.q)) : Eigen::MatrixXd(sens[j].dtool);
    const Pose& nt = p.nominal_tool[p.id[j]];
    w.r.segment<3>(6 * j) = p.meas[j].P - nt.P;
    w.r.segment<3>(6 * j + 3) = euler_xyz<double>(p.meas[j].R) - euler_xyz<double>(nt.R);
    w.sd.segment<3>(6 * j).setConstant(p.sig[j].first);
    w.sd.segment<3>(6 * j + 3).setConstant(p.sig[j].second);
  }
  return w;
}

}  // namespace

MethodResult identify_paper_linear(const Prepared& p) {
  const IdentifyOptions& o = *p.options;
  const int nid = p.nid();
  const bool paper_jac = o.model == StructuralModel::Paper;
  const Rows w = nominal_rows(p, paper_jac);
  MethodResult res;
  res.T = p.T;
  res.summary.method = to_string(o.method);
  const std::vector<int> sred =
      structural_redundant(*p.mechanism, o.model, paper_jac ? Level::PosePaper : Level::PoseExact, p.order);
  res.free = choose_free(w.H, p.order, 0, sred, o, nid, {}, &res.rank);
  Eigen::MatrixXd Jf(6 * nid, res.free.size());
  for (std::size_t c = 0; c < res.free.size(); ++c) Jf.col(static_cast<Eigen::Index>(c)) = w.H.col(res.free[c]);
  Eigen::MatrixXd inv;
  const Eigen::VectorXd x = least_squares(Jf, w.r, &inv);
  for (std::size_t c = 0; c < res.free.size(); ++c) res.e[res.free[c]] = x[static_cast<Eigen::Index>(c)];
  // Covariance of this (unweighted) estimator under the noise model: sandwich formula.
  const Eigen::MatrixXd JtS = Jf.transpose() * w.sd.cwiseAbs2().asDiagonal();
  res.cov = inv * (JtS * Jf) * inv;
  SolverSummary& sum = res.summary;
  sum.iterations = 1;
  sum.initial_cost = 0.5 * w.r.cwiseQuotient(w.sd).squaredNorm();
  sum.final_cost = 0.5 * (w.r - Jf * x).cwiseQuotient(w.sd).squaredNorm();
  sum.termination = "ONE_STEP";
  sum.converged = true;
  return res;
}

}  // namespace detail
}  // namespace pdcal

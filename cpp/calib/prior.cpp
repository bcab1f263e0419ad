// Manufacturing tolerances as a prior (pdcal/identification.hpp, calib/prior.hpp; the
// tolerances file and the parameter set's names: tolerances.cpp): the prior's residual blocks of the bundle (one per
// free error with a tolerance: (e - mean) / sigma), the physical parameter set, and what the
// calibration reports beside it: the well-determined combinations (eigenvectors of the
// covariance in units of the tolerances) and the errors beyond tolerance with 95 % confidence.
#include "calib/prior.hpp"

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/decompositions.hpp"

namespace pdcal {

namespace detail {

namespace {

// (e_k - mean) / sigma on one entry of a parameter block.
class PriorCost final : public ceres::CostFunction {
 public:
  PriorCost(int block_size, int k, double mean, double sigma) : k_(k), mean_(mean), inv_sigma_(1.0 / sigma) {
    set_num_residuals(1);
    mutable_parameter_block_sizes()->push_back(block_size);
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    residuals[0] = (parameters[0][k_] - mean_) * inv_sigma_;
    if (jacobians && jacobians[0]) {
      const int n = parameter_block_sizes()[0];
      std::fill(jacobians[0], jacobians[0] + n, 0.0);
      jacobians[0][k_] = inv_sigma_;
    }
    return true;
  }

 private:
  int k_;
  double mean_, inv_sigma_;
};

}  // namespace

int add_prior_blocks(const ErrorPrior& prior, const std::vector<int>& free, const PriorBlock* blocks, int n_blocks,
                     ceres::Problem* problem) {
  int n = 0;
  for (int f : free) {
    if (!(prior.sigma[f] > 0)) continue;
    for (int b = 0; b < n_blocks; ++b) {
      const int k = f - blocks[b].start;
      if (k < 0 || k >= blocks[b].size) continue;
      problem->AddResidualBlock(new PriorCost(blocks[b].size, k, prior.mean[f], prior.sigma[f]), nullptr,
                                blocks[b].data);
      ++n;
    }
  }
  return n;
}

std::vector<int> prior_free(const ErrorPrior& prior, const IdentifyOptions& o, const std::vector<int>& free) {
  std::vector<int> out = free;
  const std::vector<int> held = effective_fit(o.fit, o.method) == ParameterSet::Physical && o.model == StructuralModel::Paper
                                    ? paper_model_only_errors()
                                    : std::vector<int>{};
  for (int i = 0; i < err::x0; ++i)
    if (prior.sigma[i] > 0 && std::find(held.begin(), held.end(), i) == held.end()) out.push_back(i);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

ErrorVector tolerance_sizes(const ErrorPrior& prior) {
  const IdentifiabilityOptions io;
  ErrorVector d;
  for (int i = 0; i < kNumErrors; ++i)
    d[i] = prior.sigma[i] > 0 ? prior.sigma[i]
                              : (error_table()[i].angle ? io.expected_angle_deg * kDeg : io.expected_length_mm);
  return d;
}

int scaled_rank(const Eigen::MatrixXd& H, const ErrorVector& sizes) {
  IdentifiabilityOptions io;
  io.scaling = ColumnScaling::Expected;
  std::vector<std::string> names;
  for (int k = 0; k < 6; ++k) {
    names.push_back("pose" + std::to_string(k));
    io.expected_sizes.push_back(k < 3 ? io.expected_angle_deg * kDeg : io.expected_length_mm);
  }
  for (int i = 0; i < kNumErrors; ++i) {
    names.push_back(error_table()[i].name);
    io.expected_sizes.push_back(sizes[i]);
  }
  return analyze_identifiability(H, names, io).svd_rank;
}

namespace {

std::string term_text(const std::vector<std::pair<std::string, double>>& terms) {
  std::string s;
  for (const auto& [name, c] : terms) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%s%.2f %s", s.empty() ? (c < 0 ? "-" : "") : (c < 0 ? " - " : " + "),
                  std::fabs(c), name.c_str());
    s += buf;
  }
  return s;
}

}  // namespace

std::vector<ErrorCombination> error_combinations(const Calibration& cal, const ErrorVector& sizes) {
  const std::vector<int>& idx = cal.identified_indices;
  const Eigen::Index n = static_cast<Eigen::Index>(idx.size());
  std::vector<ErrorCombination> out;
  if (n == 0 || cal.covariance.rows() != n) return out;
  Eigen::VectorXd d(n);
  for (Eigen::Index a = 0; a < n; ++a) d[a] = sizes[idx[static_cast<std::size_t>(a)]];
  const Eigen::MatrixXd Cs = d.cwiseInverse().asDiagonal() * cal.covariance * d.cwiseInverse().asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Cs);
  for (Eigen::Index c = 0; c < n; ++c) {  // ascending eigenvalues: best determined first
    Eigen::VectorXd v = es.eigenvectors().col(c);
    Eigen::Index imax;
    v.cwiseAbs().maxCoeff(&imax);
    if (v[imax] < 0) v = -v;
    std::vector<Eigen::Index> order(static_cast<std::size_t>(n));
    for (Eigen::Index a = 0; a < n; ++a) order[static_cast<std::size_t>(a)] = a;
    std::sort(order.begin(), order.end(), [&](Eigen::Index a, Eigen::Index b) { return std::fabs(v[a]) > std::fabs(v[b]); });
    ErrorCombination ec;
    ec.sigma = std::sqrt(std::max(0.0, es.eigenvalues()[c]));
    for (std::size_t t = 0; t < order.size() && t < 4; ++t) {
      if (t > 0 && std::fabs(v[order[t]]) < 0.1) break;
      ec.terms.push_back({error_table()[idx[static_cast<std::size_t>(order[t])]].name, v[order[t]]});
    }
    ec.text = term_text(ec.terms);
    out.push_back(ec);
  }
  return out;
}

std::vector<ToleranceFlag> tolerance_check(const Calibration& cal, const ErrorVector& sizes) {
  std::vector<ToleranceFlag> out;
  for (int i : cal.identified_indices) {
    if (i >= err::x0) continue;  // the base frame is where the tracker put it, not a part
    const double lo = std::fabs(cal.errors[i]) - kZ95 * cal.stddev[i];
    if (lo > sizes[i]) out.push_back({i, cal.errors[i], cal.stddev[i], sizes[i]});
  }
  return out;
}

}  // namespace detail
}  // namespace pdcal

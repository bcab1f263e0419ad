// The observability indices (planning.hpp): their names, their formulas on the nonzero
// singular values, the ranking of set scores, and the reference score of a set by a full SVD.
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "pdcal/planning.hpp"
#include "plan/blocks.hpp"
#include "core/decompositions.hpp"

namespace pdcal {

using detail::kInf;
using detail::kNaN;

std::string to_string(ObservabilityIndex index) {
  switch (index) {
    case ObservabilityIndex::OT: return "OT";
    case ObservabilityIndex::O1: return "O1";
    case ObservabilityIndex::O2: return "O2";
    case ObservabilityIndex::O3: return "O3";
    case ObservabilityIndex::O4: return "O4";
    case ObservabilityIndex::O5: return "O5";
    case ObservabilityIndex::I: return "I";
  }
  return "?";
}

std::string to_string(PlanMethod method) {
  switch (method) {
    case PlanMethod::SFFS: return "SFFS";
    case PlanMethod::Greedy: return "Greedy";
    case PlanMethod::Exchange: return "Exchange";
  }
  return "?";
}

ObservabilityIndex observability_index_from_string(const std::string& name) {
  for (auto i : {ObservabilityIndex::OT, ObservabilityIndex::O1, ObservabilityIndex::O2,
                 ObservabilityIndex::O3, ObservabilityIndex::O4, ObservabilityIndex::O5, ObservabilityIndex::I})
    if (to_string(i) == name) return i;
  throw Error("unknown observability index '" + name + "' (expected OT, O1, O2, O3, O4, O5 or I)");
}

PlanMethod plan_method_from_string(const std::string& name) {
  for (auto m : {PlanMethod::SFFS, PlanMethod::Greedy, PlanMethod::Exchange})
    if (to_string(m) == name) return m;
  throw Error("unknown planning method '" + name + "' (expected SFFS, Greedy or Exchange)");
}

std::string to_string(PlanScaling scaling) {
  switch (scaling) {
    case PlanScaling::None: return "none";
    case PlanScaling::Rms: return "rms";
    case PlanScaling::Expected: return "expected";
  }
  return "?";
}

PlanScaling plan_scaling_from_string(const std::string& name) {
  for (auto s : {PlanScaling::None, PlanScaling::Rms, PlanScaling::Expected})
    if (to_string(s) == name) return s;
  throw Error("scaling: unknown column scaling '" + name +
              "' (expected none, rms (1/RMS per configuration) or expected (0.2 mm, 0.02 deg))");
}

bool minimised(ObservabilityIndex index) { return index == ObservabilityIndex::OT || index == ObservabilityIndex::I; }

// The index formulas, on the nonzero singular values only.
double observability(const Eigen::VectorXd& singular_values, ObservabilityIndex index, double tol) {
  if (singular_values.size() == 0) return kNaN;
  const double smax = singular_values.maxCoeff();
  if (!(smax > 0.0) || !std::isfinite(smax)) return kNaN;
  double smin = kInf, log_sum = 0.0, inv_sum = 0.0;
  int s = 0;
  for (Eigen::Index i = 0; i < singular_values.size(); ++i) {
    const double v = singular_values(i);
    if (!(v > tol * smax)) continue;
    ++s;
    smin = std::min(smin, v);
    log_sum += std::log(v);
    inv_sum += 1.0 / v;
  }
  switch (index) {
    case ObservabilityIndex::OT: return smax / smin;
    case ObservabilityIndex::O1: return std::exp(log_sum / s);
    case ObservabilityIndex::O2: return smin / smax;
    case ObservabilityIndex::O3: return smin;
    case ObservabilityIndex::O4: return smin * smin / smax;
    case ObservabilityIndex::O5: return 1.0 / inv_sum;
    case ObservabilityIndex::I: return kNaN;
  }
  return kNaN;
}

SetScore score_from_singular_values(const Eigen::VectorXd& singular_values, ObservabilityIndex index,
                                    double tol) {
  SetScore s;
  if (singular_values.size() == 0) return s;
  const double smax = singular_values.maxCoeff();
  if (!(smax > 0.0) || !std::isfinite(smax)) return s;
  s.rank = static_cast<int>((singular_values.array() > tol * smax).count());
  s.value = observability(singular_values, index, tol);
  return s;
}

bool better(const SetScore& a, const SetScore& b, ObservabilityIndex index) {
  if (a.rank != b.rank) return a.rank > b.rank;
  if (std::isnan(a.value)) return false;
  if (std::isnan(b.value)) return true;
  return minimised(index) ? a.value < b.value : a.value > b.value;
}

SetScore set_score_svd(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set,
                       ObservabilityIndex index, double tol) {
  const detail::BlocksView v = detail::view_of(blocks);
  detail::check_indices(set, v.n_candidates, "set");
  if (set.empty()) return SetScore{};
  const Eigen::MatrixXd H = detail::stack(v, set);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(H);
  return score_from_singular_values(svd.singularValues(), index, tol);
}

double set_observability_svd(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set,
                             ObservabilityIndex index, double tol) {
  return set_score_svd(blocks, set, index, tol).value;
}

}  // namespace pdcal

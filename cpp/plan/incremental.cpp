// The exact incremental evaluator (incremental.hpp).
#include "plan/incremental.hpp"

#include "core/decompositions.hpp"

namespace pdcal {

IncrementalScorer::IncrementalScorer(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set,
                                     double tol)
    : data_(blocks.data()),
      stride_(blocks.outerStride()),
      n_candidates_(static_cast<int>(blocks.rows() / 6)),
      k_(static_cast<int>(blocks.cols())),
      rank_(0),
      tol_(tol),
      lambda_(Eigen::VectorXd::Zero(blocks.cols())),
      V_(Eigen::MatrixXd::Identity(blocks.cols(), blocks.cols())) {
  detail::check_indices(set, n_candidates_, "set");
  if (set.empty()) return;
  const Eigen::MatrixXd H = detail::stack(detail::view_of(blocks), set);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(H, Eigen::ComputeFullV);
  const Eigen::VectorXd& sv = svd.singularValues();
  V_ = svd.matrixV();
  const double smax = sv.size() ? sv(0) : 0.0;
  while (rank_ < sv.size() && smax > 0.0 && sv(rank_) > tol * smax) ++rank_;
  for (int j = 0; j < rank_; ++j) lambda_(j) = sv(j) * sv(j);  // the rest stays exactly zero
}

Eigen::VectorXd IncrementalScorer::singular_values_with(int candidate) const {
  if (candidate < 0 || candidate >= n_candidates_)
    throw Error("planning: candidate index " + std::to_string(candidate) + " outside [0, " +
                std::to_string(n_candidates_) + ")");
  return PlanningInternals::singular_values_with(*this, candidate);
}

SetScore IncrementalScorer::score_with(int candidate, ObservabilityIndex index) const {
  return score_from_singular_values(singular_values_with(candidate), index, tol_);
}

}  // namespace pdcal

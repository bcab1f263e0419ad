// The searches' skeleton (SFFS, greedy forward selection, exchange) on any set criterion:
// a set's score, the ranking rule and the best addition. planning.cpp runs it on the
// observability indices, design.cpp on the I index.
#pragma once
#include <functional>
#include <vector>

#include "pdcal/planning.hpp"

namespace pdcal::detail {

// The best addition found by an AddFn, and its counts.
struct AddOutcome {
  int candidate = -1;
  SetScore score;
  long long exact = 0;
  long long pruned = 0;
};

// Best addition to `set` among candidates not excluded (strictly better than *incumbent
// when given; ties go to the lowest candidate index).
using AddFn = std::function<AddOutcome(const std::vector<int>& set, const std::vector<char>& excluded,
                                       const SetScore* incumbent)>;

// What a search ranks sets by.
struct SearchCriterion {
  std::function<SetScore(const std::vector<int>& set)> score;         // the set's exact score
  std::function<bool(const SetScore& a, const SetScore& b)> better;   // a strictly better than b
  std::function<double(const SetScore& s)> shown;                     // the value in the history
  std::function<bool(const std::vector<int>& set)> stop;              // optional: end the search at this set
};

// The observability-index additions of plan_configurations (incremental, pruned by bounds)
// and of plan_configurations_naive (a full SVD per candidate), for `index`.
AddOutcome index_addition(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set,
                          const std::vector<char>& excluded, const SetScore* incumbent, ObservabilityIndex index,
                          const PlanOptions& opt);
AddOutcome index_addition_naive(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set,
                                const std::vector<char>& excluded, const SetScore* incumbent,
                                ObservabilityIndex index, const PlanOptions& opt);

// lambda_min(A) < mu for the symmetric A (its lower triangle is read), decided by the breakdown of
// the Cholesky factorisation of A - mu I: the pruning test of the fast OT/O2/O3/O4 search.
bool min_eigenvalue_below(const Eigen::MatrixXd& A, double mu);

// Checks the blocks and options (throws Error naming what is wrong).
void validate_search(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt);
// The search of opt.method on the criterion, additions by `add`; validates first.
PlanResult run_search(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt,
                      const SearchCriterion& criterion, const AddFn& add);

}  // namespace pdcal::detail

// The searches on the observability indices (planning.hpp): the skeleton of search.hpp with the
// pruned best addition (exact_pass.hpp), on O1 at full rank the lazy search (lazy_greedy.hpp),
// or the reference addition by a full SVD per candidate.
#include "pdcal/planning.hpp"

#include <Eigen/SVD>
#include <memory>

#include "core/parallel.hpp"
#include "pdcal/design.hpp"
#include "plan/blocks.hpp"
#include "plan/bounds.hpp"
#include "plan/exact_pass.hpp"
#include "plan/incremental.hpp"
#include "plan/lazy_greedy.hpp"
#include "plan/search.hpp"
#include "core/decompositions.hpp"

namespace pdcal {

namespace {

using detail::AddFn;
using detail::AddOutcome;
using detail::SearchCriterion;

// The observability index as a search criterion (full SVD of the stacked set).
SearchCriterion index_criterion(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt) {
  SearchCriterion c;
  c.score = [&blocks, &opt](const std::vector<int>& s) { return set_score_svd(blocks, s, opt.index, opt.rank_tol); };
  c.better = [&opt](const SetScore& a, const SetScore& b) { return pdcal::better(a, b, opt.index); };
  c.shown = [](const SetScore& s) { return s.value; };
  return c;
}

}  // namespace

detail::AddOutcome detail::index_addition(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set,
                                          const std::vector<char>& excluded, const SetScore* incumbent,
                                          ObservabilityIndex index, const PlanOptions& opt) {
  const IncrementalScorer sc(blocks, set, opt.rank_tol);
  return detail::best_addition(sc, detail::bound_setup(sc, index, !opt.exact_search), excluded, index, incumbent,
                               opt.threads);
}

detail::AddOutcome detail::index_addition_naive(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set,
                                                const std::vector<char>& excluded, const SetScore* incumbent,
                                                ObservabilityIndex index, const PlanOptions& opt) {
  const detail::BlocksView v = detail::view_of(blocks);
  const int N = v.n_candidates;
  std::vector<SetScore> scores(N);
  parallel_for(static_cast<std::size_t>(N), opt.threads, [&](std::size_t c) {
    if (excluded[c]) return;
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(detail::stack(v, set, static_cast<int>(c)));
    scores[c] = score_from_singular_values(svd.singularValues(), index, opt.rank_tol);
  });
  AddOutcome out;
  for (int c = 0; c < N; ++c) {
    if (excluded[c]) continue;
    ++out.exact;
    const bool take = out.candidate < 0 ? (!incumbent || better(scores[c], *incumbent, index))
                                        : better(scores[c], out.score, index);
    if (take) {
      out.candidate = c;
      out.score = scores[c];
    }
  }
  return out;
}

PlanResult plan_configurations(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt) {
  if (opt.index == ObservabilityIndex::I) return plan_i_optimal(blocks, opt);
  AddFn add = [&](const std::vector<int>& set, const std::vector<char>& excluded, const SetScore* incumbent) {
    return detail::index_addition(blocks, set, excluded, incumbent, opt.index, opt);
  };
  const bool probe_index = opt.index == ObservabilityIndex::OT || opt.index == ObservabilityIndex::O2 ||
                           opt.index == ObservabilityIndex::O3 || opt.index == ObservabilityIndex::O4;
  if (probe_index && !opt.exact_search) {
    // The seeds of best_addition, carried from one addition to the next.
    auto seeds = std::make_shared<std::vector<int>>();
    add = [&blocks, &opt, seeds](const std::vector<int>& set, const std::vector<char>& excluded,
                                 const SetScore* incumbent) {
      const IncrementalScorer sc(blocks, set, opt.rank_tol);
      return detail::best_addition(sc, detail::bound_setup(sc, opt.index, true), excluded, opt.index, incumbent,
                                   opt.threads, seeds.get());
    };
  }
  if (opt.index == ObservabilityIndex::O1 && !opt.exact_search) {
    auto lazy = std::make_shared<detail::LazyLogdet>(blocks, opt);
    add = [&blocks, &opt, lazy](const std::vector<int>& set, const std::vector<char>& excluded,
                                const SetScore* incumbent) {
      const IncrementalScorer sc(blocks, set, opt.rank_tol);
      return lazy->addition(sc, set, excluded, incumbent);
    };
  }
  return detail::run_search(blocks, opt, index_criterion(blocks, opt), add);
}

PlanResult plan_configurations_naive(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt) {
  if (opt.index == ObservabilityIndex::I) return plan_i_optimal_naive(blocks, opt);
  AddFn add = [&](const std::vector<int>& set, const std::vector<char>& excluded, const SetScore* incumbent) {
    return detail::index_addition_naive(blocks, set, excluded, incumbent, opt.index, opt);
  };
  return detail::run_search(blocks, opt, index_criterion(blocks, opt), add);
}

}  // namespace pdcal

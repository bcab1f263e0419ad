// I-optimal planning (the incremental search) and the continuous relaxation with its
// certificate. Notation as in pdcal/design.hpp: blocks J_c (6 x p), M(S) = sum J_c^T J_c,
// A = M^-1, B = A W A, I(S) = trace(W A).
//
// Incremental I at full rank: every candidate's gain trace(G_c^-1 Q_c) from the state of
// plan/gain_state.hpp, kept across set changes by low-rank updates.
#include "pdcal/design.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/parallel.hpp"
#include "plan/blocks.hpp"
#include "plan/gain_state.hpp"
#include "plan/search.hpp"
#include "core/decompositions.hpp"

namespace pdcal {

namespace {

using detail::kNaN;
// Candidates whose incremental gain is within this fraction of I(S) of the best are re-scored
// exactly (covers the rounding of the incremental values).
constexpr double kShortlistSlack = 1e-9;
// A set is taken as of full rank without an SVD when M(S)'s Cholesky pivots^2 all exceed this
// fraction of its largest diagonal entry (singular values above 1e-6 of the largest, far
// above the rank tolerance).
constexpr double kClearRank = 1e-12;

using Blocks = Eigen::Ref<const MatrixXdR>;
using detail::AddOutcome;

int candidates_of(const Blocks& b) { return static_cast<int>(b.rows() / 6); }
int columns_of(const Blocks& b) { return static_cast<int>(b.cols()); }

void check_set(const Blocks& blocks, const std::vector<int>& set) {
  for (int c : set)
    if (c < 0 || c >= candidates_of(blocks))
      throw Error("design: candidate index " + std::to_string(c) + " outside [0, " +
                  std::to_string(candidates_of(blocks)) + ")");
}

void check_weight(const Blocks& blocks, const Eigen::MatrixXd& w) {
  if (w.rows() != blocks.cols() || w.cols() != blocks.cols())
    throw Error("design: the weight W is " + std::to_string(w.rows()) + " x " + std::to_string(w.cols()) +
                ", expected " + std::to_string(blocks.cols()) + " x " + std::to_string(blocks.cols()) +
                " (one row and column per column of the blocks)");
  if (!w.allFinite()) throw Error("design: the weight W holds a non-finite value");
}

// The I criterion: rank first, then I at full rank, O1 below it.
struct ICriterion {
  const Blocks& blocks;
  const PlanOptions& opt;
  int p;
  // Full rank and I when the Cholesky factor of M(S) is well away from singular (every
  // pivot^2 above kClearRank of the largest diagonal entry); else the SVD's rank and O1.
  SetScore score(const std::vector<int>& set) const {
    if (static_cast<int>(set.size()) * 6 >= p) {
      const Eigen::MatrixXd M = detail::information_matrix(blocks, set);
      const Eigen::LLT<Eigen::MatrixXd> llt(M);
      if (llt.info() == Eigen::Success &&
          llt.matrixLLT().diagonal().array().square().minCoeff() > kClearRank * M.diagonal().maxCoeff())
        return SetScore{p, llt.solve(opt.weight).trace()};
    }
    SetScore s = set_score_svd(blocks, set, ObservabilityIndex::O1, opt.rank_tol);
    if (s.rank == p) s.value = i_index(blocks, opt.weight, set);
    return s;
  }
  bool better(const SetScore& a, const SetScore& b) const {
    if (a.rank != b.rank) return a.rank > b.rank;
    if (std::isnan(a.value)) return false;
    if (std::isnan(b.value)) return true;
    return a.rank == p ? a.value < b.value : a.value > b.value;
  }
  double shown(const SetScore& s) const { return s.rank == p ? s.value : kNaN; }
  detail::SearchCriterion search() const {
    detail::SearchCriterion c;
    c.score = [this](const std::vector<int>& s) { return score(s); };
    c.better = [this](const SetScore& a, const SetScore& b) { return better(a, b); };
    c.shown = [this](const SetScore& s) { return shown(s); };
    return c;
  }
};

// The best of `candidates` (in increasing order) for set + c by the criterion, strictly better
// than *incumbent when given; ties go to the lowest index.
AddOutcome best_of(const ICriterion& crit, const std::vector<int>& set, const std::vector<int>& candidates,
                   const SetScore* incumbent, int threads) {
  std::vector<SetScore> scores(candidates.size());
  parallel_for(candidates.size(), threads, [&](std::size_t i) {
    std::vector<int> s = set;
    s.push_back(candidates[i]);
    scores[i] = crit.score(s);
  });
  AddOutcome out;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    ++out.exact;
    const bool take = out.candidate < 0 ? (!incumbent || crit.better(scores[i], *incumbent))
                                        : crit.better(scores[i], out.score);
    if (take) {
      out.candidate = candidates[i];
      out.score = scores[i];
    }
  }
  return out;
}

// Below full rank: the O1 addition (fast or naive), held against the incumbent on the criterion.
AddOutcome deficient_addition(const ICriterion& crit, const std::vector<int>& set, const std::vector<char>& excluded,
                              const SetScore* incumbent, bool naive) {
  AddOutcome a = naive ? detail::index_addition_naive(crit.blocks, set, excluded, nullptr, ObservabilityIndex::O1,
                                                      crit.opt)
                       : detail::index_addition(crit.blocks, set, excluded, nullptr, ObservabilityIndex::O1, crit.opt);
  if (a.candidate < 0) return a;
  std::vector<int> s = set;
  s.push_back(a.candidate);
  a.score = crit.score(s);
  if (incumbent && !crit.better(a.score, *incumbent)) a.candidate = -1;
  return a;
}

// The fast addition at full rank: every candidate's gain from the state, the few best re-scored.
AddOutcome full_rank_addition(const ICriterion& crit, detail::GainState& state, const std::vector<int>& set,
                              const std::vector<char>& excluded, const SetScore* incumbent) {
  if (!state.sync(set)) return deficient_addition(crit, set, excluded, incumbent, false);
  const std::vector<double>& g = state.i_gains();
  double best = -std::numeric_limits<double>::infinity();
  long long open = 0;
  for (std::size_t c = 0; c < g.size(); ++c)
    if (!excluded[c]) {
      ++open;
      if (g[c] > best) best = g[c];
    }
  const double floor = best - kShortlistSlack * std::abs(state.i_value());
  std::vector<int> shortlist;
  for (std::size_t c = 0; c < g.size(); ++c)
    if (!excluded[c] && (g[c] >= floor || std::isnan(g[c]))) shortlist.push_back(static_cast<int>(c));
  AddOutcome out = best_of(crit, set, shortlist, incumbent, crit.opt.threads);
  out.pruned = open - out.exact;
  return out;
}

PlanResult run_i_search(const Blocks& blocks, const PlanOptions& opt, bool naive,
                        const std::function<bool(const std::vector<int>&)>& stop) {
  detail::validate_search(blocks, opt);
  check_weight(blocks, opt.weight);
  const ICriterion crit{blocks, opt, columns_of(blocks)};
  detail::SearchCriterion sc = crit.search();
  sc.stop = stop;
  detail::GainState state(blocks, &opt.weight, opt.threads);
  detail::AddFn add = [&](const std::vector<int>& set, const std::vector<char>& excluded,
                          const SetScore* incumbent) {
    const int rank = set.empty() ? 0 : crit.score(set).rank;
    if (rank < crit.p) return deficient_addition(crit, set, excluded, incumbent, naive);
    if (!naive) return full_rank_addition(crit, state, set, excluded, incumbent);
    std::vector<int> open;
    for (std::size_t c = 0; c < excluded.size(); ++c)
      if (!excluded[c]) open.push_back(static_cast<int>(c));
    return best_of(crit, set, open, incumbent, opt.threads);
  };
  return detail::run_search(blocks, opt, sc, add);
}

}  // namespace

double i_index(const Blocks& blocks, const Eigen::MatrixXd& weight, const std::vector<int>& set) {
  check_weight(blocks, weight);
  check_set(blocks, set);
  if (set.empty()) return kNaN;
  Eigen::LLT<Eigen::MatrixXd> llt(detail::information_matrix(blocks, set));
  if (llt.info() != Eigen::Success) return kNaN;
  return llt.solve(weight).trace();
}

PlanResult plan_i_optimal(const Blocks& blocks, const PlanOptions& opt) {
  return run_i_search(blocks, opt, false, nullptr);
}

PlanResult plan_i_optimal_naive(const Blocks& blocks, const PlanOptions& opt) {
  return run_i_search(blocks, opt, true, nullptr);
}

PlanResult plan_i_optimal_until(const Blocks& blocks, const PlanOptions& opt,
                                const std::function<bool(const std::vector<int>&)>& stop) {
  return run_i_search(blocks, opt, false, stop);
}

}  // namespace pdcal

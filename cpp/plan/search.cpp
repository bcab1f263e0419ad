// The searches' skeleton (search.hpp): SFFS (the paper's Fig. 13), greedy forward selection and
// exchange on any set criterion, and the checks of their input.
#include "plan/search.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/parallel.hpp"
#include "plan/blocks.hpp"

namespace pdcal {

void detail::validate_search(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt) {
  if (blocks.cols() < 1) throw Error("planning: blocks have no columns (k = 0)");
  if (blocks.rows() % 6 != 0)
    throw Error("planning: blocks have " + std::to_string(blocks.rows()) +
                " rows, not a multiple of 6 (one 6 x k block per candidate)");
  if (blocks.rows() == 0) throw Error("planning: no candidate configurations (blocks have 0 rows)");
  if (blocks.rows() / 6 > std::numeric_limits<int>::max())
    throw Error("planning: too many candidates for int indices");
  const int N = static_cast<int>(blocks.rows() / 6);
  if (opt.n <= 0) throw Error("planning: n must be positive, got " + std::to_string(opt.n));
  if (opt.n > N)
    throw Error("planning: n = " + std::to_string(opt.n) + " is larger than the number of candidates N = " +
                std::to_string(N));
  if (!(opt.rank_tol > 0.0) || !std::isfinite(opt.rank_tol))
    throw Error("planning: rank_tol must be positive and finite");
  if (opt.max_cycles < 0) throw Error("planning: max_cycles must be >= 0");
  // Non-finite entries: report the lowest offending candidate.
  const detail::BlocksView v = detail::view_of(blocks);
  const int t = resolve_threads(opt.threads);
  std::vector<int> bad(std::max(t, 1), N);
  parallel_chunks(static_cast<std::size_t>(N), t, [&](std::size_t b, std::size_t e, int th) {
    for (std::size_t c = b; c < e; ++c)
      if (!v.block(static_cast<int>(c)).allFinite()) {
        bad[th] = static_cast<int>(c);
        return;
      }
  });
  const int first_bad = *std::min_element(bad.begin(), bad.end());
  if (first_bad < N)
    throw Error("planning: candidate " + std::to_string(first_bad) + " (block rows " + std::to_string(6 * first_bad) +
                ".." + std::to_string(6 * first_bad + 5) + ") contains a non-finite value");
  if (opt.method == PlanMethod::Exchange && !opt.initial.empty()) {
    if (static_cast<int>(opt.initial.size()) != opt.n)
      throw Error("planning: initial set has " + std::to_string(opt.initial.size()) + " configurations, expected n = " +
                  std::to_string(opt.n));
    detail::check_indices(opt.initial, N, "initial set");
    std::vector<char> seen(N, 0);
    for (int c : opt.initial) {
      if (seen[c]) throw Error("planning: initial set holds candidate " + std::to_string(c) + " twice");
      seen[c] = 1;
    }
  }
}

namespace {

using detail::AddFn;
using detail::AddOutcome;
using detail::kNaN;
using detail::SearchCriterion;

// One run of a search: the set, the candidates excluded from additions, the cycles and the counts.
class Search {
 public:
  Search(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt, const SearchCriterion& crit,
         const AddFn& add)
      : opt_(opt), crit_(crit), add_(add), excluded_(static_cast<std::size_t>(blocks.rows() / 6), 0) {
    res_.exact_evaluations = 0;
    res_.pruned = 0;
  }
  PlanResult run();

 private:
  SetScore score_of(const std::vector<int>& s) const { return crit_.score(s); }
  bool better(const SetScore& a, const SetScore& b) const { return crit_.better(a, b); }
  void report(const SetScore& s, const char* action) const {
    if (opt_.progress) opt_.progress(PlanProgress{cycle_, static_cast<int>(set_.size()), crit_.shown(s), action});
  }
  AddOutcome add(const std::vector<int>& set, const SetScore* incumbent) {
    const AddOutcome a = add_(set, excluded_, incumbent);
    res_.exact_evaluations += a.exact;
    res_.pruned += a.pruned;
    return a;
  }
  void forward(bool floating);
  void float_deletions(int added, PlanCycle& pc, std::vector<SetScore>& best);
  void exchange();
  bool best_exchange(int* best_p, int* best_c, SetScore* best_s);

  const PlanOptions& opt_;
  const SearchCriterion& crit_;
  const AddFn& add_;
  PlanResult res_;
  std::vector<int> set_;
  std::vector<char> excluded_;
  int cycle_ = 0;
  bool stopped_ = false;  // the criterion's stop predicate held
};

// Forward selection up to n, with SFFS conditional deletions when `floating`.
void Search::forward(bool floating) {
  std::vector<SetScore> best(opt_.n + 1);  // best set value per size
  std::vector<char> have_best(opt_.n + 1, 0);
  while (static_cast<int>(set_.size()) < opt_.n) {
    ++cycle_;
    const AddOutcome a = add(set_, nullptr);
    if (a.candidate < 0) throw Error("planning: no candidate left to add");
    set_.push_back(a.candidate);
    excluded_[a.candidate] = 1;
    const SetScore current = score_of(set_);
    const std::size_t size = set_.size();
    if (!have_best[size] || better(current, best[size])) {
      best[size] = current;
      have_best[size] = 1;
    }
    PlanCycle pc{cycle_, static_cast<int>(size), crit_.shown(current), kNaN, false};
    report(current, "add");
    stopped_ = crit_.stop && crit_.stop(set_);
    if (floating && !stopped_) float_deletions(a.candidate, pc, best);
    pc.set_size = static_cast<int>(set_.size());
    res_.cycles.push_back(pc);
    if (stopped_) break;
  }
}

// SFFS: X-, the member (not the one just added) whose removal leaves the best set, is
// removed while that set beats the best set of its size found so far.
void Search::float_deletions(int added, PlanCycle& pc, std::vector<SetScore>& best) {
  bool first_try = true;
  while (cycle_ <= opt_.max_cycles && set_.size() > 2) {
    const std::size_t m = set_.size();
    std::vector<SetScore> rest(m);
    parallel_for(m, opt_.threads, [&](std::size_t p) {
      if (set_[p] == added) return;
      std::vector<int> s2 = set_;
      s2.erase(s2.begin() + static_cast<std::ptrdiff_t>(p));
      rest[p] = score_of(s2);
    });
    int bp = -1;
    for (std::size_t p = 0; p < m; ++p) {
      if (set_[p] == added) continue;
      if (bp < 0 || better(rest[p], rest[bp]) || (!better(rest[bp], rest[p]) && set_[p] < set_[bp]))
        bp = static_cast<int>(p);
    }
    if (bp < 0) break;
    if (first_try) pc.index_best_delete = crit_.shown(rest[bp]);
    first_try = false;
    // Sizes below the current one have all been reached, so best[m - 1] is set.
    if (!better(rest[bp], best[m - 1])) break;
    excluded_[set_[bp]] = 0;
    set_.erase(set_.begin() + bp);
    best[m - 1] = rest[bp];
    pc.deleted = true;
    report(rest[bp], "delete");
    stopped_ = crit_.stop && crit_.stop(set_);
    if (stopped_) break;
  }
}

// The best single exchange (remove member p, add the best other candidate) that beats
// *best_s; false if there is none.
bool Search::best_exchange(int* best_p, int* best_c, SetScore* best_s) {
  for (std::size_t p = 0; p < set_.size(); ++p) {
    std::vector<int> rest = set_;
    rest.erase(rest.begin() + static_cast<std::ptrdiff_t>(p));
    const AddOutcome a = add(rest, best_s);  // set_[p] stays excluded
    if (a.candidate < 0) continue;
    rest.push_back(a.candidate);
    const SetScore s = score_of(rest);
    if (better(s, *best_s)) {
      *best_s = s;
      *best_p = static_cast<int>(p);
      *best_c = a.candidate;
    }
  }
  return *best_p >= 0;
}

// Exchange: from the initial set (or the greedy one), best single exchanges while they improve.
void Search::exchange() {
  if (opt_.initial.empty()) {
    forward(false);
  } else {
    set_ = opt_.initial;
    for (int c : set_) excluded_[c] = 1;
  }
  SetScore current = score_of(set_);
  for (int step = 0; step < opt_.max_cycles; ++step) {
    int best_p = -1, best_c = -1;
    SetScore best_s = current;
    if (!best_exchange(&best_p, &best_c, &best_s)) break;
    ++cycle_;
    excluded_[set_[best_p]] = 0;
    set_.erase(set_.begin() + best_p);
    set_.push_back(best_c);
    excluded_[best_c] = 1;
    current = best_s;
    res_.cycles.push_back(PlanCycle{cycle_, static_cast<int>(set_.size()), crit_.shown(current), kNaN, false});
    report(current, "exchange");
  }
}

PlanResult Search::run() {
  if (opt_.method == PlanMethod::Exchange)
    exchange();
  else
    forward(opt_.method == PlanMethod::SFFS);
  const SetScore final_score = score_of(set_);
  res_.selected = set_;
  res_.index_value = crit_.shown(final_score);
  res_.rank = final_score.rank;
  return res_;
}

}  // namespace

PlanResult detail::run_search(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt,
                              const SearchCriterion& criterion, const AddFn& add) {
  validate_search(blocks, opt);
  return Search(blocks, opt, criterion, add).run();
}

}  // namespace pdcal

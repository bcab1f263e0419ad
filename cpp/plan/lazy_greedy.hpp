// The lazy O1 search at full rank (plan_configurations on O1): each candidate's gain in log det
// kept from the set it was computed at, a bound on its gain at every later set, and the
// candidates taken in order of those bounds.
#pragma once
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "pdcal/planning.hpp"
#include "plan/bounds.hpp"
#include "plan/exact_pass.hpp"
#include "plan/search.hpp"

namespace pdcal::detail {

class GramLogdet;  // lazy_greedy.cpp

// The lazy O1 search at full rank. The gain of adding c to S, g_c(S) = log det(G_c(S)),
// G_c(S) = I + J_c M(S)^-1 J_c^T (full_rank_bounds' determinant; log det M(S + c) =
// log det M(S) + g_c(S)), can only fall as the set grows (M(S) grows in the Loewner order), so
// a gain computed at an earlier set T ⊆ S bounds it from above (and so does any upper bound on
// it: after each addition every candidate's bound is kept as its bound at the current set).
// After deletions T need not lie in S. Then, M(T) = L L^T, K = L^-1 (M(S) - M(T)) L^-T = sum kappa_i z_i z_i^T (kappa_i > -1 at
// full rank): I + K >= I + sum_{kappa_i < 0} kappa_i z_i z_i^T, whose inverse is
// I + sum_{kappa_i < 0} c_i z_i z_i^T, c_i = -kappa_i / (1 + kappa_i), so with Z = L^-T [z_i sqrt(c_i)]
// over the negative kappa_i and Y = J_c Z,
//     M(S)^-1 <= M(T)^-1 + Z Z^T,   G_c(S) <= G_c(T) + Y Y^T,
//     g_c(S) <= g_c(T) + log det(I + Y^T G_c(T)^-1 Y) <= g_c(T) + log det(I + Y^T Y)
// (G_c(T) >= I); the kappa_i within the rounding margin eps of zero are taken as -eps for
// all directions at once (a factor 1 + eps on M(T)^-1: 6 log(1 + eps) more).
// Each addition takes candidates in order of that bound, computes the gain afresh (the bound
// pass's own value) and evaluates exactly as best_addition does, until the next stale bound
// cannot beat the best; so it finds the same candidate as best_addition, which takes the best
// exact value over all candidates. Below full rank: best_addition with the determinant bound.
class LazyLogdet {
 public:
  LazyLogdet(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt)
      : blocks_(blocks), opt_(opt), N_(static_cast<int>(blocks.rows() / 6)), k_(static_cast<int>(blocks.cols())),
        gain_(N_, kNaN), version_(N_, -1) {}
  AddOutcome addition(const IncrementalScorer& sc, const std::vector<int>& set, const std::vector<char>& excluded,
                      const SetScore* incumbent);

 private:
  // A set at which gains were computed: its members (sorted), M(T)'s Cholesky factor, the
  // candidates whose gain is from it.
  struct Version {
    std::vector<int> members;
    Eigen::MatrixXd L;
    bool factored = false;
    int refs = 0;
  };
  // How a version's gains bound those at the current set (sorted members).
  struct Staleness {
    bool valid = false;   // false: no bound (the candidate is scored afresh)
    bool nested = false;  // the version's set lies in the current one: the gain itself
    Eigen::MatrixXd Z;    // k x m (see above)
    std::shared_ptr<const GramLogdet> by_z;  // log det(I + Y Y^T), Y = J_c Z (m > 0)
    double extra = 0.0;   // 6 log(1 + eps)
  };
  // An entry of the heap of stale bounds (the bound beside the index: the heap's sifts read
  // contiguous memory).
  struct Entry {
    double stale;
    int c;
    // The heap's order: a max-heap on the stale bound, ties to the lowest index.
    static bool less(const Entry& a, const Entry& b) { return a.stale != b.stale ? a.stale < b.stale : a.c > b.c; }
  };
  Staleness staleness(const Version& v, const std::vector<int>& members) const;
  // The set's members (sorted) and the Cholesky factor of M(set).
  Version version_of(const std::vector<int>& set) const;
  // Per candidate, the bound on its gain at the current set from its version's gain (stal: the
  // staleness of each version); infinite where there is none.
  std::vector<double> stale_gains(const IncrementalScorer& sc, const std::vector<Staleness>& stal,
                                  const std::vector<char>& excluded) const;
  // The optimistic O1 of a stale bound.
  double stale_index(const Entry& e) const;
  // The exact evaluations of `pass`: first of `batch` (the candidates without a finite bound,
  // refreshed), then of the candidates the heap gives out by stale bound, refreshed in batches,
  // while their bound can beat the best.
  void evaluate_by_stale_bound(const IncrementalScorer& sc, const BoundSetup& bs, std::vector<Entry>& heap,
                               std::vector<int> batch, int now, std::vector<double>& bound, ExactPass& pass);
  void refresh(const IncrementalScorer& sc, const BoundSetup& bs, std::vector<int>& list, int version,
               std::vector<double>& bound);
  void assign(int c, int version);

  const Eigen::Ref<const MatrixXdR>& blocks_;
  const PlanOptions& opt_;
  int N_, k_;
  std::vector<double> gain_;  // g_c(T) of the candidate's version T
  std::vector<int> version_;  // -1: none yet
  std::vector<Version> versions_;
};

}  // namespace pdcal::detail

// The pruned best addition of the planning searches on OT and O1..O5: the bound pass
// (bounds.hpp) over every candidate, then the exact evaluations (incremental.hpp), in order of
// the bounds and in parallel batches, until no bound can beat the best so far.
#pragma once
#include <utility>
#include <vector>

#include "pdcal/planning.hpp"
#include "plan/bounds.hpp"
#include "plan/kernels.hpp"
#include "plan/search.hpp"

namespace pdcal::detail {

// Candidates evaluated exactly per parallel batch (fixed, so that the work done does
// not depend on the thread count).
constexpr int kBatch = 64;

// The exact evaluations of best_addition, in batches: the best set score so far and the outcome.
class ExactPass {
 public:
  ExactPass(const IncrementalScorer& sc, const BoundSetup& bs, ObservabilityIndex index, const SetScore* incumbent,
            int threads)
      : sc_(sc), bs_(bs), index_(index), threads_(threads), scores_(kBatch), done_(kBatch, 1),
        vnv_((sc.columns() + 3) / 4), vtimes_(bs.fast_screen ? block_times_for(vnv_) : nullptr),
        Vm_(vtimes_ ? padded_rows(sc.basis()) : std::vector<double>{}) {
    if (incumbent) {
      best_ = *incumbent;
      have_best_ = true;
    }
  }
  // Can a candidate with this rank bound and optimistic index beat (or tie) the best so far?
  bool promising(int rank_ub, double bound) const { return can_beat(rank_ub, bound, best_, have_best_, index_); }
  // Exact scores of the batch (in parallel), then the best taken in batch order.
  void evaluate(const std::vector<int>& batch);
  const SetScore* best() const { return have_best_ ? &best_ : nullptr; }
  AddOutcome out;
  std::vector<std::pair<int, SetScore>> log;  // every exact evaluation (candidate, score)

 private:
  bool screen(const Eigen::MatrixXd& C, const Eigen::MatrixXd& B, const SetScore& best0, bool have_best0) const;
  bool fast_screen(const Eigen::MatrixXd& C, const SetScore& best0) const;
  bool quick_screen(int c, const SetScore& best0) const;
  void take(const std::vector<int>& batch);

  const IncrementalScorer& sc_;
  const BoundSetup& bs_;
  ObservabilityIndex index_;
  int threads_;
  SetScore best_;
  bool have_best_ = false;
  std::vector<SetScore> scores_;
  std::vector<char> done_;
  int vnv_;                       // quick_screen's product J_c V by the block kernel
  BlockTimes vtimes_;
  std::vector<double> Vm_;
};

// The candidates in `order` (sorted by BoundOrder), evaluated in batches until the next one's
// bound cannot beat the best. Batches grow with the position (kBatch, then a quarter of the
// candidates taken so far): where the bounds prune little (below full rank on OT, most of the
// grid is screened), few parallel passes instead of thousands.
void evaluate_in_order(ExactPass& pass, const std::vector<int>& order, const std::vector<int>& rank_ub,
                       const std::vector<double>& bound);

// The best candidate c (not excluded) for set + c, strictly better than *incumbent when
// given; ties go to the lowest index. Exact for the winner; others pruned by bounds.
//
// Bound pass (all candidates, one GEMM per chunk of candidates):
//   full rank, OT/O2/O3/O4: Rayleigh-Ritz on the span of the kRitzLow smallest and the
//     kRitzHigh largest eigenvectors of M. Any Rayleigh quotient of C bounds lambda'_min
//     from above and lambda'_max from below, so an approximate smallest Ritz vector (a few
//     inverse-iteration steps on the projected matrix) gives a valid, tight bound, capped
//     by interlacing (lambda'_min <= 7th smallest lambda);
//   full rank, O1 / O5: full B, exact determinant (O1) / Peierls (O5);
//   rank deficient: full B; range columns give C_jj = lambda_j + |b_j|^2, the new
//     directions come from the eigenvalues g of the 6 x 6 Gram B0 B0^T (the squared
//     singular values of B0), inflated by their rounding so that they stay optimistic;
//     the rank bound counts every g not clearly below the rank threshold.
// Then exact evaluation in order of the bound until the bound cannot beat the best. In the
// full-rank OT/O2/O3/O4 case each exact evaluation is screened first: with C formed, a
// Rayleigh bound on the full C (kScreenSteps inverse-iteration steps with its Cholesky
// factor) against the best known when the batch started skips the eigensolver for
// candidates that cannot beat it; the exact values themselves are computed unchanged.
//
// The fast search on OT/O2/O3/O4 (bs.count_test, `seeds` given) first evaluates exactly the
// seeds (the best kBatch candidates of the previous addition, still open): any exact value is
// a valid best so far, and the previous step's best are usually close to this one's. The bound
// pass then prunes against it by the exact definiteness test on the projected matrix
// (probe_bounds), so that the Ritz bound is computed only for the candidates that survive.
// Every candidate the seeds' value prunes is one the best's value prunes (it is at least as
// good), so the selection is that of the reference.
AddOutcome best_addition(const IncrementalScorer& sc, const BoundSetup& bs, const std::vector<char>& excluded,
                         ObservabilityIndex index, const SetScore* incumbent, int threads,
                         std::vector<int>* seeds = nullptr);

}  // namespace pdcal::detail

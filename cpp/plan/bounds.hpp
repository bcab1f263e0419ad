// The bounds of the planning searches' pruned best addition (exact_pass.hpp): bounds on the
// eigenvalues lambda' of the updated (compressed) C of each candidate (incremental.hpp), turned
// into a bound on each index that no exact value can beat, and the bound pass that computes them
// for every candidate of a set.
//
//   Rayleigh:     lambda'_min <= x^T C x <= lambda'_max for every unit x; with x = e_j,
//                 C_jj = lambda_j + |B e_j|^2; with x an approximate smallest Ritz vector
//                 of C on the span of the smallest eigenvectors of M, a tight bound
//   Interlacing:  lambda'_min <= lambda_(7th smallest) (J^T J has rank <= 6), full rank only
//   Peierls:      sum f(lambda'_i) >= sum f(C_jj) for convex f (f = x^-1/2 gives O5), and
//                 sum log lambda'_i <= sum log C_jj (Hadamard, O1 when r < k)
//   Determinant:  det M' = det M * det(I_6 + B diag(1/lambda) B^T) (O1, full rank, exact)
// optimistic_index() turns them into a bound on each index that no exact value can beat;
// candidates are evaluated exactly in order of that bound until it cannot beat the best.
#pragma once
#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "pdcal/planning.hpp"
#include "plan/blocks.hpp"

namespace pdcal::detail {

// Relative slack on the pruning test, covering rounding in bounds and exact values.
constexpr double kBoundSlack = 1e-8;

// What the bound pass knows about the eigenvalues lambda' of the updated (compressed) C.
struct EigenBounds {
  int count = 0;           // upper bound on the rank of the updated set
  double lmin_ub = kInf;   // lambda'_min <= lmin_ub
  double lmax_lb = 0.0;    // lambda'_max >= lmax_lb
  double logdet_ub = kInf; // sum log lambda' <= logdet_ub
  double inv_sqrt_lb = 0;  // sum lambda'^(-1/2) >= inv_sqrt_lb
};

// From bounds on the squared singular values to a bound on the index that no exact value
// can beat (a lower bound for OT, an upper bound for O1..O5).
inline double optimistic_index(ObservabilityIndex index, const EigenBounds& b) {
  if (b.count == 0) return kNaN;
  switch (index) {
    case ObservabilityIndex::OT: return std::sqrt(b.lmax_lb / b.lmin_ub);
    case ObservabilityIndex::O1: return std::exp(b.logdet_ub / (2.0 * b.count));
    case ObservabilityIndex::O2: return std::sqrt(b.lmin_ub / b.lmax_lb);
    case ObservabilityIndex::O3: return std::sqrt(b.lmin_ub);
    case ObservabilityIndex::O4: return b.lmin_ub / std::sqrt(b.lmax_lb);
    case ObservabilityIndex::O5: return b.inv_sqrt_lb > 0 ? 1.0 / b.inv_sqrt_lb : kInf;
    case ObservabilityIndex::I: return kNaN;
  }
  return kNaN;
}

// Can a candidate with rank bound `rank_ub` and optimistic index `bound` beat (or tie) `best`?
inline bool can_beat(int rank_ub, double bound, const SetScore& best, bool have_best, ObservabilityIndex index) {
  if (!have_best) return true;
  if (rank_ub != best.rank) return rank_ub > best.rank;
  if (std::isnan(bound) || std::isnan(best.value)) return true;
  return minimised(index) ? bound <= best.value * (1.0 + kBoundSlack)
                          : bound >= best.value * (1.0 - kBoundSlack);
}

// The pruning threshold on lambda'_min: a candidate whose lambda'_min lies below it cannot beat
// (or tie) `best` (a full-rank score) whatever lambda'_max >= lmax_lb is, by can_beat's own test
// on optimistic_index (slack included); -inf when no such threshold (no pruning).
inline double lmin_threshold(ObservabilityIndex index, const SetScore& best, double lmax_lb) {
  const double b = best.value;
  if (!(b > 0.0) || !std::isfinite(b) || !(lmax_lb > 0.0) || !std::isfinite(lmax_lb)) return -kInf;
  const double up = b * (1.0 + kBoundSlack), down = b * (1.0 - kBoundSlack);
  switch (index) {
    case ObservabilityIndex::OT: return lmax_lb / (up * up);      // sqrt(lmax / lmin) <= up
    case ObservabilityIndex::O2: return lmax_lb * down * down;    // sqrt(lmin / lmax) >= down
    case ObservabilityIndex::O3: return down * down;              // sqrt(lmin) >= down
    case ObservabilityIndex::O4: return down * std::sqrt(lmax_lb); // lmin / sqrt(lmax) >= down
    default: return -kInf;
  }
}

// What the bound pass of one set multiplies the candidates by, and the constants of its bounds.
struct BoundSetup {
  int k = 0, r = 0;               // columns, rank of the set
  bool full_rank = false;
  bool probe = false;             // full rank and OT/O2/O3/O4: the Rayleigh-Ritz bounds
  int high = 0, low = 0;          // largest / smallest eigenvectors of M in P (probe)
  Eigen::VectorXd lambda_low;     // the eigenvalues of the smallest ones, smallest first (probe)
  Eigen::MatrixXd P;              // the columns of V the bound pass multiplies by
  double interlace = kInf;        // 7th smallest lambda (full rank, k >= 7)
  double logdet_m = 0.0;          // sum log lambda (full rank, O1)
  Eigen::VectorXd inv_lambda;     // 1 / lambda (full rank, O1; rank deficient with det_bound: the r nonzero)
  bool det_bound = false;         // rank deficient, O1: the determinant bound (deficient_bounds)
  bool null_only = false;         // det_bound with k - r >= 6: P holds the null columns of M only
  bool count_test = false;        // probe, fast search: the definiteness tests of lmin_below (see there)
  bool fast_screen = false;       // OT/O2/O3/O4, fast search, any rank: ExactPass::screen's definiteness test
};

// `fast` (the fast search): below full rank on O1, bound log det by the determinant identity of
// deficient_bounds instead of Hadamard's inequality alone (the reference); at full rank on
// OT/O2/O3/O4, prune by the definiteness tests of lmin_below.
BoundSetup bound_setup(const IncrementalScorer& sc, ObservabilityIndex index, bool fast = false);

// The bound pass: rank bound and optimistic index of every candidate not excluded (one
// GEMM per chunk of candidates); excluded ones keep rank_ub -1. With `best` (probe_bounds'
// count test) the candidates that cannot beat it get rank_ub -2.
void bound_pass(const IncrementalScorer& sc, const BoundSetup& bs, const std::vector<char>& excluded,
                ObservabilityIndex index, int threads, std::vector<int>& rank_ub, std::vector<double>& bound,
                const SetScore* best = nullptr);

// The order of exact evaluation: rank bound (higher first), then bound (most promising
// first, NaN first), then candidate index.
struct BoundOrder {
  const std::vector<int>& rank_ub;
  const std::vector<double>& bound;
  bool mini;
  bool operator()(int a, int b) const {
    if (rank_ub[a] != rank_ub[b]) return rank_ub[a] > rank_ub[b];
    const double x = bound[a], y = bound[b];
    if (std::isnan(x) != std::isnan(y)) return std::isnan(x);
    if (!std::isnan(x) && x != y) return mini ? x < y : x > y;
    return a < b;
  }
};

}  // namespace pdcal::detail

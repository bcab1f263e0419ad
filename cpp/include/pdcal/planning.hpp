// Measurement configuration planning (paper section 4): choose n of N candidate
// configurations so that the stacked identification Jacobian of the chosen set is well
// conditioned, by Sequential Forward Floating Search (Fig. 13), plain greedy forward
// selection, or an exchange (DETMAX/Fedorov-style) refinement.
//
// Candidates arrive as one row-major matrix `blocks` of shape (6N x k): block i, rows
// 6i..6i+5, is the 6 x k identification Jacobian of candidate i. It is never copied
// (pass a row-major, inner-stride-1 array, e.g. a C-ordered numpy array; anything else
// makes Eigen::Ref build a temporary copy).
//
// Indices are functions of the nonzero singular values sigma of the stacked matrix H
// (sigma > tol * sigma_max). Sets are ranked first by rank (higher is better), then by
// the index (see `better`), so the search is well defined from the empty set.
#pragma once
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pdcal/common.hpp"

namespace pdcal {

// OT = smax/smin (paper Eq. 37, minimised); O1 = (prod s_i)^(1/s); O2 = smin/smax;
// O3 = smin; O4 = smin^2/smax; O5 = 1/sum(1/s_i) (O1..O5 maximised); I = trace(W M^-1),
// the weighted A-optimality of design.hpp (minimised; needs PlanOptions::weight).
enum class ObservabilityIndex { OT, O1, O2, O3, O4, O5, I };
// SFFS (the paper's Fig. 13), plain greedy forward selection, or exchange refinement.
enum class PlanMethod { SFFS, Greedy, Exchange };
// Column scaling of the candidates' Jacobian before the search: none (mm and rad, as the
// paper), rms (each column divided by its RMS norm per configuration over the candidates),
// expected (each column times its parameter's expected size). Not identifiability's "unit".
enum class PlanScaling { None, Rms, Expected };

std::string to_string(ObservabilityIndex index);  // "OT", "O1".."O5", "I"
std::string to_string(PlanMethod method);         // "SFFS", "Greedy", "Exchange"
// "OT", "O1".."O5", "I" / "SFFS", "Greedy", "Exchange" (exact spelling); throws Error naming
// an unknown name.
ObservabilityIndex observability_index_from_string(const std::string& name);
PlanMethod plan_method_from_string(const std::string& name);
std::string to_string(PlanScaling scaling);
// "none", "rms" or "expected"; throws Error naming an unknown name.
PlanScaling plan_scaling_from_string(const std::string& name);
// True for OT and I (smaller is better), false for O1..O5.
bool minimised(ObservabilityIndex index);

// The index of the nonzero singular values (sigma > tol * sigma_max; any order).
// NaN when there is none, and for I (not a function of the singular values).
double observability(const Eigen::VectorXd& singular_values, ObservabilityIndex index,
                     double tol = 1e-10);

// A set's rank (number of nonzero singular values) and index on those values.
struct SetScore {
  int rank = 0;
  double value = std::numeric_limits<double>::quiet_NaN();
};
SetScore score_from_singular_values(const Eigen::VectorXd& singular_values,
                                    ObservabilityIndex index, double tol = 1e-10);
// The ranking rule used everywhere: a beats b if its rank is higher, or the ranks are
// equal and its index is strictly better. A NaN value never beats anything at equal rank.
bool better(const SetScore& a, const SetScore& b, ObservabilityIndex index);

// The score of a set by the reference: stacks the blocks of `set` (in order) and takes a full SVD (JacobiSVD).
// Empty set: rank 0, value NaN. Throws Error on an out-of-range candidate index.
SetScore set_score_svd(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set,
                       ObservabilityIndex index, double tol = 1e-10);
// set_score_svd's value alone.
double set_observability_svd(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set,
                             ObservabilityIndex index, double tol = 1e-10);

// The fast, exact incremental evaluator the search uses, exposed for tests: it holds the
// SVD of the stacked set H = U S V^T and gives the nonzero singular values of
// [H; J_c] for a candidate c without stacking, from the compressed information matrix
// diag(S^2) + B^T B, B = J_c V (see planning.cpp). `blocks` must outlive the object.
class IncrementalScorer {
 public:
  IncrementalScorer(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set,
                    double tol = 1e-10);
  int rank() const { return rank_; }
  int columns() const { return k_; }
  // Squared singular values of the set (descending, k entries, zeros beyond the rank)
  // and the right singular vectors (k x k, column j belongs to lambda(j)).
  const Eigen::VectorXd& lambda() const { return lambda_; }
  const Eigen::MatrixXd& basis() const { return V_; }
  // Nonzero singular values (descending) of the set plus candidate c.
  Eigen::VectorXd singular_values_with(int candidate) const;
  SetScore score_with(int candidate, ObservabilityIndex index) const;

 private:
  friend struct PlanningInternals;
  const double* data_;
  Eigen::Index stride_;
  int n_candidates_, k_, rank_;
  double tol_;
  Eigen::VectorXd lambda_;
  Eigen::MatrixXd V_;
};

// What the search reports after each step (to PlanOptions::progress).
struct PlanProgress {
  int cycle;
  int set_size;
  double index_value;
  std::string action;  // "add" / "delete" / "exchange"
};

// The search's size, index, method and limits.
struct PlanOptions {
  int n = 30;  // configurations to select
  ObservabilityIndex index = ObservabilityIndex::OT;
  PlanMethod method = PlanMethod::SFFS;
  int threads = 0;         // <= 0: all hardware threads
  double rank_tol = 1e-10; // sigma > rank_tol * sigma_max counts as nonzero
  int max_cycles = 1000;   // SFFS: cycles with floating deletions; Exchange: exchange steps
  std::function<void(const PlanProgress&)> progress;  // called on the calling thread only
  std::vector<int> initial;  // Exchange: start set (size n); empty = greedy result
  Eigen::MatrixXd weight;    // index I: the k x k weight W of trace(W M^-1) (design.hpp)
  // false (default): the fast search (O1 at full rank: lazy bounds; O1 below full rank, also
  // the first additions of the I search: the determinant bound; OT/O2/O3/O4: definiteness tests
  // against the best so far, seeded by the previous addition's best); true: the reference search
  // that bounds every candidate at every step (same selection, slower; benchmarks and tests).
  bool exact_search = false;
};

// One cycle of the search's history (Fig. 14).
struct PlanCycle {
  int cycle;
  int set_size;            // after the cycle
  double index_after_add;  // O(Q_k) after the add of this cycle (Exchange: after the exchange)
  double index_best_delete;  // O(Q_k \ X-) for the first (best) deletion tried, NaN if none
  bool deleted;              // at least one deletion made in this cycle
};

// The chosen set, its index and the search's history and counts.
struct PlanResult {
  std::vector<int> selected;  // candidate indices in order of selection
  double index_value;         // index of the selected set (full SVD)
  int rank;
  std::vector<PlanCycle> cycles;
  long long exact_evaluations;  // candidate sets whose singular values were computed exactly
  long long pruned;             // candidate sets discarded by bounds alone
};

// The search. Deterministic (ties go to the lowest candidate index; the result does not
// depend on opt.threads). Throws Error on bad input: n <= 0 or n > N, rows not a multiple
// of 6, no columns, non-finite entries (naming the candidate), a bad initial set.
PlanResult plan_configurations(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt);
// Same search, but every candidate addition is scored by a full SVD of the stacked
// matrix: the reference for tests and benchmarks (slow).
PlanResult plan_configurations_naive(const Eigen::Ref<const MatrixXdR>& blocks,
                                     const PlanOptions& opt);

}  // namespace pdcal

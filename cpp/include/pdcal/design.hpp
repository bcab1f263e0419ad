// I-optimal measurement planning and the continuous relaxation of the design problem.
//
// Candidates are 6 x p blocks J_c of one row-major (6N x p) matrix, as in planning.hpp, scaled
// so that J_c^T J_c is the Fisher information of candidate c (its whitened measurement
// Jacobian). The information of a set S (a candidate may appear more than once) is
// M(S) = sum_{c in S} J_c^T J_c; the I index of S is I(S) = trace(W M(S)^-1) for a p x p
// positive semi-definite weight W. With W the workspace mean of J_tool^T diag(1,1,1,L^2,L^2,L^2)
// J_tool, J_tool the first-order tool-pose error for an error of the unknowns, I(S) is the
// predicted mean squared tool-pose error after calibration (docs/planning.md).
//
// The relaxation: a design measure w on the candidates (w >= 0, sum w = 1) with information
// M(w) = sum w_c J_c^T J_c. D: maximise log det M(w); I: minimise phi(w) = trace(W M(w)^-1).
// The directional derivatives are d_c(w) = trace(J_c M(w)^-1 J_c^T) (D) and
// d_c(w) = trace(J_c M(w)^-1 W M(w)^-1 J_c^T) (I); at the optimum w*, max_c d_c = p (D) and
// max_c d_c = phi(w*) (I) (the equivalence theorem). For any w they bound the optimum:
//   D: log det M(w*) <= log det M(w) + p log(max_c d_c(w) / p),
//   I: phi(w*) >= phi(w)^2 / max_c d_c(w).
// Efficiencies of an n-set S against the best design of n (its information is n M(w*)):
//   D-efficiency = (det(M(S) / n) / det M(w*))^(1/p),  I-efficiency = phi(w*) / (n I(S)).
#pragma once
#include <functional>
#include <vector>

#include "pdcal/planning.hpp"

namespace pdcal {

// I(S) = trace(W M(S)^-1) by a Cholesky factorisation of M(S); NaN when M(S) is not positive
// definite. Throws Error on a candidate index out of range or a weight not p x p.
double i_index(const Eigen::Ref<const MatrixXdR>& blocks, const Eigen::MatrixXd& weight, const std::vector<int>& set);

// The search on I (opt.index I, opt.weight W; opt.method SFFS, Greedy or Exchange). Sets are
// ranked by the rank of M(S) first; sets of full rank p by I (smaller is better), sets below it
// by O1 of their nonzero singular values. Until the set has full rank the additions are those
// of the O1 search (no I exists yet); from then on exact incremental evaluation: M^-1 and, per
// candidate, I + J_c M^-1 J_c^T and J_c M^-1 W M^-1 J_c^T (6 x 6) kept up to date by
// low-rank Woodbury updates, the gain of every candidate from those, and the few best
// candidates re-scored by i_index. Deterministic (ties go to the lowest candidate index).
PlanResult plan_i_optimal(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt);
// The same search with every candidate scored by a full SVD and i_index (the reference; slow).
PlanResult plan_i_optimal_naive(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt);
// plan_i_optimal, ending at the first set the search reaches (after an addition or a
// deletion) for which stop(set) holds; opt.n is the largest size tried.
PlanResult plan_i_optimal_until(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt,
                                const std::function<bool(const std::vector<int>&)>& stop);

// The criterion of the relaxation.
enum class DesignCriterion { D, I };
std::string to_string(DesignCriterion c);  // "D", "I"

// Options of relax_design.
struct RelaxationOptions {
  DesignCriterion criterion = DesignCriterion::D;
  Eigen::MatrixXd weight;       // I: the p x p weight W
  double tolerance = 5e-3;      // stop when the gap max_c d_c / (D: p, I: phi) - 1 <= tolerance
  int max_rounds = 8;           // active-set rounds, each ended by a pass over all candidates
  int max_iterations = 3000;    // multiplicative iterations per round
  int add_per_round = 1000;     // candidates with the largest d_c added to the active set per round
  std::vector<int> start;       // the first active set (e.g. the chosen configurations); empty: spread
  int threads = 0;              // <= 0: all hardware threads
};

// A design measure and what it certifies.
struct Relaxation {
  DesignCriterion criterion = DesignCriterion::D;
  int p = 0;                     // columns of the blocks
  std::vector<int> support;      // the active candidates
  std::vector<double> weights;   // their weights (sum 1)
  double value = 0;              // D: log det M(w); I: phi(w)
  double max_derivative = 0;     // max over all candidates of d_c(w)
  double gap = 0;                // max_derivative / (D: p, I: value) - 1
  double bound = 0;              // certified: D: >= log det M(w*); I: <= phi(w*)
  int rounds = 0, iterations = 0;
  bool converged = false;        // gap <= tolerance
  double tolerance = 0;
};

// The relaxation over all candidates: the multiplicative algorithm (D: w_c <- w_c d_c / p;
// I: w_c <- w_c sqrt(d_c) / sum_j w_j sqrt(d_j)) on an active set of candidates, then the
// directional derivatives of every candidate; the largest ones join the active set, until the
// gap is within the tolerance or max_rounds. The bound holds whether or not it converged.
Relaxation relax_design(const Eigen::Ref<const MatrixXdR>& blocks, const RelaxationOptions& opt);

// Bounds on an n-set's efficiency against the best design of n: lower from the certified bound,
// upper from the measure found (the optimum is at least as good as it).
struct DesignEfficiency {
  double lower = 0, upper = 0;
};
DesignEfficiency design_efficiency(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set,
                                   const Relaxation& relaxation, const Eigen::MatrixXd& weight = {});

// An n-point design from the measure (efficient rounding, Pukelsheim and Rieder 1992): counts
// n_c = ceil((n - s/2) w_c) over the s support points, then adjusted one at a time by
// n_c / w_c; candidates repeat by their counts. Throws Error when n < s.
std::vector<int> round_design(const Relaxation& relaxation, int n);

}  // namespace pdcal

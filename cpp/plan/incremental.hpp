// The exact incremental evaluator of the planning searches (IncrementalScorer, planning.hpp),
// and everything that needs its internals (PlanningInternals).
//
// Notation. The current set's stacked Jacobian H (6m x k) has the SVD H = U S V^T; the
// information matrix is M = H^T H = V diag(lambda) V^T, lambda = S^2 (descending, exactly
// zero beyond the rank r). Adding candidate c with block J (6 x k) gives
//     M' = M + J^T J = V (diag(lambda) + B^T B) V^T,      B = J V   (6 x k),
// so the singular values of [H; J] are the square roots of the eigenvalues of the k x k
// matrix C = diag(lambda) + B^T B. When r < k the null directions of M are compressed
// away (see compress()), so C only ever holds the nonzero eigenvalues.
#pragma once
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "pdcal/planning.hpp"
#include "plan/blocks.hpp"
#include "core/decompositions.hpp"

namespace pdcal {

// Everything that needs the scorer's internals.
struct PlanningInternals {
  static detail::BlocksView view(const IncrementalScorer& s) {
    return detail::BlocksView{s.data_, s.stride_, s.n_candidates_, s.k_};
  }
  static double tol(const IncrementalScorer& s) { return s.tol_; }

  // From B = J V (6 x k), the compressed update: Bt (6 x d) and lt (d) such that the
  // nonzero eigenvalues of M' are the eigenvalues of diag(lt) + Bt^T Bt; returns d.
  // Full rank: Bt = B, lt = lambda. Rank r < k: split B = [Br B0] (range / null columns of
  // M), take the thin SVD B0 = U0 S0 W0^T with rho nonzero singular values; in the basis
  // [V_r, V_0 W0_rho] the update is diag(lambda_r, 0) + [Br, U0 S0]^T [Br, U0 S0], and the
  // rest of the null space stays null. So d = r + rho = rank of [H; J].
  template <class BType>
  static int compress(const IncrementalScorer& s, const BType& B, Eigen::MatrixXd& Bt,
                      Eigen::VectorXd& lt) {
    const int k = s.k_, r = s.rank_;
    if (r == k) {
      Bt = B;
      lt = s.lambda_;
      return k;
    }
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(B.rightCols(k - r), Eigen::ComputeThinU);
    const Eigen::VectorXd& sv = svd.singularValues();
    // Nonzero relative to an estimate of the new sigma_max (the SVD reference's rule).
    const double smax = std::sqrt(s.lambda_(0) + (sv.size() ? sv(0) * sv(0) : 0.0));
    int rho = 0;
    while (rho < sv.size() && sv(rho) > s.tol_ * smax) ++rho;
    Bt.resize(6, r + rho);
    Bt.leftCols(r) = B.leftCols(r);
    Bt.rightCols(rho) = svd.matrixU().leftCols(rho) * sv.head(rho).asDiagonal();
    lt.setZero(r + rho);
    lt.head(r) = s.lambda_.head(r);
    return r + rho;
  }

  // Exact singular values (descending) from the compressed update.
  static Eigen::VectorXd exact(const Eigen::MatrixXd& Bt, const Eigen::VectorXd& lt) {
    const Eigen::Index d = lt.size();
    if (d == 0) return Eigen::VectorXd(d);
    Eigen::MatrixXd C = Bt.transpose() * Bt;
    C.diagonal() += lt;
    return exact_from(C);
  }

  // Exact singular values (descending) from C = diag(lt) + Bt^T Bt.
  static Eigen::VectorXd exact_from(const Eigen::MatrixXd& C) {
    const Eigen::Index d = C.rows();
    Eigen::VectorXd sv(d);
    if (d == 0) return sv;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C, Eigen::EigenvaluesOnly);
    const Eigen::VectorXd& ev = es.eigenvalues();  // ascending
    for (Eigen::Index j = 0; j < d; ++j) sv(j) = std::sqrt(std::max(ev(d - 1 - j), 0.0));
    return sv;
  }

  // The exact singular values with candidate c, unless `screen` (first screen.quick(c), then given the compressed
  // C = diag(lt) + Bt^T Bt, at full rank diag(lambda) + B^T B, and B = J V) shows that it
  // cannot beat the best; then false. (The reference screens at full rank only.)
  // The exact values are computed exactly as singular_values_with() computes them.
  template <class Screen>
  static bool screened_singular_values_with(const IncrementalScorer& s, int c, const Screen& screen,
                                            Eigen::VectorXd& sv) {
    if (!screen.quick(c)) return false;
    const detail::BlocksView v = view(s);
    const Eigen::MatrixXd B = v.block(c) * s.V_;
    Eigen::MatrixXd Bt;
    Eigen::VectorXd lt;
    compress(s, B, Bt, lt);
    Eigen::MatrixXd C = Bt.transpose() * Bt;
    C.diagonal() += lt;
    if (!screen(C, B)) return false;
    sv = exact_from(C);
    return true;
  }

  static Eigen::VectorXd singular_values_with(const IncrementalScorer& s, int c) {
    const detail::BlocksView v = view(s);
    const Eigen::MatrixXd B = v.block(c) * s.V_;
    Eigen::MatrixXd Bt;
    Eigen::VectorXd lt;
    compress(s, B, Bt, lt);
    return exact(Bt, lt);
  }
};

}  // namespace pdcal

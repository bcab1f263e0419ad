// The Rayleigh-Ritz bounds of the full-rank bound pass (bounds.hpp): bounds on the extreme
// eigenvalues lambda' of C = diag(lambda) + B^T B, B = J V (incremental.hpp), from the span of a
// few of the largest and smallest eigenvectors of M, and the exact definiteness test they
// approximate. Fixed-size variants on plain arrays for the subspace sizes the searches use.
#pragma once
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "plan/blocks.hpp"
#include "core/decompositions.hpp"

namespace pdcal::detail {

// Rayleigh-Ritz subspaces of the full-rank bound pass: this many smallest and largest
// eigenvectors of M, and the inverse-iteration steps for the smallest Ritz vector.
constexpr int kRitzLow = 12;
// The fast search's smallest-eigenvector count (its exact definiteness test on the compression
// prunes as well on fewer of them, and the bound pass's product is that much smaller).
constexpr int kRitzLowFast = 6;
constexpr int kRitzHigh = 2;
constexpr int kInverseSteps = 6;

// Ritz bounds for the full-rank bound pass. Yh = J [v_1 .. v_h] (largest eigenvectors):
// the largest eigenvalue of diag(lambda_1..h) + Yh^T Yh (h <= 2, closed form) is <= lambda'_max.
template <class Y>
double ritz_max(const Y& Yh, const Eigen::VectorXd& lambda) {
  const double a = lambda(0) + Yh.col(0).squaredNorm();
  if (Yh.cols() < 2) return a;
  const double c = lambda(1) + Yh.col(1).squaredNorm(), b = Yh.col(0).dot(Yh.col(1));
  return 0.5 * (a + c) + std::sqrt(0.25 * (a - c) * (a - c) + b * b);
}

// Yl = J [v_k, v_k-1, ...] (smallest eigenvectors), lambda_low their eigenvalues: the
// Rayleigh quotient of an approximate smallest eigenvector of A = diag(lambda_low) + Yl^T Yl
// (inverse iteration from the smallest diagonal entry) is >= lambda_min(A) >= lambda'_min.
template <class Y>
double ritz_min_bound(const Y& Yl, const Eigen::VectorXd& lambda_low) {
  using Small = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kRitzLow, kRitzLow>;
  using SmallVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kRitzLow, 1>;
  const Eigen::Index p = Yl.cols();
  Small A(p, p);
  A.noalias() = Yl.transpose() * Yl;
  A.diagonal() += lambda_low;
  Eigen::Index j0 = 0;
  const double dmin = A.diagonal().minCoeff(&j0);
  Eigen::LLT<Small> llt(A);
  if (llt.info() != Eigen::Success) return dmin;
  SmallVec x = SmallVec::Unit(p, j0);
  for (int step = 0; step < kInverseSteps; ++step) {
    x = llt.solve(x);
    x.normalize();
  }
  return std::min(dmin, x.dot(A * x));
}

// The steps of ritz_min_bound_fixed, on plain arrays of the fixed subspace size P.
// The projected matrix A = diag(lambda_low) + Yl^T Yl (lower triangle; y = Yl as an
// array); returns the first smallest diagonal entry's index j0 and value dmin.
template <int P, class Y>
int ritz_project(const Y& Yl, const Eigen::VectorXd& lambda_low, double (&y)[6][P], double (&A)[P][P],
                 double* dmin) {
  for (int j = 0; j < P; ++j)
    for (int i = 0; i < 6; ++i) y[i][j] = Yl(i, j);
  int j0 = 0;
  *dmin = kInf;
  for (int i = 0; i < P; ++i) {
    for (int j = 0; j <= i; ++j) {
      double t = 0.0;
      for (int q = 0; q < 6; ++q) t += y[q][i] * y[q][j];
      A[i][j] = t;
    }
    A[i][i] += lambda_low(i);
    if (A[i][i] < *dmin) {
      *dmin = A[i][i];
      j0 = i;
    }
  }
  return j0;
}

// Cholesky A = L L^T (lower triangles only); false when A is not positive definite.
template <int P>
bool ritz_cholesky(const double (&A)[P][P], double (&L)[P][P]) {
  for (int j = 0; j < P; ++j) {
    double d = A[j][j];
    for (int q = 0; q < j; ++q) d -= L[j][q] * L[j][q];
    if (!(d > 0.0)) return false;
    const double ljj = std::sqrt(d);
    L[j][j] = ljj;
    const double inv = 1.0 / ljj;
    for (int i = j + 1; i < P; ++i) {
      double t = A[i][j];
      for (int q = 0; q < j; ++q) t -= L[i][q] * L[j][q];
      L[i][j] = t * inv;
    }
  }
  return true;
}

// Li = L^-1 (lower), so that each inverse-iteration step is two triangular matrix-vector
// products (independent accumulations instead of dependent substitutions).
template <int P>
void ritz_invert_lower(const double (&L)[P][P], double (&Li)[P][P]) {
  for (int i = 0; i < P; ++i) {
    double acc[P];
    for (int j = 0; j < P; ++j) acc[j] = 0.0;
    for (int q = 0; q < i; ++q) {
      const double l = L[i][q];
      for (int j = 0; j < P; ++j) acc[j] += l * Li[q][j];  // Li[q][j > q] = 0: fixed trip count
    }
    const double d = 1.0 / L[i][i];
    for (int j = 0; j < i; ++j) Li[i][j] = -d * acc[j];
    Li[i][i] = d;
    for (int j = i + 1; j < P; ++j) Li[i][j] = 0.0;
  }
}

// kInverseSteps steps x <- A^-1 x / |A^-1 x| = L^-T (L^-1 x), normalised, from e_j0;
// false when x degenerates.
template <int P>
bool ritz_inverse_iteration(const double (&Li)[P][P], int j0, double (&x)[P]) {
  for (int i = 0; i < P; ++i) x[i] = 0.0;
  x[j0] = 1.0;
  for (int step = 0; step < kInverseSteps; ++step) {
    double z[P];
    for (int i = 0; i < P; ++i) {
      double t = 0.0;
      for (int j = 0; j < P; ++j) t += Li[i][j] * x[j];
      z[i] = t;
    }
    for (int j = 0; j < P; ++j) x[j] = 0.0;
    for (int i = 0; i < P; ++i) {
      const double zi = z[i];
      for (int j = 0; j < P; ++j) x[j] += Li[i][j] * zi;
    }
    double nn = 0.0;
    for (int i = 0; i < P; ++i) nn += x[i] * x[i];
    if (!(nn > 0.0) || !std::isfinite(nn)) return false;
    const double sc = 1.0 / std::sqrt(nn);
    for (int i = 0; i < P; ++i) x[i] *= sc;
  }
  return true;
}

// The Rayleigh quotient x^T A x = sum lambda_low_j x_j^2 + |Yl x|^2.
template <int P>
double ritz_rayleigh(const double (&y)[6][P], const Eigen::VectorXd& lambda_low, const double (&x)[P]) {
  double rq = 0.0;
  for (int i = 0; i < P; ++i) rq += lambda_low(i) * x[i] * x[i];
  for (int q = 0; q < 6; ++q) {
    double t = 0.0;
    for (int i = 0; i < P; ++i) t += y[q][i] * x[i];
    rq += t * t;
  }
  return rq;
}

// lambda_min(A) < mu for the symmetric A (lower triangle of the P x P array), decided by the
// definiteness of A - mu I: true when its Cholesky factorisation breaks down. This is the exact
// test of which Ritz bounds (ritz_min_bound) are approximations: by Cauchy interlacing
// lambda'_min <= lambda_min of any compression of C, so a failing compression prunes, and on
// the full C it decides lambda'_min against mu directly (no eigen solve). Cholesky's rounding
// is relative to the diagonal (sqrt(a_ii a_jj)), so graded matrices such as diag(lambda) + B^T B
// are decided to about their own accuracy, as the Rayleigh quotients it replaces.
template <int P>
bool lmin_below_fixed(const double (&A)[P][P], double mu) {
  double S[P][P], L[P][P];
  for (int i = 0; i < P; ++i) {
    for (int j = 0; j < i; ++j) S[i][j] = A[i][j];
    S[i][i] = A[i][i] - mu;
  }
  return !ritz_cholesky<P>(S, L);
}

template <class Mat>
bool lmin_below(const Mat& A, double mu) {
  using Dyn = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, Mat::MaxRowsAtCompileTime,
                            Mat::MaxColsAtCompileTime>;
  Dyn S = A;
  S.diagonal().array() -= mu;
  const Eigen::LLT<Dyn, Eigen::Lower> llt(S);
  return llt.info() != Eigen::Success;
}

// ritz_min_bound for the fixed subspace size P (plain arrays, no dynamic sizes): the
// projected matrix, its Cholesky factor, inverse iteration from e_j0 (j0 the first
// smallest diagonal entry) and the Rayleigh quotient.
// With mu > -inf: -inf when lambda_min of the projected matrix is below mu (lmin_below_fixed),
// so that the candidate is pruned without the rest.
template <int P, class Y>
double ritz_min_bound_fixed(const Y& Yl, const Eigen::VectorXd& lambda_low, double mu = -kInf);

template <int P, class Y>
double ritz_min_bound_fixed(const Y& Yl, const Eigen::VectorXd& lambda_low, double mu) {
  double y[6][P], A[P][P], L[P][P], Li[P][P], x[P];
  double dmin = kInf;
  const int j0 = ritz_project<P>(Yl, lambda_low, y, A, &dmin);
  if (mu > -kInf && (dmin < mu || lmin_below_fixed<P>(A, mu))) return -kInf;
  if (!ritz_cholesky<P>(A, L)) return dmin;
  ritz_invert_lower<P>(L, Li);
  if (!ritz_inverse_iteration<P>(Li, j0, x)) return dmin;
  const double rq = ritz_rayleigh<P>(y, lambda_low, x);
  return std::isfinite(rq) ? std::min(dmin, rq) : dmin;
}

}  // namespace pdcal::detail

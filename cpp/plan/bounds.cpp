// The bounds and the bound pass of the planning searches (bounds.hpp).
#include "plan/bounds.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/parallel.hpp"
#include "plan/incremental.hpp"
#include "plan/kernels.hpp"
#include "plan/ritz.hpp"
#include "core/decompositions.hpp"

namespace pdcal::detail {

namespace {

// Candidates per GEMM sub-chunk in the bound pass.
constexpr int kChunk = 128;
// Candidates ahead whose blocks the bound pass prefetches.
constexpr std::size_t kPrefetch = 2;

// Rayleigh / Peierls / Hadamard bounds from the diagonal of C.
EigenBounds bounds_from_diagonal(const Eigen::Ref<const Eigen::VectorXd>& diag) {
  EigenBounds b;
  b.count = static_cast<int>(diag.size());
  if (b.count == 0) return b;
  b.lmin_ub = diag.minCoeff();
  b.lmax_lb = diag.maxCoeff();
  b.logdet_ub = diag.array().log().sum();
  b.inv_sqrt_lb = diag.array().rsqrt().sum();
  return b;
}

// Full rank, OT/O2/O3/O4: Ritz bounds from Yc = J P, capped by interlacing. With `best` (the
// fast search, bs.count_test): *cut when the candidate cannot beat it (lmin_threshold: by
// interlacing, or by lmin_below on the projected matrix), the bounds then not computed.
template <class Yb>
EigenBounds probe_bounds(const BoundSetup& bs, const Yb& Yc, const Eigen::VectorXd& lambda, ObservabilityIndex index,
                         const SetScore* best = nullptr, bool* cut = nullptr) {
  EigenBounds eb;
  eb.count = bs.k;
  eb.lmax_lb = ritz_max(Yc.leftCols(bs.high), lambda);
  double mu = -kInf;
  if (best && best->rank == bs.k) mu = lmin_threshold(index, *best, eb.lmax_lb);
  if (mu > -kInf && bs.interlace < mu) {
    *cut = true;
    return eb;
  }
  double rb;
  if (bs.low == kRitzLow) {
    rb = ritz_min_bound_fixed<kRitzLow>(Yc.rightCols(bs.low), bs.lambda_low, mu);
  } else if (bs.low == kRitzLowFast) {
    rb = ritz_min_bound_fixed<kRitzLowFast>(Yc.rightCols(bs.low), bs.lambda_low, mu);
  } else {
    if (mu > -kInf) {
      using Small = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kRitzLow, kRitzLow>;
      Small A(bs.low, bs.low);
      A.noalias() = Yc.rightCols(bs.low).transpose() * Yc.rightCols(bs.low);
      A.diagonal() += bs.lambda_low;
      if (lmin_below(A, mu)) {
        *cut = true;
        return eb;
      }
    }
    rb = ritz_min_bound(Yc.rightCols(bs.low), bs.lambda_low);
  }
  if (rb == -kInf) {
    *cut = true;
    return eb;
  }
  eb.lmin_ub = std::min(bs.interlace, rb);
  return eb;
}

// Full rank, O1 / O5: the diagonal of C from B = Yc; O1 exactly, det(I + B diag(1/lambda) B^T).
template <class Yb>
EigenBounds full_rank_bounds(const BoundSetup& bs, const Yb& Yc, const Eigen::VectorXd& lambda,
                             ObservabilityIndex index, Eigen::VectorXd& diag) {
  EigenBounds eb;
  if (index == ObservabilityIndex::O1) {
    eb.count = bs.k;  // O1 needs the count and log det only
  } else {
    diag.head(bs.k) = lambda + Yc.colwise().squaredNorm().transpose();
    eb = bounds_from_diagonal(diag.head(bs.k));
  }
  if (index == ObservabilityIndex::O1) {
    Eigen::Matrix<double, 6, 6> G = Yc * bs.inv_lambda.asDiagonal() * Yc.transpose();
    G.diagonal().array() += 1.0;
    Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(G);
    eb.logdet_ub = bs.logdet_m + 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  }
  return eb;
}

// deficient_bounds' determinant bound where the candidate surely fills all nn = k - r < 6 null
// directions (every eigenvalue g of F = B0^T B0 counted as deficient_bounds counts them), without
// eigen solves:
// with G = I + Br Lambda_r^-1 Br^T = L L^T and W = L^-1 B0 (the Schur complement on the new
// directions, then the determinant lemma, as there),
//     det C = prod lambda_r * det G * det(W^T W),
// W^T W inflated by 1e3 eps of its trace (its rounding). NaN where that does not hold (the caller
// takes the eigen path).
template <class Yb>
double det_bound_all_counted(const BoundSetup& bs, const Yb& Yc, const Eigen::VectorXd& lambda, double tol) {
  constexpr double kEps = std::numeric_limits<double>::epsilon();
  const int r = bs.r, nn = bs.k - r;
  double F0[6][6], trF = 0.0;  // F = B0^T B0 (lower triangle)
  for (int a = 0; a < nn; ++a)
    for (int c = 0; c <= a; ++c) {
      double t = 0.0;
      for (int i = 0; i < 6; ++i) t += Yc(i, r + a) * Yc(i, r + c);
      F0[a][c] = t;
      if (a == c) trF += t;
    }
  // Every g counted when g_min + 1e3 eps g_max > tol^2 (lambda_1 + g_max); g_max lies in
  // [trF / nn, trF], so g_min > shift is enough (the largest threshold less the smallest inflation),
  // decided by the definiteness of F - shift I where shift > 0.
  const double shift = tol * tol * (lambda(0) + trF) - 1e3 * kEps * trF / nn;
  if (!(trF > 0.0)) return kNaN;
  if (shift >= 0.0) {
    for (int a = 0; a < 6; ++a)
      for (int c = 0; c <= a; ++c)
        if (a >= nn) F0[a][c] = a == c ? 1.0 : 0.0;
    for (int a = 0; a < nn; ++a) F0[a][a] -= shift;
    double Lt[6][6];
    if (!ritz_cholesky<6>(F0, Lt)) return kNaN;
  }
  double G[6][6], L[6][6];
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j <= i; ++j) {
      double t = 0.0;
      for (int q = 0; q < r; ++q) t += Yc(i, q) * Yc(j, q) * bs.inv_lambda(q);
      G[i][j] = t + (i == j ? 1.0 : 0.0);
    }
  if (!ritz_cholesky<6>(G, L)) return kNaN;
  double W[6][6];  // W = L^-1 B0, 6 x nn
  for (int c = 0; c < nn; ++c)
    for (int i = 0; i < 6; ++i) {
      double t = Yc(i, r + c);
      for (int q = 0; q < i; ++q) t -= L[i][q] * W[q][c];
      W[i][c] = t / L[i][i];
    }
  double F[6][6], Lf[6][6], tr = 0.0;
  for (int a = 0; a < nn; ++a)
    for (int c = 0; c <= a; ++c) {
      double t = 0.0;
      for (int i = 0; i < 6; ++i) t += W[i][a] * W[i][c];
      F[a][c] = t;
      if (a == c) tr += t;
    }
  for (int a = 0; a < 6; ++a)  // the unused rows as identity: log 1 = 0
    for (int c = 0; c <= a; ++c)
      if (a >= nn) F[a][c] = a == c ? 1.0 : 0.0;
  for (int a = 0; a < nn; ++a) F[a][a] += 1e3 * kEps * tr;
  if (!ritz_cholesky<6>(F, Lf)) return kNaN;
  double prod = 1.0;
  for (int i = 0; i < 6; ++i) prod *= L[i][i] * Lf[i][i];
  return bs.logdet_m + 2.0 * std::log(prod);
}

// Rank deficient: range columns give C_jj = lambda_j + |b_j|^2; the new directions the
// eigenvalues g of the Gram B0 B0^T, inflated by their rounding so that they stay optimistic.
// With bs.det_bound (O1), log det also by the identity (compress()'s basis, B0 = U0 S0 W0^T
// with the rho counted directions U0, Q the other 6 - rho eigenvectors of B0 B0^T):
//   det C = det(S0^2) det(Lambda_r + Br^T (I - U0 U0^T) Br)
//         = prod g_counted * prod lambda_r * det(I + Q^T Br Lambda_r^-1 Br^T Q)
// (Schur complement on the new directions, then the determinant lemma), exact when the
// exact evaluation counts the same rho, and the rank bound is optimistic otherwise.
// With bs.null_only (k - r >= 6, Yc = B0 alone) the rank bound is r + 6 and log det is bounded by
// the identity with Q empty and g + noise for every eigenvalue: prod (g_j + noise) = det(G + noise I)
// (a candidate of lower rank cannot win against rank r + 6, and is evaluated when none has it).
template <class Yb>
EigenBounds deficient_bounds(const BoundSetup& bs, const Yb& Yc, const Eigen::VectorXd& lambda, double tol,
                             Eigen::VectorXd& diag) {
  constexpr double kEps = std::numeric_limits<double>::epsilon();
  const int r = bs.r, nn = bs.k - r;
  if (bs.null_only) {
    Eigen::Matrix<double, 6, 6> G = Yc * Yc.transpose();
    G.diagonal().array() += 1e3 * kEps * G.trace();
    const Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(G);
    EigenBounds b;
    b.count = r + 6;
    b.logdet_ub = llt.info() == Eigen::Success ? bs.logdet_m + 2.0 * llt.matrixLLT().diagonal().array().log().sum()
                                               : kInf;
    return b;
  }
  if (bs.det_bound && r > 0 && nn < 6) {
    const double ld = det_bound_all_counted(bs, Yc, lambda, tol);
    if (!std::isnan(ld)) {
      EigenBounds b;
      b.count = bs.k;
      b.logdet_ub = ld;
      return b;
    }
  }
  diag.head(r) = lambda.head(r) + Yc.leftCols(r).colwise().squaredNorm().transpose();
  // The nonzero eigenvalues of the new directions' Gram G = B0 B0^T (6 x 6) are those of
  // F = B0^T B0 (nn x nn), the smaller eigen problem where nn < 6 (1 x 1 and 2 x 2 at the last
  // additions before full rank); with the eigenvectors where the determinant bound needs them.
  using Small = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6>;
  const auto B0 = Yc.rightCols(nn);
  const bool by_f = nn < 6;
  // (lazyProduct: coefficient-wise, a general matrix product costs more than it saves at this size)
  const Small F = by_f ? Small(B0.transpose().lazyProduct(B0)) : Small(B0.lazyProduct(B0.transpose()));
  const int m = static_cast<int>(F.rows());
  const bool vectors = bs.det_bound && r > 0;
  const Eigen::SelfAdjointEigenSolver<Small> es(F, vectors ? Eigen::ComputeEigenvectors : Eigen::EigenvaluesOnly);
  const auto& g = es.eigenvalues();  // ascending
  const double gmax = std::max(g(m - 1), 0.0);
  const double noise = 1e3 * kEps * gmax;
  const double threshold = tol * tol * ((r > 0 ? lambda(0) : 0.0) + gmax);
  int rho = 0;
  for (int j = m - 1; j >= 0 && rho < std::min(nn, 6); --j)
    if (g(j) + noise > threshold) diag(r + rho++) = std::max(g(j), 0.0) + noise;
  EigenBounds b = bounds_from_diagonal(diag.head(r + rho));
  if (bs.det_bound && rho > 0) {
    double ld = bs.logdet_m + diag.segment(r, rho).array().log().sum();
    const int q = 6 - rho;
    if (q > 0 && r > 0) {
      // Q: an orthonormal basis of the directions of R^6 that the counted ones leave, the
      // complement (by a QR) of the counted eigenvectors of G: B0 w_j for those w_j of F.
      using Tall = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, 6>;
      const Tall U = by_f ? Tall(B0 * es.eigenvectors().rightCols(rho)) : Tall(es.eigenvectors().rightCols(rho));
      const Eigen::HouseholderQR<Tall> qr(U);
      const Eigen::Matrix<double, 6, 6> full = qr.householderQ();
      const Small Q = full.rightCols(q);
      const Eigen::Matrix<double, 6, 6> H =
          (Yc.leftCols(r) * bs.inv_lambda.asDiagonal()).lazyProduct(Yc.leftCols(r).transpose());
      Small Gq = Q.transpose() * H * Q;
      Gq.diagonal().array() += 1.0;
      const Eigen::LLT<Small> llt(Gq);
      ld = llt.info() == Eigen::Success ? ld + 2.0 * llt.matrixLLT().diagonal().array().log().sum() : kInf;
    }
    if (ld < b.logdet_ub) b.logdet_ub = ld;
  }
  return b;
}

}  // namespace

// `fast` (the fast search): below full rank on O1, bound log det by the determinant identity of
// deficient_bounds instead of Hadamard's inequality alone (the reference); at full rank on
// OT/O2/O3/O4, prune by the definiteness tests of lmin_below.
BoundSetup bound_setup(const IncrementalScorer& sc, ObservabilityIndex index, bool fast) {
  const bool det_bound = fast;
  BoundSetup bs;
  const int k = sc.columns();
  const Eigen::VectorXd& lambda = sc.lambda();
  bs.k = k;
  bs.r = sc.rank();
  bs.full_rank = bs.r == k;
  bs.probe = bs.full_rank && k > kRitzHigh &&
             (index == ObservabilityIndex::OT || index == ObservabilityIndex::O2 ||
              index == ObservabilityIndex::O3 || index == ObservabilityIndex::O4);
  std::vector<int> p_index;  // eigenvalue indices of the columns of P
  bs.high = std::min(kRitzHigh, k);
  bs.low = std::min(fast ? kRitzLowFast : kRitzLow, k - bs.high);
  if (bs.probe) {
    for (int t = 0; t < bs.high; ++t) p_index.push_back(t);         // largest
    for (int t = 0; t < bs.low; ++t) p_index.push_back(k - 1 - t);  // smallest
    bs.lambda_low = lambda.tail(bs.low).reverse();
  } else {
    p_index.resize(k);
    std::iota(p_index.begin(), p_index.end(), 0);
  }
  if (!bs.full_rank && det_bound && index == ObservabilityIndex::O1 && k - bs.r >= 6) {
    bs.null_only = true;
    p_index.erase(p_index.begin(), p_index.begin() + bs.r);
  }
  bs.P.resize(k, static_cast<Eigen::Index>(p_index.size()));
  for (std::size_t j = 0; j < p_index.size(); ++j) bs.P.col(j) = sc.basis().col(p_index[j]);
  bs.interlace = (bs.full_rank && k >= 7) ? lambda(k - 7) : kInf;
  bs.count_test = fast && bs.probe;
  bs.fast_screen = fast && (index == ObservabilityIndex::OT || index == ObservabilityIndex::O2 ||
                            index == ObservabilityIndex::O3 || index == ObservabilityIndex::O4);
  if (bs.full_rank && index == ObservabilityIndex::O1) {
    bs.logdet_m = lambda.array().log().sum();
    bs.inv_lambda = lambda.cwiseInverse();
  }
  if (!bs.full_rank && det_bound && index == ObservabilityIndex::O1) {
    bs.det_bound = true;
    bs.logdet_m = lambda.head(bs.r).array().log().sum();
    bs.inv_lambda = lambda.head(bs.r).cwiseInverse();
  }
  return bs;
}

// The bound pass: rank bound and optimistic index of every candidate not excluded (one
// GEMM per chunk of candidates); excluded ones keep rank_ub -1. With `best` (probe_bounds'
// count test) the candidates that cannot beat it get rank_ub -2.
void bound_pass(const IncrementalScorer& sc, const BoundSetup& bs, const std::vector<char>& excluded,
                ObservabilityIndex index, int threads, std::vector<int>& rank_ub, std::vector<double>& bound,
                const SetScore* best) {
  const BlocksView v = PlanningInternals::view(sc);
  const Eigen::VectorXd& lambda = sc.lambda();
  const double tol = PlanningInternals::tol(sc);
  // Yc = J_c P by the fixed-size kernel (plan/kernels.hpp), one candidate at a time.
  const int w = static_cast<int>(bs.P.cols()), nv = (w + 3) / 4;
  const BlockTimes times = block_times_for(nv);
  const std::vector<double> Pm = times ? padded_rows(bs.P) : std::vector<double>{};
  parallel_chunks(static_cast<std::size_t>(v.n_candidates), threads, [&](std::size_t b, std::size_t e, int) {
    Eigen::MatrixXd Y;
    std::vector<double> X(static_cast<std::size_t>(24 * nv));
    Eigen::VectorXd diag(bs.k + 6);
    auto bound_of = [&](int c, const auto& Yc) {
      bool cut = false;
      const EigenBounds eb = bs.probe       ? probe_bounds(bs, Yc, lambda, index, best, &cut)
                             : bs.full_rank ? full_rank_bounds(bs, Yc, lambda, index, diag)
                                            : deficient_bounds(bs, Yc, lambda, tol, diag);
      if (cut) {
        rank_ub[c] = -2;
        return;
      }
      rank_ub[c] = eb.count;
      bound[c] = optimistic_index(index, eb);
    };
    if (times) {
      using RowBlock = Eigen::Map<const Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::RowMajor>, 0, Eigen::OuterStride<>>;
      const RowBlock Yc(X.data(), 6, w, Eigen::OuterStride<>(4 * nv));
      const Eigen::Index block_doubles = 6 * v.stride;
      for (std::size_t c = b; c < e; ++c) {
        // The block kPrefetch candidates ahead on its way while this one is bounded.
        if (c + kPrefetch < e) {
          const char* next = reinterpret_cast<const char*>(v.data + static_cast<Eigen::Index>(c + kPrefetch) * block_doubles);
          for (Eigen::Index off = 0; off < block_doubles * 8; off += 64) __builtin_prefetch(next + off);
        }
        if (excluded[c]) continue;
        times(v.data + 6 * static_cast<Eigen::Index>(c) * v.stride, v.stride, v.k, Pm.data(), X.data());
        bound_of(static_cast<int>(c), Yc);
      }
      return;
    }
    for (std::size_t s = b; s < e; s += kChunk) {
      const int len = static_cast<int>(std::min<std::size_t>(kChunk, e - s));
      Y.noalias() = v.rows(static_cast<int>(s), len) * bs.P;
      for (int t = 0; t < len; ++t) {
        const int c = static_cast<int>(s) + t;
        if (!excluded[c]) bound_of(c, Y.middleRows(6 * t, 6));
      }
    }
  });
}

bool min_eigenvalue_below(const Eigen::MatrixXd& A, double mu) {
  if (A.rows() != A.cols()) throw Error("min_eigenvalue_below: the matrix is not square");
  if (A.rows() == kRitzLow) {  // the bound pass's fixed-size path
    double a[kRitzLow][kRitzLow];
    for (int i = 0; i < kRitzLow; ++i)
      for (int j = 0; j <= i; ++j) a[i][j] = A(i, j);
    return lmin_below_fixed<kRitzLow>(a, mu);
  }
  return lmin_below(A, mu);
}

}  // namespace pdcal::detail

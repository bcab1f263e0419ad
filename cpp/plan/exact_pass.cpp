// The exact evaluations of the pruned best addition (exact_pass.hpp): the screens before an
// exact eigen solve, the batches and the best addition itself.
#include "plan/exact_pass.hpp"

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "core/parallel.hpp"
#include "plan/incremental.hpp"
#include "plan/ritz.hpp"
#include "core/decompositions.hpp"

namespace pdcal::detail {

namespace {
// Inverse-iteration steps on the full updated matrix in the screen before an exact evaluation.
constexpr int kScreenSteps = 3;
// Power-iteration steps for lambda'_max in the fast search's screen.
constexpr int kPowerSteps = 4;
// ExactPass::quick_screen's relative margin on its threshold (its product's rounding).
constexpr double kQuickMargin = 1e-6;

// The widest block of quick_screen (the block kernel's), and its blocks: 6 rows, row-major.
constexpr int kMaxCols = 4 * kMaxBlockVectors;
using Rows = Eigen::Map<Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::RowMajor>, 0, Eigen::OuterStride<>>;

// quick_screen's test: C - mu I positive definite, C = diag(lt) + Bc^T Bc on the first `cols`
// columns of Bc, decided on the Schur complement of C - mu I on the columns N with lt_j <= 2 mu
// (the rest, P, go into the 6 x 6 factor L; see quick_screen).
bool shifted_definite(const Rows& Bc, const double* lt, int cols, double mu) {
  Eigen::Matrix<double, 6, 6> K = Eigen::Matrix<double, 6, 6>::Identity();
  int rest[kMaxCols];
  int m = 0;
  for (int j = 0; j < cols; ++j) {
    if (lt[j] > 2.0 * mu)
      K.selfadjointView<Eigen::Lower>().rankUpdate(Bc.col(j), 1.0 / (lt[j] - mu));
    else
      rest[m++] = j;
  }
  if (m == 0) return true;  // C - mu I >= diag(lt - mu) > 0
  const Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(K);
  if (llt.info() != Eigen::Success) return true;
  Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxCols> W(6, m);
  for (int t = 0; t < m; ++t) W.col(t) = Bc.col(rest[t]);
  llt.matrixL().solveInPlace(W);
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxCols, kMaxCols> S = W.transpose() * W;
  for (int t = 0; t < m; ++t) S(t, t) += lt[rest[t]] - mu;
  return Eigen::LLT<decltype(S)>(S).info() == Eigen::Success;
}

}  // namespace

// The fast search's screen (any rank; C the compressed update, d = its size, the rank of the set
// with the candidate unless eigenvalues of C fall below the rank threshold, and then the candidate
// cannot beat a best of rank d either): the threshold mu on lambda'_min that best0 and a lower
// bound on lambda'_max allow (lmin_threshold), decided by the definiteness of C - mu I (lmin_below)
// instead of inverse iteration. Passing it, lambda'_min >= mu is known, and both ends are then
// bounded by Rayleigh quotients: inverse iteration with the factor of C - mu I (shifted just below
// lambda'_min, so a few steps converge) from the smallest diagonal entry, power iteration on C
// from the first (largest eigenvalue of M).
bool ExactPass::fast_screen(const Eigen::MatrixXd& C, const SetScore& best0) const {
  const Eigen::Index d = C.rows();
  if (best0.rank != d || d == 0) return true;
  EigenBounds eb;
  eb.count = static_cast<int>(d);
  Eigen::Index j0 = 0;
  eb.lmin_ub = C.diagonal().minCoeff(&j0);
  eb.lmax_lb = C.diagonal().maxCoeff();
  if (d >= 2) {  // the larger eigenvalue of C's leading 2 x 2 block (ritz_max on C)
    const double a = C(0, 0), c = C(1, 1), b = C(1, 0);
    eb.lmax_lb = std::max(eb.lmax_lb, 0.5 * (a + c) + std::sqrt(0.25 * (a - c) * (a - c) + b * b));
  }
  if (d == bs_.k) eb.lmin_ub = std::min(eb.lmin_ub, bs_.interlace);
  const double mu = lmin_threshold(index_, best0, eb.lmax_lb);
  if (!(mu > -kInf)) return true;
  if (eb.lmin_ub < mu) return false;
  Eigen::MatrixXd S = C;
  S.diagonal().array() -= mu;
  const Eigen::LLT<Eigen::MatrixXd> shifted(S);
  if (shifted.info() != Eigen::Success) return false;  // lambda'_min < mu (lmin_below)
  Eigen::VectorXd x = Eigen::VectorXd::Unit(d, j0);
  for (int step = 0; step < kScreenSteps; ++step) {
    x = shifted.solve(x);
    const double nx = x.norm();
    if (!(nx > 0.0) || !std::isfinite(nx)) return true;
    x /= nx;
  }
  Eigen::VectorXd y = Eigen::VectorXd::Unit(d, 0);
  for (int step = 0; step < kPowerSteps; ++step) {
    y = C * y;
    const double ny = y.norm();
    if (!(ny > 0.0) || !std::isfinite(ny)) return true;
    y /= ny;
  }
  const double rq_min = x.dot(C * x), rq_max = y.dot(C * y);
  if (std::isfinite(rq_min)) eb.lmin_ub = std::min(eb.lmin_ub, rq_min);
  if (std::isfinite(rq_max)) eb.lmax_lb = std::max(eb.lmax_lb, rq_max);
  return can_beat(eb.count, optimistic_index(index_, eb), best0, true, index_);
}

// fast_screen's definiteness test before the exact path forms anything, on B = J_c V by the block
// kernel (k <= 48). C = diag(lt) + Bc^T Bc has for columns Bc M's range columns of B (lt = lambda)
// and the new directions (lt = 0): below full rank, with nn = k - r <= 6 null columns, the first
// `need` = best0.rank - r of U0 S0 from the SVD of B0 as compress() takes them (a candidate whose
// (need + 1)-th singular value is not clearly below the rank threshold may reach a higher rank: not
// screened); with nn > 6 and best0.rank = k, B0 itself (where the candidate fills every null
// direction, U0 S0 = B0 W0 with W0 square, an orthogonal change of basis that leaves definiteness
// and -mu I unchanged; where it does not, its rank is below k and it cannot beat best0). With mu as
// in fast_screen (lmin_threshold from C's diagonal and leading 2 x 2 block), the columns split into
// P (lt_j > 2 mu) and N (the rest: the few smallest eigenvalues of M and the new directions).
// C - mu I is positive definite if and only if its Schur complement on N is, and by Woodbury that is
//     S = diag(lt_N - mu) + W^T W,   W = L^-1 Bc_N,   L L^T = I_6 + Bc_P diag(lt_P - mu)^-1 Bc_P^T,
// a 6 x 6 factor and an |N| x |N| test instead of the product, the d x d matrix and its
// factorisation (lt_P - mu > lt_P / 2 keeps L's conditioning). The tests run against mu lowered by
// kQuickMargin (this product's rounding differs from the exact path's). False: lambda'_min < mu, the
// candidate cannot beat best0.
bool ExactPass::quick_screen(int c, const SetScore& best0) const {
  const int k = bs_.k, r = sc_.rank(), d = best0.rank, nn = k - r, need = d - r;
  if (!bs_.fast_screen || need < 0 || d > k || d == 0 || k > kMaxCols) return true;
  const BlocksView v = PlanningInternals::view(sc_);
  double X[6 * kMaxCols];
  Rows B(X, 6, k, Eigen::OuterStride<>(4 * vnv_));
  if (vtimes_)
    vtimes_(v.data + 6 * static_cast<Eigen::Index>(c) * v.stride, v.stride, v.k, Vm_.data(), X);
  else
    B = v.block(c) * sc_.basis();
  const Eigen::VectorXd& lambda = sc_.lambda();
  // The columns of C (or of a matrix with C's definiteness against mu): M's range, then the new
  // directions.
  double Y[6 * kMaxCols], lt[kMaxCols];
  Rows Bc(Y, 6, k, Eigen::OuterStride<>(kMaxCols));
  int cols = r;
  Bc.leftCols(r) = B.leftCols(r);
  for (int j = 0; j < r; ++j) lt[j] = lambda(j);
  double mu_sv = kInf;  // the smallest counted new direction's sigma^2 (a diagonal entry of C)
  if (nn > 0 && need > 0) {
    if (nn <= 6) {
      // (Dynamic rows with at most 6: with 6 fixed rows the singular values would be a fixed 6-vector.)
      using Small = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6>;
      const Eigen::JacobiSVD<Small> svd(Small(B.rightCols(nn)), Eigen::ComputeThinU);
      const auto& sv = svd.singularValues();
      const double smax = std::sqrt(lambda(0) + sv(0) * sv(0));
      const double tol = PlanningInternals::tol(sc_);
      // rank r + rho, rho the singular values above tol smax (compress): where the (need+1)-th is
      // clearly below, the rank is d at most, and C (rank d) has these columns; rank below d loses.
      if (need > sv.size() || (need < sv.size() && !(sv(need) < 0.5 * tol * smax))) return true;
      for (int j = 0; j < need; ++j) {
        Bc.col(cols) = svd.matrixU().col(j) * sv(j);
        lt[cols++] = 0.0;
      }
      mu_sv = sv(need - 1) * sv(need - 1);
    } else if (d == k) {
      // Every null direction filled: B0 itself is U0 S0 up to an orthogonal change of basis
      // (W0 square), which leaves definiteness and -mu I unchanged; otherwise the rank is below k.
      Bc.middleCols(cols, nn) = B.rightCols(nn);
      for (int j = 0; j < nn; ++j) lt[cols++] = 0.0;
    } else {
      return true;
    }
  }
  double lmax_lb = 0.0, lmin_ub = mu_sv;
  for (int j = 0; j < cols; ++j) {
    const double dj = lt[j] + Bc.col(j).squaredNorm();
    lmax_lb = std::max(lmax_lb, dj);
    lmin_ub = std::min(lmin_ub, dj);
  }
  if (r >= 2) {
    const double a = lt[0] + Bc.col(0).squaredNorm(), cc = lt[1] + Bc.col(1).squaredNorm(),
                 b = Bc.col(0).dot(Bc.col(1));
    lmax_lb = std::max(lmax_lb, 0.5 * (a + cc) + std::sqrt(0.25 * (a - cc) * (a - cc) + b * b));
  }
  if (d == k) lmin_ub = std::min(lmin_ub, bs_.interlace);
  const double mu0 = lmin_threshold(index_, best0, lmax_lb);
  if (!(mu0 > -kInf)) return true;
  const double mu = mu0 * (1.0 - kQuickMargin);
  if (lmin_ub < mu) return false;
  return shifted_definite(Bc, lt, cols, mu);
}

// Before an exact evaluation in the probe case: a Rayleigh bound on the full C (a few steps
// of inverse iteration with its Cholesky factor, from the smallest direction of M) against
// the best known when the batch started (so independent of the thread count).
bool ExactPass::screen(const Eigen::MatrixXd& C, const Eigen::MatrixXd& B, const SetScore& best0,
                       bool have_best0) const {
  if (!have_best0) return true;
  const int k = bs_.k;
  if (bs_.fast_screen) return fast_screen(C, best0);
  Eigen::LLT<Eigen::MatrixXd> llt(C);
  if (llt.info() != Eigen::Success) return true;
  EigenBounds eb;
  eb.count = k;
  eb.lmax_lb = std::max(ritz_max(B.leftCols(bs_.high), sc_.lambda()), C.diagonal().maxCoeff());
  Eigen::VectorXd x = Eigen::VectorXd::Unit(k, k - 1);
  for (int step = 0; step < kScreenSteps; ++step) {
    x = llt.solve(x);
    const double nx = x.norm();
    if (!(nx > 0.0) || !std::isfinite(nx)) return true;
    x /= nx;
  }
  const double rq = x.dot(C * x);
  if (!std::isfinite(rq)) return true;
  eb.lmin_ub = std::min({bs_.interlace, C.diagonal().minCoeff(), rq});
  return can_beat(k, optimistic_index(index_, eb), best0, have_best0, index_);
}

void ExactPass::evaluate(const std::vector<int>& batch) {
  using PI = PlanningInternals;
  const SetScore best0 = best_;
  const bool have_best0 = have_best_;
  if (scores_.size() < batch.size()) {
    scores_.resize(batch.size());
    done_.resize(batch.size(), 1);
  }
  struct Screen {
    const ExactPass& pass;
    const SetScore& best0;
    bool have_best0;
    bool quick(int c) const { return !have_best0 || pass.quick_screen(c, best0); }
    bool operator()(const Eigen::MatrixXd& C, const Eigen::MatrixXd& B) const {
      return pass.screen(C, B, best0, have_best0);
    }
  };
  const Screen screen{*this, best0, have_best0};
  parallel_for(batch.size(), threads_, [&](std::size_t i) {
    if (bs_.probe || bs_.fast_screen) {
      Eigen::VectorXd sv;
      done_[i] = PI::screened_singular_values_with(sc_, batch[i], screen, sv);
      if (done_[i]) scores_[i] = score_from_singular_values(sv, index_, PI::tol(sc_));
    } else {
      done_[i] = 1;
      scores_[i] = score_from_singular_values(PI::singular_values_with(sc_, batch[i]), index_, PI::tol(sc_));
    }
  });
  take(batch);
}

// The best of the batch in order: strictly better, or as good with a lower candidate index.
void ExactPass::take(const std::vector<int>& batch) {
  for (std::size_t i = 0; i < batch.size(); ++i) {
    if (!done_[i]) continue;
    ++out.exact;
    const int c = batch[i];
    const SetScore& s = scores_[i];
    log.emplace_back(c, s);
    const bool wins = out.candidate < 0 ? (!have_best_ || better(s, best_, index_))
                                        : (better(s, best_, index_) || (!better(best_, s, index_) && c < out.candidate));
    if (wins) {
      out.candidate = c;
      out.score = s;
      best_ = s;
      have_best_ = true;
    }
  }
}

void evaluate_in_order(ExactPass& pass, const std::vector<int>& order, const std::vector<int>& rank_ub,
                       const std::vector<double>& bound) {
  std::vector<int> batch;
  for (std::size_t pos = 0; pos < order.size();) {
    batch.clear();
    const std::size_t limit = std::max<std::size_t>(kBatch, pos / 4);
    while (pos < order.size() && batch.size() < limit) {
      const int c = order[pos];
      if (!pass.promising(rank_ub[c], bound[c])) {
        pos = order.size();  // sorted: nothing later can beat it either
        break;
      }
      batch.push_back(c);
      ++pos;
    }
    if (!batch.empty()) pass.evaluate(batch);
  }
}

AddOutcome best_addition(const IncrementalScorer& sc, const BoundSetup& bs, const std::vector<char>& excluded,
                         ObservabilityIndex index, const SetScore* incumbent, int threads,
                         std::vector<int>* seeds) {
  const int N = PlanningInternals::view(sc).n_candidates;
  ExactPass pass(sc, bs, index, incumbent, threads);
  std::vector<char> seeded;
  if (seeds && bs.count_test) {
    std::vector<int> batch;
    seeded.assign(N, 0);
    for (int c : *seeds)
      if (!excluded[c] && !seeded[c]) {
        seeded[c] = 1;
        batch.push_back(c);
      }
    if (!batch.empty()) pass.evaluate(batch);
  }
  std::vector<int> rank_ub(N, -1);
  std::vector<double> bound(N, kNaN);
  bound_pass(sc, bs, excluded, index, threads, rank_ub, bound, bs.count_test ? pass.best() : nullptr);
  const BoundOrder key_less{rank_ub, bound, minimised(index)};
  long long open = 0;
  int first = -1;
  for (int c = 0; c < N; ++c) {
    if (rank_ub[c] == -1) continue;
    ++open;
    if (rank_ub[c] < 0 || (!seeded.empty() && seeded[c])) continue;
    if (first < 0 || key_less(c, first)) first = c;
  }
  if (first >= 0) {
    // The most promising candidate first: its exact value prunes most of the rest.
    if (pass.promising(rank_ub[first], bound[first])) pass.evaluate({first});
    std::vector<int> order;
    for (int c = 0; c < N; ++c)
      if (rank_ub[c] >= 0 && c != first && (seeded.empty() || !seeded[c]) && pass.promising(rank_ub[c], bound[c]))
        order.push_back(c);
    std::sort(order.begin(), order.end(), key_less);
    evaluate_in_order(pass, order, rank_ub, bound);
  }
  pass.out.pruned = open - pass.out.exact;
  if (seeds && bs.count_test) {
    // The next seeds: the best kBatch exact values of this addition (ties to the lowest index).
    auto& log = pass.log;
    std::sort(log.begin(), log.end(), [index](const auto& a, const auto& b) {
      if (better(a.second, b.second, index)) return true;
      if (better(b.second, a.second, index)) return false;
      return a.first < b.first;
    });
    seeds->clear();
    for (std::size_t i = 0; i < log.size() && static_cast<int>(seeds->size()) < kBatch; ++i)
      seeds->push_back(log[i].first);
  }
  return pass.out;
}

}  // namespace pdcal::detail

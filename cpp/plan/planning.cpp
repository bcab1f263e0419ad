// Measurement configuration planning: observability indices, the exact incremental
// evaluator with pruning bounds, and the SFFS / greedy / exchange searches.
//
// Notation. The current set's stacked Jacobian H (6m x k) has the SVD H = U S V^T; the
// information matrix is M = H^T H = V diag(lambda) V^T, lambda = S^2 (descending, exactly
// zero beyond the rank r). Adding candidate c with block J (6 x k) gives
//     M' = M + J^T J = V (diag(lambda) + B^T B) V^T,      B = J V   (6 x k),
// so the singular values of [H; J] are the square roots of the eigenvalues of the k x k
// matrix C = diag(lambda) + B^T B. When r < k the null directions of M are compressed
// away (see compress()), so C only ever holds the nonzero eigenvalues.
//
// Bounds (all on the eigenvalues lambda' of C, i.e. squared singular values):
//   Rayleigh:     lambda'_min <= x^T C x <= lambda'_max for every unit x; with x = e_j,
//                 C_jj = lambda_j + |B e_j|^2; with x an approximate smallest Ritz vector
//                 of C on the span of the smallest eigenvectors of M, a tight bound
//   Interlacing:  lambda'_min <= lambda_(7th smallest) (J^T J has rank <= 6), full rank only
//   Peierls:      sum f(lambda'_i) >= sum f(C_jj) for convex f (f = x^-1/2 gives O5), and
//                 sum log lambda'_i <= sum log C_jj (Hadamard, O1 when r < k)
//   Determinant:  det M' = det M * det(I_6 + B diag(1/lambda) B^T) (O1, full rank, exact)
// optimistic_index() turns them into a bound on each index that no exact value can beat;
// candidates are evaluated exactly in order of that bound until it cannot beat the best.
#include "pdcal/planning.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <memory>
#include <numeric>

#include "core/parallel.hpp"
#include "pdcal/design.hpp"
#include "plan/kernels.hpp"
#include "plan/search.hpp"

namespace pdcal {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
// Relative slack on the pruning test, covering rounding in bounds and exact values.
constexpr double kBoundSlack = 1e-8;
// Candidates evaluated exactly per parallel batch (fixed, so that the work done does
// not depend on the thread count).
constexpr int kBatch = 64;
// Candidates per GEMM sub-chunk in the bound pass.
constexpr int kChunk = 128;
// Candidates ahead whose blocks the bound pass prefetches.
constexpr std::size_t kPrefetch = 2;
// Rayleigh-Ritz subspaces of the full-rank bound pass: this many smallest and largest
// eigenvectors of M, and the inverse-iteration steps for the smallest Ritz vector.
constexpr int kRitzLow = 12;
// The fast search's smallest-eigenvector count (its exact definiteness test on the compression
// prunes as well on fewer of them, and the bound pass's product is that much smaller).
constexpr int kRitzLowFast = 6;
constexpr int kRitzHigh = 2;
constexpr int kInverseSteps = 6;
// Inverse-iteration steps on the full updated matrix in the screen before an exact evaluation.
constexpr int kScreenSteps = 3;
// Power-iteration steps for lambda'_max in the fast search's screen.
constexpr int kPowerSteps = 4;
// ExactPass::quick_screen's relative margin on its threshold (its product's rounding).
constexpr double kQuickMargin = 1e-6;

using BlockMap = Eigen::Map<const MatrixXdR, 0, Eigen::OuterStride<>>;

// A view of the (6N x k) candidate matrix.
struct BlocksView {
  const double* data;
  Eigen::Index stride;
  int n_candidates;
  int k;
  // Rows of candidates first .. first+count-1.
  BlockMap rows(int first, int count) const {
    return BlockMap(data + static_cast<Eigen::Index>(6) * first * stride, 6 * count, k,
                    Eigen::OuterStride<>(stride));
  }
  BlockMap block(int i) const { return rows(i, 1); }
};

BlocksView view_of(const Eigen::Ref<const MatrixXdR>& blocks) {
  return BlocksView{blocks.data(), blocks.outerStride(), static_cast<int>(blocks.rows() / 6),
                    static_cast<int>(blocks.cols())};
}

Eigen::MatrixXd stack(const BlocksView& v, const std::vector<int>& set, int extra = -1) {
  const int m = static_cast<int>(set.size()) + (extra >= 0 ? 1 : 0);
  Eigen::MatrixXd H(6 * m, v.k);
  for (std::size_t i = 0; i < set.size(); ++i) H.middleRows(6 * i, 6) = v.block(set[i]);
  if (extra >= 0) H.bottomRows(6) = v.block(extra);
  return H;
}

void check_indices(const std::vector<int>& set, int n_candidates, const char* what) {
  for (int c : set)
    if (c < 0 || c >= n_candidates)
      throw Error(std::string("planning: ") + what + " holds candidate index " + std::to_string(c) +
                  ", outside [0, " + std::to_string(n_candidates) + ")");
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Names and index formulas
// ---------------------------------------------------------------------------------------

std::string to_string(ObservabilityIndex index) {
  switch (index) {
    case ObservabilityIndex::OT: return "OT";
    case ObservabilityIndex::O1: return "O1";
    case ObservabilityIndex::O2: return "O2";
    case ObservabilityIndex::O3: return "O3";
    case ObservabilityIndex::O4: return "O4";
    case ObservabilityIndex::O5: return "O5";
    case ObservabilityIndex::I: return "I";
  }
  return "?";
}

std::string to_string(PlanMethod method) {
  switch (method) {
    case PlanMethod::SFFS: return "SFFS";
    case PlanMethod::Greedy: return "Greedy";
    case PlanMethod::Exchange: return "Exchange";
  }
  return "?";
}

ObservabilityIndex observability_index_from_string(const std::string& name) {
  for (auto i : {ObservabilityIndex::OT, ObservabilityIndex::O1, ObservabilityIndex::O2,
                 ObservabilityIndex::O3, ObservabilityIndex::O4, ObservabilityIndex::O5, ObservabilityIndex::I})
    if (to_string(i) == name) return i;
  throw Error("unknown observability index '" + name + "' (expected OT, O1, O2, O3, O4, O5 or I)");
}

PlanMethod plan_method_from_string(const std::string& name) {
  for (auto m : {PlanMethod::SFFS, PlanMethod::Greedy, PlanMethod::Exchange})
    if (to_string(m) == name) return m;
  throw Error("unknown planning method '" + name + "' (expected SFFS, Greedy or Exchange)");
}

std::string to_string(PlanScaling scaling) {
  switch (scaling) {
    case PlanScaling::None: return "none";
    case PlanScaling::Rms: return "rms";
    case PlanScaling::Expected: return "expected";
  }
  return "?";
}

PlanScaling plan_scaling_from_string(const std::string& name) {
  for (auto s : {PlanScaling::None, PlanScaling::Rms, PlanScaling::Expected})
    if (to_string(s) == name) return s;
  throw Error("scaling: unknown column scaling '" + name +
              "' (expected none, rms (1/RMS per configuration) or expected (0.2 mm, 0.02 deg))");
}

bool minimised(ObservabilityIndex index) { return index == ObservabilityIndex::OT || index == ObservabilityIndex::I; }

// The index formulas, on the nonzero singular values only.
double observability(const Eigen::VectorXd& singular_values, ObservabilityIndex index, double tol) {
  if (singular_values.size() == 0) return kNaN;
  const double smax = singular_values.maxCoeff();
  if (!(smax > 0.0) || !std::isfinite(smax)) return kNaN;
  double smin = kInf, log_sum = 0.0, inv_sum = 0.0;
  int s = 0;
  for (Eigen::Index i = 0; i < singular_values.size(); ++i) {
    const double v = singular_values(i);
    if (!(v > tol * smax)) continue;
    ++s;
    smin = std::min(smin, v);
    log_sum += std::log(v);
    inv_sum += 1.0 / v;
  }
  switch (index) {
    case ObservabilityIndex::OT: return smax / smin;
    case ObservabilityIndex::O1: return std::exp(log_sum / s);
    case ObservabilityIndex::O2: return smin / smax;
    case ObservabilityIndex::O3: return smin;
    case ObservabilityIndex::O4: return smin * smin / smax;
    case ObservabilityIndex::O5: return 1.0 / inv_sum;
    case ObservabilityIndex::I: return kNaN;
  }
  return kNaN;
}

SetScore score_from_singular_values(const Eigen::VectorXd& singular_values, ObservabilityIndex index,
                                    double tol) {
  SetScore s;
  if (singular_values.size() == 0) return s;
  const double smax = singular_values.maxCoeff();
  if (!(smax > 0.0) || !std::isfinite(smax)) return s;
  s.rank = static_cast<int>((singular_values.array() > tol * smax).count());
  s.value = observability(singular_values, index, tol);
  return s;
}

bool better(const SetScore& a, const SetScore& b, ObservabilityIndex index) {
  if (a.rank != b.rank) return a.rank > b.rank;
  if (std::isnan(a.value)) return false;
  if (std::isnan(b.value)) return true;
  return minimised(index) ? a.value < b.value : a.value > b.value;
}

SetScore set_score_svd(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set,
                       ObservabilityIndex index, double tol) {
  const BlocksView v = view_of(blocks);
  check_indices(set, v.n_candidates, "set");
  if (set.empty()) return SetScore{};
  const Eigen::MatrixXd H = stack(v, set);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(H);
  return score_from_singular_values(svd.singularValues(), index, tol);
}

double set_observability_svd(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set,
                             ObservabilityIndex index, double tol) {
  return set_score_svd(blocks, set, index, tol).value;
}

// ---------------------------------------------------------------------------------------
// The incremental evaluator
// ---------------------------------------------------------------------------------------

// Everything that needs the scorer's internals.
struct PlanningInternals {
  static BlocksView view(const IncrementalScorer& s) {
    return BlocksView{s.data_, s.stride_, s.n_candidates_, s.k_};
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
    const BlocksView v = view(s);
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
    const BlocksView v = view(s);
    const Eigen::MatrixXd B = v.block(c) * s.V_;
    Eigen::MatrixXd Bt;
    Eigen::VectorXd lt;
    compress(s, B, Bt, lt);
    return exact(Bt, lt);
  }
};

IncrementalScorer::IncrementalScorer(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set,
                                     double tol)
    : data_(blocks.data()),
      stride_(blocks.outerStride()),
      n_candidates_(static_cast<int>(blocks.rows() / 6)),
      k_(static_cast<int>(blocks.cols())),
      rank_(0),
      tol_(tol),
      lambda_(Eigen::VectorXd::Zero(blocks.cols())),
      V_(Eigen::MatrixXd::Identity(blocks.cols(), blocks.cols())) {
  check_indices(set, n_candidates_, "set");
  if (set.empty()) return;
  const Eigen::MatrixXd H = stack(view_of(blocks), set);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(H, Eigen::ComputeFullV);
  const Eigen::VectorXd& sv = svd.singularValues();
  V_ = svd.matrixV();
  const double smax = sv.size() ? sv(0) : 0.0;
  while (rank_ < sv.size() && smax > 0.0 && sv(rank_) > tol * smax) ++rank_;
  for (int j = 0; j < rank_; ++j) lambda_(j) = sv(j) * sv(j);  // the rest stays exactly zero
}

Eigen::VectorXd IncrementalScorer::singular_values_with(int candidate) const {
  if (candidate < 0 || candidate >= n_candidates_)
    throw Error("planning: candidate index " + std::to_string(candidate) + " outside [0, " +
                std::to_string(n_candidates_) + ")");
  return PlanningInternals::singular_values_with(*this, candidate);
}

SetScore IncrementalScorer::score_with(int candidate, ObservabilityIndex index) const {
  return score_from_singular_values(singular_values_with(candidate), index, tol_);
}

// ---------------------------------------------------------------------------------------
// Bounds and the pruned best-addition pass
// ---------------------------------------------------------------------------------------

namespace {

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
double optimistic_index(ObservabilityIndex index, const EigenBounds& b) {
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

using detail::AddOutcome;

// Can a candidate with rank bound `rank_ub` and optimistic index `bound` beat (or tie) `best`?
bool can_beat(int rank_ub, double bound, const SetScore& best, bool have_best, ObservabilityIndex index) {
  if (!have_best) return true;
  if (rank_ub != best.rank) return rank_ub > best.rank;
  if (std::isnan(bound) || std::isnan(best.value)) return true;
  return minimised(index) ? bound <= best.value * (1.0 + kBoundSlack)
                          : bound >= best.value * (1.0 - kBoundSlack);
}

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

// The pruning threshold on lambda'_min: a candidate whose lambda'_min lies below it cannot beat
// (or tie) `best` (a full-rank score) whatever lambda'_max >= lmax_lb is, by can_beat's own test
// on optimistic_index (slack included); -inf when no such threshold (no pruning).
double lmin_threshold(ObservabilityIndex index, const SetScore& best, double lmax_lb) {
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
BoundSetup bound_setup(const IncrementalScorer& sc, ObservabilityIndex index, bool fast = false) {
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

// The bound pass: rank bound and optimistic index of every candidate not excluded (one
// GEMM per chunk of candidates); excluded ones keep rank_ub -1. With `best` (probe_bounds'
// count test) the candidates that cannot beat it get rank_ub -2.
void bound_pass(const IncrementalScorer& sc, const BoundSetup& bs, const std::vector<char>& excluded,
                ObservabilityIndex index, int threads, std::vector<int>& rank_ub, std::vector<double>& bound,
                const SetScore* best = nullptr) {
  const BlocksView v = PlanningInternals::view(sc);
  const Eigen::VectorXd& lambda = sc.lambda();
  const double tol = PlanningInternals::tol(sc);
  // Yc = J_c P by the fixed-size kernel (plan/kernels.hpp), one candidate at a time.
  const int w = static_cast<int>(bs.P.cols()), nv = (w + 3) / 4;
  const detail::BlockTimes times = detail::block_times_for(nv);
  const std::vector<double> Pm = times ? detail::padded_rows(bs.P) : std::vector<double>{};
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

// The exact evaluations of best_addition, in batches: the best set score so far and the outcome.
class ExactPass {
 public:
  ExactPass(const IncrementalScorer& sc, const BoundSetup& bs, ObservabilityIndex index, const SetScore* incumbent,
            int threads)
      : sc_(sc), bs_(bs), index_(index), threads_(threads), scores_(kBatch), done_(kBatch, 1),
        vnv_((sc.columns() + 3) / 4), vtimes_(bs.fast_screen ? detail::block_times_for(vnv_) : nullptr),
        Vm_(vtimes_ ? detail::padded_rows(sc.basis()) : std::vector<double>{}) {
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
  detail::BlockTimes vtimes_;
  std::vector<double> Vm_;
};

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
  constexpr int kMaxCols = 4 * detail::kMaxBlockVectors;
  if (!bs_.fast_screen || need < 0 || d > k || d == 0 || k > kMaxCols) return true;
  const BlocksView v = PlanningInternals::view(sc_);
  double X[6 * kMaxCols];
  using Rows = Eigen::Map<Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::RowMajor>, 0, Eigen::OuterStride<>>;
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

// The candidates in `order` (sorted by BoundOrder), evaluated in batches until the next one's
// bound cannot beat the best. Batches grow with the position (kBatch, then a quarter of the
// candidates taken so far): where the bounds prune little (below full rank on OT, most of the
// grid is screened), few parallel passes instead of thousands.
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
                         std::vector<int>* seeds = nullptr) {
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

// log det(I + X X^T) of X = J_c R (R: k x w, the same for many candidates) by the block kernel,
// the 6 x 6 Cholesky factors kLanes candidates at a time (plan/kernels.hpp).
class GramLogdet {
 public:
  explicit GramLogdet(Eigen::MatrixXd R)
      : R_(std::move(R)), w_(static_cast<int>(R_.cols())), nv_(std::max(1, (w_ + 3) / 4)),
        times_(detail::block_times_for(nv_)), Rm_(detail::padded_rows(R_)) {}
  int vectors() const { return nv_; }
  // G = I + X X^T of candidate c into g (36 values); X: 24 vectors() values of scratch.
  void gram(const BlocksView& v, int c, double* X, double* g) const {
    const double* J = v.data + 6 * static_cast<Eigen::Index>(c) * v.stride;
    if (times_) {
      times_(J, v.stride, v.k, Rm_.data(), X);
    } else {
      using Rows = Eigen::Map<Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::RowMajor>, 0, Eigen::OuterStride<>>;
      Rows Xm(X, 6, 4 * nv_, Eigen::OuterStride<>(4 * nv_));
      Xm.setZero();
      Xm.leftCols(w_).noalias() = v.block(c) * R_;
    }
    detail::identity_plus_gram(X, nv_, g);
  }

 private:
  Eigen::MatrixXd R_;
  int w_, nv_;
  detail::BlockTimes times_;
  std::vector<double> Rm_;
};

// Collects the G of up to kLanes candidates and hands out their log det (NaN where G is not
// positive definite by rounding).
class LogdetLanes {
 public:
  double* next(int c) {
    who_[n_] = c;
    return G_[n_];
  }
  template <class F>
  void commit(F&& f) {
    if (++n_ == detail::kLanes) flush(f);
  }
  template <class F>
  void flush(F&& f) {
    if (n_ == 0) return;
    const double* g[detail::kLanes];
    const double* const q[detail::kLanes] = {};
    for (int l = 0; l < detail::kLanes; ++l) g[l] = G_[l < n_ ? l : 0];
    double ld[detail::kLanes], ig[detail::kLanes];
    detail::gains_lanes(g, q, ld, ig);
    for (int l = 0; l < n_; ++l) f(who_[l], ld[l]);
    n_ = 0;
  }

 private:
  double G_[detail::kLanes][36];
  int who_[detail::kLanes];
  int n_ = 0;
};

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
  Staleness staleness(const Version& v, const std::vector<int>& members) const;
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

void LazyLogdet::assign(int c, int version) {
  if (version_[c] >= 0 && --versions_[version_[c]].refs == 0) versions_[version_[c]] = Version{};
  version_[c] = version;
  ++versions_[version].refs;
}

LazyLogdet::Staleness LazyLogdet::staleness(const Version& v, const std::vector<int>& members) const {
  Staleness st;
  if (std::includes(members.begin(), members.end(), v.members.begin(), v.members.end())) {
    st.valid = st.nested = true;
    return st;
  }
  if (!v.factored) return st;
  // K from the blocks that differ: + added, - removed.
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(k_, k_);
  auto add_block = [&](int c, double sign) {
    const Eigen::MatrixXd X = v.L.triangularView<Eigen::Lower>().solve(blocks_.middleRows(6 * c, 6).transpose());
    K.noalias() += sign * X * X.transpose();
  };
  std::vector<int> diff;
  std::set_difference(members.begin(), members.end(), v.members.begin(), v.members.end(), std::back_inserter(diff));
  for (int c : diff) add_block(c, 1.0);
  diff.clear();
  std::set_difference(v.members.begin(), v.members.end(), members.begin(), members.end(), std::back_inserter(diff));
  for (int c : diff) add_block(c, -1.0);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(K);
  const Eigen::VectorXd& kappa = es.eigenvalues();  // ascending
  // Rounding of the solves, relative to the largest term.
  const double eps = 1e-8 * std::max(1.0, kappa.cwiseAbs().maxCoeff());
  int m = 0;
  while (m < k_ && kappa(m) < -eps) ++m;
  if (m > 0 && !(1.0 + kappa(0) - eps > 0.0)) return st;  // not bounded away from singular
  const Eigen::VectorXd c = (-(kappa.head(m).array() - eps) / (1.0 + kappa.head(m).array() - eps)).sqrt().matrix();
  if (m == 0)  // no direction lost: no correction (and no triangular solve of an empty right side)
    st.Z.resize(v.L.rows(), 0);
  else
    st.Z = v.L.transpose().triangularView<Eigen::Upper>().solve(es.eigenvectors().leftCols(m) * c.asDiagonal());
  st.extra = 6.0 * std::log1p(eps / (1.0 - eps));
  st.valid = st.Z.allFinite();
  if (st.valid && m > 0) st.by_z = std::make_shared<const GramLogdet>(st.Z);
  return st;
}

// The bound pass on `list` (sorted here): each candidate's fresh O1 bound and its gain at
// `version`, g_c = log det(I + Y Y^T), Y = J_c V Lambda^-1/2 (the determinant of
// full_rank_bounds in M's scaled eigenbasis).
void LazyLogdet::refresh(const IncrementalScorer& sc, const BoundSetup& bs, std::vector<int>& list, int version,
                         std::vector<double>& bound) {
  const BlocksView v = PlanningInternals::view(sc);
  std::sort(list.begin(), list.end());
  const GramLogdet gl(bs.P * bs.inv_lambda.cwiseSqrt().asDiagonal());
  parallel_chunks(list.size(), opt_.threads, [&](std::size_t b, std::size_t e, int) {
    std::vector<double> X(static_cast<std::size_t>(24 * gl.vectors()));
    LogdetLanes lanes;
    auto store = [&](int c, double g) {
      EigenBounds eb;
      eb.count = bs.k;
      eb.logdet_ub = std::isnan(g) ? kInf : bs.logdet_m + g;
      bound[c] = optimistic_index(ObservabilityIndex::O1, eb);
      gain_[c] = g;
    };
    for (std::size_t i = b; i < e; ++i) {
      gl.gram(v, list[i], X.data(), lanes.next(list[i]));
      lanes.commit(store);
    }
    lanes.flush(store);
  });
  for (int c : list) assign(c, version);
}

AddOutcome LazyLogdet::addition(const IncrementalScorer& sc, const std::vector<int>& set,
                                const std::vector<char>& excluded, const SetScore* incumbent) {
  constexpr ObservabilityIndex kO1 = ObservabilityIndex::O1;
  const BoundSetup bs = bound_setup(sc, kO1, true);
  if (!bs.full_rank) return best_addition(sc, bs, excluded, kO1, incumbent, opt_.threads);
  Version cur;
  cur.members = set;
  std::sort(cur.members.begin(), cur.members.end());
  {
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(k_, k_);
    for (int c : set) M.selfadjointView<Eigen::Lower>().rankUpdate(blocks_.middleRows(6 * c, 6).transpose());
    const Eigen::LLT<Eigen::MatrixXd> llt(M.selfadjointView<Eigen::Lower>());
    cur.factored = llt.info() == Eigen::Success;
    if (cur.factored) cur.L = llt.matrixL();
  }
  std::vector<Staleness> stal(versions_.size());
  for (std::size_t t = 0; t < versions_.size(); ++t)
    if (versions_[t].refs > 0) stal[t] = staleness(versions_[t], cur.members);
  const int now = static_cast<int>(versions_.size());
  versions_.push_back(std::move(cur));

  // Stale bounds on log det M(S + c); none (infinite) for candidates never scored at full rank.
  // log det(I + Y^T Y) = log det(I_6 + Y Y^T).
  std::vector<double> sgain(N_, kInf), stale(N_, kInf), bound(N_, kNaN);
  const BlocksView view = PlanningInternals::view(sc);
  int max_vectors = 1;
  for (const Staleness& st : stal)
    if (st.by_z) max_vectors = std::max(max_vectors, st.by_z->vectors());
  parallel_chunks(static_cast<std::size_t>(N_), opt_.threads, [&](std::size_t b, std::size_t e, int) {
    std::vector<double> X(static_cast<std::size_t>(24 * max_vectors));
    LogdetLanes lanes;
    auto store = [&](int c, double g) {
      const double s = gain_[c] + stal[version_[c]].extra + g;
      sgain[c] = std::isnan(s) ? kInf : s;
    };
    for (std::size_t i = b; i < e; ++i) {
      const int c = static_cast<int>(i);
      if (excluded[c] || version_[c] < 0) continue;
      const Staleness& st = stal[version_[c]];
      if (!st.valid) continue;
      if (st.nested) {
        sgain[c] = gain_[c];
      } else if (!st.by_z) {
        sgain[c] = gain_[c] + st.extra;
      } else {
        st.by_z->gram(view, c, X.data(), lanes.next(c));
        lanes.commit(store);
      }
    }
    lanes.flush(store);
  });
  // Every bound is one at the current set too (for later, larger sets as well): all move to it.
  for (int c = 0; c < N_; ++c) {
    if (excluded[c] || !std::isfinite(sgain[c]) || std::isnan(gain_[c])) continue;
    stale[c] = bs.logdet_m + sgain[c];
    gain_[c] = sgain[c];
    assign(c, now);
  }
  // Max-heap on the stale bound, ties to the lowest index (the bound beside the index: the heap's
  // sifts then read contiguous memory).
  struct Entry {
    double stale;
    int c;
  };
  std::vector<Entry> heap;
  std::vector<int> fresh;
  for (int c = 0; c < N_; ++c)
    if (!excluded[c]) {
      if (std::isfinite(stale[c]))
        heap.push_back({stale[c], c});
      else
        fresh.push_back(c);
    }
  const long long open = static_cast<long long>(heap.size() + fresh.size());
  // Candidates without a finite bound: all afresh first.
  refresh(sc, bs, fresh, now, bound);
  auto heap_less = [](const Entry& a, const Entry& b) { return a.stale != b.stale ? a.stale < b.stale : a.c > b.c; };
  std::make_heap(heap.begin(), heap.end(), heap_less);

  const std::vector<int> rank_ub(N_, k_);
  const BoundOrder key_less{rank_ub, bound, false};
  ExactPass pass(sc, bs, kO1, incumbent, opt_.threads);
  auto stale_index = [&](const Entry& e) {
    EigenBounds eb;
    eb.count = k_;
    eb.logdet_ub = e.stale;
    return optimistic_index(kO1, eb);
  };
  std::vector<int> batch = fresh;
  std::size_t refreshed = 0;
  bool filtered = false;
  for (;;) {
    std::vector<int> order;
    for (int c : batch)
      if (pass.promising(k_, bound[c])) order.push_back(c);
    std::sort(order.begin(), order.end(), key_less);
    // The most promising first (as best_addition): its exact value prunes most of the rest.
    if (!order.empty()) {
      pass.evaluate({order.front()});
      order.erase(order.begin());
    }
    evaluate_in_order(pass, order, rank_ub, bound);
    // The next candidates by stale bound, while they can beat the best.
    // (batches grow with the candidates refreshed so far: at most a quarter more are refreshed
    // than one at a time would, in few parallel passes)
    refreshed += batch.size();
    std::size_t limit = std::max<std::size_t>(kBatch, refreshed / 4);
    batch.clear();
    if (!filtered && pass.best()) {
      // Once there is a best: only the candidates whose stale bound can beat it can ever be taken
      // (the best only improves). When they are many (early additions: the gains fall fast while
      // the set is small), all are refreshed in one pass instead of popped one by one.
      filtered = true;
      std::vector<Entry> keep;
      for (const Entry& e : heap)
        if (pass.promising(k_, stale_index(e))) keep.push_back(e);
      if (4 * keep.size() >= heap.size() && keep.size() > static_cast<std::size_t>(kBatch)) {
        for (const Entry& e : keep) batch.push_back(e.c);
        heap.clear();
      } else {
        heap = std::move(keep);
        std::make_heap(heap.begin(), heap.end(), heap_less);
      }
    }
    while (!heap.empty() && batch.size() < limit && pass.promising(k_, stale_index(heap.front()))) {
      std::pop_heap(heap.begin(), heap.end(), heap_less);
      batch.push_back(heap.back().c);
      heap.pop_back();
    }
    if (batch.empty()) break;
    refresh(sc, bs, batch, now, bound);
  }
  if (versions_[now].refs == 0) versions_[now] = Version{};
  pass.out.pruned = open - pass.out.exact;
  return pass.out;
}

// ---------------------------------------------------------------------------------------
// The searches
// ---------------------------------------------------------------------------------------

}  // namespace

bool detail::min_eigenvalue_below(const Eigen::MatrixXd& A, double mu) {
  if (A.rows() != A.cols()) throw Error("min_eigenvalue_below: the matrix is not square");
  if (A.rows() == kRitzLow) {  // the bound pass's fixed-size path
    double a[kRitzLow][kRitzLow];
    for (int i = 0; i < kRitzLow; ++i)
      for (int j = 0; j <= i; ++j) a[i][j] = A(i, j);
    return lmin_below_fixed<kRitzLow>(a, mu);
  }
  return lmin_below(A, mu);
}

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
  const BlocksView v = view_of(blocks);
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
    check_indices(opt.initial, N, "initial set");
    std::vector<char> seen(N, 0);
    for (int c : opt.initial) {
      if (seen[c]) throw Error("planning: initial set holds candidate " + std::to_string(c) + " twice");
      seen[c] = 1;
    }
  }
}

namespace {

using detail::AddFn;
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

// The observability index as a search criterion (full SVD of the stacked set).
SearchCriterion index_criterion(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt) {
  SearchCriterion c;
  c.score = [&blocks, &opt](const std::vector<int>& s) { return set_score_svd(blocks, s, opt.index, opt.rank_tol); };
  c.better = [&opt](const SetScore& a, const SetScore& b) { return pdcal::better(a, b, opt.index); };
  c.shown = [](const SetScore& s) { return s.value; };
  return c;
}

}  // namespace

PlanResult detail::run_search(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt,
                              const SearchCriterion& criterion, const AddFn& add) {
  validate_search(blocks, opt);
  return Search(blocks, opt, criterion, add).run();
}

detail::AddOutcome detail::index_addition(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set,
                                          const std::vector<char>& excluded, const SetScore* incumbent,
                                          ObservabilityIndex index, const PlanOptions& opt) {
  const IncrementalScorer sc(blocks, set, opt.rank_tol);
  return best_addition(sc, bound_setup(sc, index, !opt.exact_search), excluded, index, incumbent, opt.threads);
}

detail::AddOutcome detail::index_addition_naive(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set,
                                                const std::vector<char>& excluded, const SetScore* incumbent,
                                                ObservabilityIndex index, const PlanOptions& opt) {
  const BlocksView v = view_of(blocks);
  const int N = v.n_candidates;
  std::vector<SetScore> scores(N);
  parallel_for(static_cast<std::size_t>(N), opt.threads, [&](std::size_t c) {
    if (excluded[c]) return;
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(stack(v, set, static_cast<int>(c)));
    scores[c] = score_from_singular_values(svd.singularValues(), index, opt.rank_tol);
  });
  AddOutcome out;
  for (int c = 0; c < N; ++c) {
    if (excluded[c]) continue;
    ++out.exact;
    const bool take = out.candidate < 0 ? (!incumbent || better(scores[c], *incumbent, index))
                                        : better(scores[c], out.score, index);
    if (take) {
      out.candidate = c;
      out.score = scores[c];
    }
  }
  return out;
}

PlanResult plan_configurations(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt) {
  if (opt.index == ObservabilityIndex::I) return plan_i_optimal(blocks, opt);
  AddFn add = [&](const std::vector<int>& set, const std::vector<char>& excluded, const SetScore* incumbent) {
    return detail::index_addition(blocks, set, excluded, incumbent, opt.index, opt);
  };
  const bool probe_index = opt.index == ObservabilityIndex::OT || opt.index == ObservabilityIndex::O2 ||
                           opt.index == ObservabilityIndex::O3 || opt.index == ObservabilityIndex::O4;
  if (probe_index && !opt.exact_search) {
    // The seeds of best_addition, carried from one addition to the next.
    auto seeds = std::make_shared<std::vector<int>>();
    add = [&blocks, &opt, seeds](const std::vector<int>& set, const std::vector<char>& excluded,
                                 const SetScore* incumbent) {
      const IncrementalScorer sc(blocks, set, opt.rank_tol);
      return best_addition(sc, bound_setup(sc, opt.index, true), excluded, opt.index, incumbent, opt.threads,
                           seeds.get());
    };
  }
  if (opt.index == ObservabilityIndex::O1 && !opt.exact_search) {
    auto lazy = std::make_shared<LazyLogdet>(blocks, opt);
    add = [&blocks, &opt, lazy](const std::vector<int>& set, const std::vector<char>& excluded,
                                const SetScore* incumbent) {
      const IncrementalScorer sc(blocks, set, opt.rank_tol);
      return lazy->addition(sc, set, excluded, incumbent);
    };
  }
  return detail::run_search(blocks, opt, index_criterion(blocks, opt), add);
}

PlanResult plan_configurations_naive(const Eigen::Ref<const MatrixXdR>& blocks, const PlanOptions& opt) {
  if (opt.index == ObservabilityIndex::I) return plan_i_optimal_naive(blocks, opt);
  AddFn add = [&](const std::vector<int>& set, const std::vector<char>& excluded, const SetScore* incumbent) {
    return detail::index_addition_naive(blocks, set, excluded, incumbent, opt.index, opt);
  };
  return detail::run_search(blocks, opt, index_criterion(blocks, opt), add);
}

}  // namespace pdcal

// The incremental O1 and I gains of every candidate (see gain_state.hpp).
#include "plan/gain_state.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

#include "core/parallel.hpp"

namespace pdcal::detail {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Pending set changes applied as one low-rank update; more, or this many updates since the
// last fresh computation, and the state is computed afresh.
constexpr int kMaxChanges = 4;
constexpr int kRefreshUpdates = 64;
// Candidates per GEMM chunk.
constexpr int kChunk = 128;

using Mat6 = Eigen::Matrix<double, 6, 6>;

}  // namespace

Eigen::MatrixXd information_matrix(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set) {
  const auto p = blocks.cols();
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(p, p);
  for (int c : set) M.selfadjointView<Eigen::Lower>().rankUpdate(blocks.middleRows(6 * c, 6).transpose());
  return M.selfadjointView<Eigen::Lower>();
}

GainState::GainState(const Eigen::Ref<const MatrixXdR>& blocks, const Eigen::MatrixXd* weight, int threads)
    : blocks_(blocks), W_(weight), threads_(threads), N_(static_cast<int>(blocks.rows() / 6)),
      p_(static_cast<int>(blocks.cols())), G_(36 * static_cast<std::size_t>(N_)),
      Q_(weight ? G_.size() : 0), ldgain_(N_, kNaN), igain_(N_, kNaN) {}

namespace {

// The Cholesky factor L (lower) of the symmetric 6 x 6 g (either triangle read as the lower
// one), on plain arrays: Eigen's LLT of a fixed 6 x 6 solves through its general triangular
// kernels, most of the per-candidate time. False when g is not positive definite.
bool cholesky6(const double* g, double (&L)[6][6]) {
  for (int j = 0; j < 6; ++j) {
    double d = g[7 * j];
    for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
    if (!(d > 0.0)) return false;
    L[j][j] = std::sqrt(d);
    const double inv = 1.0 / L[j][j];
    for (int i = j + 1; i < 6; ++i) {
      double x = g[6 * j + i];  // column-major (i, j)
      for (int k = 0; k < j; ++k) x -= L[i][k] * L[j][k];
      L[i][j] = x * inv;
    }
  }
  return true;
}

// trace(G^-1 Q) = trace(Y Q Y^T), Y = L^-1 (G = L L^T), for the symmetric Q.
double trace_inverse_times6(const double (&L)[6][6], const double* q) {
  double Y[6][6] = {};
  for (int i = 0; i < 6; ++i) {
    Y[i][i] = 1.0 / L[i][i];
    for (int j = 0; j < i; ++j) {
      double x = 0.0;
      for (int k = j; k < i; ++k) x -= L[i][k] * Y[k][j];
      Y[i][j] = x * Y[i][i];
    }
  }
  double t = 0.0;
  for (int i = 0; i < 6; ++i)
    for (int b = 0; b < 6; ++b) {
      double yq = 0.0;
      for (int a = 0; a <= i; ++a) yq += Y[i][a] * q[6 * b + a];
      t += yq * Y[i][b];
    }
  return t;
}

// One candidate's low-rank update (see gain_state.hpp): X = J_c R (6 x R, with Z beside it
// when WITH_Q), then G_c -= X s X^T and Q_c -= X s Z^T + Z s X^T, in place (column-major, both
// triangles). J_c: 6 rows of k at `stride`; Rm: k rows of R (or 2R) values; s: the R signs.
template <int R, bool WITH_Q>
void update_one(const double* J, Eigen::Index stride, int k, const double* Rm, const double* s, double* g,
                double* q) {
  constexpr int NC = WITH_Q ? 2 * R : R;
  double X[6][NC];
  for (int i = 0; i < 6; ++i) {
    double acc[NC] = {};
    const double* row = J + i * stride;
    for (int j = 0; j < k; ++j) {
      const double a = row[j];
      const double* rj = Rm + j * NC;
      for (int t = 0; t < NC; ++t) acc[t] += a * rj[t];
    }
    for (int t = 0; t < NC; ++t) X[i][t] = acc[t];
  }
  for (int a = 0; a < 6; ++a)
    for (int b = 0; b <= a; ++b) {
      double vg = 0.0, vq = 0.0;
      for (int t = 0; t < R; ++t) {
        vg += s[t] * X[a][t] * X[b][t];
        if (WITH_Q) vq += s[t] * (X[a][t] * X[b][R + t] + X[a][R + t] * X[b][t]);
      }
      g[a + 6 * b] -= vg;
      g[b + 6 * a] = g[a + 6 * b];
      if (WITH_Q) {
        q[a + 6 * b] -= vq;
        q[b + 6 * a] = q[a + 6 * b];
      }
    }
}

}  // namespace

// The gains of candidate c from its stored G_c (and Q_c).
void GainState::gains(int c) {
  const double* g = &G_[36 * static_cast<std::size_t>(c)];
  double L[6][6];
  const bool ok = cholesky6(g, L);
  // One logarithm: G_c >= I by construction, so every pivot is about >= 1 and their product
  // stays far from overflow.
  ldgain_[c] = ok ? 2.0 * std::log(L[0][0] * L[1][1] * L[2][2] * L[3][3] * L[4][4] * L[5][5]) : kNaN;
  if (W_) igain_[c] = ok ? trace_inverse_times6(L, &Q_[36 * static_cast<std::size_t>(c)]) : kNaN;
}

// G_c (and Q_c) of every candidate from A (and B): one product with A (or [A | B]) per chunk.
void GainState::fresh() {
  const int w = W_ ? 2 * p_ : p_;
  Eigen::MatrixXd R(p_, w);
  R.leftCols(p_) = A_;
  if (W_) R.rightCols(p_) = B_;
  parallel_chunks(static_cast<std::size_t>(N_), threads_, [&](std::size_t b, std::size_t e, int) {
    Eigen::MatrixXd Y;
    for (std::size_t s = b; s < e; s += kChunk) {
      const int len = static_cast<int>(std::min<std::size_t>(kChunk, e - s));
      const auto J = blocks_.middleRows(6 * static_cast<Eigen::Index>(s), 6 * len);
      Y.noalias() = J * R;
      for (int t = 0; t < len; ++t) {
        const auto Jc = J.middleRows(6 * t, 6);
        Mat6 G = Y.block(6 * t, 0, 6, p_) * Jc.transpose();
        G.diagonal().array() += 1.0;
        const std::size_t c = s + static_cast<std::size_t>(t);
        Eigen::Map<Mat6>{&G_[36 * c]} = 0.5 * (G + G.transpose());
        if (W_) {
          const Mat6 Q = Y.block(6 * t, p_, 6, p_) * Jc.transpose();
          Eigen::Map<Mat6>{&Q_[36 * c]} = 0.5 * (Q + Q.transpose());
        }
        gains(static_cast<int>(c));
      }
    }
  });
}

// The low-rank update of every G_c (and Q_c) for the members added and removed (A_, B_ still
// those of the old set).
void GainState::update(const std::vector<int>& added, const std::vector<int>& removed) {
  const int r = 6 * static_cast<int>(added.size() + removed.size());
  Eigen::MatrixXd U(p_, r);
  Eigen::VectorXd sign(r);
  int col = 0;
  for (const auto* list : {&added, &removed})
    for (int c : *list) {
      U.middleCols(col, 6) = blocks_.middleRows(6 * c, 6).transpose();
      sign.segment(col, 6).setConstant(list == &added ? 1.0 : -1.0);
      col += 6;
    }
  const Eigen::MatrixXd AU = A_ * U;
  Eigen::MatrixXd H = U.transpose() * AU;
  H.diagonal() += sign;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (H + H.transpose()));
  const Eigen::VectorXd& h = es.eigenvalues();
  const Eigen::MatrixXd T = es.eigenvectors() * h.cwiseAbs().cwiseSqrt().cwiseInverse().asDiagonal();
  const Eigen::VectorXd s = h.array().sign().matrix();
  Eigen::MatrixXd R(p_, W_ ? 2 * r : r);
  R.leftCols(r) = AU * T;
  if (W_) {
    const Eigen::MatrixXd Hinv = es.eigenvectors() * h.cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
    const Eigen::MatrixXd BU = B_ * U;
    const Eigen::MatrixXd E = U.transpose() * BU;
    R.rightCols(r) = (BU - 0.5 * AU * (Hinv * E)) * T;
  }
  // R row by row (p x w), the layout of the fixed-size kernel.
  const int w = static_cast<int>(R.cols());
  std::vector<double> Rr(static_cast<std::size_t>(p_) * w);
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(Rr.data(), p_, w) = R;
  using Kernel = void (*)(const double*, Eigen::Index, int, const double*, const double*, double*, double*);
  // r = 6 per change, at most kMaxChanges changes.
  static constexpr Kernel kG[4] = {update_one<6, false>, update_one<12, false>, update_one<18, false>,
                                   update_one<24, false>};
  static constexpr Kernel kGQ[4] = {update_one<6, true>, update_one<12, true>, update_one<18, true>,
                                    update_one<24, true>};
  const Kernel kernel = (W_ ? kGQ : kG)[r / 6 - 1];
  const double* J = blocks_.data();
  const Eigen::Index stride = blocks_.outerStride();
  parallel_chunks(static_cast<std::size_t>(N_), threads_, [&](std::size_t b, std::size_t e, int) {
    for (std::size_t c = b; c < e; ++c) {
      kernel(J + 6 * static_cast<Eigen::Index>(c) * stride, stride, p_, Rr.data(), s.data(), &G_[36 * c],
             W_ ? &Q_[36 * c] : nullptr);
      gains(static_cast<int>(c));
    }
  });
}

bool GainState::sync(const std::vector<int>& set) {
  const Eigen::LLT<Eigen::MatrixXd> llt(information_matrix(blocks_, set));
  if (llt.info() != Eigen::Success) return false;
  Eigen::MatrixXd A = llt.solve(Eigen::MatrixXd::Identity(p_, p_));
  if (!A.allFinite()) return false;
  Eigen::MatrixXd B;
  if (W_) B = A * (*W_) * A;
  std::vector<int> added, removed;
  std::vector<int> old_sorted = set_, new_sorted = set;
  std::sort(old_sorted.begin(), old_sorted.end());
  std::sort(new_sorted.begin(), new_sorted.end());
  std::set_difference(new_sorted.begin(), new_sorted.end(), old_sorted.begin(), old_sorted.end(),
                      std::back_inserter(added));
  std::set_difference(old_sorted.begin(), old_sorted.end(), new_sorted.begin(), new_sorted.end(),
                      std::back_inserter(removed));
  const bool incremental = valid_ && updates_ < kRefreshUpdates &&
                           static_cast<int>(added.size() + removed.size()) <= kMaxChanges;
  if (incremental && !(added.empty() && removed.empty())) {
    update(added, removed);
    ++updates_;
  }
  A_ = std::move(A);
  B_ = std::move(B);
  if (!incremental) {
    fresh();
    updates_ = 0;
  }
  set_ = set;
  valid_ = true;
  logdet_ = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  i_value_ = W_ ? ((*W_) * A_).trace() : kNaN;
  return true;
}

}  // namespace pdcal::detail

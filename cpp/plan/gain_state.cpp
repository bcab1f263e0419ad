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

// The gains of kLanes candidates at once on plain arrays, the lanes innermost: the Cholesky
// factor G = L L^T (the lower triangle read; Eigen's LLT of a fixed 6 x 6 solves through its
// general triangular kernels), log det G = 2 log prod L_jj, and trace(G^-1 Q) = trace(Y Q Y^T)
// with Y = L^-1. The square roots and divisions of independent candidates overlap (and fill the
// vector units) instead of forming one chain of latencies per candidate. g[l]: candidate l's G
// (column-major), q[l] its Q (or all null: the log det only); NaN where G is not positive
// definite.
constexpr int kLanes = 4;
void gains_lanes(const double* const (&g)[kLanes], const double* const (&q)[kLanes], double (&ld)[kLanes],
                 double (&ig)[kLanes]) {
  double L[6][6][kLanes];
  bool ok[kLanes];
  for (int l = 0; l < kLanes; ++l) ok[l] = true;
  for (int j = 0; j < 6; ++j) {
    double d[kLanes], inv[kLanes];
    for (int l = 0; l < kLanes; ++l) d[l] = g[l][7 * j];
    for (int k = 0; k < j; ++k)
      for (int l = 0; l < kLanes; ++l) d[l] -= L[j][k][l] * L[j][k][l];
    for (int l = 0; l < kLanes; ++l) {
      ok[l] = ok[l] && d[l] > 0.0;
      L[j][j][l] = std::sqrt(d[l] > 0.0 ? d[l] : 1.0);
      inv[l] = 1.0 / L[j][j][l];
    }
    for (int i = j + 1; i < 6; ++i) {
      double x[kLanes];
      for (int l = 0; l < kLanes; ++l) x[l] = g[l][6 * j + i];
      for (int k = 0; k < j; ++k)
        for (int l = 0; l < kLanes; ++l) x[l] -= L[i][k][l] * L[j][k][l];
      for (int l = 0; l < kLanes; ++l) L[i][j][l] = x[l] * inv[l];
    }
  }
  for (int l = 0; l < kLanes; ++l) {
    double prod = 1.0;
    for (int j = 0; j < 6; ++j) prod *= L[j][j][l];
    ld[l] = ok[l] ? 2.0 * std::log(prod) : kNaN;
  }
  if (!q[0]) return;
  double Y[6][6][kLanes];
  for (int i = 0; i < 6; ++i) {
    for (int l = 0; l < kLanes; ++l) Y[i][i][l] = 1.0 / L[i][i][l];
    for (int j = 0; j < i; ++j) {
      double x[kLanes] = {};
      for (int k = j; k < i; ++k)
        for (int l = 0; l < kLanes; ++l) x[l] -= L[i][k][l] * Y[k][j][l];
      for (int l = 0; l < kLanes; ++l) Y[i][j][l] = x[l] * Y[i][i][l];
    }
  }
  double t[kLanes] = {};
  for (int i = 0; i < 6; ++i)
    for (int b = 0; b <= i; ++b) {  // Y is lower triangular
      double yq[kLanes] = {};
      for (int a = 0; a <= i; ++a)
        for (int l = 0; l < kLanes; ++l) yq[l] += Y[i][a][l] * q[l][6 * b + a];
      for (int l = 0; l < kLanes; ++l) t[l] += yq[l] * Y[i][b][l];
    }
  for (int l = 0; l < kLanes; ++l) ig[l] = ok[l] ? t[l] : kNaN;
}

// Four doubles as one vector (GCC/clang vector extension: AVX registers where built for them,
// pairs of SSE2 registers otherwise), loaded and stored unaligned.
typedef double V4 __attribute__((vector_size(32), aligned(8)));

// One candidate's low-rank update (see gain_state.hpp): X = J_c R (6 x R, with Z beside it
// when WITH_Q), then G_c -= X s X^T and Q_c -= X s Z^T + Z s X^T, in place (column-major, both
// triangles). J_c: 6 rows of k at `stride`; Rm: k rows of the R (or 2R) columns, padded with
// zeros to a multiple of 4; s: the R signs.
template <int R, bool WITH_Q>
void update_one(const double* J, Eigen::Index stride, int k, const double* Rm, const double* s, double* g,
                double* q) {
  constexpr int NC = WITH_Q ? 2 * R : R;
  constexpr int NV = (NC + 3) / 4;  // Rm rows are padded to 4 NV values
  // RG rows at a time: RG x NV independent accumulations (one alone waits on the latency of each
  // multiply-add), all in registers, and one load of each row of R for all of them.
  constexpr int RG = NV <= 3 ? 3 : (NV <= 6 ? 2 : 1);
  double X[6][4 * NV];
  for (int i0 = 0; i0 < 6; i0 += RG) {
    V4 acc[RG][NV];
    for (int ii = 0; ii < RG; ++ii)
      for (int v = 0; v < NV; ++v) acc[ii][v] = V4{0.0, 0.0, 0.0, 0.0};
    for (int j = 0; j < k; ++j) {
      const V4* rj = reinterpret_cast<const V4*>(Rm + 4 * NV * j);
      for (int ii = 0; ii < RG; ++ii) {
        const double a = J[(i0 + ii) * stride + j];
        const V4 av = {a, a, a, a};
        for (int v = 0; v < NV; ++v) acc[ii][v] += av * rj[v];
      }
    }
    for (int ii = 0; ii < RG; ++ii)
      for (int v = 0; v < NV; ++v) *reinterpret_cast<V4*>(&X[i0 + ii][4 * v]) = acc[ii][v];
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

// The gains of candidates [b, e) from their stored G_c (and Q_c), kLanes at a time.
void GainState::gains_of(std::size_t b, std::size_t e) {
  for (std::size_t c = b; c < e; c += kLanes) {
    const double* g[kLanes];
    const double* q[kLanes];
    for (int l = 0; l < kLanes; ++l) {
      // Past the end: the lane repeats the last candidate (its result is not stored).
      const std::size_t cl = std::min(c + static_cast<std::size_t>(l), e - 1);
      g[l] = &G_[36 * cl];
      q[l] = W_ ? &Q_[36 * cl] : nullptr;
    }
    double ld[kLanes], ig[kLanes];
    gains_lanes(g, q, ld, ig);
    for (int l = 0; l < kLanes && c + static_cast<std::size_t>(l) < e; ++l) {
      ldgain_[c + l] = ld[l];
      if (W_) igain_[c + l] = ig[l];
    }
  }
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
      }
      gains_of(s, s + static_cast<std::size_t>(len));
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
  // R row by row (p x w, each row padded with zeros to a multiple of 4), the layout of the kernel.
  const int w = static_cast<int>(R.cols()), wp = (w + 3) / 4 * 4;
  std::vector<double> Rr(static_cast<std::size_t>(p_) * wp, 0.0);
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>, 0, Eigen::OuterStride<>>(
      Rr.data(), p_, w, Eigen::OuterStride<>(wp)) = R;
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
    for (std::size_t c = b; c < e; ++c)
      kernel(J + 6 * static_cast<Eigen::Index>(c) * stride, stride, p_, Rr.data(), s.data(), &G_[36 * c],
             W_ ? &Q_[36 * c] : nullptr);
    gains_of(b, e);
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

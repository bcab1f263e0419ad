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

template <class GM, class QM>
void GainState::finish(int c, const GM& G, const QM& Q) {
  Eigen::Map<Mat6> g(&G_[36 * static_cast<std::size_t>(c)]);
  g = G;
  const Eigen::LLT<Mat6> llt(g);
  const bool ok = llt.info() == Eigen::Success;
  // One logarithm: G_c >= I by construction, so every pivot is about >= 1 and their product
  // stays far from overflow.
  ldgain_[c] = ok ? 2.0 * std::log(llt.matrixLLT().diagonal().prod()) : kNaN;
  if (W_) {
    Eigen::Map<Mat6> q(&Q_[36 * static_cast<std::size_t>(c)]);
    q = Q;
    igain_[c] = ok ? llt.solve(q).trace() : kNaN;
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
        Mat6 Q = Mat6::Zero();
        if (W_) Q = Y.block(6 * t, p_, 6, p_) * Jc.transpose();
        finish(static_cast<int>(s) + t, 0.5 * (G + G.transpose()), 0.5 * (Q + Q.transpose()));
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
  parallel_chunks(static_cast<std::size_t>(N_), threads_, [&](std::size_t b, std::size_t e, int) {
    Eigen::MatrixXd Y;
    for (std::size_t st = b; st < e; st += kChunk) {
      const int len = static_cast<int>(std::min<std::size_t>(kChunk, e - st));
      Y.noalias() = blocks_.middleRows(6 * static_cast<Eigen::Index>(st), 6 * len) * R;
      for (int t = 0; t < len; ++t) {
        const int c = static_cast<int>(st) + t;
        const auto X = Y.block(6 * t, 0, 6, r);
        const Eigen::Matrix<double, 6, Eigen::Dynamic> Xs = X * s.asDiagonal();
        const Mat6 G = Eigen::Map<const Mat6>(&G_[36 * static_cast<std::size_t>(c)]) - Xs * X.transpose();
        if (W_) {
          const auto Z = Y.block(6 * t, r, 6, r);
          const Mat6 XZ = Xs * Z.transpose();
          const Mat6 Q = Eigen::Map<const Mat6>(&Q_[36 * static_cast<std::size_t>(c)]) - XZ - XZ.transpose();
          finish(c, G, Q);
        } else {
          finish(c, G, G);
        }
      }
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

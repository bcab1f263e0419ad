// The incremental O1 and I gains of every candidate (see gain_state.hpp).
#include "plan/gain_state.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

#include "core/parallel.hpp"
#include "plan/kernels.hpp"

namespace pdcal::detail {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Pending set changes applied as one low-rank update; more, or this many updates since the
// last fresh computation, and the state is computed afresh.
constexpr int kMaxChanges = 4;
constexpr int kRefreshUpdates = 64;
// The smallest |eigenvalue| of H = C + U^T A U that an incremental update takes (see update()).
constexpr double kMinUpdatePivot = 1e-2;
// Candidates per GEMM chunk.
constexpr int kChunk = 128;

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

// One candidate's low-rank update (see gain_state.hpp): X = J_c R (6 x R, with Z beside it
// when WITH_Q), then G_c -= X s X^T and Q_c -= X s Z^T + Z s X^T, in place (column-major, both
// triangles). J_c: 6 rows of k at `stride`; Rm: k rows of the R (or 2R) columns, padded with
// zeros to a multiple of 4; s: the R signs.
template <int R, bool WITH_Q>
void update_one(const double* J, Eigen::Index stride, int k, const double* Rm, const double* s, double* g,
                double* q) {
  constexpr int NC = WITH_Q ? 2 * R : R;
  constexpr int NV = (NC + 3) / 4;  // Rm rows are padded to 4 NV values
  double X[6][4 * NV];
  block_times<NV>(J, stride, k, Rm, &X[0][0]);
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

// G_c (and Q_c) of every candidate afresh, from M = L L^T: A = L^-T L^-1, and with
// C = L^-1 W L^-T = E diag(mu) E^T and R = L^-T E (R = L^-T without a weight),
//     G_c = I + X X^T,   Q_c = X diag(mu) X^T,   X = J_c R,
// one product with p columns per candidate (instead of p for A and p more for B).
void GainState::fresh(const Eigen::MatrixXd& L) {
  const Eigen::MatrixXd Linv = L.triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(p_, p_));
  Eigen::MatrixXd R = Linv.transpose();
  Eigen::VectorXd mu;
  if (W_) {
    const Eigen::MatrixXd C = Linv * (*W_) * Linv.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (C + C.transpose()));
    R = R * es.eigenvectors();
    mu = es.eigenvalues();
  }
  const int nv = (p_ + 3) / 4;
  const BlockTimes times = block_times_for(nv);
  const std::vector<double> Rm = times ? padded_rows(R) : std::vector<double>{};
  parallel_chunks(static_cast<std::size_t>(N_), threads_, [&](std::size_t b, std::size_t e, int) {
    std::vector<double> X(static_cast<std::size_t>(24 * nv));
    // G_c and Q_c from the 6 x p rows x (at stride ld) of candidate c.
    auto store = [&](std::size_t c, const double* x, Eigen::Index ld) {
      double* g = &G_[36 * c];
      double* q = W_ ? &Q_[36 * c] : nullptr;
      for (int a = 0; a < 6; ++a)
        for (int bb = 0; bb <= a; ++bb) {
          double vg = 0.0, vq = 0.0;
          for (int t = 0; t < p_; ++t) {
            const double xx = x[a * ld + t] * x[bb * ld + t];
            vg += xx;
            if (q) vq += mu(t) * xx;
          }
          g[a + 6 * bb] = g[bb + 6 * a] = (a == bb ? 1.0 : 0.0) + vg;
          if (q) q[a + 6 * bb] = q[bb + 6 * a] = vq;
        }
    };
    for (std::size_t s = b; s < e; s += kChunk) {
      const int len = static_cast<int>(std::min<std::size_t>(kChunk, e - s));
      if (times) {
        for (int t = 0; t < len; ++t) {
          const std::size_t c = s + static_cast<std::size_t>(t);
          times(blocks_.data() + 6 * static_cast<Eigen::Index>(c) * blocks_.outerStride(), blocks_.outerStride(), p_,
                Rm.data(), X.data());
          store(c, X.data(), 4 * nv);
        }
      } else {
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Yr =
            blocks_.middleRows(6 * static_cast<Eigen::Index>(s), 6 * len) * R;
        for (int t = 0; t < len; ++t) store(s + static_cast<std::size_t>(t), Yr.data() + 6 * t * Yr.cols(), Yr.cols());
      }
      gains_of(s, s + static_cast<std::size_t>(len));
    }
  });
}

// The low-rank update of every G_c (and Q_c) for the members added and removed (A_, B_ still
// those of the old set).
bool GainState::update(const std::vector<int>& added, const std::vector<int>& removed) {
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
  // A removal that leaves M nearly singular in some direction gives an h near 0, and the update
  // (scaled by |h|^-1/2) would amplify the rounding by 1/|h|: computed afresh instead.
  if (!(h.cwiseAbs().minCoeff() >= kMinUpdatePivot)) return false;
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
  const std::vector<double> Rr = padded_rows(R);
  using Kernel = void (*)(const double*, Eigen::Index, int, const double*, const double*, double*, double*);
  // r = 6 per change, at most kMaxChanges changes.
  static_assert(kMaxChanges <= 4, "update_one is instantiated for up to 4 changes");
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
  return true;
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
  bool incremental = valid_ && updates_ < kRefreshUpdates &&
                     static_cast<int>(added.size() + removed.size()) <= kMaxChanges;
  if (incremental && !(added.empty() && removed.empty())) {
    incremental = update(added, removed);
    ++updates_;
  }
  A_ = std::move(A);
  B_ = std::move(B);
  if (!incremental) {
    fresh(llt.matrixL());
    updates_ = 0;
  }
  set_ = set;
  valid_ = true;
  logdet_ = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  i_value_ = W_ ? ((*W_) * A_).trace() : kNaN;
  return true;
}

}  // namespace pdcal::detail

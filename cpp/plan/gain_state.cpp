// The incremental O1 and I gains of every candidate (see gain_state.hpp).
#include "plan/gain_state.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

#include "core/parallel.hpp"
#include "plan/blocks.hpp"
#include "plan/kernels.hpp"
#include "core/decompositions.hpp"

namespace pdcal::detail {

namespace {

// Pending set changes applied as one low-rank update; more, or this many updates since the
// last fresh computation, and the state is computed afresh.
constexpr int kMaxChanges = 4;
constexpr int kRefreshUpdates = 64;
// The smallest |eigenvalue| of H = C + U^T A U that an incremental update takes (see update()).
constexpr double kMinUpdatePivot = 1e-2;

}  // namespace

Eigen::MatrixXd information_matrix(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set) {
  const auto p = blocks.cols();
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(p, p);
  for (int c : set) M.selfadjointView<Eigen::Lower>().rankUpdate(blocks.middleRows(6 * c, 6).transpose());
  return M.selfadjointView<Eigen::Lower>();
}

GainState::GainState(const Eigen::Ref<const MatrixXdR>& blocks, const Eigen::MatrixXd* weight, int threads)
    : blocks_(blocks), W_(weight), threads_(threads), N_(static_cast<int>(blocks.rows() / 6)),
      p_(static_cast<int>(blocks.cols())), groups_((N_ + kLanes - 1) / kLanes),
      G_(static_cast<std::size_t>(kTri * kLanes) * groups_), Q_(weight ? G_.size() : 0), ldgain_(N_, kNaN),
      igain_(N_, kNaN) {}

namespace {

// The lanes layout of kLanes candidates' 6 x NC products X_l (6 rows of 4 NV values each): Xv[a][t]
// holds X_l(a, t) of the lanes.
template <int NC, int NV>
void lanes_of(const double (&X)[kLanes][6][4 * NV], V4 (&Xv)[6][NC]) {
  for (int a = 0; a < 6; ++a)
    for (int t = 0; t < NC; ++t) Xv[a][t] = V4{X[0][a][t], X[1][a][t], X[2][a][t], X[3][a][t]};
}

// The low-rank update of one group of kLanes candidates (see gain_state.hpp): X = J_c R (6 x R,
// with Z beside it when WITH_Q), then G_c -= X s X^T and Q_c -= X s Z^T + Z s X^T, in place on the
// group's packed lanes (g, q: kTri vectors each). J[l]: lane l's block, 6 rows of k at `stride`;
// Rm: k rows of the R (or 2R) columns, padded with zeros to a multiple of 4; s: the R signs.
template <int R, bool WITH_Q>
void update_group(const double* const (&J)[kLanes], Eigen::Index stride, int k, const double* Rm, const double* s,
                  V4* g, V4* q) {
  constexpr int NC = WITH_Q ? 2 * R : R;
  constexpr int NV = (NC + 3) / 4;  // Rm rows are padded to 4 NV values
  double X[kLanes][6][4 * NV];
  for (int l = 0; l < kLanes; ++l) block_times<NV>(J[l], stride, k, Rm, &X[l][0][0]);
  V4 Xv[6][NC], Xs[6][R];
  lanes_of<NC, NV>(X, Xv);
  for (int a = 0; a < 6; ++a)
    for (int t = 0; t < R; ++t) Xs[a][t] = s[t] * Xv[a][t];
  for (int a = 0; a < 6; ++a)
    for (int b = 0; b <= a; ++b) {
      V4 vg = Xs[a][0] * Xv[b][0];
      for (int t = 1; t < R; ++t) vg += Xs[a][t] * Xv[b][t];
      g[tri(a, b)] -= vg;
      if (WITH_Q) {
        V4 vq = Xs[a][0] * Xv[b][R] + Xs[b][0] * Xv[a][R];
        for (int t = 1; t < R; ++t) vq += Xs[a][t] * Xv[b][R + t] + Xs[b][t] * Xv[a][R + t];
        q[tri(a, b)] -= vq;
      }
    }
}

// The blocks of group gr's lanes (past the last candidate a lane repeats it; its result is not
// stored).
void group_blocks(const double* data, Eigen::Index stride, int N, std::size_t gr, const double* (&J)[kLanes]) {
  for (int l = 0; l < kLanes; ++l) {
    const std::size_t c = std::min(static_cast<std::size_t>(N - 1), gr * kLanes + static_cast<std::size_t>(l));
    J[l] = data + 6 * static_cast<Eigen::Index>(c) * stride;
  }
}

}  // namespace

// The gains of the candidates of groups [gb, ge) from their stored G_c (and Q_c).
void GainState::gains_of(std::size_t gb, std::size_t ge) {
  for (std::size_t gr = gb; gr < ge; ++gr) {
    double ld[kLanes], ig[kLanes];
    gains_lanes(g_of(gr), q_of(gr), ld, ig);
    for (int l = 0; l < kLanes; ++l) {
      const std::size_t c = gr * kLanes + static_cast<std::size_t>(l);
      if (c >= static_cast<std::size_t>(N_)) break;
      ldgain_[c] = ld[l];
      if (W_) igain_[c] = ig[l];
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
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Eigen::MatrixXd(0.5 * (C + C.transpose())));
    R = R * es.eigenvectors();
    mu = es.eigenvalues();
  }
  const int nv = (p_ + 3) / 4;
  const BlockTimes times = block_times_for(nv);
  const std::vector<double> Rm = times ? padded_rows(R) : std::vector<double>{};
  const Eigen::VectorXd mu0 = W_ ? mu : Eigen::VectorXd::Zero(p_);
  parallel_chunks(static_cast<std::size_t>(groups_), threads_, [&](std::size_t gb, std::size_t ge, int) {
    const Eigen::Index ld = 4 * nv;
    std::vector<double> X(static_cast<std::size_t>(kLanes * 6 * ld));
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Yr;
    std::vector<double> xv(static_cast<std::size_t>(kLanes * 6 * p_)), xm(W_ ? xv.size() : 0);
    V4* Xv = reinterpret_cast<V4*>(xv.data());
    V4* Xm = reinterpret_cast<V4*>(xm.data());
    for (std::size_t gr = gb; gr < ge; ++gr) {
      const double* J[kLanes];
      group_blocks(blocks_.data(), blocks_.outerStride(), N_, gr, J);
      for (int l = 0; l < kLanes; ++l) {
        double* x = X.data() + l * 6 * ld;
        if (times) {
          times(J[l], blocks_.outerStride(), p_, Rm.data(), x);
        } else {
          const std::size_t c = std::min(static_cast<std::size_t>(N_ - 1), gr * kLanes + static_cast<std::size_t>(l));
          Yr.noalias() = blocks_.middleRows(6 * static_cast<Eigen::Index>(c), 6) * R;
          for (int a = 0; a < 6; ++a)
            for (int t = 0; t < p_; ++t) x[a * ld + t] = Yr(a, t);
        }
      }
      // X in the lanes layout (and scaled by mu for Q), then G_c = I + X X^T, Q_c = X diag(mu) X^T.
      for (int a = 0; a < 6; ++a)
        for (int t = 0; t < p_; ++t) {
          const double* x = X.data() + a * ld + t;
          const V4 v = {x[0], x[6 * ld], x[12 * ld], x[18 * ld]};
          Xv[a * p_ + t] = v;
          if (W_) Xm[a * p_ + t] = mu0(t) * v;
        }
      V4* g = g_of(gr);
      V4* q = q_of(gr);
      for (int a = 0; a < 6; ++a)
        for (int b = 0; b <= a; ++b) {
          const V4* xa = &Xv[a * p_];
          const V4* xb = &Xv[b * p_];
          V4 vg = {a == b ? 1.0 : 0.0, a == b ? 1.0 : 0.0, a == b ? 1.0 : 0.0, a == b ? 1.0 : 0.0};
          for (int t = 0; t < p_; ++t) vg += xa[t] * xb[t];
          g[tri(a, b)] = vg;
          if (q) {
            const V4* ma = &Xm[a * p_];
            V4 vq = ma[0] * xb[0];
            for (int t = 1; t < p_; ++t) vq += ma[t] * xb[t];
            q[tri(a, b)] = vq;
          }
        }
      gains_of(gr, gr + 1);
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
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Eigen::MatrixXd(0.5 * (H + H.transpose())));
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
  using Kernel = void (*)(const double* const (&)[kLanes], Eigen::Index, int, const double*, const double*, V4*, V4*);
  // r = 6 per change, at most kMaxChanges changes.
  static_assert(kMaxChanges <= 4, "update_group is instantiated for up to 4 changes");
  static constexpr Kernel kG[4] = {update_group<6, false>, update_group<12, false>, update_group<18, false>,
                                   update_group<24, false>};
  static constexpr Kernel kGQ[4] = {update_group<6, true>, update_group<12, true>, update_group<18, true>,
                                    update_group<24, true>};
  const Kernel kernel = (W_ ? kGQ : kG)[r / 6 - 1];
  const Eigen::Index stride = blocks_.outerStride();
  // Each group's gains right after its update, while its G_c and Q_c are in the cache.
  parallel_chunks(static_cast<std::size_t>(groups_), threads_, [&](std::size_t gb, std::size_t ge, int) {
    for (std::size_t gr = gb; gr < ge; ++gr) {
      const double* J[kLanes];
      group_blocks(blocks_.data(), stride, N_, gr, J);
      kernel(J, stride, p_, Rr.data(), s.data(), g_of(gr), q_of(gr));
      gains_of(gr, gr + 1);
    }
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

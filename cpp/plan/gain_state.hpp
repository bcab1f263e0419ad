// The incremental gains of every candidate at a full-rank set, kept across set changes: the
// state of the fast O1 and I searches at full rank (planning.cpp, design.cpp).
//
// Notation: blocks J_c (6 x p), M(S) = sum J_c^T J_c, A = M^-1, B = A W A. For each candidate c
// the state holds G_c = I_6 + J_c A J_c^T and, with a weight W, Q_c = J_c B J_c^T. Adding c to S
// raises log det M by the O1 gain log det G_c (the determinant lemma) and lowers the I index
// trace(W A) by the I gain trace(G_c^-1 Q_c) (Woodbury). A change of the set
// M' = M + U C U^T (U = [J_a^T ...] of the added and removed members, C = diag(+-1)) gives, with
// H = C + U^T A U = V diag(h) V^T, T = V |h|^-1/2, s = sign(h), E = U^T B U:
//     G'_c = G_c - X s X^T,    Q'_c = Q_c - X s Z^T - Z s X^T,
//     X = J_c A U T,           Z = J_c (B U - A U H^-1 E / 2) T,
// one product of each candidate's block with a p x r matrix (G only) or p x 2r (G and Q),
// r = 6 per change.
#pragma once
#include <Eigen/Core>
#include <vector>

#include "pdcal/planning.hpp"
#include "plan/kernels.hpp"

namespace pdcal::detail {

// M(S) = sum over the set of J_c^T J_c.
Eigen::MatrixXd information_matrix(const Eigen::Ref<const MatrixXdR>& blocks, const std::vector<int>& set);

class GainState {
 public:
  // `weight` null: G only (the O1 gains); else G and Q (the I gains, W = *weight).
  GainState(const Eigen::Ref<const MatrixXdR>& blocks, const Eigen::MatrixXd* weight, int threads);
  // Brings the state to `set` and computes every candidate's gain; false when M(set) is not
  // positive definite (the state is then left as it was).
  bool sync(const std::vector<int>& set);
  // At the synced set: log det M (O1) and trace(W A) (I; NaN without a weight).
  double logdet() const { return logdet_; }
  double i_value() const { return i_value_; }
  // Per candidate: the O1 gain log det G_c and the I gain (NaN without a weight, or where G_c is
  // not positive definite by rounding).
  const std::vector<double>& logdet_gains() const { return ldgain_; }
  const std::vector<double>& i_gains() const { return igain_; }
  // Changes applied since the last fresh computation (for tests).
  int updates() const { return updates_; }

 private:
  void fresh(const Eigen::MatrixXd& L);
  // False (nothing changed) when the update would be ill-conditioned.
  bool update(const std::vector<int>& added, const std::vector<int>& removed);
  void gains_of(std::size_t gb, std::size_t ge);

  Eigen::Ref<const MatrixXdR> blocks_;  // a view (the caller keeps the blocks alive)
  const Eigen::MatrixXd* W_;             // the caller keeps the weight alive
  int threads_, N_, p_;
  std::size_t groups_;  // of kLanes candidates (plan/kernels.hpp's lanes layout of G_ and Q_)
  std::vector<int> set_;
  bool valid_ = false;
  int updates_ = 0;
  Eigen::MatrixXd A_, B_;  // M^-1 and M^-1 W M^-1 of set_
  double logdet_ = 0.0, i_value_ = 0.0;
  // Per group: kTri vectors (V4) of 4 doubles, the packed lower triangles of its lanes.
  std::vector<double> G_, Q_;
  V4* g_of(std::size_t group) { return reinterpret_cast<V4*>(G_.data()) + kTri * group; }
  V4* q_of(std::size_t group) { return W_ ? reinterpret_cast<V4*>(Q_.data()) + kTri * group : nullptr; }
  std::vector<double> ldgain_, igain_;
};

}  // namespace pdcal::detail

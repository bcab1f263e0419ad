// I-optimal planning (the incremental search) and the continuous relaxation with its
// certificate. Notation as in pdcal/design.hpp: blocks J_c (6 x p), M(S) = sum J_c^T J_c,
// A = M^-1, B = A W A, I(S) = trace(W A).
//
// Incremental I. For each candidate c the state holds G_c = I_6 + J_c A J_c^T and
// Q_c = J_c B J_c^T; adding c lowers I by gain_c = trace(G_c^-1 Q_c) (Woodbury). A change of the
// set M' = M + U C U^T (U = [J_a^T ...] of the added and removed members, C = diag(+-1)) gives,
// with H = C + U^T A U = V diag(h) V^T, T = V |h|^-1/2, s = sign(h), E = U^T B U:
//     G'_c = G_c - X s X^T,    Q'_c = Q_c - X s Z^T - Z s X^T,
//     X = J_c A U T,           Z = J_c (B U - A U H^-1 E / 2) T,
// one product of each candidate's block with a p x 2r matrix (r = 6 per change).
#include "pdcal/design.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/parallel.hpp"
#include "plan/search.hpp"

namespace pdcal {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Pending set changes applied as one low-rank update; more, or this many updates since the
// last fresh computation, and the state is computed afresh.
constexpr int kMaxChanges = 4;
constexpr int kRefreshUpdates = 64;
// Candidates whose incremental gain is within this fraction of I(S) of the best are re-scored
// exactly (covers the rounding of the incremental values).
constexpr double kShortlistSlack = 1e-9;
// Candidates per GEMM chunk.
constexpr int kChunk = 128;
// A set is taken as of full rank without an SVD when M(S)'s Cholesky pivots^2 all exceed this
// fraction of its largest diagonal entry (singular values above 1e-6 of the largest, far
// above the rank tolerance).
constexpr double kClearRank = 1e-12;

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Blocks = Eigen::Ref<const MatrixXdR>;
using detail::AddOutcome;

int candidates_of(const Blocks& b) { return static_cast<int>(b.rows() / 6); }
int columns_of(const Blocks& b) { return static_cast<int>(b.cols()); }

void check_set(const Blocks& blocks, const std::vector<int>& set) {
  for (int c : set)
    if (c < 0 || c >= candidates_of(blocks))
      throw Error("design: candidate index " + std::to_string(c) + " outside [0, " +
                  std::to_string(candidates_of(blocks)) + ")");
}

void check_weight(const Blocks& blocks, const Eigen::MatrixXd& w) {
  if (w.rows() != blocks.cols() || w.cols() != blocks.cols())
    throw Error("design: the weight W is " + std::to_string(w.rows()) + " x " + std::to_string(w.cols()) +
                ", expected " + std::to_string(blocks.cols()) + " x " + std::to_string(blocks.cols()) +
                " (one row and column per column of the blocks)");
  if (!w.allFinite()) throw Error("design: the weight W holds a non-finite value");
}

Eigen::MatrixXd information(const Blocks& blocks, const std::vector<int>& set) {
  const int p = columns_of(blocks);
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(p, p);
  for (int c : set) M.selfadjointView<Eigen::Lower>().rankUpdate(blocks.middleRows(6 * c, 6).transpose());
  return M.selfadjointView<Eigen::Lower>();
}

// M^-1 and M^-1 W M^-1 of a positive definite M; false when M is not.
bool inverse_and_weighted(const Eigen::MatrixXd& M, const Eigen::MatrixXd& W, Eigen::MatrixXd* A,
                          Eigen::MatrixXd* B) {
  Eigen::LLT<Eigen::MatrixXd> llt(M);
  if (llt.info() != Eigen::Success) return false;
  *A = llt.solve(Eigen::MatrixXd::Identity(M.rows(), M.cols()));
  *B = (*A) * W * (*A);
  return A->allFinite();
}

// The I criterion: rank first, then I at full rank, O1 below it.
struct ICriterion {
  const Blocks& blocks;
  const PlanOptions& opt;
  int p;
  // Full rank and I when the Cholesky factor of M(S) is well away from singular (every
  // pivot^2 above kClearRank of the largest diagonal entry); else the SVD's rank and O1.
  SetScore score(const std::vector<int>& set) const {
    if (static_cast<int>(set.size()) * 6 >= p) {
      const Eigen::MatrixXd M = information(blocks, set);
      const Eigen::LLT<Eigen::MatrixXd> llt(M);
      if (llt.info() == Eigen::Success &&
          llt.matrixLLT().diagonal().array().square().minCoeff() > kClearRank * M.diagonal().maxCoeff())
        return SetScore{p, llt.solve(opt.weight).trace()};
    }
    SetScore s = set_score_svd(blocks, set, ObservabilityIndex::O1, opt.rank_tol);
    if (s.rank == p) s.value = i_index(blocks, opt.weight, set);
    return s;
  }
  bool better(const SetScore& a, const SetScore& b) const {
    if (a.rank != b.rank) return a.rank > b.rank;
    if (std::isnan(a.value)) return false;
    if (std::isnan(b.value)) return true;
    return a.rank == p ? a.value < b.value : a.value > b.value;
  }
  double shown(const SetScore& s) const { return s.rank == p ? s.value : kNaN; }
  detail::SearchCriterion search() const {
    detail::SearchCriterion c;
    c.score = [this](const std::vector<int>& s) { return score(s); };
    c.better = [this](const SetScore& a, const SetScore& b) { return better(a, b); };
    c.shown = [this](const SetScore& s) { return shown(s); };
    return c;
  }
};

// The best of `candidates` (in increasing order) for set + c by the criterion, strictly better
// than *incumbent when given; ties go to the lowest index.
AddOutcome best_of(const ICriterion& crit, const std::vector<int>& set, const std::vector<int>& candidates,
                   const SetScore* incumbent, int threads) {
  std::vector<SetScore> scores(candidates.size());
  parallel_for(candidates.size(), threads, [&](std::size_t i) {
    std::vector<int> s = set;
    s.push_back(candidates[i]);
    scores[i] = crit.score(s);
  });
  AddOutcome out;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    ++out.exact;
    const bool take = out.candidate < 0 ? (!incumbent || crit.better(scores[i], *incumbent))
                                        : crit.better(scores[i], out.score);
    if (take) {
      out.candidate = candidates[i];
      out.score = scores[i];
    }
  }
  return out;
}

// Below full rank: the O1 addition (fast or naive), held against the incumbent on the criterion.
AddOutcome deficient_addition(const ICriterion& crit, const std::vector<int>& set, const std::vector<char>& excluded,
                              const SetScore* incumbent, bool naive) {
  AddOutcome a = naive ? detail::index_addition_naive(crit.blocks, set, excluded, nullptr, ObservabilityIndex::O1,
                                                      crit.opt)
                       : detail::index_addition(crit.blocks, set, excluded, nullptr, ObservabilityIndex::O1, crit.opt);
  if (a.candidate < 0) return a;
  std::vector<int> s = set;
  s.push_back(a.candidate);
  a.score = crit.score(s);
  if (incumbent && !crit.better(a.score, *incumbent)) a.candidate = -1;
  return a;
}

// The incremental state of the I search (see the top of the file).
class IState {
 public:
  IState(const Blocks& blocks, const Eigen::MatrixXd& W, int threads)
      : blocks_(blocks), W_(W), threads_(threads), N_(candidates_of(blocks)), p_(columns_of(blocks)),
        G_(36 * static_cast<std::size_t>(N_)), Q_(G_.size()), gain_(N_) {}
  // Brings the state to `set` (full rank) and computes every candidate's gain; false when M(set)
  // is not positive definite.
  bool sync(const std::vector<int>& set);
  double value() const { return value_; }
  const std::vector<double>& gains() const { return gain_; }

 private:
  void fresh();
  void update(const std::vector<int>& added, const std::vector<int>& removed);
  void finish(int c, const Mat6& G, const Mat6& Q);

  const Blocks& blocks_;
  const Eigen::MatrixXd& W_;
  int threads_, N_, p_;
  std::vector<int> set_;
  bool valid_ = false;
  int updates_ = 0;
  Eigen::MatrixXd A_, B_;  // M^-1 and M^-1 W M^-1 of set_
  double value_ = kNaN;
  std::vector<double> G_, Q_, gain_;
};

void IState::finish(int c, const Mat6& G, const Mat6& Q) {
  Eigen::Map<Mat6> g(&G_[36 * static_cast<std::size_t>(c)]), q(&Q_[36 * static_cast<std::size_t>(c)]);
  g = G;
  q = Q;
  const Eigen::LLT<Mat6> llt(G);
  gain_[c] = llt.info() == Eigen::Success ? llt.solve(Q).trace() : kNaN;
}

// G_c and Q_c of every candidate from A and B: one product with [A | B] per chunk.
void IState::fresh() {
  Eigen::MatrixXd R(p_, 2 * p_);
  R << A_, B_;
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
        const Mat6 Q = Y.block(6 * t, p_, 6, p_) * Jc.transpose();
        finish(static_cast<int>(s) + t, 0.5 * (G + G.transpose()), 0.5 * (Q + Q.transpose()));
      }
    }
  });
}

// The low-rank update of every G_c, Q_c for the members added and removed (A_, B_ still those
// of the old set).
void IState::update(const std::vector<int>& added, const std::vector<int>& removed) {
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
  const Eigen::MatrixXd Hinv = es.eigenvectors() * h.cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
  const Eigen::MatrixXd BU = B_ * U;
  const Eigen::MatrixXd E = U.transpose() * BU;
  Eigen::MatrixXd R(p_, 2 * r);
  R << AU * T, (BU - 0.5 * AU * (Hinv * E)) * T;
  parallel_chunks(static_cast<std::size_t>(N_), threads_, [&](std::size_t b, std::size_t e, int) {
    Eigen::MatrixXd Y;
    for (std::size_t st = b; st < e; st += kChunk) {
      const int len = static_cast<int>(std::min<std::size_t>(kChunk, e - st));
      Y.noalias() = blocks_.middleRows(6 * static_cast<Eigen::Index>(st), 6 * len) * R;
      for (int t = 0; t < len; ++t) {
        const int c = static_cast<int>(st) + t;
        const auto X = Y.block(6 * t, 0, 6, r);
        const auto Z = Y.block(6 * t, r, 6, r);
        const Eigen::Matrix<double, 6, Eigen::Dynamic> Xs = X * s.asDiagonal();
        const Mat6 G = Eigen::Map<const Mat6>(&G_[36 * static_cast<std::size_t>(c)]) - Xs * X.transpose();
        const Mat6 XZ = Xs * Z.transpose();
        const Mat6 Q = Eigen::Map<const Mat6>(&Q_[36 * static_cast<std::size_t>(c)]) - XZ - XZ.transpose();
        finish(c, G, Q);
      }
    }
  });
}

bool IState::sync(const std::vector<int>& set) {
  Eigen::MatrixXd A, B;
  if (!inverse_and_weighted(information(blocks_, set), W_, &A, &B)) return false;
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
  value_ = (W_ * A_).trace();
  return true;
}

// The fast addition at full rank: every candidate's gain from the state, the few best re-scored.
AddOutcome full_rank_addition(const ICriterion& crit, IState& state, const std::vector<int>& set,
                              const std::vector<char>& excluded, const SetScore* incumbent) {
  if (!state.sync(set)) return deficient_addition(crit, set, excluded, incumbent, false);
  const std::vector<double>& g = state.gains();
  double best = -std::numeric_limits<double>::infinity();
  long long open = 0;
  for (std::size_t c = 0; c < g.size(); ++c)
    if (!excluded[c]) {
      ++open;
      if (g[c] > best) best = g[c];
    }
  const double floor = best - kShortlistSlack * std::abs(state.value());
  std::vector<int> shortlist;
  for (std::size_t c = 0; c < g.size(); ++c)
    if (!excluded[c] && (g[c] >= floor || std::isnan(g[c]))) shortlist.push_back(static_cast<int>(c));
  AddOutcome out = best_of(crit, set, shortlist, incumbent, crit.opt.threads);
  out.pruned = open - out.exact;
  return out;
}

PlanResult run_i_search(const Blocks& blocks, const PlanOptions& opt, bool naive,
                        const std::function<bool(const std::vector<int>&)>& stop) {
  detail::validate_search(blocks, opt);
  check_weight(blocks, opt.weight);
  const ICriterion crit{blocks, opt, columns_of(blocks)};
  detail::SearchCriterion sc = crit.search();
  sc.stop = stop;
  IState state(blocks, opt.weight, opt.threads);
  detail::AddFn add = [&](const std::vector<int>& set, const std::vector<char>& excluded,
                          const SetScore* incumbent) {
    const int rank = set.empty() ? 0 : crit.score(set).rank;
    if (rank < crit.p) return deficient_addition(crit, set, excluded, incumbent, naive);
    if (!naive) return full_rank_addition(crit, state, set, excluded, incumbent);
    std::vector<int> open;
    for (std::size_t c = 0; c < excluded.size(); ++c)
      if (!excluded[c]) open.push_back(static_cast<int>(c));
    return best_of(crit, set, open, incumbent, opt.threads);
  };
  return detail::run_search(blocks, opt, sc, add);
}

}  // namespace

double i_index(const Blocks& blocks, const Eigen::MatrixXd& weight, const std::vector<int>& set) {
  check_weight(blocks, weight);
  check_set(blocks, set);
  if (set.empty()) return kNaN;
  Eigen::LLT<Eigen::MatrixXd> llt(information(blocks, set));
  if (llt.info() != Eigen::Success) return kNaN;
  return llt.solve(weight).trace();
}

PlanResult plan_i_optimal(const Blocks& blocks, const PlanOptions& opt) {
  return run_i_search(blocks, opt, false, nullptr);
}

PlanResult plan_i_optimal_naive(const Blocks& blocks, const PlanOptions& opt) {
  return run_i_search(blocks, opt, true, nullptr);
}

PlanResult plan_i_optimal_until(const Blocks& blocks, const PlanOptions& opt,
                                const std::function<bool(const std::vector<int>&)>& stop) {
  return run_i_search(blocks, opt, false, stop);
}

}  // namespace pdcal

// The lazy O1 search at full rank (lazy_greedy.hpp).
#include "plan/lazy_greedy.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <iterator>

#include "core/parallel.hpp"
#include "plan/incremental.hpp"
#include "plan/kernels.hpp"
#include "core/decompositions.hpp"

namespace pdcal::detail {

// log det(I + X X^T) of X = J_c R (R: k x w, the same for many candidates) by the block kernel,
// the 6 x 6 Cholesky factors kLanes candidates at a time (plan/kernels.hpp).
class GramLogdet {
 public:
  explicit GramLogdet(Eigen::MatrixXd R)
      : R_(std::move(R)), w_(static_cast<int>(R_.cols())), nv_(std::max(1, (w_ + 3) / 4)),
        times_(block_times_for(nv_)), Rm_(padded_rows(R_)) {}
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
    identity_plus_gram(X, nv_, g);
  }

 private:
  Eigen::MatrixXd R_;
  int w_, nv_;
  BlockTimes times_;
  std::vector<double> Rm_;
};

namespace {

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
    if (++n_ == kLanes) flush(f);
  }
  template <class F>
  void flush(F&& f) {
    if (n_ == 0) return;
    const double* g[kLanes];
    const double* const q[kLanes] = {};
    for (int l = 0; l < kLanes; ++l) g[l] = G_[l < n_ ? l : 0];
    double ld[kLanes], ig[kLanes];
    gains_lanes(g, q, ld, ig);
    for (int l = 0; l < n_; ++l) f(who_[l], ld[l]);
    n_ = 0;
  }

 private:
  double G_[kLanes][36];
  int who_[kLanes];
  int n_ = 0;
};

}  // namespace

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

LazyLogdet::Version LazyLogdet::version_of(const std::vector<int>& set) const {
  Version cur;
  cur.members = set;
  std::sort(cur.members.begin(), cur.members.end());
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(k_, k_);
  for (int c : set) M.selfadjointView<Eigen::Lower>().rankUpdate(blocks_.middleRows(6 * c, 6).transpose());
  const Eigen::LLT<Eigen::MatrixXd> llt(M.selfadjointView<Eigen::Lower>());
  cur.factored = llt.info() == Eigen::Success;
  if (cur.factored) cur.L = llt.matrixL();
  return cur;
}

// log det(I + Y^T Y) = log det(I_6 + Y Y^T).
std::vector<double> LazyLogdet::stale_gains(const IncrementalScorer& sc, const std::vector<Staleness>& stal,
                                            const std::vector<char>& excluded) const {
  std::vector<double> sgain(N_, kInf);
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
  return sgain;
}

double LazyLogdet::stale_index(const Entry& e) const {
  EigenBounds eb;
  eb.count = k_;
  eb.logdet_ub = e.stale;
  return optimistic_index(ObservabilityIndex::O1, eb);
}

void LazyLogdet::evaluate_by_stale_bound(const IncrementalScorer& sc, const BoundSetup& bs, std::vector<Entry>& heap,
                                         std::vector<int> batch, int now, std::vector<double>& bound,
                                         ExactPass& pass) {
  const std::vector<int> rank_ub(N_, k_);
  const BoundOrder key_less{rank_ub, bound, false};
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
        std::make_heap(heap.begin(), heap.end(), Entry::less);
      }
    }
    while (!heap.empty() && batch.size() < limit && pass.promising(k_, stale_index(heap.front()))) {
      std::pop_heap(heap.begin(), heap.end(), Entry::less);
      batch.push_back(heap.back().c);
      heap.pop_back();
    }
    if (batch.empty()) break;
    refresh(sc, bs, batch, now, bound);
  }
}

AddOutcome LazyLogdet::addition(const IncrementalScorer& sc, const std::vector<int>& set,
                                const std::vector<char>& excluded, const SetScore* incumbent) {
  constexpr ObservabilityIndex kO1 = ObservabilityIndex::O1;
  const BoundSetup bs = bound_setup(sc, kO1, true);
  if (!bs.full_rank) return best_addition(sc, bs, excluded, kO1, incumbent, opt_.threads);
  Version cur = version_of(set);
  std::vector<Staleness> stal(versions_.size());
  for (std::size_t t = 0; t < versions_.size(); ++t)
    if (versions_[t].refs > 0) stal[t] = staleness(versions_[t], cur.members);
  const int now = static_cast<int>(versions_.size());
  versions_.push_back(std::move(cur));

  // Stale bounds on log det M(S + c); none (infinite) for candidates never scored at full rank.
  const std::vector<double> sgain = stale_gains(sc, stal, excluded);
  std::vector<double> stale(N_, kInf), bound(N_, kNaN);
  // Every bound is one at the current set too (for later, larger sets as well): all move to it.
  for (int c = 0; c < N_; ++c) {
    if (excluded[c] || !std::isfinite(sgain[c]) || std::isnan(gain_[c])) continue;
    stale[c] = bs.logdet_m + sgain[c];
    gain_[c] = sgain[c];
    assign(c, now);
  }
  // Max-heap on the stale bound, ties to the lowest index.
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
  std::make_heap(heap.begin(), heap.end(), Entry::less);
  ExactPass pass(sc, bs, kO1, incumbent, opt_.threads);
  evaluate_by_stale_bound(sc, bs, heap, fresh, now, bound, pass);
  if (versions_[now].refs == 0) versions_[now] = Version{};
  pass.out.pruned = open - pass.out.exact;
  return pass.out;
}

}  // namespace pdcal::detail

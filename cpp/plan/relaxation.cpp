// The continuous relaxation of the design problem (pdcal/design.hpp): the multiplicative
// algorithm on an active set of candidates, the directional derivatives of every candidate
// to certify it (the equivalence theorem), the efficiencies of a set, and efficient rounding.
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/parallel.hpp"
#include "pdcal/design.hpp"
#include "core/decompositions.hpp"

namespace pdcal {

namespace {

using Blocks = Eigen::Ref<const MatrixXdR>;
constexpr int kChunk = 128;
// Every this many iterations, active candidates whose weight fell below kDropWeight / (active
// size) leave the active set (they may come back from a pass over all candidates).
constexpr int kDropEvery = 50;
constexpr double kDropWeight = 1e-4;
// Weight given to the candidates that join the active set in a round.
constexpr double kJoinWeight = 0.05;

Eigen::MatrixXd measure_information(const Blocks& blocks, const std::vector<int>& idx, const Eigen::VectorXd& w) {
  const int p = static_cast<int>(blocks.cols());
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(p, p);
  Eigen::MatrixXd Y(6, p);
  for (std::size_t i = 0; i < idx.size(); ++i) {
    Y = std::sqrt(w(static_cast<Eigen::Index>(i))) * blocks.middleRows(6 * static_cast<Eigen::Index>(idx[i]), 6);
    M.selfadjointView<Eigen::Lower>().rankUpdate(Y.transpose());
  }
  return M.selfadjointView<Eigen::Lower>();
}

// K with K K^T = S for a positive semi-definite S (eigenvectors of the positive eigenvalues).
Eigen::MatrixXd psd_factor(const Eigen::MatrixXd& S) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Eigen::MatrixXd(0.5 * (S + S.transpose())));
  const Eigen::VectorXd& ev = es.eigenvalues();
  const double tiny = 1e-14 * std::max(ev.cwiseAbs().maxCoeff(), 1e-300);
  std::vector<int> keep;
  for (Eigen::Index j = 0; j < ev.size(); ++j)
    if (ev(j) > tiny) keep.push_back(static_cast<int>(j));
  Eigen::MatrixXd K(S.rows(), static_cast<Eigen::Index>(keep.size()));
  for (std::size_t j = 0; j < keep.size(); ++j) K.col(j) = es.eigenvectors().col(keep[j]) * std::sqrt(ev(keep[j]));
  return K;
}

// What one measure gives: M, its value and the factor K of the matrix of the derivatives
// (D: M^-1; I: M^-1 W M^-1), so that d_c = |J_c K|_F^2.
struct MeasureEval {
  double value = 0;
  Eigen::MatrixXd K;
};

MeasureEval evaluate_measure(const Blocks& blocks, const std::vector<int>& idx, const Eigen::VectorXd& w,
                             const RelaxationOptions& opt) {
  const Eigen::MatrixXd M = measure_information(blocks, idx, w);
  Eigen::LLT<Eigen::MatrixXd> llt(M);
  if (llt.info() != Eigen::Success)
    throw Error("relaxation: the information matrix of the design measure is singular (" +
                std::to_string(idx.size()) + " candidates with weight)");
  const Eigen::MatrixXd A = llt.solve(Eigen::MatrixXd::Identity(M.rows(), M.cols()));
  MeasureEval e;
  if (opt.criterion == DesignCriterion::D) {
    e.value = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
    e.K = psd_factor(A);
  } else {
    e.value = (opt.weight * A).trace();
    e.K = psd_factor(A * opt.weight * A);
  }
  return e;
}

// d_c = |J_c K|_F^2 for the candidates idx (all when `all`).
std::vector<double> derivatives(const Blocks& blocks, const Eigen::MatrixXd& K, const std::vector<int>* idx,
                                int threads) {
  const std::size_t n = idx ? idx->size() : static_cast<std::size_t>(blocks.rows() / 6);
  std::vector<double> d(n);
  if (!idx) {
    parallel_chunks(n, threads, [&](std::size_t b, std::size_t e, int) {
      Eigen::MatrixXd Y;
      for (std::size_t s = b; s < e; s += kChunk) {
        const int len = static_cast<int>(std::min<std::size_t>(kChunk, e - s));
        Y.noalias() = blocks.middleRows(6 * static_cast<Eigen::Index>(s), 6 * len) * K;
        for (int t = 0; t < len; ++t) d[s + t] = Y.middleRows(6 * t, 6).squaredNorm();
      }
    });
    return d;
  }
  parallel_for(n, threads, [&](std::size_t i) {
    d[i] = (blocks.middleRows(6 * static_cast<Eigen::Index>((*idx)[i]), 6) * K).squaredNorm();
  });
  return d;
}

double target_of(const RelaxationOptions& opt, int p, double value) {
  return opt.criterion == DesignCriterion::D ? static_cast<double>(p) : value;
}

// The multiplicative algorithm on the active set until its own gap is a quarter of the
// tolerance; drops candidates whose weight vanished. Returns the iterations made. On the active
// set the candidates' information matrices G_c = J_c^T J_c are formed once, so that each
// iteration is M = sum w_c G_c and d_c = <G_c, Phi> (D: Phi = M^-1; I: M^-1 W M^-1; the same
// d_c = |J_c K|_F^2 as the pass over all candidates) on contiguous p x p arrays.
int multiplicative(const Blocks& blocks, const RelaxationOptions& opt, std::vector<int>& idx, Eigen::VectorXd& w) {
  const int p = static_cast<int>(blocks.cols());
  const Eigen::Index pp = static_cast<Eigen::Index>(p) * p;
  Eigen::MatrixXd G(pp, static_cast<Eigen::Index>(idx.size()));  // column i: G of idx[i]
  parallel_for(idx.size(), opt.threads, [&](std::size_t i) {
    const auto J = blocks.middleRows(6 * static_cast<Eigen::Index>(idx[i]), 6);
    Eigen::Map<Eigen::MatrixXd>(G.col(static_cast<Eigen::Index>(i)).data(), p, p).noalias() = J.transpose() * J;
  });
  int it = 0;
  Eigen::VectorXd d;
  for (; it < opt.max_iterations; ++it) {
    const Eigen::Index n = static_cast<Eigen::Index>(idx.size());
    const Eigen::VectorXd m = G.leftCols(n) * w;
    const Eigen::Map<const Eigen::MatrixXd> M(m.data(), p, p);
    const Eigen::LLT<Eigen::MatrixXd> llt(M);
    if (llt.info() != Eigen::Success)
      throw Error("relaxation: the information matrix of the design measure is singular (" +
                  std::to_string(idx.size()) + " candidates with weight)");
    const Eigen::MatrixXd A = llt.solve(Eigen::MatrixXd::Identity(p, p));
    double value;
    Eigen::MatrixXd Phi;
    if (opt.criterion == DesignCriterion::D) {
      value = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
      Phi = A;
    } else {
      value = (opt.weight * A).trace();
      Phi = A * opt.weight * A;
    }
    d.noalias() = G.leftCols(n).transpose() * Eigen::Map<const Eigen::VectorXd>(Phi.data(), pp);
    const double target = target_of(opt, p, value);
    if (d.maxCoeff() / target - 1.0 <= 0.25 * opt.tolerance) break;
    d = d.cwiseMax(0.0);  // (d_c >= 0; the inner product can round below)
    if (opt.criterion == DesignCriterion::D)
      w = w.cwiseProduct(d) / static_cast<double>(p);
    else
      w = w.cwiseProduct(d.cwiseSqrt());
    w /= w.sum();
    if ((it + 1) % kDropEvery != 0) continue;
    Eigen::Index kept = 0;
    for (Eigen::Index i = 0; i < n; ++i)
      if (w(i) * static_cast<double>(n) >= kDropWeight) {
        idx[static_cast<std::size_t>(kept)] = idx[static_cast<std::size_t>(i)];
        w(kept) = w(i);
        if (kept != i) G.col(kept) = G.col(i);
        ++kept;
      }
    idx.resize(static_cast<std::size_t>(kept));
    w.conservativeResize(kept);
    w /= w.sum();
  }
  return it;
}

// The first active set: the start set, or every (N / 4p)-th candidate.
std::vector<int> first_active(const Blocks& blocks, const RelaxationOptions& opt) {
  const int N = static_cast<int>(blocks.rows() / 6), p = static_cast<int>(blocks.cols());
  std::vector<int> idx = opt.start;
  if (idx.empty()) {
    const int step = std::max(1, N / (4 * p));
    for (int c = 0; c < N; c += step) idx.push_back(c);
  }
  for (int c : idx)
    if (c < 0 || c >= N) throw Error("relaxation: start candidate " + std::to_string(c) + " out of range");
  std::sort(idx.begin(), idx.end());
  idx.erase(std::unique(idx.begin(), idx.end()), idx.end());
  return idx;
}

// Candidates not active with the largest d above the target join with weight kJoinWeight in all.
bool join(const std::vector<double>& d, double target, int count, std::vector<int>& idx, Eigen::VectorXd& w) {
  std::vector<char> active(d.size(), 0);
  for (int c : idx) active[c] = 1;
  std::vector<int> out;
  for (std::size_t c = 0; c < d.size(); ++c)
    if (!active[c] && d[c] > target) out.push_back(static_cast<int>(c));
  if (out.empty()) return false;
  const std::size_t k = std::min<std::size_t>(out.size(), static_cast<std::size_t>(std::max(count, 1)));
  std::partial_sort(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(k), out.end(),
                    [&](int a, int b) { return d[a] > d[b] || (d[a] == d[b] && a < b); });
  out.resize(k);
  Eigen::VectorXd w2(static_cast<Eigen::Index>(idx.size() + k));
  w2.head(w.size()) = (1.0 - kJoinWeight) * w;
  w2.tail(static_cast<Eigen::Index>(k)).setConstant(kJoinWeight / static_cast<double>(k));
  idx.insert(idx.end(), out.begin(), out.end());
  w = w2;
  return true;
}

}  // namespace

std::string to_string(DesignCriterion c) { return c == DesignCriterion::D ? "D" : "I"; }

Relaxation relax_design(const Blocks& blocks, const RelaxationOptions& opt) {
  const int p = static_cast<int>(blocks.cols());
  if (blocks.rows() % 6 != 0 || blocks.rows() == 0 || p < 1)
    throw Error("relaxation: blocks must be 6N x p with N, p >= 1");
  if (opt.criterion == DesignCriterion::I && (opt.weight.rows() != p || opt.weight.cols() != p))
    throw Error("relaxation: the weight W must be p x p (p = " + std::to_string(p) + ")");
  if (!(opt.tolerance > 0)) throw Error("relaxation: tolerance must be positive");
  Relaxation r;
  r.criterion = opt.criterion;
  r.p = p;
  r.tolerance = opt.tolerance;
  std::vector<int> idx = first_active(blocks, opt);
  Eigen::VectorXd w = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(idx.size()), 1.0 / idx.size());
  for (r.rounds = 1;; ++r.rounds) {
    r.iterations += multiplicative(blocks, opt, idx, w);
    const MeasureEval e = evaluate_measure(blocks, idx, w, opt);
    const std::vector<double> d = derivatives(blocks, e.K, nullptr, opt.threads);
    const double target = target_of(opt, p, e.value);
    r.value = e.value;
    r.max_derivative = *std::max_element(d.begin(), d.end());
    r.gap = r.max_derivative / target - 1.0;
    r.support = idx;
    r.weights.assign(w.data(), w.data() + w.size());
    r.converged = r.gap <= opt.tolerance;
    if (r.converged || r.rounds >= opt.max_rounds || !join(d, target, opt.add_per_round, idx, w)) break;
  }
  const double ratio = std::max(r.max_derivative / target_of(opt, p, r.value), 1.0);
  r.bound = opt.criterion == DesignCriterion::D ? r.value + p * std::log(ratio) : r.value / ratio;
  return r;
}

DesignEfficiency design_efficiency(const Blocks& blocks, const std::vector<int>& set, const Relaxation& rel,
                                   const Eigen::MatrixXd& weight) {
  if (set.empty()) throw Error("design efficiency: empty set");
  const double n = static_cast<double>(set.size());
  DesignEfficiency e;
  if (rel.criterion == DesignCriterion::D) {
    Eigen::VectorXd ones = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(set.size()), 1.0 / n);
    Eigen::LLT<Eigen::MatrixXd> llt(measure_information(blocks, set, ones));
    if (llt.info() != Eigen::Success) return e;  // singular: efficiency 0
    const double ld = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
    e.upper = std::exp((ld - rel.value) / rel.p);
    e.lower = std::exp((ld - rel.bound) / rel.p);
  } else {
    const double I = i_index(blocks, weight, set);
    if (!(I > 0) || !std::isfinite(I)) return e;
    e.upper = rel.value / (n * I);
    e.lower = rel.bound / (n * I);
  }
  return e;
}

std::vector<int> round_design(const Relaxation& rel, int n) {
  std::vector<int> pts;
  std::vector<double> w;
  for (std::size_t i = 0; i < rel.support.size(); ++i)
    if (rel.weights[i] * n >= 0.01) {
      pts.push_back(rel.support[i]);
      w.push_back(rel.weights[i]);
    }
  const int s = static_cast<int>(pts.size());
  if (n < s) throw Error("round_design: n = " + std::to_string(n) + " is below the support size " + std::to_string(s));
  const double total = std::accumulate(w.begin(), w.end(), 0.0);
  std::vector<int> cnt(s);
  int sum = 0;
  for (int i = 0; i < s; ++i) sum += cnt[i] = static_cast<int>(std::ceil((n - 0.5 * s) * w[i] / total));
  while (sum != n) {
    int j = 0;
    for (int i = 1; i < s; ++i) {
      const bool up = sum < n;
      const double ri = up ? cnt[i] / w[i] : (cnt[i] - 1) / w[i], rj = up ? cnt[j] / w[j] : (cnt[j] - 1) / w[j];
      if (up ? ri < rj : ri > rj) j = i;
    }
    cnt[j] += sum < n ? 1 : -1;
    sum += sum < n ? 1 : -1;
  }
  std::vector<int> out;
  for (int i = 0; i < s; ++i) out.insert(out.end(), cnt[i], pts[i]);
  return out;
}

}  // namespace pdcal

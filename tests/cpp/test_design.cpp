// Tests for I-optimal planning and the continuous relaxation (pdcal/design.hpp).
#include "pdcal/design.hpp"

#include <gtest/gtest.h>

#include "plan/gain_state.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace {

using pdcal::MatrixXdR;
using pdcal::PlanMethod;
using pdcal::PlanOptions;

// Gaussian 6 x p blocks with spread column scales, and a weight W = F F^T on the first k
// columns (zero on the last p - k, the nuisance columns).
MatrixXdR design_blocks(int n, int p, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss;
  std::uniform_real_distribution<double> uni(std::log(0.05), 0.0);
  Eigen::VectorXd scale(p);
  for (int j = 0; j < p; ++j) scale(j) = std::exp(uni(rng));
  MatrixXdR b(6 * n, p);
  for (Eigen::Index i = 0; i < b.rows(); ++i)
    for (int j = 0; j < p; ++j) b(i, j) = gauss(rng) * scale(j);
  return b;
}

Eigen::MatrixXd design_weight(int p, int k, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss;
  Eigen::MatrixXd F = Eigen::MatrixXd::Zero(p, 6);
  for (int i = 0; i < k; ++i)
    for (int j = 0; j < 6; ++j) F(i, j) = gauss(rng);
  return F * F.transpose();
}

// trace(W M^-1) by a plain inverse of the stacked matrix's H^T H.
double brute_force_i(const MatrixXdR& b, const Eigen::MatrixXd& W, const std::vector<int>& set) {
  Eigen::MatrixXd H(6 * set.size(), b.cols());
  for (std::size_t i = 0; i < set.size(); ++i) H.middleRows(6 * i, 6) = b.middleRows(6 * set[i], 6);
  const Eigen::MatrixXd M = H.transpose() * H;
  return (W * M.fullPivLu().inverse()).trace();
}

PlanOptions i_options(int n, PlanMethod method, const Eigen::MatrixXd& W) {
  PlanOptions o;
  o.n = n;
  o.index = pdcal::ObservabilityIndex::I;
  o.method = method;
  o.weight = W;
  return o;
}

TEST(DesignIndex, EqualsBruteForce) {
  const MatrixXdR b = design_blocks(40, 14, 3);
  const Eigen::MatrixXd W = design_weight(14, 10, 4);
  for (const std::vector<int>& set : {std::vector<int>{0, 1, 2}, std::vector<int>{5, 9, 11, 30, 31},
                                      std::vector<int>{1, 3, 5, 7, 9, 11, 13, 15, 17, 19}}) {
    const double fast = pdcal::i_index(b, W, set), ref = brute_force_i(b, W, set);
    EXPECT_NEAR(fast, ref, 1e-9 * std::abs(ref));
  }
  EXPECT_TRUE(std::isnan(pdcal::i_index(b, W, {0, 1})));  // 12 rows, 14 columns: singular
  EXPECT_THROW(pdcal::i_index(b, Eigen::MatrixXd::Identity(3, 3), {0}), pdcal::Error);
  EXPECT_THROW(pdcal::i_index(b, W, {40}), pdcal::Error);
}

// The incremental gains of every candidate (plan/gain_state.hpp) against plain inverses and
// determinants, along a walk of set changes: additions, removals, exchanges (incremental
// updates of up to 4 changes), a jump of 6 changes (computed afresh) and more than 64 updates in
// a row (the periodic fresh computation), with and without the weight.
TEST(GainState, GainsMatchDirectComputationAlongSetChanges) {
  const int n = 60, p = 14;
  const MatrixXdR b = design_blocks(n, p, 21);
  const Eigen::MatrixXd W = design_weight(p, 10, 22);
  auto info = [&](const std::vector<int>& set) {
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(p, p);
    for (int c : set) M += b.middleRows(6 * c, 6).transpose() * b.middleRows(6 * c, 6);
    return M;
  };
  std::vector<std::vector<int>> walk = {{0, 1, 2, 3}, {0, 1, 2, 3, 4}, {0, 2, 3, 4}, {0, 2, 3, 4, 9, 10},
                                        {2, 3, 4, 9, 10, 11}, {20, 21, 22, 23, 24, 25}};
  std::mt19937 rng(23);
  std::vector<int> set = walk.back();
  for (int step = 0; step < 70; ++step) {  // single exchanges: 70 incremental updates in a row
    int out = static_cast<int>(rng() % set.size()), in;
    do in = static_cast<int>(rng() % n);
    while (std::find(set.begin(), set.end(), in) != set.end());
    set[out] = in;
    walk.push_back(set);
  }
  for (const Eigen::MatrixXd* weight : {static_cast<const Eigen::MatrixXd*>(nullptr), &W}) {
    pdcal::detail::GainState state(b, weight, 2);
    int updates_seen = 0;
    for (const auto& s : walk) {
      ASSERT_TRUE(state.sync(s));
      updates_seen = std::max(updates_seen, state.updates());
      const Eigen::MatrixXd M = info(s);
      const double logdet = std::log(M.determinant());
      const Eigen::MatrixXd A = M.inverse();
      EXPECT_NEAR(state.logdet(), logdet, 1e-9 * std::max(1.0, std::abs(logdet)));
      if (weight) {
        EXPECT_NEAR(state.i_value(), (W * A).trace(), 1e-9 * (W * A).trace());
      }
      for (int c = 0; c < n; ++c) {
        const Eigen::MatrixXd Mc = M + b.middleRows(6 * c, 6).transpose() * b.middleRows(6 * c, 6);
        const double ld = std::log(Mc.determinant()) - logdet;
        EXPECT_NEAR(state.logdet_gains()[c], ld, 1e-8 * std::max(1.0, std::abs(ld))) << "candidate " << c;
        if (weight) {
          const double gain = (W * A).trace() - (W * Mc.inverse()).trace();
          EXPECT_NEAR(state.i_gains()[c], gain, 1e-8 * (W * A).trace()) << "candidate " << c;
        } else {
          EXPECT_TRUE(std::isnan(state.i_gains()[c]));
        }
      }
    }
    EXPECT_EQ(updates_seen, 64);  // the periodic fresh computation was reached
  }
  // A singular set: false, and the state keeps serving the last set.
  pdcal::detail::GainState state(b, nullptr, 1);
  ASSERT_TRUE(state.sync({0, 1, 2}));
  const double before = state.logdet_gains()[5];
  EXPECT_FALSE(state.sync({0}));
  EXPECT_EQ(state.logdet_gains()[5], before);
}

TEST(DesignSearch, IncrementalMatchesNaive) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const MatrixXdR b = design_blocks(150, 20, seed);
    const Eigen::MatrixXd W = design_weight(20, 14, seed + 10);
    for (PlanMethod m : {PlanMethod::Greedy, PlanMethod::SFFS, PlanMethod::Exchange}) {
      const PlanOptions o = i_options(12, m, W);
      const pdcal::PlanResult fast = pdcal::plan_configurations(b, o);
      const pdcal::PlanResult naive = pdcal::plan_configurations_naive(b, o);
      EXPECT_EQ(fast.selected, naive.selected) << "seed " << seed << " method " << pdcal::to_string(m);
      EXPECT_NEAR(fast.index_value, brute_force_i(b, W, fast.selected), 1e-9 * fast.index_value);
    }
  }
}

TEST(DesignSearch, SffsAtLeastAsGoodAsGreedyAndRandom) {
  const MatrixXdR b = design_blocks(300, 20, 7);
  const Eigen::MatrixXd W = design_weight(20, 14, 8);
  const double g = pdcal::plan_configurations(b, i_options(15, PlanMethod::Greedy, W)).index_value;
  const double s = pdcal::plan_configurations(b, i_options(15, PlanMethod::SFFS, W)).index_value;
  EXPECT_LE(s, g * (1 + 1e-12));
  std::vector<int> first15;
  for (int c = 0; c < 15; ++c) first15.push_back(c * 17);
  EXPECT_LT(g, pdcal::i_index(b, W, first15));
}

TEST(DesignSearch, StopsAtTheFirstSetMeetingATarget) {
  const MatrixXdR b = design_blocks(200, 16, 5);
  const Eigen::MatrixXd W = design_weight(16, 12, 6);
  const pdcal::PlanResult full = pdcal::plan_configurations(b, i_options(30, PlanMethod::Greedy, W));
  std::vector<int> prefix(full.selected.begin(), full.selected.begin() + 12);
  const double target = pdcal::i_index(b, W, prefix);
  const pdcal::PlanResult r = pdcal::plan_i_optimal_until(
      b, i_options(30, PlanMethod::Greedy, W),
      [&](const std::vector<int>& set) { return pdcal::i_index(b, W, set) <= target; });
  ASSERT_EQ(r.selected.size(), 12u);
  EXPECT_LE(pdcal::i_index(b, W, r.selected), target);
  std::vector<int> less(r.selected.begin(), r.selected.end() - 1);
  EXPECT_GT(pdcal::i_index(b, W, less), target);
}

TEST(DesignRelaxation, EquivalenceTheoremAndEfficiencies) {
  const MatrixXdR b = design_blocks(400, 12, 11);
  const Eigen::MatrixXd W = design_weight(12, 9, 12);
  for (pdcal::DesignCriterion crit : {pdcal::DesignCriterion::D, pdcal::DesignCriterion::I}) {
    pdcal::RelaxationOptions ro;
    ro.criterion = crit;
    ro.weight = W;
    ro.tolerance = 1e-3;
    ro.max_iterations = 20000;
    ro.add_per_round = 100;
    const pdcal::Relaxation r = pdcal::relax_design(b, ro);
    EXPECT_TRUE(r.converged) << pdcal::to_string(crit) << " gap " << r.gap;
    EXPECT_LE(r.gap, 1e-3);
    // The rounded design of 40 and a greedy design of 40: efficiencies in (0, 1].
    const std::vector<int> rounded = pdcal::round_design(r, 40);
    ASSERT_EQ(rounded.size(), 40u);
    const pdcal::DesignEfficiency er = pdcal::design_efficiency(b, rounded, r, W);
    EXPECT_LE(er.lower, 1.0);
    EXPECT_LE(er.lower, er.upper);
    EXPECT_GT(er.lower, 0.8);
    PlanOptions o = i_options(40, PlanMethod::Greedy, W);
    if (crit == pdcal::DesignCriterion::D) o.index = pdcal::ObservabilityIndex::O1;
    const pdcal::PlanResult g = pdcal::plan_configurations(b, o);
    const pdcal::DesignEfficiency eg = pdcal::design_efficiency(b, g.selected, r, W);
    EXPECT_LE(eg.lower, 1.0);
    EXPECT_LE(eg.upper, 1.0 + 1e-3);
    EXPECT_GT(eg.lower, 0.5);
  }
}

}  // namespace

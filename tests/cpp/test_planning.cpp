// Tests for measurement configuration planning (pdcal/planning.hpp).
#include "pdcal/planning.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <thread>

#include "plan/search.hpp"
#include "core/decompositions.hpp"

namespace {

using pdcal::MatrixXdR;
using pdcal::ObservabilityIndex;
using pdcal::PlanMethod;
using pdcal::PlanOptions;
using pdcal::PlanResult;

const ObservabilityIndex kAllIndices[] = {ObservabilityIndex::OT, ObservabilityIndex::O1, ObservabilityIndex::O2,
                                          ObservabilityIndex::O3, ObservabilityIndex::O4, ObservabilityIndex::O5};

// Synthetic candidates: Gaussian 6 x k blocks times a fixed column scaling spanning
// [0.05, 1] plus a few small columns, so that the choice matters.
MatrixXdR make_blocks(int n, int k, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss;
  std::uniform_real_distribution<double> uni(std::log(0.05), 0.0);
  Eigen::VectorXd scale(k);
  for (int j = 0; j < k; ++j) scale(j) = std::exp(uni(rng));
  for (int j = 0; j < k; j += 7) scale(j) = 0.02;
  MatrixXdR b(6 * n, k);
  for (Eigen::Index i = 0; i < b.rows(); ++i)
    for (int j = 0; j < k; ++j) b(i, j) = gauss(rng) * scale(j);
  return b;
}

double rel_diff(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }

bool at_least_as_good(double a, double b, ObservabilityIndex index) {
  const double slack = 1e-12 * std::abs(b);
  return pdcal::minimised(index) ? a <= b + slack : a >= b - slack;
}

PlanOptions options(int n, ObservabilityIndex index, PlanMethod method, int threads = 0) {
  PlanOptions o;
  o.n = n;
  o.index = index;
  o.method = method;
  o.threads = threads;
  return o;
}

// ---------------------------------------------------------------------------------------

TEST(PlanningIndex, FormulasOnKnownSingularValues) {
  Eigen::VectorXd s(5);
  s << 1.0, 4.0, 2.0, 1e-14, 0.0;  // the last two are zero for tol = 1e-10
  EXPECT_DOUBLE_EQ(pdcal::observability(s, ObservabilityIndex::OT), 4.0);
  EXPECT_DOUBLE_EQ(pdcal::observability(s, ObservabilityIndex::O1), 2.0);  // (1*4*2)^(1/3)
  EXPECT_DOUBLE_EQ(pdcal::observability(s, ObservabilityIndex::O2), 0.25);
  EXPECT_DOUBLE_EQ(pdcal::observability(s, ObservabilityIndex::O3), 1.0);
  EXPECT_DOUBLE_EQ(pdcal::observability(s, ObservabilityIndex::O4), 0.25);
  EXPECT_DOUBLE_EQ(pdcal::observability(s, ObservabilityIndex::O5), 1.0 / 1.75);
  const pdcal::SetScore sc = pdcal::score_from_singular_values(s, ObservabilityIndex::OT);
  EXPECT_EQ(sc.rank, 3);
  EXPECT_TRUE(std::isnan(pdcal::observability(Eigen::VectorXd(), ObservabilityIndex::OT)));
  EXPECT_TRUE(pdcal::minimised(ObservabilityIndex::OT));
  for (auto i : {ObservabilityIndex::O1, ObservabilityIndex::O2, ObservabilityIndex::O3, ObservabilityIndex::O4,
                 ObservabilityIndex::O5})
    EXPECT_FALSE(pdcal::minimised(i));
}

TEST(PlanningIndex, NamesRoundTripAndUnknownNamesThrow) {
  for (auto i : kAllIndices) EXPECT_EQ(pdcal::observability_index_from_string(pdcal::to_string(i)), i);
  for (auto m : {PlanMethod::SFFS, PlanMethod::Greedy, PlanMethod::Exchange})
    EXPECT_EQ(pdcal::plan_method_from_string(pdcal::to_string(m)), m);
  try {
    pdcal::observability_index_from_string("O9");
    FAIL() << "no throw";
  } catch (const pdcal::Error& e) {
    EXPECT_NE(std::string(e.what()).find("O9"), std::string::npos);
  }
  try {
    pdcal::plan_method_from_string("annealing");
    FAIL() << "no throw";
  } catch (const pdcal::Error& e) {
    EXPECT_NE(std::string(e.what()).find("annealing"), std::string::npos);
  }
}

TEST(PlanningIndex, RankComesBeforeIndex) {
  const pdcal::SetScore full{35, 1000.0}, deficient{30, 2.0}, empty{};
  EXPECT_TRUE(pdcal::better(full, deficient, ObservabilityIndex::OT));
  EXPECT_FALSE(pdcal::better(deficient, full, ObservabilityIndex::OT));
  EXPECT_TRUE(pdcal::better(deficient, empty, ObservabilityIndex::OT));
  EXPECT_TRUE(pdcal::better(pdcal::SetScore{35, 2.0}, full, ObservabilityIndex::OT));
  EXPECT_TRUE(pdcal::better(full, pdcal::SetScore{35, 2.0}, ObservabilityIndex::O3));
  EXPECT_FALSE(pdcal::better(full, full, ObservabilityIndex::OT));
  EXPECT_FALSE(pdcal::better(empty, empty, ObservabilityIndex::OT));
}

// (a) The incremental evaluator equals the stacked SVD, full rank and rank deficient,
// including candidates that add no new direction (a copy of a member, a zero block).
TEST(PlanningScorer, IncrementalMatchesSvdForEveryIndex) {
  const int N = 400, k = 35;
  MatrixXdR b = make_blocks(N, k, 7);
  b.middleRows(6 * (N - 1), 6) = b.middleRows(0, 6);  // candidate N-1 copies candidate 0
  b.middleRows(6 * (N - 2), 6).setZero();             // candidate N-2 is zero
  b.middleRows(6 * (N - 3), 3).setZero();             // candidate N-3 has rank 3
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> pick(0, N - 4);
  for (int size : {0, 1, 2, 3, 5, 6, 7, 10, 20}) {
    std::vector<int> set = {0};
    while (static_cast<int>(set.size()) < size) {
      int c = pick(rng);
      if (std::find(set.begin(), set.end(), c) == set.end()) set.push_back(c);
    }
    if (size == 0) set.clear();
    const pdcal::IncrementalScorer sc(b, set);
    std::vector<int> cands = {N - 1, N - 2, N - 3};
    for (int t = 0; t < 15; ++t) cands.push_back(pick(rng));
    for (int c : cands) {
      std::vector<int> with = set;
      with.push_back(c);
      for (auto index : kAllIndices) {
        const pdcal::SetScore fast = sc.score_with(c, index);
        const pdcal::SetScore ref = pdcal::set_score_svd(b, with, index);
        ASSERT_EQ(fast.rank, ref.rank) << "size " << size << " candidate " << c;
        if (ref.rank == 0) continue;
        EXPECT_LT(rel_diff(fast.value, ref.value), 1e-9)
            << pdcal::to_string(index) << " size " << size << " candidate " << c;
        EXPECT_DOUBLE_EQ(ref.value, pdcal::set_observability_svd(b, with, index));
      }
    }
  }
}

// (b) The pruned search chooses exactly what the full-SVD search chooses.
struct NaiveCase {
  ObservabilityIndex index;
  PlanMethod method;
};

class PlanningMatchesNaive : public ::testing::TestWithParam<NaiveCase> {};

TEST_P(PlanningMatchesNaive, SameSelection) {
  const NaiveCase p = GetParam();
  const bool exchange = p.method == PlanMethod::Exchange;
  const int N = exchange ? 120 : 300, n = exchange ? 7 : 10;
  const MatrixXdR b = make_blocks(N, 35, 3);
  PlanOptions o = options(n, p.index, p.method);
  if (exchange) o.max_cycles = 20;
  const PlanResult fast = pdcal::plan_configurations(b, o);
  const PlanResult naive = pdcal::plan_configurations_naive(b, o);
  EXPECT_EQ(fast.selected, naive.selected);
  EXPECT_EQ(fast.rank, naive.rank);
  EXPECT_LT(rel_diff(fast.index_value, naive.index_value), 1e-12);
  ASSERT_EQ(fast.cycles.size(), naive.cycles.size());
  for (std::size_t i = 0; i < fast.cycles.size(); ++i) EXPECT_EQ(fast.cycles[i].deleted, naive.cycles[i].deleted);
  EXPECT_EQ(static_cast<int>(fast.selected.size()), n);
  EXPECT_LE(fast.exact_evaluations, naive.exact_evaluations);
}

std::vector<NaiveCase> naive_cases() {
  std::vector<NaiveCase> v;
  for (auto i : kAllIndices)
    for (auto m : {PlanMethod::SFFS, PlanMethod::Greedy}) v.push_back({i, m});
  v.push_back({ObservabilityIndex::OT, PlanMethod::Exchange});
  v.push_back({ObservabilityIndex::O1, PlanMethod::Exchange});
  return v;
}

INSTANTIATE_TEST_SUITE_P(Planning, PlanningMatchesNaive, ::testing::ValuesIn(naive_cases()),
                         [](const ::testing::TestParamInfo<NaiveCase>& param_info) {
                           return pdcal::to_string(param_info.param.index) + "_" +
                                  pdcal::to_string(param_info.param.method);
                         });

// A parameter no configuration observes (zero column): the rank never reaches k, so the
// rank-deficient path runs throughout; a few rank-3 candidates too.
TEST(PlanningSearch, RankDeficientThroughoutMatchesNaive) {
  const int N = 200, k = 20;
  MatrixXdR b = make_blocks(N, k, 5);
  b.col(4).setZero();
  for (int c = 0; c < N; c += 9) b.middleRows(6 * c, 3).setZero();
  for (auto index : {ObservabilityIndex::OT, ObservabilityIndex::O1, ObservabilityIndex::O5}) {
    const PlanOptions o = options(8, index, PlanMethod::SFFS);
    const PlanResult fast = pdcal::plan_configurations(b, o);
    const PlanResult naive = pdcal::plan_configurations_naive(b, o);
    EXPECT_EQ(fast.selected, naive.selected) << pdcal::to_string(index);
    EXPECT_EQ(fast.rank, k - 1);
  }
}

// Few parameters (k below the Ritz subspace sizes, down to one column).
TEST(PlanningSearch, SmallParameterCountsMatchNaive) {
  for (int k : {1, 2, 3, 8}) {
    const MatrixXdR b = make_blocks(150, k, 13 + k);
    for (auto index : kAllIndices) {
      const PlanOptions o = options(6, index, PlanMethod::SFFS);
      const PlanResult fast = pdcal::plan_configurations(b, o);
      const PlanResult naive = pdcal::plan_configurations_naive(b, o);
      EXPECT_EQ(fast.selected, naive.selected) << "k " << k << " " << pdcal::to_string(index);
      EXPECT_EQ(fast.rank, k);
    }
  }
}

// (c) SFFS is at least as good as greedy; exchange is at least as good as its start.
TEST(PlanningSearch, SffsAtLeastAsGoodAsGreedy) {
  const MatrixXdR b = make_blocks(600, 35, 21);
  for (auto index : kAllIndices) {
    const PlanResult sffs = pdcal::plan_configurations(b, options(24, index, PlanMethod::SFFS));
    const PlanResult greedy = pdcal::plan_configurations(b, options(24, index, PlanMethod::Greedy));
    EXPECT_TRUE(at_least_as_good(sffs.index_value, greedy.index_value, index))
        << pdcal::to_string(index) << " sffs " << sffs.index_value << " greedy " << greedy.index_value;
    EXPECT_EQ(sffs.rank, 35);
    EXPECT_EQ(sffs.selected.size(), 24u);
    EXPECT_GT(sffs.pruned, 0);
  }
}

TEST(PlanningSearch, ExchangeAtLeastAsGoodAsItsStart) {
  const MatrixXdR b = make_blocks(1000, 35, 23);
  for (auto index : {ObservabilityIndex::OT, ObservabilityIndex::O3}) {
    PlanOptions o = options(12, index, PlanMethod::Exchange);
    for (int c = 0; c < o.n; ++c) o.initial.push_back(3 * c);
    const double start = pdcal::set_observability_svd(b, o.initial, index);
    const PlanResult ex = pdcal::plan_configurations(b, o);
    EXPECT_TRUE(at_least_as_good(ex.index_value, start, index));
    EXPECT_EQ(ex.selected.size(), 12u);
    const PlanResult greedy = pdcal::plan_configurations(b, options(12, index, PlanMethod::Greedy));
    const PlanResult from_greedy = pdcal::plan_configurations(b, options(12, index, PlanMethod::Exchange));
    EXPECT_TRUE(at_least_as_good(from_greedy.index_value, greedy.index_value, index));
  }
}

// The fast search (lazy bounds for O1, the determinant bound below full rank) against the
// reference of every candidate each step (PlanOptions::exact_search): same selection in the same
// order, same cycles, fewer exact evaluations. Smooth real-like blocks (a few dominant
// directions per candidate) so that SFFS deletes, which the lazy bounds must survive.
MatrixXdR smooth_blocks(int n, int k, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss;
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int features = 9;
  std::vector<Eigen::MatrixXd> A(features, Eigen::MatrixXd(6, k));
  for (auto& a : A)
    for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = gauss(rng) * (i % 7 == 0 ? 0.02 : 1.0);
  MatrixXdR b(6 * n, k);
  for (int c = 0; c < n; ++c) {
    const double x = u(rng), y = u(rng), z = u(rng);
    const double f[features] = {1.0, x, y, z, x * y, y * z, x * z, std::sin(3 * x), std::cos(2 * y + z)};
    Eigen::MatrixXd blk = Eigen::MatrixXd::Zero(6, k);
    for (int t = 0; t < features; ++t) blk += f[t] * A[t];
    b.middleRows(6 * c, 6) = blk;
  }
  return b;
}

TEST(PlanningSearch, FastSearchMatchesExactSearch) {
  for (unsigned seed : {61u, 62u}) {
    const MatrixXdR b = seed == 61u ? smooth_blocks(1500, 35, seed) : make_blocks(1500, 35, seed);
    for (auto index : {ObservabilityIndex::O1, ObservabilityIndex::OT})
      for (auto method : {PlanMethod::SFFS, PlanMethod::Greedy, PlanMethod::Exchange}) {
        PlanOptions o = options(method == PlanMethod::Exchange ? 12 : 24, index, method, 2);
        o.max_cycles = method == PlanMethod::Exchange ? 6 : 1000;
        PlanOptions ro = o;
        ro.exact_search = true;
        const PlanResult fast = pdcal::plan_configurations(b, o);
        const PlanResult ref = pdcal::plan_configurations(b, ro);
        const std::string what = pdcal::to_string(index) + " " + pdcal::to_string(method) + " seed " +
                                 std::to_string(seed);
        EXPECT_EQ(fast.selected, ref.selected) << what;
        EXPECT_EQ(fast.index_value, ref.index_value) << what;
        ASSERT_EQ(fast.cycles.size(), ref.cycles.size()) << what;
        for (std::size_t i = 0; i < fast.cycles.size(); ++i) EXPECT_EQ(fast.cycles[i].deleted, ref.cycles[i].deleted);
        if (index == ObservabilityIndex::O1) {
          EXPECT_LT(fast.exact_evaluations, ref.exact_evaluations) << what;
        }
        if (index == ObservabilityIndex::O1 && method == PlanMethod::SFFS) {
          // The deletions happen, so the bounds after a deletion are exercised.
          const bool any = std::any_of(fast.cycles.begin(), fast.cycles.end(),
                                       [](const pdcal::PlanCycle& c) { return c.deleted; });
          EXPECT_TRUE(any) << what;
        }
      }
  }
}

// The fast O1 search gives the same plan, evaluations and cycles with 1 and 2 threads.
TEST(PlanningSearch, FastO1ThreadCountDoesNotChangeTheResult) {
  const MatrixXdR b = smooth_blocks(2000, 35, 71);
  const PlanResult one = pdcal::plan_configurations(b, options(20, ObservabilityIndex::O1, PlanMethod::SFFS, 1));
  const PlanResult two = pdcal::plan_configurations(b, options(20, ObservabilityIndex::O1, PlanMethod::SFFS, 2));
  EXPECT_EQ(one.selected, two.selected);
  EXPECT_EQ(one.index_value, two.index_value);
  EXPECT_EQ(one.exact_evaluations, two.exact_evaluations);
  EXPECT_EQ(one.pruned, two.pruned);
  EXPECT_EQ(one.cycles.size(), two.cycles.size());
}

// (d) Same result with 1 and 2 threads.
TEST(PlanningSearch, ThreadCountDoesNotChangeTheResult) {
  const MatrixXdR b = make_blocks(3000, 35, 31);
  for (auto method : {PlanMethod::SFFS, PlanMethod::Greedy}) {
    const PlanResult one = pdcal::plan_configurations(b, options(20, ObservabilityIndex::OT, method, 1));
    const PlanResult two = pdcal::plan_configurations(b, options(20, ObservabilityIndex::OT, method, 2));
    EXPECT_EQ(one.selected, two.selected);
    EXPECT_EQ(one.index_value, two.index_value);
    EXPECT_EQ(one.exact_evaluations, two.exact_evaluations);
    EXPECT_EQ(one.pruned, two.pruned);
    ASSERT_EQ(one.cycles.size(), two.cycles.size());
  }
}

TEST(PlanningSearch, ProgressAndCyclesAreConsistent) {
  const MatrixXdR b = make_blocks(1500, 35, 41);
  PlanOptions o = options(25, ObservabilityIndex::OT, PlanMethod::SFFS);
  const std::thread::id caller = std::this_thread::get_id();
  int calls = 0, adds = 0;
  bool other_thread = false;
  o.progress = [&](const pdcal::PlanProgress& p) {
    ++calls;
    if (p.action == "add") ++adds;
    if (std::this_thread::get_id() != caller) other_thread = true;
    EXPECT_TRUE(p.action == "add" || p.action == "delete") << p.action;
  };
  const PlanResult r = pdcal::plan_configurations(b, o);
  EXPECT_FALSE(other_thread);
  EXPECT_EQ(adds, static_cast<int>(r.cycles.size()));
  EXPECT_GE(calls, adds);
  ASSERT_FALSE(r.cycles.empty());
  EXPECT_EQ(r.cycles.back().set_size, 25);
  for (std::size_t i = 0; i < r.cycles.size(); ++i) {
    EXPECT_EQ(r.cycles[i].cycle, static_cast<int>(i) + 1);
    if (r.cycles[i].deleted) {
      EXPECT_FALSE(std::isnan(r.cycles[i].index_best_delete));
    }
  }
  // index_value is the SVD index of the selection; all distinct, valid indices.
  EXPECT_EQ(r.index_value, pdcal::set_observability_svd(b, r.selected, ObservabilityIndex::OT));
  std::vector<int> s = r.selected;
  std::sort(s.begin(), s.end());
  EXPECT_EQ(std::unique(s.begin(), s.end()), s.end());
}

// The definiteness test of the fast OT search (lambda_min(C) < mu by the breakdown of the Cholesky
// factorisation of C - mu I) against Eigen's eigen solver, on rank-6 updates C = diag(lambda) + B^T B
// as the search forms them: graded, clustered and repeated lambda, columns of B that are zero (so
// that eigenvalues of M stay eigenvalues of C, repeated), the full 35 x 35 C and the bound pass's
// 12 x 12 compression.
TEST(PlanningScorer, DefinitenessTestMatchesEigenSolver) {
  std::mt19937 rng(97);
  std::normal_distribution<double> gauss;
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  int checked = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int k = trial % 2 ? 35 : 12;
    Eigen::VectorXd lambda(k);
    const int kind = trial % 5;
    for (int j = 0; j < k; ++j) {
      switch (kind) {
        case 0: lambda(j) = std::pow(10.0, -10.0 * uni(rng)); break;     // graded over 10 decades
        case 1: lambda(j) = 1.0 + 1e-13 * j; break;                      // a tight cluster
        case 2: lambda(j) = j < k / 2 ? 1e-6 : 1.0; break;               // two repeated values
        case 3: lambda(j) = std::pow(10.0, -(j % 4)); break;              // repeated, graded
        default: lambda(j) = uni(rng); break;
      }
    }
    std::sort(lambda.data(), lambda.data() + k, std::greater<double>());
    Eigen::MatrixXd B(6, k);
    for (Eigen::Index i = 0; i < B.size(); ++i) B.data()[i] = gauss(rng) * (trial % 3 ? 1.0 : 1e-4);
    if (trial % 4 == 0)
      for (int j = k - 1; j >= std::max(0, k - 1 - 2 * (trial % 7)); --j) B.col(j).setZero();  // lambda_min stays
    Eigen::MatrixXd C = B.transpose() * B;
    C.diagonal() += lambda;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C, Eigen::EigenvaluesOnly);
    const double lmin = es.eigenvalues()(0), lmax = es.eigenvalues()(k - 1);
    // Eigen's own accuracy: relative to lmin for these graded matrices, eps-size against lmax.
    const double margin = 1e-7 * lmin + 1e-13 * lmax;
    EXPECT_TRUE(pdcal::detail::min_eigenvalue_below(C, lmin + margin)) << "trial " << trial;
    EXPECT_FALSE(pdcal::detail::min_eigenvalue_below(C, lmin - margin)) << "trial " << trial;
    EXPECT_FALSE(pdcal::detail::min_eigenvalue_below(C, -1.0)) << "trial " << trial;
    EXPECT_TRUE(pdcal::detail::min_eigenvalue_below(C, 2.0 * lmax)) << "trial " << trial;
    ++checked;
  }
  EXPECT_EQ(checked, 400);
}

// (e) Bad input.
TEST(PlanningInput, RejectsBadInput) {
  MatrixXdR b = make_blocks(50, 35, 1);
  EXPECT_THROW(pdcal::plan_configurations(b, options(51, ObservabilityIndex::OT, PlanMethod::SFFS)), pdcal::Error);
  EXPECT_THROW(pdcal::plan_configurations(b, options(0, ObservabilityIndex::OT, PlanMethod::SFFS)), pdcal::Error);
  EXPECT_THROW(pdcal::plan_configurations(b, options(-3, ObservabilityIndex::OT, PlanMethod::Greedy)), pdcal::Error);
  const MatrixXdR odd = b.topRows(6 * 10 + 4);
  EXPECT_THROW(pdcal::plan_configurations(odd, options(5, ObservabilityIndex::OT, PlanMethod::SFFS)), pdcal::Error);
  b(6 * 17 + 2, 9) = std::numeric_limits<double>::quiet_NaN();
  try {
    pdcal::plan_configurations(b, options(5, ObservabilityIndex::OT, PlanMethod::SFFS));
    FAIL() << "no throw";
  } catch (const pdcal::Error& e) {
    EXPECT_NE(std::string(e.what()).find("candidate 17"), std::string::npos) << e.what();
  }
  b(6 * 17 + 2, 9) = 0.0;
  PlanOptions o = options(3, ObservabilityIndex::OT, PlanMethod::Exchange);
  o.initial = {1, 2, 2};
  EXPECT_THROW(pdcal::plan_configurations(b, o), pdcal::Error);
  o.initial = {1, 2, 50};
  EXPECT_THROW(pdcal::plan_configurations(b, o), pdcal::Error);
  o.initial = {1, 2};
  EXPECT_THROW(pdcal::plan_configurations(b, o), pdcal::Error);
  EXPECT_THROW(pdcal::set_score_svd(b, {0, 50}, ObservabilityIndex::OT), pdcal::Error);
}

}  // namespace

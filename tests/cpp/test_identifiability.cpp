#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "app/commands_model.hpp"
#include "pdcal/identifiability.hpp"

using namespace pdcal;

namespace {
std::vector<int> v(std::initializer_list<int> l) { return std::vector<int>(l); }
ModelIdentifiability paper_run(ColumnScaling sc = ColumnScaling::None, std::vector<std::string> order = {},
                               int n = 60, unsigned seed = 1) {
  Mechanism m;
  ModelIdentifiabilityOptions o;
  o.model = StructuralModel::Paper;
  o.analysis.scaling = sc;
  o.order = std::move(order);
  return model_identifiability(m, random_grid_poses(m, n, seed), o);
}
const std::vector<std::string> kPaperRedundant{"b1y", "b2y", "l2", "l3", "b3y", "l6", "l7", "ty", "y0"};
}  // namespace

TEST(Identifiability, PaperModelRank35AndThePapersZeroDiagonals) {
  for (unsigned seed : {1u, 2u, 7u}) {
    const auto r = paper_run(ColumnScaling::None, {}, 60, seed);
    EXPECT_EQ(r.method, "paper");
    EXPECT_EQ(r.result.rank, 35) << "seed " << seed;
    EXPECT_EQ(r.result.zero_diagonal_columns, v({6, 15, 20, 21, 28, 33, 34, 37, 40})) << "seed " << seed;
    EXPECT_EQ(r.result.redundant,
              (std::vector<std::string>{"b1y", "b2y", "l4", "l5", "b3y", "l8", "l9", "ty", "y0"}));
    EXPECT_TRUE(r.result.zero_columns.empty());  // the paper: no all-zero columns
    EXPECT_EQ(r.result.identifiable.size(), 35u);
    // The decision has a wide margin: kept diagonals are >= 1e-5 of their column norm,
    // dropped ones at rounding level.
    EXPECT_GT(r.result.qr_smallest_kept, 1e-5);
    EXPECT_LT(r.result.qr_largest_dropped, 1e-12);
    EXPECT_EQ(r.result.relative_tolerance, 1e-9);
    EXPECT_NEAR(r.result.tolerance, 1e-9 * *std::max_element(r.result.r_diagonal.begin(), r.result.r_diagonal.end()),
                1e-20);
  }
}

TEST(Identifiability, PaperReorderingGivesThePapersRedundantSet) {
  const auto r = paper_run(ColumnScaling::None, paper_reordered_names());
  EXPECT_EQ(r.result.rank, 35);
  EXPECT_EQ(r.result.redundant, kPaperRedundant);
  // 1-based positions in that order: l2, l3 come after l4, l5 (positions 20, 21), l6, l7 at 33, 34.
  EXPECT_EQ(r.result.zero_diagonal_columns, v({6, 15, 20, 21, 28, 33, 34, 37, 40}));
  for (const auto& n : kPaperRedundant)
    EXPECT_EQ(std::count(r.result.identifiable.begin(), r.result.identifiable.end(), n), 0) << n;
  // Moving the redundant ones to the end: the last nine columns are the redundant ones.
  const auto e = paper_run(ColumnScaling::None, {"l4", "l5", "l8", "l9"});
  std::vector<std::string> order;
  for (const auto& n : error_names())
    if (std::find(kPaperRedundant.begin(), kPaperRedundant.end(), n) == kPaperRedundant.end()) order.push_back(n);
  for (const auto& n : kPaperRedundant) order.push_back(n);
  const auto t = paper_run(ColumnScaling::None, order);
  EXPECT_EQ(t.result.zero_diagonal_columns, v({36, 37, 38, 39, 40, 41, 42, 43, 44}));
  EXPECT_EQ(t.result.redundant, kPaperRedundant);
  // Giving just the ones to move first is enough.
  EXPECT_EQ(e.result.redundant, kPaperRedundant);
  // A different order gives a different (equally valid) redundant set, same rank: with y0
  // first, y0 is identifiable and another column takes its place.
  const auto y = paper_run(ColumnScaling::None, {"y0"});
  EXPECT_EQ(y.result.rank, 35);
  EXPECT_EQ(y.result.identifiable.front(), "y0");
  EXPECT_EQ(std::count(y.result.redundant.begin(), y.result.redundant.end(), "y0"), 0);
  EXPECT_EQ(y.result.redundant.size(), 9u);
}

TEST(Identifiability, PivotedQrAndSvdRankAgreeWithPlainQr) {
  for (auto sc : {ColumnScaling::None, ColumnScaling::Unit, ColumnScaling::Expected}) {
    const auto r = paper_run(sc);
    EXPECT_EQ(r.result.rank, 35);
    EXPECT_EQ(r.result.pivoted_rank, 35);
    EXPECT_EQ(r.result.svd_rank, 35);
    ASSERT_EQ(r.result.singular_values.size(), 44u);
    // A clean gap at the rank: sigma_35 / sigma_36 > 1e8.
    EXPECT_GT(r.result.gap, 1e8) << to_string(sc);
    EXPECT_NEAR(r.result.gap, r.result.singular_values[34] / r.result.singular_values[35], 1e-6 * r.result.gap);
    for (size_t i = 1; i < r.result.singular_values.size(); ++i)
      EXPECT_LE(r.result.singular_values[i], r.result.singular_values[i - 1]);
  }
  // The paper model with the exact J: the same rank (Eq. 29 does not change it).
  Mechanism m;
  ModelIdentifiabilityOptions o;
  o.method = "exact";
  const auto x = model_identifiability(m, random_grid_poses(m, 60, 1), o);
  EXPECT_EQ(x.result.rank, 35);
  EXPECT_EQ(x.result.zero_diagonal_columns, v({6, 15, 20, 21, 28, 33, 34, 37, 40}));
}

TEST(Identifiability, JointAxesModelFindsTheFrameRedundancies) {
  Mechanism m;
  ModelIdentifiabilityOptions o;
  o.model = StructuralModel::JointAxes;
  const auto r = model_identifiability(m, random_grid_poses(m, 60, 1), o);
  EXPECT_EQ(r.method, "exact");
  EXPECT_EQ(r.result.rank, 30);
  EXPECT_EQ(r.result.pivoted_rank, 30);
  EXPECT_EQ(r.result.svd_rank, 30);
  EXPECT_EQ(r.result.redundant, (std::vector<std::string>{"b1y", "b2y", "l4", "l5", "b3y", "l8", "l9", "tx", "ty", "tz",
                                                          "x0", "y0", "z0", "c0"}));
  o.order = paper_reordered_names();
  const auto p = model_identifiability(m, random_grid_poses(m, 60, 1), o);
  EXPECT_EQ(p.result.redundant, (std::vector<std::string>{"b1y", "b2y", "l2", "l3", "b3y", "l6", "l7", "tx", "ty", "tz",
                                                          "x0", "y0", "z0", "c0"}));
}

TEST(Identifiability, ScalingChangesTheNumbersNotTheExactDependencies) {
  const auto none = paper_run(ColumnScaling::None);
  const auto unit = paper_run(ColumnScaling::Unit);
  const auto expd = paper_run(ColumnScaling::Expected);
  EXPECT_EQ(none.result.redundant, unit.result.redundant);
  EXPECT_EQ(none.result.redundant, expd.result.redundant);
  // Unit: every column norm 1, so the squares of the singular values sum to k = 44.
  double s2 = 0;
  for (double s : unit.result.singular_values) s2 += s * s;
  EXPECT_NEAR(s2, 44.0, 1e-9);
  for (double nj : unit.result.column_norms) EXPECT_NEAR(nj, 1.0, 1e-12);
  // Expected: lengths x 0.2 mm, angles x 0.02 deg.
  EXPECT_DOUBLE_EQ(expd.result.column_scales[err::g1], 0.2);
  EXPECT_DOUBLE_EQ(expd.result.column_scales[err::phi1], 0.02 * kDeg);
  EXPECT_DOUBLE_EQ(none.result.column_scales[err::phi1], 1.0);
  // The spectrum changes: mixed units (none) spread it far wider.
  EXPECT_GT(none.result.condition_number, 100 * unit.result.condition_number);
  EXPECT_NE(none.result.pivot_order, unit.result.pivot_order);
  for (int j = 0; j < 44; ++j)
    EXPECT_NEAR(expd.result.column_norms[j], none.result.column_norms[j] * expd.result.column_scales[j],
                1e-12 * none.result.column_norms[j]);
  // |R_jj| / |h_j| does not depend on the column scaling (up to rounding).
  for (int j = 0; j < 44; ++j)
    if (none.result.r_relative[j] > 1e-6) {
      EXPECT_NEAR(unit.result.r_relative[j], none.result.r_relative[j], 1e-9);
    }
}

TEST(Identifiability, ScalingDecidesTheRankOfAWeakColumnInMixedUnits) {
  // Two orthogonal columns of very different size: in mixed units the small one is below
  // the relative tolerance of the SVD and the pivoted QR; unit scaling keeps it. The plain QR
  // compares each diagonal with its own column norm and keeps it in both.
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(4, 2);
  H(0, 0) = 1e6;
  H(1, 1) = 1e-6;
  const auto n = analyze_identifiability(H, {"big", "small"}, {});
  EXPECT_EQ(n.svd_rank, 1);
  EXPECT_EQ(n.pivoted_rank, 1);
  EXPECT_EQ(n.rank, 1);  // |R_22| = 1e-6 <= 1e-9 * max |R_ii| = 1e-3
  IdentifiabilityOptions u;
  u.scaling = ColumnScaling::Unit;
  const auto s = analyze_identifiability(H, {"big", "small"}, u);
  EXPECT_EQ(s.svd_rank, 2);
  EXPECT_EQ(s.pivoted_rank, 2);
  EXPECT_EQ(s.rank, 2);
  // Expected scaling with explicit sizes (e.g. a tracker-pose block).
  IdentifiabilityOptions e;
  e.scaling = ColumnScaling::Expected;
  e.expected_sizes = {1e-6, 1e6};
  EXPECT_EQ(analyze_identifiability(H, {"big", "small"}, e).svd_rank, 2);
  EXPECT_THROW(analyze_identifiability(H, {"big", "small"}, [] { IdentifiabilityOptions x; x.scaling = ColumnScaling::Expected; return x; }()), Error);
}

TEST(Identifiability, GenericStackWithATrackerPoseBlock) {
  // 44 kinematic columns plus a 6-column frame block that duplicates the base errors:
  // the analysis finds the extra dependencies on the problem as posed.
  Mechanism m;
  const MatrixXdR P = random_grid_poses(m, 30, 4);
  const MatrixXdR J = identification_jacobians(m, P, StructuralModel::Paper, JacobianMethod::Paper);
  Eigen::MatrixXd H(J.rows(), 50);
  H.leftCols(44) = J;
  H.rightCols(6) = J.middleCols(err::x0, 6);
  std::vector<std::string> names = error_names();
  for (const char* s : {"tr_x", "tr_y", "tr_z", "tr_a", "tr_b", "tr_c"}) names.push_back(s);
  const auto r = analyze_identifiability(H, names);
  EXPECT_EQ(r.rank, 35);
  EXPECT_EQ(r.redundant.size(), 15u);
  EXPECT_EQ(r.redundant.back(), "tr_c");
  EXPECT_EQ(r.identifiable_indices.size() + r.redundant_indices.size(), 50u);
}

TEST(Identifiability, BadInputNamesIt) {
  Eigen::MatrixXd H = Eigen::MatrixXd::Identity(3, 3);
  EXPECT_THROW(analyze_identifiability(H, {"a", "b"}), Error);
  H(1, 1) = std::nan("");
  try {
    analyze_identifiability(H, {"a", "b", "c"});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'b'"), std::string::npos);
  }
  try {
    column_order_from_names({"l4", "nope"}, error_names());
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'nope'"), std::string::npos);
  }
  EXPECT_THROW(column_order_from_names({"l4", "l4"}, error_names()), Error);
  EXPECT_THROW(column_scaling_from_string("bogus"), Error);
  Mechanism m;
  EXPECT_THROW(random_grid_poses(m, 0, 1), Error);
  EXPECT_THROW(random_grid_poses(m, 304921, 1), Error);
  // Distinct, deterministic draws.
  const MatrixXdR a = random_grid_poses(m, 100, 9), b = random_grid_poses(m, 100, 9);
  EXPECT_EQ((a - b).norm(), 0.0);
}

namespace {
std::string tmp_path(const std::string& name) { return testing::TempDir() + "pdcal_idf_" + name; }
int run(const std::string& args, std::string* err = nullptr) {
  const std::string errf = tmp_path("stderr.txt");
  const int rc = std::system((std::string(PDCAL_CLI) + " " + args + " > /dev/null 2> " + errf).c_str());
  if (err) *err = read_file(errf);
  return WEXITSTATUS(rc);
}
}  // namespace

TEST(Identifiability, CliJsonAndBadInput) {
  const std::string out = tmp_path("paper.json");
  ASSERT_EQ(run("identifiability --model paper --n 60 --seed 1 --order paper-reordered -o " + out), 0);
  const auto j = nlohmann::json::parse(read_file(out));
  for (const char* k : {"model", "rank", "n_configurations", "zero_diagonal_columns", "redundant", "identifiable",
                        "singular_values", "tolerance", "pivoted_rank", "svd_rank", "gap"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["model"], "paper");
  EXPECT_EQ(j["rank"], 35);
  EXPECT_EQ(j["n_configurations"], 60);
  EXPECT_EQ(j["redundant"].get<std::vector<std::string>>(), kPaperRedundant);
  EXPECT_EQ(j["singular_values"].size(), 44u);
  // The JSON is the engine's (the Python CLI writes the same text).
  CommonOptions co;
  IdentifiabilityArgs a;
  a.order = "paper-reordered";
  EXPECT_EQ(read_file(out), identifiability_to_json(run_identifiability(co, a)));

  std::string err;
  EXPECT_EQ(run("identifiability --order b1y,nope", &err), 2);
  EXPECT_NE(err.find("'nope'"), std::string::npos) << err;
  const std::string bad = tmp_path("bad.csv");
  write_file_atomic(bad, "x_mm,y_mm,z_mm,alpha_deg,beta_deg\n0,550,500,0,0\n10,560,oops,0,0\n");
  EXPECT_EQ(run("identifiability --configurations " + bad, &err), 2);
  EXPECT_NE(err.find(bad), std::string::npos) << err;
  EXPECT_NE(err.find("z_mm"), std::string::npos) << err;
  write_file_atomic(bad, "x_mm,y_mm,z_mm,alpha_deg\n0,550,500,0\n");
  EXPECT_EQ(run("identifiability --configurations " + bad, &err), 2);
  EXPECT_NE(err.find("beta_deg"), std::string::npos) << err;
  EXPECT_EQ(run("identifiability --scaling bogus", &err), 2);
  EXPECT_NE(err.find("bogus"), std::string::npos) << err;
  // A configurations file: 10 configurations are enough (60 rows > 44 columns).
  const std::string good = tmp_path("good.csv");
  MatrixXdR P = random_grid_poses(Mechanism(), 10, 3);
  std::ostringstream s;
  s << "x_mm,y_mm,z_mm,alpha_deg,beta_deg\n";
  for (int i = 0; i < P.rows(); ++i)
    s << P(i, 0) << "," << P(i, 1) << "," << P(i, 2) << "," << P(i, 3) / kDeg << "," << P(i, 4) / kDeg << "\n";
  write_file_atomic(good, s.str());
  ASSERT_EQ(run("identifiability --configurations " + good + " -o " + out), 0);
  const auto k = nlohmann::json::parse(read_file(out));
  EXPECT_EQ(k["n_configurations"], 10);
  EXPECT_EQ(k["rank"], 35);
}

TEST(Identifiability, MixedUnitsDecideTheRankWithFewConfigurations) {
  // Eight configurations (48 rows), the paper's minimum: in mm and rad (no scaling) the
  // weakest identifiable direction falls below the relative SVD / pivoted-QR tolerance
  // (rank 34), while unit or expected scaling keeps it (rank 35). The plain QR, which compares
  // each diagonal with its own column norm, says 35 in every case.
  const auto none = paper_run(ColumnScaling::None, {}, 8, 1);
  EXPECT_EQ(none.result.rank, 35);
  EXPECT_EQ(none.result.svd_rank, 34);
  EXPECT_EQ(none.result.pivoted_rank, 34);
  EXPECT_LT(none.result.gap, 100);  // no clear gap at the decision: a warning sign
  for (auto sc : {ColumnScaling::Unit, ColumnScaling::Expected}) {
    const auto s = paper_run(sc, {}, 8, 1);
    EXPECT_EQ(s.result.rank, 35);
    EXPECT_EQ(s.result.svd_rank, 35);
    EXPECT_EQ(s.result.pivoted_rank, 35);
    EXPECT_GT(s.result.gap, 1e8);
  }
}

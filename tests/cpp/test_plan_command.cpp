// Measurement planning on the real mechanism: commands_plan.hpp and `pdcal_cpp plan`.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <string>

#include "core/decompositions.hpp"
#include "app/commands_plan.hpp"
#include "plan/design_model.hpp"
#include "calib/bundle.hpp"
#include "pdcal/errormodel.hpp"
#include "core/table.hpp"
#include "test_util.hpp"

using namespace pdcal;

namespace {

std::string tmp_dir() {
  static const std::string d = pdcal_test::scratch_dir("plan_command");
  return d;
}
void write(const std::string& path, const std::string& text) { pdcal_test::write_text(path, text); }
int run_cli(const std::string& args, std::string* err) { return pdcal_test::run_cli(tmp_dir(), args, err); }

// A candidates CSV of n seeded grid configurations.
std::string candidates_file(int n, unsigned seed) {
  const std::string p = tmp_dir() + "/candidates_" + std::to_string(n) + "_" + std::to_string(seed) + ".csv";
  Table t;
  t.source = p;
  set_table_columns(&t, pose5_columns(), random_grid_poses(Mechanism::reference(), n, seed));
  write_table(p, t);
  return p;
}

// OT etc. of a stacked matrix by a full SVD (independent of planning.cpp).
double svd_index(const MatrixXdR& H, ObservabilityIndex index) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(H);
  return observability(svd.singularValues(), index);
}

const PlanRun& plan_3000() {
  static const PlanRun r = [] {
    const Mechanism m;
    const MatrixXdR cand = random_grid_poses(m, 3000, 11);
    PlanSetup s;
    s.n = 30;
    s.candidates_source = "3000 grid configurations";
    return plan_measurements(m, &cand, s);
  }();
  return r;
}

}  // namespace

TEST(PlanCommand, IdentifiableSetIsThePapers35) {
  const PlanRun& r = plan_3000();
  ASSERT_EQ(r.columns.size(), 35u);
  const std::set<std::string> red(r.redundant.begin(), r.redundant.end());
  EXPECT_EQ(red, (std::set<std::string>{"b1y", "b2y", "l2", "l3", "b3y", "l6", "l7", "ty", "y0"}));
  for (const std::string& name : red)
    EXPECT_EQ(std::find(r.columns.begin(), r.columns.end(), error_index(name)), r.columns.end()) << name;
}

TEST(PlanCommand, ChosenSetsIndexEqualsFullSvdOfItsStackedJacobian) {
  const PlanRun& r = plan_3000();
  ASSERT_EQ(r.result.selected.size(), 30u);
  EXPECT_EQ(r.result.rank, 35);
  // The stacked identification matrix of the chosen poses, computed afresh from the poses.
  const MatrixXdR H = identification_jacobians(Mechanism::reference(), r.poses, StructuralModel::Paper,
                                               JacobianMethod::Paper, r.columns);
  ASSERT_EQ(H.rows(), 180);
  const double ot = svd_index(H, ObservabilityIndex::OT);
  EXPECT_NEAR(r.result.index_value, ot, 1e-9 * ot);
  EXPECT_NEAR(r.index_value_unscaled, ot, 1e-9 * ot);
  // Every cycle's history is finite where it must be, and the set grows to n.
  ASSERT_FALSE(r.result.cycles.empty());
  EXPECT_EQ(r.result.cycles.back().set_size, 30);
  for (const PlanCycle& c : r.result.cycles) EXPECT_TRUE(std::isfinite(c.index_after_add)) << c.cycle;
  // The rows are distinct candidates; the run order is a permutation of the selection.
  std::set<int> cands(r.candidate.begin(), r.candidate.end());
  EXPECT_EQ(cands.size(), 30u);
  std::vector<int> ro = r.run_order;
  std::sort(ro.begin(), ro.end());
  for (int i = 0; i < 30; ++i) EXPECT_EQ(ro[i], i);
  for (int i = 0; i < 30; ++i) EXPECT_EQ(r.candidate[i], r.result.selected[r.run_order[i]]);
  // The tour is no longer than the order of selection.
  EXPECT_LE(r.travel_run_order_mm, r.travel_selection_order_mm);
}

TEST(PlanCommand, PlannedSetBeatsRandomSetsOnOT) {
  const PlanRun& r = plan_3000();
  const Mechanism m;
  // 30 random grid configurations, 10 seeds: the best of them is still far worse.
  double best_random = std::numeric_limits<double>::infinity();
  for (unsigned seed = 100; seed < 110; ++seed) {
    const MatrixXdR poses = random_grid_poses(m, 30, seed);
    const MatrixXdR H = identification_jacobians(m, poses, StructuralModel::Paper, JacobianMethod::Paper, r.columns);
    best_random = std::min(best_random, svd_index(H, ObservabilityIndex::OT));
  }
  EXPECT_LT(r.result.index_value * 5, best_random) << "planned " << r.result.index_value << ", best random "
                                                     << best_random;
}

TEST(PlanCommand, FastSearchMatchesNaiveOnRealBlocks) {
  const Mechanism m;
  const MatrixXdR cand = random_grid_poses(m, 300, 5);
  const std::vector<int> cols = plan_3000().columns;
  const MatrixXdR blocks = identification_jacobians(m, cand, StructuralModel::Paper, JacobianMethod::Paper, cols);
  for (ObservabilityIndex ix : {ObservabilityIndex::OT, ObservabilityIndex::O1}) {
    PlanOptions o;
    o.n = 10;
    o.index = ix;
    const PlanResult fast = plan_configurations(blocks, o);
    const PlanResult naive = plan_configurations_naive(blocks, o);
    EXPECT_EQ(fast.selected, naive.selected) << to_string(ix);
    EXPECT_NEAR(fast.index_value, naive.index_value, 1e-9 * std::abs(naive.index_value));
    EXPECT_EQ(fast.cycles.size(), naive.cycles.size());
    EXPECT_GT(fast.pruned, 0);
  }
}

TEST(PlanCommand, ScalingIsAppliedAndReported) {
  const Mechanism m;
  const MatrixXdR cand = random_grid_poses(m, 400, 9);
  for (PlanScaling sc : {PlanScaling::Expected, PlanScaling::Rms}) {
    PlanSetup s;
    s.n = 12;
    s.scaling = sc;
    const PlanRun r = plan_measurements(m, &cand, s);
    ASSERT_EQ(r.column_scales.size(), r.columns.size());
    if (sc == PlanScaling::Expected) {
      for (std::size_t j = 0; j < r.columns.size(); ++j) {
        const bool angle = r.column_keys[j].find("_deg") != std::string::npos;
        EXPECT_DOUBLE_EQ(r.column_scales[j], angle ? 0.02 * kDeg : 0.2) << r.column_keys[j];
      }
    } else {
      // Rms: the candidates' stacked column has norm sqrt(N).
      const MatrixXdR all = identification_jacobians(m, cand, StructuralModel::Paper, JacobianMethod::Paper, r.columns);
      for (std::size_t j = 0; j < r.columns.size(); ++j)
        EXPECT_NEAR(all.col(j).norm() * r.column_scales[j], std::sqrt(400.0), 1e-9) << r.column_keys[j];
    }
    MatrixXdR H = identification_jacobians(m, r.poses, StructuralModel::Paper, JacobianMethod::Paper, r.columns);
    EXPECT_NEAR(r.index_value_unscaled, svd_index(H, ObservabilityIndex::OT), 1e-9 * r.index_value_unscaled);
    for (std::size_t j = 0; j < r.columns.size(); ++j) H.col(j) *= r.column_scales[j];
    EXPECT_NEAR(r.result.index_value, svd_index(H, ObservabilityIndex::OT), 1e-9 * r.result.index_value);
    EXPECT_NE(r.result.index_value, r.index_value_unscaled);
    EXPECT_NE(plan_to_json(r).find("\"kind\": \"" + to_string(sc) + "\""), std::string::npos);
  }
  // "unit" means unit column norm (identifiability); planning's 1/RMS scaling is "rms".
  EXPECT_THROW(plan_scaling_from_string("unit"), Error);
}

TEST(PlanCommand, TourIsAPermutationAndNoLongerThanNearestNeighbour) {
  MatrixXdR q(6, 5);
  q << 0, 0, 0, 0, 0, 10, 0, 0, 0, 0, 1, 0, 0, 0, 0, 11, 0, 0, 0, 0, 2, 0, 0, 0, 0, 12, 0, 0, 0, 0;
  const Vec5 start = Vec5::Zero();
  const std::vector<int> t = actuator_tour(q, start);
  EXPECT_EQ(t, (std::vector<int>{0, 2, 4, 1, 3, 5}));
  EXPECT_DOUBLE_EQ(path_length(q, start, t), 12.0);
}

TEST(PlanCommand, CliWritesThePlanAndItsCommandsAreTheNominalIk) {
  const std::string cand = candidates_file(500, 3);
  const std::string out = tmp_dir() + "/plan.csv";
  std::string err;
  ASSERT_EQ(run_cli("plan -n 12 --candidates '" + cand + "' -o '" + out + "' --threads 2", &err), 0) << err;
  const Table t = read_table(out);
  const std::vector<std::string> expect{"step",      "selection_order", "candidate", "x_mm",  "y_mm",
                                        "z_mm",      "alpha_deg",       "beta_deg",  "gamma_deg", "g1_mm",
                                        "g2_mm",     "g3_mm",           "g4_mm",     "g5_mm"};
  EXPECT_EQ(t.columns, expect);
  ASSERT_EQ(t.data.rows(), 12);
  for (int i = 0; i < 12; ++i) EXPECT_EQ(t.data(i, 0), i + 1);
  // The summary JSON next to it.
  const std::string js = read_file(tmp_dir() + "/plan.json");
  for (const char* key : {"\"index\": \"OT\"", "\"history\"", "\"timings\"", "\"n_candidates\": 500", "\"scaling\""})
    EXPECT_NE(js.find(key), std::string::npos) << key;
  // g columns = `pdcal_cpp ik` of the plan's poses.
  const std::string ik = tmp_dir() + "/plan_ik.csv";
  ASSERT_EQ(run_cli("ik --poses '" + out + "' -o '" + ik + "'", &err), 0) << err;
  const Table ti = read_table(ik);
  const MatrixXdR q = table_columns(t, q_columns()), qi = table_columns(ti, q_columns());
  ASSERT_EQ(qi.rows(), 12);
  EXPECT_LT((q - qi).cwiseAbs().maxCoeff(), 1e-9);
  // The same plan as the engine call with the same candidates.
  PlanArgs a;
  a.n = 12;
  a.candidates = cand;
  a.output = tmp_dir() + "/plan_engine.csv";
  CommonOptions o;
  run_plan_command(o, a);
  EXPECT_EQ(read_file(out), read_file(a.output));
}

TEST(PlanCommand, BadInputExitsTwoNamingIt) {
  const std::string cand = candidates_file(50, 4);
  const std::string out = tmp_dir() + "/bad.csv";
  std::string err;
  EXPECT_EQ(run_cli("plan -n 5 --index O9 --candidates '" + cand + "' -o '" + out + "'", &err), 2);
  EXPECT_NE(err.find("O9"), std::string::npos) << err;
  EXPECT_EQ(run_cli("plan -n 5 --method simplex --candidates '" + cand + "' -o '" + out + "'", &err), 2);
  EXPECT_NE(err.find("simplex"), std::string::npos) << err;
  EXPECT_EQ(run_cli("plan -n 51 --candidates '" + cand + "' -o '" + out + "'", &err), 2);
  EXPECT_NE(err.find("51"), std::string::npos) << err;
  EXPECT_NE(err.find("50"), std::string::npos) << err;
  const std::string bad = tmp_dir() + "/malformed.csv";
  write(bad, "x_mm,y_mm,z_mm,alpha_deg,beta_deg\n0,550,500,0,0\n0,550,abc,0,0\n");
  EXPECT_EQ(run_cli("plan -n 1 --candidates '" + bad + "' -o '" + out + "'", &err), 2);
  EXPECT_NE(err.find("malformed.csv"), std::string::npos) << err;
  const std::string nocol = tmp_dir() + "/nocol.csv";
  write(nocol, "x_mm,y_mm,z_mm,alpha_deg\n0,550,500,0\n");
  EXPECT_EQ(run_cli("plan -n 1 --candidates '" + nocol + "' -o '" + out + "'", &err), 2);
  EXPECT_NE(err.find("beta_deg"), std::string::npos) << err;
  const std::string far = tmp_dir() + "/unreachable.csv";
  write(far, "x_mm,y_mm,z_mm,alpha_deg,beta_deg\n0,550,500,0,0\n0,550,5000,0,0\n");
  EXPECT_EQ(run_cli("plan -n 1 --candidates '" + far + "' -o '" + out + "'", &err), 2);
  EXPECT_NE(err.find("unreachable.csv"), std::string::npos) << err;
  EXPECT_EQ(run_cli("plan -n 0 --candidates '" + cand + "' -o '" + out + "'", &err), 2);
  EXPECT_EQ(run_cli("plan -n 3 --scaling cubic --candidates '" + cand + "' -o '" + out + "'", &err), 2);
  EXPECT_NE(err.find("cubic"), std::string::npos) << err;
  EXPECT_EQ(run_cli("plan -n 3 --candidates /nonexistent/c.csv -o '" + out + "'", &err), 2);
  EXPECT_NE(err.find("/nonexistent/c.csv"), std::string::npos) << err;
  // Nothing written on failure.
  std::ifstream f(out);
  EXPECT_FALSE(f.good());
}

// Below full rank (issue 25): every index refuses the set with the equations, the unknowns and
// the n needed, which the greedy search then plans at full rank.
static std::string plan_error(const MatrixXdR& cand, const PlanSetup& s) {  // "" when it plans
  try {
    plan_measurements(Mechanism(), &cand, s);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(PlanCommand, BelowFullRankSaysHowManyConfigurationsAreNeeded) {
  const Mechanism m;
  const MatrixXdR cand = random_grid_poses(m, 300, 12);
  for (ObservabilityIndex ix : {ObservabilityIndex::O1, ObservabilityIndex::I}) {
    PlanSetup s;
    s.index = ix;
    s.n = 5;
    const std::string msg = plan_error(cand, s);
    ASSERT_NE(msg.find("n: 5 configurations give 5 x 6 = 30 equations, which determine only 30 of the 35"),
              std::string::npos) << msg;
    const std::size_t at = msg.find("at least ");
    ASSERT_NE(at, std::string::npos) << msg;
    s.n = std::stoi(msg.substr(at + 9));
    EXPECT_GE(s.n, 6) << msg;  // the count: 35 unknowns, 6 equations per configuration
    s.method = PlanMethod::Greedy;
    const PlanRun r = plan_measurements(m, &cand, s);
    EXPECT_EQ(r.result.rank, ix == ObservabilityIndex::I ? static_cast<int>(r.design_columns.size())
                                                         : static_cast<int>(r.columns.size()));
    EXPECT_TRUE(r.certificate.done);
    EXPECT_TRUE(std::isfinite(r.predicted.position_mm));
  }
}

TEST(PlanCommand, RandomBaselineIsSeededAndScoredExactly) {
  const Mechanism m;
  const MatrixXdR cand = random_grid_poses(m, 800, 12);
  PlanSetup s;
  s.n = 30;
  s.random = true;
  s.seed = 7;
  const PlanRun a = plan_measurements(m, &cand, s);
  const PlanRun b = plan_measurements(m, &cand, s);
  s.seed = 8;
  const PlanRun c = plan_measurements(m, &cand, s);
  EXPECT_EQ(a.method, "Random");
  EXPECT_EQ(a.result.selected, b.result.selected);
  EXPECT_NE(a.result.selected, c.result.selected);
  EXPECT_EQ(std::set<int>(a.result.selected.begin(), a.result.selected.end()).size(), 30u);
  const MatrixXdR H = identification_jacobians(m, a.poses, StructuralModel::Paper, JacobianMethod::Paper, a.columns);
  EXPECT_NEAR(a.result.index_value, svd_index(H, ObservabilityIndex::OT), 1e-9 * a.result.index_value);
  EXPECT_TRUE(a.result.cycles.empty());
  // The search on the same candidates is far better than the baseline.
  PlanSetup p;
  p.n = 30;
  EXPECT_LT(plan_measurements(m, &cand, p).result.index_value * 2.5, a.result.index_value);
}

// The I index's blocks (plan/design_model.hpp): each configuration's 6 x p block carries the whole
// information of its three whitened reflector points, J_c^T J_c = repeats J9^T J9 with J9 formed
// here independently (exact_sensitivity per configuration, the bundle's point Jacobian, each
// point whitened by the tracker's noise at its place), and the machine-wide SensitivityModel
// equals exact_sensitivity configuration by configuration.
TEST(PlanDesignBlocks, CarryTheWhitenedPointInformationOfEachConfiguration) {
  const Mechanism m;
  DesignModel d;
  d.threads = 1;
  const std::vector<int> errors = design_errors(m, random_grid_poses(m, 60, 1), d);
  ASSERT_GT(errors.size(), 20u);
  const MatrixXdR poses = random_grid_poses(m, 25, 9);
  const MatrixXdR ik = Kinematics(m, ErrorVector::Zero()).ik_batch(poses);
  const MatrixXdR blocks = design_blocks(m, poses, ik, errors, d);
  const int p = 6 + static_cast<int>(errors.size());
  ASSERT_EQ(blocks.cols(), p);
  const SensitivityModel sens(m.nominal(), ErrorVector::Zero(), d.model);
  const Eigen::Isometry3d bt = d.tracker_pose_in_base.inverse();
  for (Eigen::Index i = 0; i < poses.rows(); ++i) {
    Vec6 X;
    X << poses.row(i).transpose(), ik(i, 0);
    const Vec5 q = ik.row(i).tail<5>().transpose();
    const ExactSensitivity s = exact_sensitivity(m.nominal(), ErrorVector::Zero(), X, q, d.model);
    const ExactSensitivity s2 = sens(X, q);
    EXPECT_EQ((s.dtool - s2.dtool).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ((s.dTheta - s2.dTheta).cwiseAbs().maxCoeff(), 0.0);
    const auto J = detail::point_jacobian(s, m.nominal().reflectors, bt);
    Eigen::MatrixXd J9(9, p);
    for (int c = 0; c < p; ++c) J9.col(c) = J.col(c < 6 ? c : 6 + errors[c - 6]);
    for (int k = 0; k < 3; ++k) {
      const Vec3 xt = bt * (s.P + s.R * m.nominal().reflectors.col(k));
      J9.middleRows<3>(3 * k) = d.noise.whitening(xt) * J9.middleRows<3>(3 * k);
    }
    const Eigen::MatrixXd want = d.repeats * J9.transpose() * J9;
    const auto Jc = blocks.middleRows(6 * i, 6);
    const Eigen::MatrixXd got = Jc.transpose() * Jc;
    EXPECT_LT((got - want).norm(), 1e-10 * want.norm()) << "configuration " << i;
  }
}

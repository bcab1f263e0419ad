// The built-in reference mechanism written as a description (data/mechanisms/reference, written by
// scripts/make_reference_urdf.py; docs/reference-description.md): its mobility and home, its FK
// against the built-in joint-axes model over the workspace grid, the 44 errors as generic
// joint-origin errors (the machine with them against the built-in with them), and the identifiable
// counts of its generic errors beside the 44-error model's.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <string>

#include "pdcal/described_identifiability.hpp"
#include "pdcal/kinematics.hpp"

using namespace pdcal;

namespace {

const DescribedModel& reference_model() {
  static const DescribedModel m = load_described("reference");
  return m;
}

Kinematics builtin(const ErrorVector& e) {
  KinematicsOptions o;
  o.model = StructuralModel::JointAxes;
  o.check_limits = false;
  o.threads = 1;
  return Kinematics(Mechanism(), e, o);
}

// The 44 errors of the built-in (engine units) as the description's generic errors: exact, the
// table of docs/reference-description.md.
Eigen::VectorXd generic_errors(const Description& d, const ErrorVector& e) {
  const std::vector<std::string> names = described_error_names(d);
  Eigen::VectorXd v = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(names.size()));
  auto add = [&](const std::string& name, double x) {
    const auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end()) throw Error("no generic error " + name);
    v[it - names.begin()] += x;
  };
  const char* xyz[3] = {".dx_mm", ".dy_mm", ".dz_mm"};
  auto add3 = [&](const std::string& joint, const Vec3& x) {
    for (int k = 0; k < 3; ++k) add(joint + xyz[k], x[k]);
  };
  const Nominal n;
  const int g_idx[5] = {err::g1, err::g2, err::g3, err::g4, err::g5};
  for (int k = 0; k < 5; ++k) add("g" + std::to_string(k + 1) + ".offset_mm", e[g_idx[k]]);
  const int phi_idx[3] = {err::phi1, err::phi2, err::phi3}, b_idx[3] = {err::b1x, err::b2x, err::b3x};
  const int c_idx[3] = {err::c1x, err::c2x, err::c3x};
  const char* b_joint[3] = {"u1_x", "r2", "r3"};
  for (int i = 0; i < 3; ++i) {
    add("rail" + std::to_string(i + 1) + ".drz_deg", e[phi_idx[i]]);
    // b_i in base coordinates, the joint at B_i in the (actual) rail frame
    const Mat3 Rz = rot_xyz(0.0, 0.0, -(n.phi[i] + e[phi_idx[i]]));
    add3(b_joint[i], Rz * Vec3(e.segment<3>(b_idx[i])));
  }
  add3("platform_joint", -Vec3(e.segment<3>(c_idx[0])));  // the platform hangs from C1 by -c1
  add3("anchor2", e.segment<3>(c_idx[1]));
  add3("anchor3", e.segment<3>(c_idx[2]));
  add("u1_c.dz_mm", e[err::l1]);
  for (int k = 0; k < 2; ++k) {
    const std::string s = std::to_string(k + 2);
    const int o = k == 0 ? err::l2 : err::l6;  // l2 l3 l4 l5 (l6 l7 l8 l9)
    add("e" + s + ".dz_mm", e[o]);             // E at l2 from B
    add("d" + s + ".dz_mm", e[o] + e[o + 3]);  // D at l2 + l5 from B
    add("c" + s + "tip.dz_mm", e[o + 1]);      // C at l3 from D
    add("f" + s + ".dz_mm", -e[o + 2]);        // F at l4 beyond D
  }
  add3("tool_joint", e.segment<3>(err::tx));
  // x_model = R0 x_base + p0, so the model frame in the base frame is (R0^T, -R0^T p0)
  const Mat3 R0 = rot_xyz(e[err::a0], e[err::b0], e[err::c0]);
  add3("model_frame", -R0.transpose() * Vec3(e.segment<3>(err::x0)));
  const Vec3 a = euler_xyz(Mat3(R0.transpose()));
  add("model_frame.drx_deg", a[0]);
  add("model_frame.dry_deg", a[1]);
  add("model_frame.drz_deg", a[2]);
  return v;
}

// A seeded subset of the built-in's workspace grid.
MatrixXdR grid_subset(int count, unsigned seed) {
  const MatrixXdR grid = workspace_grid(Mechanism());
  std::mt19937 rng(seed);
  std::uniform_int_distribution<Eigen::Index> pick(0, grid.rows() - 1);
  MatrixXdR out(count, 5);
  for (int i = 0; i < count; ++i) out.row(i) = grid.row(pick(rng));
  return out;
}

struct Agreement {
  double position = 0, angle = 0;  // max |tool pose difference| (mm, rad)
  int failed = 0;
};

// The built-in (joint-axes, errors e) against the description's machine with generic errors v:
// IK of the built-in at each pose, then both FKs of its actuators; the tool poses in {O1'}.
Agreement compare(const ErrorVector& e, const Eigen::VectorXd& v, const MatrixXdR& poses) {
  const Kinematics k = builtin(e);
  const DescribedModel m(apply_described_errors(reference_model().description(), v));
  DescribedData data = m.make_data();
  Agreement a;
  Eigen::VectorXd q = m.home();
  for (Eigen::Index r = 0; r < poses.rows(); ++r) {
    const IkSolution ik = k.ik(poses.row(r).transpose());
    Vec6 X0;
    X0 << poses.row(r).transpose(), ik.gamma;
    const Vec6 tool = k.tool_pose(k.fk(ik.q, &X0).X);
    const DescribedSolve s = m.fk(Eigen::VectorXd(ik.q), q, data);  // seeded at the previous solution
    if (!s.converged) {
      ++a.failed;
      q = m.home();
      continue;
    }
    m.placements(q, data);
    const Vec6 diff = m.tool_pose(data) - tool;
    a.position = std::max(a.position, diff.head<3>().cwiseAbs().maxCoeff());
    a.angle = std::max(a.angle, diff.tail<3>().cwiseAbs().maxCoeff());
  }
  return a;
}

}  // namespace

TEST(ReferenceDescription, MobilityAndHome) {
  const DescribedModel& m = reference_model();
  EXPECT_EQ(m.nv(), 15);
  EXPECT_EQ(m.num_actuators(), 5);
  EXPECT_EQ(m.num_commanded(), 5);
  EXPECT_EQ(m.num_closure_equations(), 12);  // 4 x 3d, rank 10: each sub-loop's out-of-plane row is idle
  for (int a = 0; a < 5; ++a) EXPECT_EQ(actuator_column(m.description(), a), "g" + std::to_string(a + 1) + "_mm");
  // the assembled home is the built-in's home, in its assembly mode
  const Kinematics k = builtin(ErrorVector::Zero());
  const IkSolution ik = k.ik(Mechanism().home());
  EXPECT_LT((m.actuators(m.home()) - Eigen::VectorXd(ik.q)).cwiseAbs().maxCoeff(), 1e-9);
  DescribedData data = m.make_data();
  m.placements(m.home(), data);
  const Vec6 tool = m.tool_pose(data);
  Vec6 X;
  X << Mechanism().home(), ik.gamma;
  EXPECT_LT((tool - k.tool_pose(X)).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(described_errors(m.description()).size(), 27u * 6 + 5);
  EXPECT_EQ(described_error_set(m.description(), "reference44").size(), 44u);
}

TEST(ReferenceDescription, NominalFkIsTheBuiltInJointAxesFk) {
  const Agreement a = compare(ErrorVector::Zero(), Eigen::VectorXd::Zero(27 * 6 + 5), grid_subset(400, 7));
  std::printf("nominal, 400 grid configurations: max |dp| %.3g mm, max |dangle| %.3g rad\n", a.position, a.angle);
  EXPECT_EQ(a.failed, 0);
  EXPECT_LT(a.position, 1e-9);
  EXPECT_LT(a.angle, 1e-9);
}

TEST(ReferenceDescription, EachErrorIsItsGenericErrors) {
  const Description& d = reference_model().description();
  const MatrixXdR poses = grid_subset(8, 3);
  double worst_p = 0, worst_a = 0;
  for (int i = 0; i < kNumErrors; ++i) {
    ErrorVector e = ErrorVector::Zero();
    e[i] = error_table()[i].angle ? 0.02 * kDeg : 0.2;
    const Agreement a = compare(e, generic_errors(d, e), poses);
    EXPECT_EQ(a.failed, 0) << error_table()[i].name;
    EXPECT_LT(a.position, 1e-9) << error_table()[i].name;
    EXPECT_LT(a.angle, 1e-9) << error_table()[i].name;
    worst_p = std::max(worst_p, a.position);
    worst_a = std::max(worst_a, a.angle);
  }
  std::printf("each error alone, 8 configurations: max |dp| %.3g mm, max |dangle| %.3g rad\n", worst_p, worst_a);
}

TEST(ReferenceDescription, RandomErrorsAreTheirGenericErrors) {
  const Description& d = reference_model().description();
  const MatrixXdR poses = grid_subset(150, 11);
  double worst_p = 0, worst_a = 0;
  for (unsigned seed : {1u, 2u, 3u, 4u}) {
    const ErrorVector e = random_errors(seed);
    const Agreement a = compare(e, generic_errors(d, e), poses);
    EXPECT_EQ(a.failed, 0) << seed;
    EXPECT_LT(a.position, 1e-9) << seed;
    EXPECT_LT(a.angle, 1e-9) << seed;
    worst_p = std::max(worst_p, a.position);
    worst_a = std::max(worst_a, a.angle);
  }
  std::printf("random errors (4 seeds), 150 configurations: max |dp| %.3g mm, max |dangle| %.3g rad\n", worst_p,
              worst_a);
}

TEST(ReferenceDescription, IdentifiableCounts) {
  const DescribedModel& m = reference_model();
  DescribedIdentifiabilityOptions o;
  const DescribedIdentifiability full = described_identifiability(m, o);
  o.error_set = "reference44";
  const DescribedIdentifiability r44 = described_identifiability(m, o);
  ModelIdentifiabilityOptions mo;
  mo.model = StructuralModel::JointAxes;
  const ModelIdentifiability builtin44 = model_identifiability(Mechanism(), random_grid_poses(Mechanism(), 60, 1), mo);
  std::printf("identifiable: full %zu of %zu (%zu break the closure), reference44 %zu of %zu, built-in %d of 44\n",
              full.identifiable.size(), full.errors.size(), full.breaks_closure.size(), r44.identifiable.size(),
              r44.errors.size(), builtin44.result.rank);
  for (const auto& red : r44.redundant) std::printf("  reference44 redundant: %s: %s\n", red.name.c_str(), red.reason().c_str());
  const std::vector<int> set44 = described_error_set(m.description(), "reference44");
  const std::vector<std::string> names = described_error_names(m.description());
  std::string beyond, broken;
  for (const std::string& name : full.identifiable)
    if (std::none_of(set44.begin(), set44.end(), [&](int i) { return names[i] == name; })) beyond += " " + name;
  for (const std::string& name : full.breaks_closure) broken += " " + name;
  std::printf("identifiable beyond the 44:%s\nbreak the closure:%s\n", beyond.c_str(), broken.c_str());
  // the 44 errors are an exact reparametrisation of reference44: with the tracker's 6 columns in
  // front, 6 + 24 = the built-in's rank 30 (the base frame's six are among its 44)
  EXPECT_EQ(builtin44.result.rank, 30);
  EXPECT_EQ(r44.errors.size(), 44u);
  EXPECT_EQ(r44.identifiable.size(), 24u);
  EXPECT_EQ(static_cast<int>(r44.identifiable.size()) + 6, builtin44.result.rank);
  EXPECT_EQ(full.identifiable.size(), 42u);
  EXPECT_EQ(full.breaks_closure.size(), 18u);
}

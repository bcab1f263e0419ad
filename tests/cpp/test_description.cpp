// Described mechanisms (pdcal/description.hpp, pdcal/described_kinematics.hpp): the reader's
// errors, one per defect of the issue's list; the shipped descriptions' FK(IK(x)) = x round
// trips; mobility; the joint replacements of the Extended URDF.
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "pdcal/described_kinematics.hpp"

using namespace pdcal;

namespace {

// A planar 2R arm: base -j1-> l1 -j2-> l2 -tip_joint-> tip, 0.3 m links, about z.
std::string arm_urdf(const std::string& j2_type = "revolute", const std::string& j2_axis = "0 0 1",
                     const std::string& extra = "", const std::string& j2_parent = "l1") {
  return R"(<robot name="arm"><link name="base"/><link name="l1"/><link name="l2"/><link name="tip"/>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
  <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
<joint name="j2" type=")" + j2_type + R"("><parent link=")" + j2_parent + R"("/><child link="l2"/>
  <origin xyz="0.3 0 0"/><axis xyz=")" + j2_axis + R"("/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
<joint name="tip_joint" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.3 0 0"/></joint>
)" + extra + "</robot>";
}

std::string arm_yaml(const std::string& pdcal_extra = "", const std::string& mot = "['j1', 'j2']",
                     const std::string& loops = "") {
  return loops + "name_mot: " + mot + R"(
pdcal:
  tool_frame: tip
  commanded: [x, y]
  reflectors: [[0, 0, 0]]
  home: {j1: 0.3, j2: 1.0}
  workspace: {x: [0.2, 0.4, 3], y: [0.1, 0.3, 3]}
)" + pdcal_extra;
}

// The message of the Error the texts give ("" when they give none).
std::string error_of(const std::string& urdf, const std::string& yaml) {
  try {
    DescribedModel m(parse_description(urdf, yaml, "arm.urdf", "arm.yaml"));
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

#define EXPECT_ERROR(urdf, yaml, text) \
  do {                                 \
    const std::string msg = error_of(urdf, yaml); \
    EXPECT_NE(msg.find(text), std::string::npos) << "message: " << msg; \
  } while (0)

// FK(IK(x)) = x over random poses of the workspace box, IK and FK both seeded at home.
double worst_round_trip(const std::string& name, int n, int* failures) {
  DescribedModel m(read_description(resolve_mechanism(name)));
  const Description& d = m.description();
  DescribedData data = m.make_data();
  std::mt19937 rng(7);
  double worst = 0;
  *failures = 0;
  for (int t = 0; t < n; ++t) {
    Eigen::VectorXd x(m.num_commanded());
    for (int i = 0; i < m.num_commanded(); ++i)
      x[i] = std::uniform_real_distribution<double>(d.workspace[i].lo, d.workspace[i].hi)(rng);
    Eigen::VectorXd q = m.home();
    if (!m.ik(x, q, data).converged) { ++*failures; continue; }
    const Eigen::VectorXd a = m.actuators(q);
    q = m.home();
    if (!m.fk(a, q, data).converged) { ++*failures; continue; }
    const Vec6 pose = m.tool_pose(data);
    for (int i = 0; i < m.num_commanded(); ++i) {
      const int c = d.commanded[i];
      worst = std::max(worst, std::abs(pose[c] - x[i]) * (c < 3 ? 1.0 : 1000.0));  // rad as mrad-mm
    }
  }
  return worst;
}

}  // namespace

TEST(Description, ReadsTheArm) {
  Description d = parse_description(arm_urdf(), arm_yaml(), "arm.urdf", "arm.yaml");
  EXPECT_EQ(d.nv, 2);
  EXPECT_EQ(d.actuated.size(), 2u);
  EXPECT_EQ(actuator_column(d, 0), "j1_deg");
  EXPECT_EQ(pose_column(0), "x_mm");
  EXPECT_EQ(pose_column(5), "gamma_deg");
  EXPECT_DOUBLE_EQ(d.workspace[0].hi, 400.0);  // m -> mm
  EXPECT_DOUBLE_EQ(d.home[1], 1.0);
  DescribedModel m(d);
  DescribedData data = m.make_data();
  Eigen::VectorXd q = m.home();
  m.placements(q, data);
  const Vec6 x = m.tool_pose(data);
  EXPECT_NEAR(x[0], 300 * std::cos(0.3) + 300 * std::cos(1.3), 1e-12);
  EXPECT_NEAR(x[1], 300 * std::sin(0.3) + 300 * std::sin(1.3), 1e-12);
}

TEST(Description, BadUrdfs) {
  EXPECT_ERROR("<robot name='x'><link", arm_yaml(), "arm.urdf: not a valid URDF");
  EXPECT_ERROR(arm_urdf("revolute", "0 0 1", "", "nowhere"), arm_yaml(), "parent link [nowhere] of joint [j2] not found");
  EXPECT_ERROR(arm_urdf("revolute", "0 0 1",
                        R"(<joint name="j3" type="fixed"><parent link="base"/><child link="l2"/></joint>)"),
               arm_yaml(), "link 'l2' is the child of two joints");
  EXPECT_ERROR(arm_urdf("screw"), arm_yaml(), "arm.urdf: not a valid URDF");
  EXPECT_ERROR(arm_urdf("floating"), arm_yaml(), "joint 'j2': type floating is not supported");
  EXPECT_ERROR(arm_urdf("revolute", "0 0 0"), arm_yaml(), "joint 'j2': axis is zero or not a number");
  // bytes that are not UTF-8 (a lead byte at the very end made urdfdom's XML reader read past the
  // text: the fuzz target's finding), in either file
  EXPECT_ERROR(arm_urdf() + "\xfe-\xe0", arm_yaml(), "arm.urdf: not a valid URDF: byte ");
  EXPECT_ERROR(arm_urdf() + std::string(1, '\0'), arm_yaml(), "is not UTF-8 text");
  EXPECT_ERROR(arm_urdf(), arm_yaml() + "# \xc3", "arm.yaml: not valid YAML: byte ");
}

TEST(Description, BadClosuresAndPdcalMaps) {
  const std::string u = arm_urdf();
  EXPECT_ERROR(u, arm_yaml("", "['j1', 'j9']"), "arm.yaml: name_mot: actuated joint 'j9' is not a joint of arm.urdf");
  EXPECT_ERROR(u, arm_yaml("", "['j1', 'j2']", "closed_loop: [['tip', 'nowhere']]\ntype: ['3d']\n"),
               "arm.yaml: closed_loop[0]: frame 'nowhere' is no link or joint of arm.urdf");
  EXPECT_ERROR(u, arm_yaml("", "['j1', 'j2']", "closed_loop: [['tip', 'base']]\ntype: ['4d']\n"), "'4d' (expected 6d or 3d)");
  EXPECT_ERROR(u, arm_yaml("", "['j1', 'j2']", "joint_name: ['j2']\njoint_type: ['BALL']\n"),
               "joint_type 'BALL' of joint 'j2' is unknown");
  std::string y = arm_yaml();
  EXPECT_ERROR(u, y.replace(y.find("reflectors: [[0, 0, 0]]"), 23, "reflectors: []"), "pdcal.reflectors: at least one");
  y = arm_yaml();
  EXPECT_ERROR(u, y.replace(y.find("[[0, 0, 0]]"), 11, "[[0, 0, 0], [0.1, 0, 0], [0, 0, 0]]"),
               "pdcal.reflectors[0] and [2] coincide");
  y = arm_yaml();
  EXPECT_ERROR(u, y.replace(y.find("y: [0.1"), 1, "z"), "pdcal.workspace.z: not a commanded coordinate");
  y = arm_yaml();
  EXPECT_ERROR(u, y.replace(y.find("tool_frame: tip"), 15, "tool_frame: hand"), "pdcal.tool_frame: 'hand' is no link");
  EXPECT_ERROR(u, "closed_loop: [[", "arm.yaml: not valid YAML");
}

TEST(Description, KinematicChecks) {
  const std::string u = arm_urdf("revolute", "0 0 1",
                                 R"(<link name="far"/><joint name="f" type="fixed"><parent link="base"/>
<child link="far"/><origin xyz="10 0 0"/></joint>)");
  // a loop that cannot close: the tip cannot reach a point 10 m away
  EXPECT_ERROR(u, arm_yaml("", "['j1']", "closed_loop: [['tip', 'far']]\ntype: ['3d']\n"),
               "arm.yaml: the loops cannot be assembled from the home configuration (pdcal.home): closure residual 9");
  // mobility: two actuated joints, three commanded coordinates
  std::string y = arm_yaml();
  EXPECT_ERROR(arm_urdf(), y.replace(y.find("[x, y]"), 6, "[x, y, gamma]"),
               "mobility mismatch: the closures leave 2 degrees of freedom at home (2 joint velocities, constraint rank 0), "
               "the description has 2 actuated joints (name_mot) and 3 commanded coordinates");
  EXPECT_ERROR(arm_urdf(), arm_yaml("", "['j1']"), "mobility mismatch: the closures leave 2 degrees of freedom");
}

TEST(Description, JointReplacements) {
  auto with = [](const std::string& type) {
    std::string y = arm_yaml("", "['j1']", "joint_name: ['j2']\njoint_type: ['" + type + "']\n");
    return parse_description(arm_urdf(), y.replace(y.find(", j2: 1.0"), 9, ""), "arm.urdf", "arm.yaml");
  };
  Description d = with("UJOINT_XZ");
  ASSERT_EQ(d.nv, 3);
  EXPECT_EQ(d.joints[1].name, "j2_X");
  EXPECT_EQ(d.joints[2].name, "j2_Z");
  EXPECT_EQ(d.joints[2].axis, Vec3::UnitZ());
  EXPECT_EQ(with("SPHERICAL").nv, 4);
  EXPECT_EQ(with("SPHERICAL").joints[1].type, JointType::Spherical);
  EXPECT_EQ(with("FIXED").nv, 1);
}

TEST(Description, ShortNamesAndMobility) {
  EXPECT_NE(resolve_mechanism("hexapod").find("hexapod/hexapod.urdf"), std::string::npos);
  EXPECT_THROW(resolve_mechanism("tricept"), Error);
  DescribedModel hex(read_description(resolve_mechanism("hexapod")));
  EXPECT_EQ(hex.nv(), 21);
  EXPECT_EQ(hex.num_closure_equations(), 15);
  EXPECT_EQ(hex.num_actuators(), 6);
  DescribedModel five(read_description(resolve_mechanism("5bar_linkage")));
  // a planar loop closed by a 6d pair: 6 equations, 3 independent, 5 joints, 2 actuated
  EXPECT_EQ(five.num_closure_equations(), 6);
  EXPECT_EQ(five.nv(), 5);
  EXPECT_EQ(five.num_actuators(), 2);
  DescribedModel ur5(read_description(resolve_mechanism("ur5")));
  EXPECT_EQ(ur5.num_closure_equations(), 0);
  EXPECT_EQ(ur5.num_commanded(), 6);
}

TEST(Description, RoundTripsOnTheShippedDescriptions) {
  for (const std::string name : {"hexapod", "ur5", "5bar_linkage"}) {
    int failures = 0;
    const double worst = worst_round_trip(name, 300, &failures);
    EXPECT_EQ(failures, 0) << name;
    EXPECT_LT(worst, 1e-9) << name;  // mm (angles: rad x 1000)
    std::cout << name << ": FK(IK(x)) - x worst " << worst << " mm over 300 poses\n";
  }
}

// The workspace grid of a description: its size and order; every reachable row's actuators
// give the row's pose back by FK; the status agrees with the actuator limits; the conditioning is
// finite and at least 1.
TEST(DescribedWorkspace, TheArmsGridChecked) {
  // the 2R arm of 0.3 m links, x in [0.2, 0.4] (3), y in [0.1, 0.3] (3), j2 limited to [-3, 1.8] rad
  std::string urdf = arm_urdf();
  const std::string limit = "lower=\"-3\" upper=\"3\"";
  const auto at = urdf.find(limit, urdf.find("name=\"j2\""));
  ASSERT_NE(at, std::string::npos);
  urdf.replace(at, limit.size(), "lower=\"-3\" upper=\"1.8\"");
  DescribedModel m(parse_description(urdf, arm_yaml(), "arm.urdf", "arm.yaml"));
  const Eigen::MatrixXd grid = described_workspace_grid(m);
  ASSERT_EQ(grid.rows(), 9);
  EXPECT_DOUBLE_EQ(grid(0, 0), 200.0);
  EXPECT_DOUBLE_EQ(grid(0, 1), 100.0);
  EXPECT_DOUBLE_EQ(grid(1, 1), 200.0);  // the last coordinate varies fastest
  EXPECT_DOUBLE_EQ(grid(3, 0), 300.0);
  const DescribedWorkspaceCheck w = check_described_workspace(m);
  EXPECT_EQ(w.n, 9);
  EXPECT_EQ(w.reachable + w.failed, 9);
  EXPECT_EQ(w.failed, 0);  // all within the 0.6 m reach
  DescribedData data = m.make_data();
  long long within = 0;
  for (int r = 0; r < 9; ++r) {
    const Eigen::VectorXd act = w.table.row(r).segment(2, 2).transpose();
    Eigen::VectorXd q = m.home();
    ASSERT_TRUE(m.fk(act, q, data).converged);
    const Vec6 pose = m.tool_pose(data);
    EXPECT_NEAR(pose[0], grid(r, 0), 1e-9);
    EXPECT_NEAR(pose[1], grid(r, 1), 1e-9);
    const bool ok = act[1] >= -3 && act[1] <= 1.8 && act[0] >= -3 && act[0] <= 3;
    within += ok;
    EXPECT_EQ(w.table(r, 5), ok ? 0.0 : 1.0) << "row " << r;
    EXPECT_GE(w.table(r, 4), 1.0);
  }
  EXPECT_EQ(w.within_limits, within);
  EXPECT_GT(within, 0);
  EXPECT_LT(within, 9);  // the 1.8 rad limit cuts off the nearest corner (x 0.2, y 0.1: j2 = 2.4 rad)
  EXPECT_GE(w.cond_min, 1.0);
  EXPECT_LE(w.cond_min, w.cond_median);
  EXPECT_LE(w.cond_median, w.cond_max);
  EXPECT_TRUE(w.first_failure.empty());
}

TEST(DescribedWorkspace, UnreachableRowsAreCountedAndNamed) {
  // x = 0.25 m, then 0.9 m: beyond the arm's 0.6 m reach
  std::string far = arm_yaml();
  const std::string axis = "x: [0.2, 0.4, 3]";
  ASSERT_NE(far.find(axis), std::string::npos);
  far.replace(far.find(axis), axis.size(), "x: [0.25, 0.9, 2]");
  DescribedModel m(parse_description(arm_urdf(), far, "arm.urdf", "arm.yaml"));
  const DescribedWorkspaceCheck w = check_described_workspace(m);
  EXPECT_EQ(w.n, 6);
  EXPECT_EQ(w.failed, 3);  // x = 0.9 m at every y
  EXPECT_EQ(w.reachable, 3);
  EXPECT_NE(w.first_failure.find("row 4 (x 900 mm, y 100 mm)"), std::string::npos) << w.first_failure;
  for (int r = 3; r < 6; ++r) {
    EXPECT_EQ(w.table(r, 5), 2.0);
    EXPECT_EQ(w.table(r, 4), 0.0);
    EXPECT_TRUE(w.table.row(r).allFinite());
  }
}

TEST(DescribedWorkspace, TheHexapodsGrid) {
  DescribedModel hex(read_description(resolve_mechanism("hexapod")));
  const DescribedWorkspaceCheck w = check_described_workspace(hex);
  EXPECT_EQ(w.n, 5 * 5 * 5 * 3 * 3 * 3);
  EXPECT_EQ(w.failed, 0);
  EXPECT_EQ(w.singular, 0);
  EXPECT_TRUE(w.table.allFinite());
  EXPECT_TRUE(w.actuator_min.allFinite());
  EXPECT_GT(w.cond_min, 1.0);
}

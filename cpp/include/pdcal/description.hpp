// A mechanism described in the robotics ecosystem's own format: a URDF file (read with urdfdom)
// and, beside it, a YAML file of the same stem (read with yaml-cpp) holding the Extended-URDF keys
// of Gepetto's example-parallel-robots (closed_loop, type, name_mot, joint_name, joint_type) and
// a `pdcal:` map (tool frame, commanded coordinates, reflectors, workspace, limits, home).
// The files are in SI units (m, rad); the description holds engine units (mm, rad).
// docs/mechanisms.md describes the format.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "pdcal/common.hpp"

namespace pdcal {

enum class JointType { Revolute, Prismatic, Fixed, Spherical };

// One joint of the tree: child = parent * origin * motion(q). A URDF universal joint
// (UJOINT_XY, ...) becomes two revolute joints at the same origin, named <joint>_X, <joint>_Y.
struct DescribedJoint {
  std::string name;
  JointType type = JointType::Fixed;
  int parent = -1, child = -1;  // link indices
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // mm
  Vec3 axis = Vec3::UnitZ();    // unit, in the joint frame
  bool limited = false;
  double lo = 0, hi = 0;        // mm or rad
  int dof = -1;                 // first velocity index (-1: fixed); a spherical joint has 3
  int ndof() const { return type == JointType::Fixed ? 0 : type == JointType::Spherical ? 3 : 1; }
};

// A closure: the frames of two links made to coincide, whole (6d) or in position (3d).
struct DescribedClosure {
  std::string frame_a, frame_b;  // as written (link or joint names)
  int link_a = -1, link_b = -1;
  bool six_d = true;
};

// One commanded coordinate's grid axis: count values from lo to hi (mm or rad).
struct DescribedAxis {
  int coordinate = 0;  // 0..5: x y z alpha beta gamma
  double lo = 0, hi = 0;
  int count = 1;
};

// A named subset of the generic errors (pdcal.error_sets, pdcal/described_errors.hpp): its entries as
// written (error names or a joint's group), checked when the description is read.
struct DescribedErrorSet {
  std::string name;
  std::vector<std::string> entries;
};

struct Description {
  std::string name;           // the file's stem
  std::string urdf_path, yaml_path;
  std::string urdf_sha256, yaml_sha256;  // of the two files' texts: a calibration's fingerprint
  std::vector<std::string> links;
  std::vector<DescribedJoint> joints;  // parents before children
  std::vector<DescribedClosure> closures;
  std::vector<int> actuated;           // joint indices, in actuator order (1-DOF joints)
  int tool_link = -1;
  std::string tool_frame;
  std::vector<int> commanded;          // coordinates 0..5, ascending
  std::vector<Vec3> reflectors;        // in the tool frame, mm
  std::vector<DescribedAxis> workspace;
  std::vector<std::array<double, 2>> actuator_limits;  // per actuator; {0, 0}: no limit
  Eigen::VectorXd home;                // per velocity index (a spherical joint: rotation vector)
  std::vector<DescribedErrorSet> error_sets;  // pdcal.error_sets, in the file's order
  int nv = 0;                          // velocity dimension of the tree
};

// The coordinate names x y z alpha beta gamma.
const std::array<const char*, 6>& pose_coordinate_names();
// File column of a commanded coordinate (x_mm ... gamma_deg) and of an actuator (<joint>_mm|_deg).
std::string pose_column(int coordinate);
std::string actuator_column(const Description& d, int actuator);

// Reads a description. closures_path "" takes the YAML file of the URDF's stem beside it.
// Every defect is an Error naming the file and the element.
Description read_description(const std::string& urdf_path, const std::string& closures_path = "");
// The same from texts (for tests and fuzzing); the names are used in messages.
Description parse_description(const std::string& urdf_text, const std::string& yaml_text,
                              const std::string& urdf_name, const std::string& yaml_name);

// A shipped description's short name ("hexapod") or a path: the URDF's path. Short names are
// looked up in $PDCAL_MECHANISMS_DIR, else in the source tree's data/mechanisms.
std::string resolve_mechanism(const std::string& name_or_path);
// Names of the shipped descriptions.
std::vector<std::string> shipped_mechanisms();

}  // namespace pdcal

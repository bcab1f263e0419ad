// The description reader: the URDF through urdfdom, the closures' YAML through yaml-cpp.
#include "pdcal/description.hpp"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>

#include "core/sha256.hpp"
#include "model/description_checks.hpp"

namespace pdcal {

namespace {

// urdfdom reports why a file does not parse through console_bridge: the message is kept here.
class Capture : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR && first.empty()) first = text;
  }
  std::string first;
};

// The first byte that is not part of valid UTF-8 (or a NUL), npos when there is none. TinyXML,
// urdfdom's XML reader, skips a lead byte's whole sequence without looking: a lead byte at the end
// of the text made it read past the text's end (a heap overflow the fuzz target found).
std::size_t invalid_utf8_at(const std::string& s) {
  for (std::size_t i = 0; i < s.size();) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    const std::size_t n = c == 0 ? 0 : c < 0x80 ? 1 : (c >= 0xc2 && c <= 0xdf) ? 2 : (c >= 0xe0 && c <= 0xef) ? 3
                                     : (c >= 0xf0 && c <= 0xf4) ? 4 : 0;
    if (n == 0 || i + n > s.size()) return i;
    for (std::size_t k = 1; k < n; ++k)
      if ((static_cast<unsigned char>(s[i + k]) & 0xc0) != 0x80) return i;
    i += n;
  }
  return std::string::npos;
}

urdf::ModelInterfaceSharedPtr parse_urdf(const std::string& text, const std::string& file) {
  const std::size_t bad = invalid_utf8_at(text);
  if (bad != std::string::npos)
    throw Error(file + ": not a valid URDF: byte " + std::to_string(bad + 1) + " is not UTF-8 text");
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  Capture capture;
  console_bridge::useOutputHandler(&capture);
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(text);
  } catch (const std::exception& e) {
    if (capture.first.empty()) capture.first = e.what();
  }
  console_bridge::restorePreviousOutputHandler();
  if (!model)
    throw Error(file + ": not a valid URDF: " + (capture.first.empty() ? "urdfdom could not parse it" : capture.first));
  return model;
}

Eigen::Isometry3d to_isometry(const urdf::Pose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z).toRotationMatrix();
  T.translation() = 1000.0 * Vec3(p.position.x, p.position.y, p.position.z);
  return T;
}

// A link with two parent joints is a loop that the YAML file must cut (urdfdom keeps the last).
void check_single_parents(const urdf::ModelInterface& m, const std::string& file) {
  std::map<std::string, std::string> parent_of;
  for (const auto& [name, joint] : m.joints_) {
    auto [it, fresh] = parent_of.emplace(joint->child_link_name, name);
    if (!fresh)
      throw Error(file + ": link '" + joint->child_link_name + "' is the child of two joints, '" + it->second +
                  "' and '" + name + "': a cycle not declared as a closure (cut it: keep one joint, and make the two "
                  "frames coincide with a closed_loop pair in the YAML file)");
  }
}

struct Replacement {
  std::map<std::string, std::string> type_of;  // joint -> SPHERICAL, UJOINT_XY, FIXED
};

Replacement read_replacements(const YAML::Node& y, const std::string& file) {
  Replacement r;
  YAML::Node names = y["joint_name"], types = y["joint_type"];
  if (!names && !types) return r;
  if (!names || !types || names.size() != types.size())
    throw Error(file + ": joint_name and joint_type must be lists of the same length");
  for (std::size_t i = 0; i < names.size(); ++i) r.type_of[names[i].as<std::string>()] = types[i].as<std::string>();
  return r;
}

struct Builder {
  Description& d;
  const std::string& urdf_file;
  const std::string& yaml_file;
  std::map<std::string, int> link_index;

  int add_link(const std::string& name) {
    link_index[name] = static_cast<int>(d.links.size());
    d.links.push_back(name);
    return link_index[name];
  }

  void add_joint(DescribedJoint j) {
    j.dof = j.ndof() ? d.nv : -1;
    d.nv += j.ndof();
    d.joints.push_back(std::move(j));
  }

  // One URDF joint, with its replacement from the YAML file.
  void joint(const urdf::Joint& uj, int parent, int child, const std::string& replacement) {
    DescribedJoint j;
    j.name = uj.name;
    j.parent = parent;
    j.child = child;
    j.origin = to_isometry(uj.parent_to_joint_origin_transform);
    j.axis = Vec3(uj.axis.x, uj.axis.y, uj.axis.z);
    if (!replacement.empty()) {
      replaced(j, replacement);
      return;
    }
    switch (uj.type) {
      case urdf::Joint::REVOLUTE: case urdf::Joint::CONTINUOUS: j.type = JointType::Revolute; break;
      case urdf::Joint::PRISMATIC: j.type = JointType::Prismatic; break;
      case urdf::Joint::FIXED: j.type = JointType::Fixed; break;
      default:
        throw Error(urdf_file + ": joint '" + uj.name + "': type " +
                    (uj.type == urdf::Joint::FLOATING ? "floating" : uj.type == urdf::Joint::PLANAR ? "planar" : "unknown") +
                    " is not supported (revolute, continuous, prismatic, fixed; spherical and universal through joint_type)");
    }
    if (j.type != JointType::Fixed) {
      const double n = j.axis.norm();
      if (!std::isfinite(n) || n < 1e-12)
        throw Error(urdf_file + ": joint '" + uj.name + "': axis is zero or not a number");
      j.axis /= n;
    }
    const double scale = j.type == JointType::Prismatic ? 1000.0 : 1.0;
    if (uj.limits && uj.type != urdf::Joint::CONTINUOUS && !(uj.limits->lower == 0 && uj.limits->upper == 0)) {
      j.limited = true;
      j.lo = uj.limits->lower * scale;
      j.hi = uj.limits->upper * scale;
    }
    add_joint(j);
  }

  void replaced(DescribedJoint j, const std::string& type) {
    if (type == "FIXED") {
      j.type = JointType::Fixed;
      add_joint(j);
    } else if (type == "SPHERICAL") {
      j.type = JointType::Spherical;
      add_joint(j);
    } else if (type.size() == 9 && type.rfind("UJOINT_", 0) == 0 && std::string("XYZ").find(type[7]) != std::string::npos &&
               std::string("XYZ").find(type[8]) != std::string::npos && type[7] != type[8]) {
      const int child = j.child;
      DescribedJoint a = j, b = j;
      a.name = j.name + "_" + type[7];
      a.type = b.type = JointType::Revolute;
      a.axis = Vec3::Unit(type[7] - 'X');
      a.child = add_link(j.name + "_" + type[7] + "_link");
      b.name = j.name + "_" + type[8];
      b.axis = Vec3::Unit(type[8] - 'X');
      b.parent = a.child;
      b.child = child;
      b.origin = Eigen::Isometry3d::Identity();
      add_joint(a);
      add_joint(b);
    } else {
      throw Error(yaml_file + ": joint_type '" + type + "' of joint '" + j.name +
                  "' is unknown (expected SPHERICAL, FIXED or UJOINT_XY, UJOINT_YZ, ... )");
    }
  }

  void tree(const urdf::Link& link, const Replacement& rep, std::set<std::string>& used) {
    for (const auto& uj : link.child_joints) {
      auto it = rep.type_of.find(uj->name);
      std::string replacement = it == rep.type_of.end() ? "" : it->second;
      if (!replacement.empty()) used.insert(uj->name);
      const int parent = link_index.at(link.name);
      const int child = add_link(uj->child_link_name);
      joint(*uj, parent, child, replacement);
      urdf::LinkConstSharedPtr next;
      for (const auto& c : link.child_links)
        if (c->name == uj->child_link_name) next = c;
      if (next) tree(*next, rep, used);
    }
  }
};

std::string stem_yaml(const std::string& urdf_path) {
  const auto dot = urdf_path.find_last_of('.');
  const auto slash = urdf_path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return urdf_path + ".yaml";
  return urdf_path.substr(0, dot) + ".yaml";
}

std::string file_stem(const std::string& path) {
  const auto slash = path.find_last_of('/');
  std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  const auto dot = base.find_last_of('.');
  return dot == std::string::npos ? base : base.substr(0, dot);
}

}  // namespace

const std::array<const char*, 6>& pose_coordinate_names() {
  static const std::array<const char*, 6> names{"x", "y", "z", "alpha", "beta", "gamma"};
  return names;
}

std::string pose_column(int coordinate) {
  return std::string(pose_coordinate_names().at(coordinate)) + (coordinate < 3 ? "_mm" : "_deg");
}

std::string actuator_column(const Description& d, int actuator) {
  const DescribedJoint& j = d.joints.at(d.actuated.at(actuator));
  return j.name + (j.type == JointType::Prismatic ? "_mm" : "_deg");
}

Description parse_description(const std::string& urdf_text, const std::string& yaml_text,
                              const std::string& urdf_name, const std::string& yaml_name) {
  auto model = parse_urdf(urdf_text, urdf_name);
  check_single_parents(*model, urdf_name);
  YAML::Node y;
  if (const std::size_t bad = invalid_utf8_at(yaml_text); bad != std::string::npos)
    throw Error(yaml_name + ": not valid YAML: byte " + std::to_string(bad + 1) + " is not UTF-8 text");
  try {
    y = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw Error(yaml_name + ": not valid YAML: " + e.what());
  }
  if (!y.IsMap()) throw Error(yaml_name + ": expected a map with closed_loop, type, name_mot and pdcal");
  Description d;
  d.name = file_stem(urdf_name);
  d.urdf_path = urdf_name;
  d.yaml_path = yaml_name;
  d.urdf_sha256 = sha256_hex(urdf_text);
  d.yaml_sha256 = sha256_hex(yaml_text);
  try {
    Replacement rep = read_replacements(y, yaml_name);
    Builder b{d, urdf_name, yaml_name, {}};
    b.add_link(model->getRoot()->name);
    std::set<std::string> used;
    b.tree(*model->getRoot(), rep, used);
    for (const auto& [name, type] : rep.type_of)
      if (!used.count(name)) throw Error(yaml_name + ": joint_name '" + name + "' is not a joint of " + urdf_name);
    if (d.joints.size() < model->joints_.size())
      throw Error(urdf_name + ": some joints are not reachable from the root link '" + model->getRoot()->name + "'");
    read_closures(d, y, yaml_name);
    read_pdcal_map(d, y, yaml_name);
  } catch (const YAML::Exception& e) {
    throw Error(yaml_name + ": " + e.what());
  }
  check_description(d);
  return d;
}

Description read_description(const std::string& urdf_path, const std::string& closures_path) {
  const std::string yaml_path = closures_path.empty() ? stem_yaml(urdf_path) : closures_path;
  const std::string urdf_text = read_file(urdf_path);
  std::string yaml_text;
  try {
    yaml_text = read_file(yaml_path);
  } catch (const Error& e) {
    if (!closures_path.empty()) throw Error("closures of " + urdf_path + ": " + e.what());
    throw Error(urdf_path + ": no closures file " + yaml_path + " beside it (or give one with --closures)");
  }
  return parse_description(urdf_text, yaml_text, urdf_path, yaml_path);
}

std::vector<std::string> shipped_mechanisms() { return {"hexapod", "ur5", "5bar_linkage", "reference"}; }

std::string resolve_mechanism(const std::string& name_or_path) {
  namespace fs = std::filesystem;
  if (name_or_path.find('/') != std::string::npos || name_or_path.find('.') != std::string::npos) return name_or_path;
  const char* env = std::getenv("PDCAL_MECHANISMS_DIR");
  const fs::path dir = fs::path(env && *env ? env : PDCAL_MECHANISMS_DIR) / name_or_path;
  std::vector<std::string> urdfs;  // a shipped description's folder holds one URDF file
  std::error_code ec;
  if (fs::is_directory(dir, ec))
    for (const auto& e : fs::directory_iterator(dir, ec))
      if (e.path().extension() == ".urdf") urdfs.push_back(e.path().string());
  if (urdfs.size() != 1) {
    std::string names;
    for (const auto& n : shipped_mechanisms()) names += (names.empty() ? "" : ", ") + n;
    throw Error("mechanism: '" + name_or_path + "' is neither a file nor a shipped description (" + names + ")");
  }
  return urdfs[0];
}

}  // namespace pdcal

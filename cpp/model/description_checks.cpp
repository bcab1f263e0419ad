// The description's YAML maps: closures (Gepetto's Extended-URDF keys) and the pdcal: map.
#include "model/description_checks.hpp"

#include <cmath>

#include "pdcal/described_errors.hpp"

namespace pdcal {

namespace {

int joint_index(const Description& d, const std::string& name) {
  for (std::size_t i = 0; i < d.joints.size(); ++i)
    if (d.joints[i].name == name) return static_cast<int>(i);
  return -1;
}

double finite(const YAML::Node& n, const std::string& what, const std::string& file) {
  const double v = n.as<double>();
  if (!std::isfinite(v)) throw Error(file + ": " + what + ": not a finite number");
  return v;
}

int coordinate_index(const std::string& name, const std::string& file, const std::string& where) {
  const auto& names = pose_coordinate_names();
  for (int i = 0; i < 6; ++i)
    if (name == names[i]) return i;
  throw Error(file + ": " + where + ": unknown coordinate '" + name + "' (expected x, y, z, alpha, beta or gamma)");
}

void read_commanded(Description& d, const YAML::Node& p, const std::string& file) {
  const YAML::Node c = p["commanded"];
  if (!c || !c.IsSequence() || c.size() == 0)
    throw Error(file + ": pdcal.commanded: a list of coordinates (x y z alpha beta gamma) is required");
  std::array<bool, 6> seen{};
  for (const auto& n : c) {
    const int k = coordinate_index(n.as<std::string>(), file, "pdcal.commanded");
    if (seen[k]) throw Error(file + ": pdcal.commanded: '" + n.as<std::string>() + "' given twice");
    seen[k] = true;
  }
  for (int k = 0; k < 6; ++k)
    if (seen[k]) d.commanded.push_back(k);
}

void read_reflectors(Description& d, const YAML::Node& p, const std::string& file) {
  const YAML::Node r = p["reflectors"];
  if (!r || !r.IsSequence() || r.size() == 0)
    throw Error(file + ": pdcal.reflectors: at least one reflector position [x, y, z] (m, in the tool frame) is required");
  for (std::size_t k = 0; k < r.size(); ++k) {
    const std::string what = "pdcal.reflectors[" + std::to_string(k) + "]";
    if (!r[k].IsSequence() || r[k].size() != 3) throw Error(file + ": " + what + ": expected [x, y, z]");
    d.reflectors.push_back(1000.0 * Vec3(finite(r[k][0], what, file), finite(r[k][1], what, file), finite(r[k][2], what, file)));
  }
}

void read_workspace(Description& d, const YAML::Node& p, const std::string& file) {
  const YAML::Node w = p["workspace"];
  if (!w || !w.IsMap() || w.size() == 0)
    throw Error(file + ": pdcal.workspace: a map {coordinate: [min, max, count]} is required");
  for (const auto& kv : w) {
    const std::string name = kv.first.as<std::string>();
    const std::string what = "pdcal.workspace." + name;
    DescribedAxis a;
    a.coordinate = coordinate_index(name, file, "pdcal.workspace");
    const YAML::Node& v = kv.second;
    if (!v.IsSequence() || v.size() != 3) throw Error(file + ": " + what + ": expected [min, max, count]");
    const double scale = a.coordinate < 3 ? 1000.0 : 1.0;
    a.lo = scale * finite(v[0], what, file);
    a.hi = scale * finite(v[1], what, file);
    a.count = v[2].as<int>();
    if (a.count < 1 || a.hi < a.lo) throw Error(file + ": " + what + ": expected min <= max and a count >= 1");
    d.workspace.push_back(a);
  }
}

void read_limits_and_home(Description& d, const YAML::Node& p, const std::string& file) {
  d.actuator_limits.assign(d.actuated.size(), {0.0, 0.0});
  for (std::size_t a = 0; a < d.actuated.size(); ++a) {
    const DescribedJoint& j = d.joints[d.actuated[a]];
    if (j.limited) d.actuator_limits[a] = {j.lo, j.hi};
  }
  if (const YAML::Node l = p["actuator_limits"]) {
    for (const auto& kv : l) {
      const std::string name = kv.first.as<std::string>();
      const std::string what = "pdcal.actuator_limits." + name;
      std::size_t a = 0;
      while (a < d.actuated.size() && d.joints[d.actuated[a]].name != name) ++a;
      if (a == d.actuated.size()) throw Error(file + ": " + what + ": not an actuated joint (name_mot)");
      const double s = d.joints[d.actuated[a]].type == JointType::Prismatic ? 1000.0 : 1.0;
      if (!kv.second.IsSequence() || kv.second.size() != 2) throw Error(file + ": " + what + ": expected [min, max]");
      d.actuator_limits[a] = {s * finite(kv.second[0], what, file), s * finite(kv.second[1], what, file)};
    }
  }
  d.home = Eigen::VectorXd::Zero(d.nv);
  if (const YAML::Node h = p["home"]) {
    for (const auto& kv : h) {
      const std::string name = kv.first.as<std::string>();
      const std::string what = "pdcal.home." + name;
      const int ji = joint_index(d, name);
      if (ji < 0 || d.joints[ji].dof < 0) throw Error(file + ": " + what + ": not a moving joint of the description");
      const DescribedJoint& j = d.joints[ji];
      if (j.type == JointType::Spherical) {
        if (!kv.second.IsSequence() || kv.second.size() != 3) throw Error(file + ": " + what + ": expected a rotation vector");
        for (int i = 0; i < 3; ++i) d.home[j.dof + i] = finite(kv.second[i], what, file);
      } else {
        d.home[j.dof] = (j.type == JointType::Prismatic ? 1000.0 : 1.0) * finite(kv.second, what, file);
      }
    }
  }
}

// pdcal.error_sets: {name: [entries]}, each entry an error name or a joint's group
// (pdcal/described_errors.hpp), checked here so that a typo is an error at reading.
void read_error_sets(Description& d, const YAML::Node& p, const std::string& file) {
  const YAML::Node s = p["error_sets"];
  if (!s) return;
  if (!s.IsMap()) throw Error(file + ": pdcal.error_sets: expected a map {name: [error names or <joint>.translation ...]}");
  for (const auto& kv : s) {
    DescribedErrorSet set;
    set.name = kv.first.as<std::string>();
    const std::string what = file + ": pdcal.error_sets." + set.name;
    if (set.name == "full") throw Error(what + ": 'full' is reserved (every error)");
    if (!kv.second.IsSequence() || kv.second.size() == 0) throw Error(what + ": expected a non-empty list");
    for (const auto& e : kv.second) set.entries.push_back(e.as<std::string>());
    expand_error_entries(d, set.entries, what);
    d.error_sets.push_back(set);
  }
}

}  // namespace

int frame_link(const Description& d, const std::string& name) {
  for (std::size_t i = 0; i < d.links.size(); ++i)
    if (d.links[i] == name) return static_cast<int>(i);
  int found = -1;
  for (const auto& j : d.joints)  // a joint's frame; a universal joint's is that of its second half
    if (j.name == name || (j.name.size() == name.size() + 2 && j.name.compare(0, name.size() + 1, name + "_") == 0))
      found = j.child;
  return found;
}

void read_closures(Description& d, const YAML::Node& y, const std::string& file) {
  const YAML::Node loops = y["closed_loop"], types = y["type"], mot = y["name_mot"];
  if (loops) {
    if (!loops.IsSequence() || (types && types.size() != loops.size()))
      throw Error(file + ": closed_loop and type must be lists of the same length");
    for (std::size_t i = 0; i < loops.size(); ++i) {
      const std::string what = "closed_loop[" + std::to_string(i) + "]";
      if (!loops[i].IsSequence() || loops[i].size() != 2) throw Error(file + ": " + what + ": expected a pair of frame names");
      DescribedClosure c;
      c.frame_a = loops[i][0].as<std::string>();
      c.frame_b = loops[i][1].as<std::string>();
      c.link_a = frame_link(d, c.frame_a);
      c.link_b = frame_link(d, c.frame_b);
      for (const auto* f : {&c.frame_a, &c.frame_b})
        if (frame_link(d, *f) < 0) throw Error(file + ": " + what + ": frame '" + *f + "' is no link or joint of " + d.urdf_path);
      const std::string t = types ? types[i].as<std::string>() : "6d";
      if (t != "6d" && t != "3d") throw Error(file + ": type[" + std::to_string(i) + "]: '" + t + "' (expected 6d or 3d)");
      c.six_d = t == "6d";
      d.closures.push_back(c);
    }
  }
  if (!mot || !mot.IsSequence() || mot.size() == 0) throw Error(file + ": name_mot: the list of actuated joints is required");
  for (const auto& n : mot) {
    const std::string name = n.as<std::string>();
    const int ji = joint_index(d, name);
    if (ji < 0) throw Error(file + ": name_mot: actuated joint '" + name + "' is not a joint of " + d.urdf_path);
    if (d.joints[ji].ndof() != 1)
      throw Error(file + ": name_mot: actuated joint '" + name + "' must be revolute, continuous or prismatic");
    d.actuated.push_back(ji);
  }
}

void read_pdcal_map(Description& d, const YAML::Node& y, const std::string& file) {
  const YAML::Node p = y["pdcal"];
  if (!p || !p.IsMap()) throw Error(file + ": the pdcal: map (tool_frame, commanded, reflectors, workspace) is required");
  if (!p["tool_frame"]) throw Error(file + ": pdcal.tool_frame is required");
  d.tool_frame = p["tool_frame"].as<std::string>();
  d.tool_link = frame_link(d, d.tool_frame);
  if (d.tool_link < 0) throw Error(file + ": pdcal.tool_frame: '" + d.tool_frame + "' is no link or joint of " + d.urdf_path);
  read_commanded(d, p, file);
  read_reflectors(d, p, file);
  read_workspace(d, p, file);
  read_limits_and_home(d, p, file);
  read_error_sets(d, p, file);
}

void check_description(const Description& d) {
  for (std::size_t i = 0; i < d.reflectors.size(); ++i)
    for (std::size_t k = i + 1; k < d.reflectors.size(); ++k)
      if ((d.reflectors[i] - d.reflectors[k]).norm() < 1e-6)
        throw Error(d.yaml_path + ": pdcal.reflectors[" + std::to_string(i) + "] and [" + std::to_string(k) + "] coincide");
  for (const auto& a : d.workspace) {
    bool commanded = false;
    for (int c : d.commanded) commanded = commanded || c == a.coordinate;
    if (!commanded)
      throw Error(d.yaml_path + ": pdcal.workspace." + pose_coordinate_names()[a.coordinate] + ": not a commanded coordinate");
  }
}

}  // namespace pdcal

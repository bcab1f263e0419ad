// The generic error model of a described mechanism: names, sets, the true machine, and the
// identification Jacobian through the closures (implicit-function theorem).
#include "pdcal/described_errors.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/decompositions.hpp"
#include "core/json.hpp"
#include "pdcal/rotation.hpp"

namespace pdcal {

namespace {

constexpr const char* kOriginSuffixes[6] = {".dx_mm", ".dy_mm", ".dz_mm", ".drx_deg", ".dry_deg", ".drz_deg"};

// A closure column's part that no passive motion absorbs is "zero" below this, relative to the
// column's own size (1 + its norm: mm per mm, or mm per rad for a rotation about a far point).
constexpr double kClosureGapTolerance = 1e-6;

std::string offset_name(const DescribedJoint& j) {
  return j.name + (j.type == JointType::Prismatic ? ".offset_mm" : ".offset_deg");
}

// Per link: the joint whose child it is (-1 for the root).
std::vector<int> parent_joints(const Description& d) {
  std::vector<int> pj(d.links.size(), -1);
  for (std::size_t ji = 0; ji < d.joints.size(); ++ji) pj[d.joints[ji].child] = static_cast<int>(ji);
  return pj;
}

// Adds sign times d(world point p fixed to `link`)/d(origin errors) to lin (3 x n) and the link's
// angular velocity per error to ang (3 x n, or 0 rows): the 6 virtual joints of every joint origin
// between the root and the link, at the origin frame Tj = parent * origin (the nominal: E = I).
void add_origin_columns(const Description& d, const DescribedData& data, const std::vector<int>& parent_joint,
                        int link, const Vec3& p, Eigen::Ref<Eigen::MatrixXd> lin, Eigen::Ref<Eigen::MatrixXd> ang,
                        double sign) {
  for (int ji = parent_joint[link]; ji >= 0; ji = parent_joint[d.joints[ji].parent]) {
    const DescribedJoint& j = d.joints[ji];
    const Eigen::Isometry3d Tj = data.oMl[j.parent] * j.origin;
    for (int k = 0; k < 3; ++k) {
      const Vec3 a = Tj.linear().col(k);
      lin.col(6 * ji + k) += sign * a;
      lin.col(6 * ji + 3 + k) += sign * a.cross(p - Tj.translation());
      if (ang.rows()) ang.col(6 * ji + 3 + k) += sign * a;
    }
  }
}

}  // namespace

std::vector<DescribedError> described_errors(const Description& d) {
  std::vector<DescribedError> v;
  for (std::size_t ji = 0; ji < d.joints.size(); ++ji)
    for (int k = 0; k < 6; ++k)
      v.push_back({d.joints[ji].name + kOriginSuffixes[k], static_cast<DescribedErrorKind>(k), static_cast<int>(ji), -1,
                   k >= 3});
  for (std::size_t a = 0; a < d.actuated.size(); ++a) {
    const DescribedJoint& j = d.joints[d.actuated[a]];
    v.push_back({offset_name(j), DescribedErrorKind::Offset, d.actuated[a], static_cast<int>(a), j.type != JointType::Prismatic});
  }
  return v;
}

std::vector<std::string> described_error_names(const Description& d) {
  std::vector<std::string> names;
  for (const auto& e : described_errors(d)) names.push_back(e.name);
  return names;
}

std::vector<int> expand_error_entries(const Description& d, const std::vector<std::string>& entries,
                                      const std::string& where) {
  const std::vector<DescribedError> all = described_errors(d);
  std::map<std::string, int> by_name, joint_index, offset_of;
  for (std::size_t i = 0; i < all.size(); ++i) by_name[all[i].name] = static_cast<int>(i);
  for (std::size_t ji = 0; ji < d.joints.size(); ++ji) joint_index[d.joints[ji].name] = static_cast<int>(ji);
  for (std::size_t a = 0; a < d.actuated.size(); ++a)
    offset_of[d.joints[d.actuated[a]].name] = static_cast<int>(6 * d.joints.size() + a);
  std::vector<int> out;
  for (const std::string& e : entries) {
    if (auto it = by_name.find(e); it != by_name.end()) {
      out.push_back(it->second);
      continue;
    }
    const auto dot = e.find_last_of('.');
    const std::string joint = dot == std::string::npos ? e : e.substr(0, dot);
    const std::string group = dot == std::string::npos ? "" : e.substr(dot + 1);
    auto jt = joint_index.find(joint);
    if (jt == joint_index.end())
      throw Error(where + ": '" + e + "': no joint '" + joint + "' in " + d.urdf_path);
    const int base = 6 * jt->second;
    if (group == "translation" || group == "origin")
      for (int k = 0; k < 3; ++k) out.push_back(base + k);
    if (group == "rotation" || group == "origin")
      for (int k = 3; k < 6; ++k) out.push_back(base + k);
    if (group == "offset") {
      auto ot = offset_of.find(joint);
      if (ot == offset_of.end()) throw Error(where + ": '" + e + "': joint '" + joint + "' is not actuated (name_mot): no offset");
      out.push_back(ot->second);
    }
    if (group != "translation" && group != "rotation" && group != "origin" && group != "offset")
      throw Error(where + ": '" + e + "': unknown error (expected <joint>.dx_mm, .dy_mm, .dz_mm, .drx_deg, .dry_deg, " +
                  ".drz_deg, .offset_mm or .offset_deg, or a group <joint>.translation, .rotation, .origin, .offset)");
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<int> described_error_set(const Description& d, const std::string& set) {
  if (set == "full" || set.empty()) {
    std::vector<int> all(6 * d.joints.size() + d.actuated.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    return all;
  }
  std::string known = "full";
  for (const auto& s : d.error_sets) {
    if (s.name == set) return expand_error_entries(d, s.entries, d.yaml_path + ": pdcal.error_sets." + s.name);
    known += ", " + s.name;
  }
  throw Error("error set '" + set + "': not defined for " + d.name + " (" + known + "; pdcal.error_sets in " +
              d.yaml_path + ")");
}

Eigen::VectorXd described_errors_from_json(const Description& d, const std::string& text, const std::string& source) {
  const nlohmann::ordered_json j = parse_json(text, source);
  JsonReader rd;
  rd.source = source;
  if (!j.is_object()) rd.fail("", "expected an object with the key errors");
  rd.only(j, "", {"errors", "format", "mechanism"});
  const nlohmann::ordered_json& e = rd.at(j, "errors", "");
  if (!e.is_object()) rd.fail("errors", "expected an object keyed by error name (" + d.joints.front().name + ".dx_mm, ...)");
  const std::vector<DescribedError> errors = described_errors(d);
  Eigen::VectorXd v = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(errors.size()));
  for (auto it = e.begin(); it != e.end(); ++it) {
    const double x = rd.num(it.value(), "errors." + it.key());
    for (int k : expand_error_entries(d, {it.key()}, source + ": errors")) v[k] = x * (errors[k].angular ? kDeg : 1.0);
  }
  return v;
}

Eigen::VectorXd read_described_errors(const Description& d, const std::string& path) {
  return described_errors_from_json(d, read_file(path), path);
}

std::string described_errors_to_json(const Description& d, const Eigen::VectorXd& values) {
  const std::vector<DescribedError> errors = described_errors(d);
  if (values.size() != static_cast<Eigen::Index>(errors.size()))
    throw Error("errors: expected " + std::to_string(errors.size()) + " values, got " + std::to_string(values.size()));
  nlohmann::ordered_json e = nlohmann::ordered_json::object();
  for (std::size_t i = 0; i < errors.size(); ++i)
    e[errors[i].name] = values[static_cast<Eigen::Index>(i)] / (errors[i].angular ? kDeg : 1.0);
  nlohmann::ordered_json j;
  j["mechanism"] = d.name;
  j["errors"] = e;
  return j.dump(1) + "\n";
}

Description apply_described_errors(const Description& d, const Eigen::VectorXd& values) {
  const std::size_t n = 6 * d.joints.size() + d.actuated.size();
  if (static_cast<std::size_t>(values.size()) != n)
    throw Error("errors of " + d.name + ": expected " + std::to_string(n) + " values, got " + std::to_string(values.size()));
  if (!values.allFinite()) throw Error("errors of " + d.name + ": non-finite value");
  Description t = d;
  for (std::size_t ji = 0; ji < t.joints.size(); ++ji) {
    const auto e = values.segment<6>(6 * ji);
    Eigen::Isometry3d E = Eigen::Isometry3d::Identity();
    E.translate(Vec3(e[0], e[1], e[2]));
    E.rotate(Eigen::AngleAxisd(e[3], Vec3::UnitX()) * Eigen::AngleAxisd(e[4], Vec3::UnitY()) *
             Eigen::AngleAxisd(e[5], Vec3::UnitZ()));
    t.joints[ji].origin = t.joints[ji].origin * E;
  }
  // motion(offset) * motion(a) = motion(a + offset) for a 1-DOF joint: the offset joins the origin
  for (std::size_t a = 0; a < t.actuated.size(); ++a) {
    DescribedJoint& j = t.joints[t.actuated[a]];
    const double off = values[6 * t.joints.size() + a];
    if (j.type == JointType::Prismatic)
      j.origin.translate(j.axis * off);
    else
      j.origin.rotate(Eigen::AngleAxisd(off, j.axis));
  }
  return t;
}

namespace {

// d(outputs)/d(q) and d(outputs)/d(errors) before the closures: the tool pose's 6 rows, then the
// reflectors' 3K rows.
void output_jacobians(const DescribedModel& model, const DescribedData& data, const std::vector<int>& parent_joint,
                      Eigen::MatrixXd& Fq, Eigen::MatrixXd& Fe) {
  const Description& d = model.description();
  const Eigen::Isometry3d& T = data.oMl[d.tool_link];
  const Vec6 x = model.tool_pose(data);
  const Mat3 Einv = euler_rate_matrix<double>(x[3], x[4]).inverse();
  Eigen::MatrixXd wq = Eigen::MatrixXd::Zero(3, model.nv()), we = Eigen::MatrixXd::Zero(3, Fe.cols());
  model.point_jacobian(data, d.tool_link, T.translation(), Fq.topRows(3), wq, 1.0);
  add_origin_columns(d, data, parent_joint, d.tool_link, T.translation(), Fe.topRows(3), we, 1.0);
  Fq.middleRows(3, 3) = Einv * wq;
  Fe.middleRows(3, 3) = Einv * we;
  Eigen::MatrixXd none(0, 0), none_q(0, model.nv());
  for (std::size_t k = 0; k < d.reflectors.size(); ++k) {
    const Vec3 p = T * d.reflectors[k];
    model.point_jacobian(data, d.tool_link, p, Fq.middleRows(6 + 3 * k, 3), none_q, 1.0);
    add_origin_columns(d, data, parent_joint, d.tool_link, p, Fe.middleRows(6 + 3 * k, 3), none, 1.0);
  }
}

// d(closures)/d(errors), with the rows of DescribedModel::closure_jacobian.
void closure_error_columns(const Description& d, const DescribedData& data, const std::vector<int>& parent_joint,
                           Eigen::MatrixXd& Ce) {
  int row = 0;
  for (const auto& c : d.closures) {
    auto lin = Ce.middleRows(row, 3);
    auto ang = Ce.middleRows(row + (c.six_d ? 3 : 0), c.six_d ? 3 : 0);
    add_origin_columns(d, data, parent_joint, c.link_b, data.oMl[c.link_b].translation(), lin, ang, 1.0);
    add_origin_columns(d, data, parent_joint, c.link_a, data.oMl[c.link_a].translation(), lin, ang, -1.0);
    if (c.six_d) ang *= kDescribedRotScale;
    row += c.six_d ? 6 : 3;
  }
}

}  // namespace

DescribedErrorJacobian described_error_jacobian(const DescribedModel& model, const Eigen::VectorXd& q,
                                                DescribedData& data) {
  const Description& d = model.description();
  const int nj = static_cast<int>(d.joints.size()), na = model.num_actuators(), n = 6 * nj + na;
  const int m = model.num_closure_equations(), rows = 6 + 3 * static_cast<int>(d.reflectors.size());
  if (q.size() != model.nv()) throw Error("q: expected " + std::to_string(model.nv()) + " values");
  const std::vector<int> parent_joint = parent_joints(d);
  model.placements(q, data);
  Eigen::MatrixXd Fq = Eigen::MatrixXd::Zero(rows, model.nv()), Fe = Eigen::MatrixXd::Zero(rows, n);
  output_jacobians(model, data, parent_joint, Fq, Fe);
  Eigen::MatrixXd Cq = Eigen::MatrixXd::Zero(m, model.nv()), Ce = Eigen::MatrixXd::Zero(m, n);
  model.closure_jacobian(data, Cq);
  closure_error_columns(d, data, parent_joint, Ce);
  // an offset moves as its joint does: q = a + offset
  for (int a = 0; a < na; ++a) {
    const int dof = d.joints[d.actuated[a]].dof;
    Fe.col(6 * nj + a) = Fq.col(dof);
    Ce.col(6 * nj + a) = Cq.col(dof);
  }
  DescribedErrorJacobian J;
  J.closure_gap = Eigen::VectorXd::Zero(n);
  Eigen::MatrixXd X = Fe;
  const std::vector<int>& passive = model.passive_dofs();
  if (m > 0 && !passive.empty()) {
    Eigen::MatrixXd Cp(m, passive.size()), Fp(rows, passive.size());
    for (std::size_t i = 0; i < passive.size(); ++i) {
      Cp.col(i) = Cq.col(passive[i]);
      Fp.col(i) = Fq.col(passive[i]);
    }
    // the passive joints' least-norm response dqp = -pinv(Cp) Ce keeps the loops closed
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(Cp, Eigen::ComputeThinU | Eigen::ComputeThinV);
    svd.setThreshold(1e-10);
    const Eigen::MatrixXd dqp = -svd.solve(Ce);
    X.noalias() += Fp * dqp;
    J.closure_gap = (Ce + Cp * dqp).colwise().norm().transpose();
  } else if (m > 0) {
    J.closure_gap = Ce.colwise().norm().transpose();
  }
  for (int i = 0; i < n; ++i)
    if (J.closure_gap[i] > kClosureGapTolerance * (1.0 + Ce.col(i).norm())) J.breaks_closure.push_back(i);
  J.tool = X.topRows(6);
  J.points = X.bottomRows(rows - 6);
  return J;
}

DescribedErrorJacobian described_error_jacobian_at(const DescribedModel& model, const Eigen::VectorXd& actuators) {
  if (actuators.size() != model.num_actuators())
    throw Error("actuators: expected " + std::to_string(model.num_actuators()) + " values, got " +
                std::to_string(actuators.size()));
  DescribedData data = model.make_data();
  Eigen::VectorXd q = model.home();
  const DescribedSolve s = model.fk(actuators, q, data);
  if (!s.converged) throw Error("actuators: FK did not converge from home (out of reach, or past a singularity?)");
  return described_error_jacobian(model, q, data);
}

}  // namespace pdcal

#include "app/commands.hpp"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "core/table.hpp"
#include "pdcal/described_kinematics.hpp"

namespace pdcal {

Mechanism load_mechanism(const CommonOptions& o) {
  if (!o.closures.empty())
    throw Error("--closures " + o.closures + ": closures belong to a described mechanism (--mechanism FILE.urdf or a " +
                "shipped name), not to " + (o.mechanism.empty() ? "the embedded reference mechanism" : o.mechanism));
  return o.mechanism.empty() ? Mechanism::reference() : Mechanism::from_file(o.mechanism);
}
ErrorVector load_errors(const CommonOptions& o) { return o.errors.empty() ? ErrorVector::Zero() : read_errors(o.errors); }
Kinematics load_kinematics(const CommonOptions& o, bool check_limits) {
  KinematicsOptions ko;
  ko.model = structural_model_from_string(o.model);
  ko.threads = o.threads;
  ko.check_limits = check_limits;
  return Kinematics(load_mechanism(o), load_errors(o), ko);
}

namespace {
void rethrow_with_source(const std::string& source, const Error& e) {
  std::string m = e.what();
  if (m.rfind(source, 0) == 0) throw e;
  throw Error(source + ": " + m);
}
}  // namespace

void command_ik(const CommonOptions& o, const std::string& in, const std::string& out) {
  if (is_description(o.mechanism)) return command_described_ik(o, in, out);
  Kinematics k = load_kinematics(o);
  Table t = read_table(in);
  MatrixXdR poses = table_columns(t, pose5_columns());
  MatrixXdR res;
  try {
    res = k.ik_batch(poses);
  } catch (const Error& e) {
    rethrow_with_source(in, e);
  }
  std::vector<std::string> cols{"gamma_deg"};
  for (auto& c : q_columns()) cols.push_back(c);
  set_table_columns(&t, cols, res);
  write_table(out, t);
}

void command_fk(const CommonOptions& o, const std::string& in, const std::string& out) {
  if (is_description(o.mechanism)) return command_described_fk(o, in, out);
  Kinematics k = load_kinematics(o);
  Table t = read_table(in);
  MatrixXdR q = table_columns(t, q_columns());
  MatrixXdR X, tool;
  try {
    X = k.fk_batch(q);
    tool = k.tool_pose_batch(X);
  } catch (const Error& e) {
    rethrow_with_source(in, e);
  }
  set_table_columns(&t, pose6_columns(), X);
  set_table_columns(&t, tool6_columns(), tool);
  write_table(out, t);
}

std::string format_workspace_summary(const WorkspaceSummary& s) {
  std::ostringstream o;
  char buf[256];
  o << "workspace grid: " << s.n << " configurations\n";
  o << "  reachable: " << s.reachable << ", within the actuator limits: " << s.within_limits
    << ", failing: " << s.failed << "\n";
  for (int k = 0; k < 5; ++k) {
    std::snprintf(buf, sizeof buf, "  g%d in [%.3f, %.3f] mm\n", k + 1, s.q_min[k], s.q_max[k]);
    o << buf;
  }
  for (int k = 0; k < 2; ++k) {
    std::snprintf(buf, sizeof buf, "  sub-loop angle E-D-F, limb %d: [%.2f, %.2f] deg\n", k + 2,
                  s.subloop_angle_min[k] / kDeg, s.subloop_angle_max[k] / kDeg);
    o << buf;
  }
  std::snprintf(buf, sizeof buf, "  parasitic gamma in [%.4f, %.4f] deg\n", s.gamma_min / kDeg, s.gamma_max / kDeg);
  o << buf;
  std::snprintf(buf, sizeof buf, "  condition number of the 6x6 constraint Jacobian: min %.1f, median %.1f, max %.1f\n",
                s.cond_min, s.cond_median, s.cond_max);
  o << buf;
  if (!s.first_failure.empty()) o << "  first failure: " << s.first_failure << "\n";
  return o.str();
}

std::string command_workspace(const CommonOptions& o, const std::string& out, const std::function<void(double)>& progress) {
  if (is_description(o.mechanism)) return command_described_workspace(o, out);
  Mechanism m = load_mechanism(o);
  WorkspaceCheck wc = check_workspace(m, structural_model_from_string(o.model), o.threads, progress);
  if (!out.empty()) {
    Table t;
    t.source = out;
    std::vector<std::string> cols = pose5_columns();
    cols.push_back("gamma_deg");
    for (auto& c : q_columns()) cols.push_back(c);
    for (auto c : {"edf2_deg", "edf3_deg", "condition", "status"}) cols.push_back(c);
    set_table_columns(&t, cols, wc.table);
    write_table(out, t);
  }
  return format_workspace_summary(wc.summary);
}

// ---- ik and fk on a described mechanism: CSV in, CSV out, file units (mm, degrees) ----

DescribedModel load_described_mechanism(const CommonOptions& o, bool takes_errors) {
  if (!takes_errors && !o.errors.empty()) throw Error("--errors: not yet supported for a described mechanism (" + o.mechanism + ")");
  if (o.model_given)
    throw Error("--model " + o.model + ": the structural model of the reference mechanism's PUU limb; a described "
                "mechanism (" + o.mechanism + ") has its joints from its URDF");
  return load_described(o.mechanism, o.closures);
}

std::vector<std::string> described_pose_columns(const DescribedModel& m) {
  std::vector<std::string> v;
  for (int c : m.description().commanded) v.push_back(pose_column(c));
  return v;
}

std::vector<std::string> described_actuator_columns(const DescribedModel& m) {
  std::vector<std::string> v;
  for (int a = 0; a < m.num_actuators(); ++a) v.push_back(actuator_column(m.description(), a));
  return v;
}

namespace {

void check_converged(const DescribedBatch& b, const std::string& in, const char* what) {
  for (std::size_t i = 0; i < b.converged.size(); ++i)
    if (!b.converged[i])
      throw Error(in + ": row " + std::to_string(i + 1) + ": " + what +
                  " did not converge from home (out of reach, or past a singularity?)");
}

void run(const CommonOptions& o, const std::string& in, const std::string& out, bool forward) {
  const DescribedModel m = load_described_mechanism(o);
  Table t = read_table(in);
  const auto in_cols = forward ? described_actuator_columns(m) : described_pose_columns(m);
  const auto out_cols = forward ? described_pose_columns(m) : described_actuator_columns(m);
  // table_columns and set_table_columns convert the *_deg columns (degrees in the file, radians here)
  const MatrixXdR x = table_columns(t, in_cols);
  const DescribedBatch b = forward ? described_fk(m, x) : described_ik(m, x);
  check_converged(b, in, forward ? "FK" : "IK");
  set_table_columns(&t, out_cols, forward ? MatrixXdR(b.poses) : MatrixXdR(b.actuators));
  write_table(out, t);
}

}  // namespace

bool is_description(const std::string& mechanism) {
  const auto names = shipped_mechanisms();
  return (mechanism.size() > 5 && mechanism.compare(mechanism.size() - 5, 5, ".urdf") == 0) ||
         std::find(names.begin(), names.end(), mechanism) != names.end();
}

std::string command_described_workspace(const CommonOptions& o, const std::string& out) {
  const DescribedModel m = load_described_mechanism(o);
  const DescribedWorkspaceCheck w = check_described_workspace(m);
  const auto pose_cols = described_pose_columns(m), act_cols = described_actuator_columns(m);
  if (!out.empty()) {
    std::vector<std::string> cols = pose_cols;
    cols.insert(cols.end(), act_cols.begin(), act_cols.end());
    cols.push_back("condition");
    cols.push_back("status");
    Table t;
    t.source = out;
    set_table_columns(&t, cols, w.table);  // *_deg columns in degrees
    write_table(out, t);
  }
  std::ostringstream s;
  char buf[256];
  s << "workspace grid of " << m.description().name << ": " << w.n << " configurations\n";
  s << "  reachable: " << w.reachable << ", within the actuator limits: " << w.within_limits
    << ", failing: " << w.failed << ", singular: " << w.singular << "\n";
  for (int a = 0; a < m.num_actuators(); ++a) {
    const bool deg = act_cols[a].compare(act_cols[a].size() - 4, 4, "_deg") == 0;
    const double f = deg ? 1.0 / kDeg : 1.0;
    std::snprintf(buf, sizeof buf, "  %s in [%.3f, %.3f] %s\n", act_cols[a].substr(0, act_cols[a].size() - (deg ? 4 : 3)).c_str(),
                  f * w.actuator_min[a], f * w.actuator_max[a], deg ? "deg" : "mm");
    s << buf;
  }
  std::snprintf(buf, sizeof buf,
                "  condition number of IK's system (closures and commanded coordinates): min %.1f, median %.1f, max %.1f\n",
                w.cond_min, w.cond_median, w.cond_max);
  s << buf;
  if (!w.first_failure.empty()) s << "  first failure: " << w.first_failure << "\n";
  return s.str();
}

void command_described_ik(const CommonOptions& o, const std::string& in, const std::string& out) {
  run(o, in, out, false);
}

void command_described_fk(const CommonOptions& o, const std::string& in, const std::string& out) {
  run(o, in, out, true);
}

}  // namespace pdcal

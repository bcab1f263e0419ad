#include "app/commands.hpp"

#include <cstdio>
#include <sstream>

#include "core/table.hpp"

namespace pdcal {

Mechanism load_mechanism(const CommonOptions& o) {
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

}  // namespace pdcal

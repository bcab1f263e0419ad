// The identification problem: measurements prepared, registered and weighted; the machine
// evaluated at them (calib/problem.hpp).
#include "calib/problem.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/parallel.hpp"
#include "pdcal/identifiability.hpp"

namespace pdcal {
namespace detail {

namespace {

void check_table_finite(const MeasurementTable& t) {
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const MeasurementRow& r = t.rows[i];
    const std::string where = t.source + ":" + (r.line > 0 ? std::to_string(r.line) : "row " + std::to_string(i));
    if (!r.target.allFinite()) throw Error(where + ": target pose is not finite (NaN or inf)");
    if (!r.q.allFinite()) throw Error(where + ": actuator commands are not finite (NaN or inf)");
    for (int k = 0; k < 3; ++k) {  // a reflector is observed (finite) or not (all NaN)
      const auto col = r.points.col(k).array();
      if (!col.isFinite().all() && !col.isNaN().all())
        throw Error(where + ": reflector M" + std::to_string(k + 1) +
                    " is not finite (NaN or inf), or only partly given (a reflector not observed has all three "
                    "coordinates NaN)");
    }
    if (r.set != "identify" && r.set != "verify")
      throw Error(where + ": set '" + r.set + "' is not a set, expected identify or verify");
  }
}

// The raw repeats of each configuration, in repeat order, without those its checks rejected.
// keep_failed: also those (the bundle's outlier rejection judges their points one by one).
void collect_repeats(const MeasurementTable& table, bool keep_failed, Prepared* p) {
  std::map<std::pair<std::string, int>, std::vector<const MeasurementRow*>> groups;
  for (const auto& r : table.rows) {
    groups[{r.set, r.config}].push_back(&r);
    if (r.set == "identify" && r.sigma.array().isFinite().any()) p->point_sigma[{r.config, r.repeat}] = r.sigma;
  }
  for (const ConfigMeasurement& c : p->cm) {
    auto rows = groups[{c.set, c.config}];
    std::stable_sort(rows.begin(), rows.end(),
                     [](const MeasurementRow* a, const MeasurementRow* b) { return a->repeat < b->repeat; });
    std::vector<Mat3> used;
    std::vector<int> ids, lines;
    for (std::size_t k = 0; k < rows.size(); ++k)
      if (keep_failed || k >= c.checks.size() || c.checks[k].ok) {
        used.push_back(rows[k]->points);
        ids.push_back(rows[k]->repeat);
        lines.push_back(rows[k]->line);
      }
    p->repeats.push_back(used);
    p->repeat_ids.push_back(ids);
    p->repeat_lines.push_back(lines);
  }
}

int observed_points(const std::vector<Mat3>& repeats) {
  int n = 0;
  for (const Mat3& r : repeats)
    for (int k = 0; k < 3; ++k) n += r.col(k).allFinite() ? 1 : 0;
  return n;
}

// Moves the configurations without a complete triangle out of p->cm (identify ones to
// p->point_only) and counts what was observed.
void split_partial(Prepared* p) {
  Observations& ob = p->observations;
  std::vector<ConfigMeasurement> keep;
  std::vector<std::vector<Mat3>> keep_rep;
  std::vector<std::vector<int>> keep_ids, keep_lines;
  int n_verify_dropped = 0;
  for (std::size_t i = 0; i < p->cm.size(); ++i) {
    const ConfigMeasurement& c = p->cm[i];
    const bool id = c.set == "identify";
    if (id) {
      ob.rows += static_cast<int>(c.lines.size());
      ob.rows_incomplete += c.n_incomplete;
      ob.points_expected += 3 * static_cast<int>(c.lines.size());
      ob.points_observed += observed_points(p->repeats[i]);
    }
    if (c.n_repeats > 0) {
      keep.push_back(c);
      keep_rep.push_back(p->repeats[i]);
      keep_ids.push_back(p->repeat_ids[i]);
      keep_lines.push_back(p->repeat_lines[i]);
    } else if (id) {
      ++ob.configs_without_triangle;
      p->point_only.push_back(c);
      p->point_only_repeats.push_back(p->repeats[i]);
      p->point_only_ids.push_back(p->repeat_ids[i]);
      p->point_only_lines.push_back(p->repeat_lines[i]);
    } else {
      ++n_verify_dropped;
    }
  }
  p->cm = std::move(keep);
  p->repeats = std::move(keep_rep);
  p->repeat_ids = std::move(keep_ids);
  p->repeat_lines = std::move(keep_lines);
  if (ob.rows_incomplete > 0)
    ob.notes.push_back(std::to_string(ob.rows_incomplete) + " of " + std::to_string(ob.rows) +
                       " identify rows have a reflector not observed (" + std::to_string(ob.points_observed) + " of " +
                       std::to_string(ob.points_expected) + " points observed)");
  if (n_verify_dropped > 0)
    ob.notes.push_back(std::to_string(n_verify_dropped) +
                       " verify configurations left out: no repeat with all three reflectors observed");
}

// Nominal FK of each configuration's commands, its nominal tool pose, and the two sets.
void solve_nominal(const MeasurementTable& table, Prepared* p) {
  KinematicsOptions ko;
  ko.model = p->options->model;
  ko.check_limits = false;
  const Kinematics nom(*p->mechanism, ErrorVector::Zero(), ko);
  for (std::size_t i = 0; i < p->cm.size(); ++i) {
    const ConfigMeasurement& c = p->cm[i];
    Vec6 start;
    start << c.target, 0.0;
    Kinematics::FkResult fk;
    KinStatus st = nom.fk_solve(c.q, &start, &fk);
    if (!st.ok())
      throw Error(table.source + ": " + cfg_name(c.set, c.config) +
                  ": nominal forward kinematics of the commands failed: " + st.message());
    p->X_nom.push_back(fk.X);
    Pose tp;
    Vec6 t6 = nom.tool_pose(fk.X);
    tp.P = t6.head<3>();
    tp.R = rot_xyz(t6[3], t6[4], t6[5]);
    p->nominal_tool.push_back(tp);
    (c.set == "identify" ? p->id : p->ver).push_back(static_cast<int>(i));
  }
}

// Registration (Eq. 39): measured tool positions (tracker) to nominal ones (base).
void register_tracker(const MeasurementTable& table, Prepared* p) {
  const int nid = p->nid();
  Eigen::Matrix3Xd tp(3, nid), bp(3, nid);
  for (int j = 0; j < nid; ++j) {
    tp.col(j) = p->cm[p->id[j]].tool_pose_tracker.translation();
    bp.col(j) = p->nominal_tool[p->id[j]].P;
  }
  Registration reg;
  try {
    reg = register_points(tp, bp);
  } catch (const Error& e) {
    throw Error(table.source + ": registration of the tracker frame to the base frame: " + e.what());
  }
  p->registration_rms_mm = reg.rms_mm;
  p->T = reg.T;
}

// Sigma of the pose rows of configuration c (position, angle), from the tracker noise model.
std::pair<double, double> pose_sigmas(const ConfigMeasurement& c, const Mat3& layout, const TrackerNoise& noise) {
  double dist = 0;
  for (int k = 0; k < 3; ++k) dist += c.mean_points.col(k).norm() / 3.0;
  const double sp = noise.sigma(dist);  // the RMS sigma of a coordinate (the anisotropic model: its mean)
  const double nrep = std::max(1, c.n_repeats);
  return {sp / std::sqrt(3.0 * nrep), triangle_angle_sigma(layout, sp) / std::sqrt(nrep)};
}

// Pose-level data at the nominal machine.
void pose_level_data(Prepared* p) {
  const int nid = p->nid();
  p->Xid.resize(nid);
  p->meas.resize(nid);
  p->sig.resize(nid);
  for (int j = 0; j < nid; ++j) {
    p->Xid[j] = p->X_nom[p->id[j]];
    p->meas[j] = measured_in_base(p->cm[p->id[j]], p->T);
    p->sig[j] = pose_sigmas(p->cm[p->id[j]], p->mechanism->nominal().reflectors, p->options->noise);
  }
  p->order = paper_qr_order();
}

}  // namespace

std::string cfg_name(const std::string& set, int config) { return set + " config " + std::to_string(config); }

Prepared prepare(const Mechanism& m, const MeasurementTable& table, const IdentifyOptions& o) {
  if (table.rows.empty()) throw Error(table.source + ": no measurements");
  check_table_finite(table);
  const Nominal& n = m.nominal();
  check_actuator_limits(table, n.q_lo, n.q_hi);
  Prepared p;
  p.mechanism = &m;
  p.options = &o;
  // The bundle rejecting outliers keeps a repeat failing the triangle check out of the mean
  // pose only: its points enter the bundle, whose rejection finds the bad one.
  const bool point_level = o.method == IdentifyMethod::Bundle && o.reject_outliers;
  p.cm = average_repeats(table, n.reflectors, o.triangle_tolerance_mm, o.drop_bad_triangles || point_level);
  collect_repeats(table, point_level, &p);
  split_partial(&p);
  solve_nominal(table, &p);
  if (p.id.empty()) throw Error(table.source + ": no configurations of set identify");
  register_tracker(table, &p);
  pose_level_data(&p);
  return p;
}

Pose measured_in_base(const ConfigMeasurement& c, const Eigen::Isometry3d& T) {
  const Eigen::Isometry3d b = T * c.tool_pose_tracker;
  Pose ps;
  ps.P = b.translation();
  ps.R = b.linear();
  return ps;
}

Pose model_pose(const Mechanism& m, const ErrorVector& e, const Vec6& X) {
  const Geometry g = make_geometry(m.nominal(), e);
  Pose ps;
  tool_pose_in_base(g, X.data(), &ps.P, &ps.R);
  return ps;
}

PoseErrors make_pose_errors(const Prepared& p) {
  const std::size_t N = p.cm.size();
  PoseErrors pe;
  pe.position_mm.resize(N);
  pe.orientation_deg.resize(N);
  pe.alpha_beta_deg.resize(N);
  for (const auto& c : p.cm) {
    pe.set.push_back(c.set);
    pe.config.push_back(c.config);
  }
  return pe;
}

void pose_error(const Pose& measured, const Pose& model, double* dp, double* dom, double* dab) {
  Vec6 a, b;
  a << measured.P, euler_xyz<double>(measured.R);
  b << model.P, euler_xyz<double>(model.R);
  tool_pose_error(a, b, dp, dom, dab);
}

double triangle_angle_sigma(const Mat3& layout, double sigma_mm) {
  const double side = (layout.col(1) - layout.col(2)).norm();
  return sigma_mm * std::sqrt(2.0) / side;
}

MachineEval try_evaluate_machine(const ErrorVector& e, const Prepared& p, const std::vector<int>& which,
                                 const std::vector<Vec6>& starts, bool sens, int* failed, std::string* why) {
  const IdentifyOptions& o = *p.options;
  KinematicsOptions ko;
  ko.model = o.model;
  ko.check_limits = false;
  const Kinematics k(*p.mechanism, e, ko);
  MachineEval out;
  out.X.resize(which.size());
  if (sens) out.s.resize(which.size());
  std::vector<KinStatus> st(which.size());
  parallel_for(which.size(), o.threads, [&](std::size_t j) {
    const ConfigMeasurement& c = p.cm[which[j]];
    Kinematics::FkResult fk;
    st[j] = k.fk_solve(c.q, &starts[j], &fk);
    if (!st[j].ok()) return;
    out.X[j] = fk.X;
    if (sens) out.s[j] = exact_sensitivity(p.mechanism->nominal(), e, fk.X, c.q, o.model);
  });
  *failed = -1;
  for (std::size_t j = 0; j < which.size(); ++j)
    if (!st[j].ok()) {
      *failed = static_cast<int>(j);
      *why = st[j].message();
      break;
    }
  return out;
}

MachineEval evaluate_machine(const ErrorVector& e, const Prepared& p, const std::vector<int>& which,
                             const std::vector<Vec6>& starts, bool sens, const std::string& what) {
  int failed = -1;
  std::string why;
  MachineEval out = try_evaluate_machine(e, p, which, starts, sens, &failed, &why);
  if (failed >= 0) {
    const ConfigMeasurement& c = p.cm[which[static_cast<std::size_t>(failed)]];
    throw Error(cfg_name(c.set, c.config) + ": forward kinematics of the " + what + " machine failed: " + why);
  }
  return out;
}

}  // namespace detail
}  // namespace pdcal

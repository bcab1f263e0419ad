#include "pdcal/simulation.hpp"

#include "model/grid_sampling.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

namespace pdcal {

// ---- configurations -------------------------------------------------------------------
MatrixXdR random_grid_configurations(const Mechanism& m, int n, std::uint64_t seed) {
  Rng rng(seed, 1);
  return sample_grid(m, n, rng, IndexDraw::Exact);
}

// ---- options ----------------------------------------------------------------------------
std::string to_string(NoiseKind k) {
  switch (k) {
    case NoiseKind::None: return "none";
    case NoiseKind::Pose: return "pose";
    case NoiseKind::Point: return "point";
  }
  return "none";
}
NoiseKind noise_kind_from_string(const std::string& s) {
  if (s == "none") return NoiseKind::None;
  if (s == "pose") return NoiseKind::Pose;
  if (s == "point") return NoiseKind::Point;
  throw Error("noise: unknown kind '" + s + "' (expected none, pose or point)");
}

Eigen::Isometry3d parse_tracker_pose(const std::string& text, const std::string& what) {
  std::vector<double> vals;
  std::stringstream ss(text);
  std::string f;
  while (std::getline(ss, f, ',')) {
    size_t b = f.find_first_not_of(" \t"), e = f.find_last_not_of(" \t");
    std::string t = b == std::string::npos ? std::string() : f.substr(b, e - b + 1);
    char* end = nullptr;
    double v = std::strtod(t.c_str(), &end);
    if (t.empty() || *end != '\0' || !std::isfinite(v))
      throw Error(what + ": '" + t + "' (value " + std::to_string(vals.size() + 1) +
                  ") is not a finite number; expected x_mm,y_mm,z_mm,a_deg,b_deg,c_deg");
    vals.push_back(v);
  }
  if (vals.size() != 6)
    throw Error(what + ": expected 6 comma-separated values x_mm,y_mm,z_mm,a_deg,b_deg,c_deg, got " +
                std::to_string(vals.size()));
  Vec6 v;
  v << vals[0], vals[1], vals[2], vals[3] * kDeg, vals[4] * kDeg, vals[5] * kDeg;
  return pose_from_xyzabc(v);
}

// ---- pose errors --------------------------------------------------------------------------
PoseErrors tool_pose_errors(const MatrixXdR& reached, const MatrixXdR& target, const std::vector<std::string>& set,
                            const std::vector<int>& config) {
  const Eigen::Index n = reached.rows();
  if (reached.cols() != 6 || target.cols() != 6 || target.rows() != n || static_cast<Eigen::Index>(set.size()) != n ||
      static_cast<Eigen::Index>(config.size()) != n)
    throw Error("tool pose errors: expected N x 6 poses and targets and N set/config labels");
  PoseErrors e;
  e.set = set;
  e.config = config;
  e.position_mm.resize(n);
  e.orientation_deg.resize(n);
  e.alpha_beta_deg.resize(n);
  for (Eigen::Index i = 0; i < n; ++i)
    tool_pose_error(reached.row(i).transpose(), target.row(i).transpose(), &e.position_mm[i], &e.orientation_deg[i],
                    &e.alpha_beta_deg[i]);
  return e;
}

// ---- the simulation -----------------------------------------------------------------
namespace {

void check_simulation_inputs(const ErrorVector& errors, const MatrixXdR& identify, const MatrixXdR& verify,
                             const SimulationOptions& o) {
  if (identify.cols() != 5 || verify.cols() != 5)
    throw Error("simulate: targets must be N x 5 (x, y, z, alpha, beta)");
  if (o.repeats < 1 || o.repeats > 100000) throw Error("simulate: repeats must be in 1..100000, got " + std::to_string(o.repeats));
  if (!errors.allFinite()) throw Error("simulate: the errors are not finite");
  if (!(o.pose_sigma_mm >= 0) || !(o.pose_sigma_rad >= 0) || !(o.tracker.a_mm >= 0) || !(o.tracker.b_mm_per_m >= 0) ||
      !std::isfinite(o.pose_sigma_mm) || !std::isfinite(o.pose_sigma_rad) || !std::isfinite(o.tracker.a_mm) ||
      !std::isfinite(o.tracker.b_mm_per_m))
    throw Error("simulate: noise sigmas must be finite and >= 0");
  if (!o.tracker_pose_in_base.matrix().allFinite()) throw Error("simulate: the tracker pose is not finite");
  if (!(o.missing_fraction >= 0 && o.missing_fraction < 1))
    throw Error("simulate: missing fraction must be in [0, 1), got " + format_double(o.missing_fraction));
  if (o.outliers < 0 || !(o.outlier_mm >= 0) || !std::isfinite(o.outlier_mm))
    throw Error("simulate: outliers must be >= 0 and outlier_mm finite and >= 0");
  if (o.seconds_per_config && !(std::isfinite(*o.seconds_per_config) && *o.seconds_per_config >= 0))
    throw Error("simulate: seconds per configuration must be finite and >= 0, got " + format_double(*o.seconds_per_config));
  if (!o.identify_approach.empty() && static_cast<Eigen::Index>(o.identify_approach.size()) != identify.rows())
    throw Error("simulate: identify_approach: expected one entry per identification configuration (" +
                std::to_string(identify.rows()) + "), got " + std::to_string(o.identify_approach.size()));
  for (std::size_t i = 0; i < o.identify_approach.size(); ++i)
    if (o.identify_approach[i] < -1 || o.identify_approach[i] > 1)
      throw Error("simulate: identify_approach[" + std::to_string(i) + "]: expected -1, 0 or +1");
}

KinematicsOptions truth_kinematics_options(const SimulationOptions& o) {
  KinematicsOptions ko;
  ko.model = o.model;
  ko.check_limits = false;  // the commands are checked against the strokes by the nominal IK
  return ko;
}

// The machine of one campaign: the nominal IK gives the commands, the machine with errors
// goes where they take it, the tracker sees its reflectors (with the noise stream).
class CampaignSimulator {
 public:
  CampaignSimulator(const Mechanism& m, const ErrorVector& errors, const SimulationOptions& o)
      : nom_(m.nominal()),
        gn_(make_geometry(nom_, ErrorVector::Zero())),
        truth_(m, errors, truth_kinematics_options(o)),
        base_to_tracker_(o.tracker_pose_in_base.inverse()),
        o_(o),
        rng_(o.seed, 2),
        machine_(m, errors, o.model, o.nongeometric) {}
  // Target i of `set`: commands, reached pose and tool poses (*R: the reached tool
  // orientation); throws Error naming it. Moves the machine (non-geometric errors): call in
  // run order, at the campaign clock t_s.
  TruthPose pose(const char* set, Eigen::Index i, const Vec5& target, double t_s, Mat3* R);
  // Repeat r of the tracker's measurement of a reached pose at time t_s (draws the noise).
  MeasurementRow measure(const TruthPose& tp, const Mat3& R, int r, double t_s);

 private:
  const Nominal& nom_;
  const Geometry gn_;
  const Kinematics truth_;
  const Eigen::Isometry3d base_to_tracker_;
  const SimulationOptions& o_;
  Rng rng_;
  NonGeometricMachine machine_;
};

TruthPose CampaignSimulator::pose(const char* set, Eigen::Index i, const Vec5& target, double t_s, Mat3* R) {
  const std::string what = std::string(set) + " configuration " + std::to_string(i);
  TruthPose tp;
  tp.set = set;
  tp.config = static_cast<int>(i);
  tp.target = target;
  IkSolution ik;
  KinStatus st = ik_solve(gn_, tp.target, o_.model, &ik, o_.check_limits ? &nom_.q_lo : nullptr,
                          o_.check_limits ? &nom_.q_hi : nullptr);
  if (!st.ok()) throw Error("simulate: " + what + ": nominal inverse kinematics: " + st.message());
  tp.q = ik.q;
  Vec6 Xn;
  Xn << tp.target, ik.gamma;
  tp.target_tool = tool_pose6(gn_, Xn);
  std::array<int, 5> ap;
  const bool explicit_approach = std::string(set) == "identify" && i < static_cast<Eigen::Index>(o_.identify_approach.size()) &&
                                 o_.identify_approach[static_cast<std::size_t>(i)] != 0;
  if (explicit_approach) ap.fill(o_.identify_approach[static_cast<std::size_t>(i)]);
  machine_.set_clock_s(t_s);
  const NonGeometricMachine::Move mv = machine_.move(tp.q, explicit_approach ? &ap : nullptr, "simulate: " + what, &Xn);
  tp.X = mv.X;
  tp.approach = mv.approach;
  tp.time_s = mv.time_s;
  Vec3 P;
  tool_pose_in_base(truth_.geometry(), tp.X.data(), &P, R);
  tp.tool << P, euler_xyz(*R);
  return tp;
}

MeasurementRow CampaignSimulator::measure(const TruthPose& tp, const Mat3& R, int r, double t_s) {
  Vec3 Pm = tp.tool.head<3>();
  Mat3 Rm = R;
  if (o_.noise == NoiseKind::Pose) {
    Vec6 tn = tp.tool;
    for (int k = 0; k < 3; ++k) tn[k] += o_.pose_sigma_mm * rng_.normal();
    for (int k = 3; k < 6; ++k) tn[k] += o_.pose_sigma_rad * rng_.normal();
    Pm = tn.head<3>();
    Rm = rot_xyz(tn[3], tn[4], tn[5]);
  }
  MeasurementRow row;
  row.set = tp.set;
  row.config = tp.config;
  row.repeat = r;
  row.target = tp.target;
  row.q = tp.q;
  if (campaign_seconds_per_config(o_) > 0 || o_.seconds_per_repeat > 0) row.time_s = t_s;
  if (o_.nongeometric.any()) row.approach = tp.approach;
  for (int k = 0; k < 3; ++k) {
    Vec3 x = base_to_tracker_ * (Pm + Rm * nom_.reflectors.col(k));
    x += (t_s / 3600.0) * (o_.drift_rotation_rad_per_h.cross(x) + o_.drift_translation_mm_per_h);
    if (o_.noise == NoiseKind::Point) {  // x += L n, L L^T = Sigma(x) (isotropic: sigma * n, as before)
      Vec3 n;
      for (int c = 0; c < 3; ++c) n[c] = rng_.normal();
      x += o_.tracker.sqrt_covariance(x) * n;
    }
    row.points.col(k) = x;
  }
  return row;
}

// Reached against target tool poses of every simulated configuration (noise-free).
PoseErrors errors_before(const std::vector<TruthPose>& poses) {
  const Eigen::Index n = static_cast<Eigen::Index>(poses.size());
  MatrixXdR reached(n, 6), target(n, 6);
  std::vector<std::string> set;
  std::vector<int> config;
  for (Eigen::Index i = 0; i < n; ++i) {
    reached.row(i) = poses[i].tool.transpose();
    target.row(i) = poses[i].target_tool.transpose();
    set.push_back(poses[i].set);
    config.push_back(poses[i].config);
  }
  return tool_pose_errors(reached, target, set, config);
}

// Missing points and gross outliers in the identify rows (SimulationOptions), from stream 3.
void spoil_campaign(const SimulationOptions& o, SimulationResult* res) {
  if (o.missing_fraction <= 0 && o.outliers <= 0) return;
  Rng rng(o.seed, 3);
  std::vector<std::size_t> id_rows;
  for (std::size_t i = 0; i < res->table.rows.size(); ++i)
    if (res->table.rows[i].set == "identify") id_rows.push_back(i);
  const std::uint64_t n_points = 3 * id_rows.size();
  if (o.outliers > 0) {
    if (static_cast<std::uint64_t>(o.outliers) > n_points)
      throw Error("simulate: --outliers " + std::to_string(o.outliers) + " exceeds the identify points");
    for (std::uint64_t idx : distinct_indices(rng, o.outliers, n_points, IndexDraw::Exact)) {
      MeasurementRow& row = res->table.rows[id_rows[idx / 3]];
      Vec3 d(rng.normal(), rng.normal(), rng.normal());
      row.points.col(static_cast<int>(idx % 3)) += o.outlier_mm * d.normalized();
      OutlierPoint op;
      op.config = row.config;
      op.repeat = row.repeat;
      op.reflector = static_cast<int>(idx % 3) + 1;
      res->outliers.push_back(op);
    }
  }
  for (std::size_t i : id_rows)
    for (int k = 0; k < 3; ++k)
      if (o.missing_fraction > 0 && rng.uniform() < o.missing_fraction) {
        res->table.rows[i].points.col(k).setConstant(std::nan(""));
        ++res->n_missing;
      }
}

}  // namespace

SimulationResult simulate_campaign(const Mechanism& m, const ErrorVector& errors, const MatrixXdR& identify,
                                   const MatrixXdR& verify, const SimulationOptions& o) {
  check_simulation_inputs(errors, identify, verify, o);
  CampaignSimulator sim(m, errors, o);
  SimulationResult res;
  res.errors = errors;
  res.options = o;
  res.table.source = "simulation";
  const MatrixXdR* sets[2] = {&identify, &verify};
  const char* names[2] = {"identify", "verify"};
  const int n_run = static_cast<int>(identify.rows() + verify.rows());
  const std::vector<int> checks = drift_check_positions(n_run, o.drift_check_every);
  const double step_s = campaign_seconds_per_config(o);
  double clock_s = 0;
  int run = 0, n_checks = 0;
  // Measures a configuration's repeats at the clock and advances it.
  auto measure = [&](const TruthPose& tp, const Mat3& R) {
    for (int r = 0; r < o.repeats; ++r) res.table.rows.push_back(sim.measure(tp, R, r, clock_s + r * o.seconds_per_repeat));
    clock_s += (o.repeats - 1) * o.seconds_per_repeat + step_s;
  };
  auto drift_check = [&] {
    if (std::find(checks.begin(), checks.end(), run) == checks.end()) return;
    Mat3 R;
    measure(sim.pose("drift", n_checks++, m.home(), clock_s, &R), R);
  };
  for (int s = 0; s < 2; ++s) {
    for (Eigen::Index i = 0; i < sets[s]->rows(); ++i, ++run) {
      drift_check();
      Mat3 R;
      const TruthPose tp = sim.pose(names[s], i, sets[s]->row(i).transpose(), clock_s, &R);
      measure(tp, R);
      res.poses.push_back(tp);
    }
  }
  drift_check();
  res.before = errors_before(res.poses);
  spoil_campaign(o, &res);
  return res;
}

double campaign_seconds_per_config(const SimulationOptions& o) {
  if (o.seconds_per_config) return *o.seconds_per_config;
  return o.nongeometric.seconds_per_config >= 0 ? o.nongeometric.seconds_per_config : 0;
}

std::vector<int> drift_check_positions(int n, int every) {
  if (every < 0) throw Error("drift checks: every must be >= 0 configurations, got " + std::to_string(every));
  std::vector<int> p;
  if (every == 0) return p;
  for (int k = 0; k < n; k += every) p.push_back(k);
  p.push_back(n);
  return p;
}

std::string truth_to_json(const SimulationResult& r) {
  using nlohmann::ordered_json;
  ordered_json j;
  j["structural_model"] = to_string(r.options.model);
  j["seed"] = r.options.seed;
  j["noisy"] = r.options.noise != NoiseKind::None;
  j["noise"] = to_string(r.options.noise);
  j["repeats"] = r.options.repeats;
  j["noise_model"] = ordered_json::parse(tracker_noise_json(r.options.tracker));
  j["n_missing_points"] = r.n_missing;
  ordered_json out = ordered_json::array();
  for (const OutlierPoint& p : r.outliers)
    out.push_back({{"config", p.config}, {"repeat", p.repeat}, {"reflector", p.reflector}});
  j["outliers"] = out;
  if (r.options.drift_check_every > 0 || !r.options.drift_translation_mm_per_h.isZero() ||
      !r.options.drift_rotation_rad_per_h.isZero()) {
    const Vec3& u = r.options.drift_translation_mm_per_h;
    const Vec3& w = r.options.drift_rotation_rad_per_h;
    j["drift"] = {{"translation_mm_per_h", {u.x(), u.y(), u.z()}},
                  {"rotation_rad_per_h", {w.x(), w.y(), w.z()}},
                  {"about", "tracker origin"},
                  {"check_every", r.options.drift_check_every},
                  {"seconds_per_config", campaign_seconds_per_config(r.options)},
                  {"seconds_per_repeat", r.options.seconds_per_repeat}};
  }
  j["errors"] = nlohmann::ordered_json::parse(errors_to_json(r.errors))["errors"];
  ordered_json T = ordered_json::array();
  const Eigen::Matrix4d M = r.options.tracker_pose_in_base.matrix();
  for (int i = 0; i < 4; ++i) {
    ordered_json row = ordered_json::array();
    for (int k = 0; k < 4; ++k) row.push_back(M(i, k));
    T.push_back(row);
  }
  j["tracker_pose_in_base"] = T;
  ordered_json poses = ordered_json::array();
  auto v3 = [](const Vec6& v, int o, double s) {
    return ordered_json::array({v[o] * s, v[o + 1] * s, v[o + 2] * s});
  };
  for (const auto& p : r.poses) {
    ordered_json e;
    e["set"] = p.set;
    e["config"] = p.config;
    e["tool_position_mm"] = v3(p.tool, 0, 1.0);
    e["tool_euler_xyz_deg"] = v3(p.tool, 3, 1.0 / kDeg);
    e["target_tool_position_mm"] = v3(p.target_tool, 0, 1.0);
    e["target_tool_euler_xyz_deg"] = v3(p.target_tool, 3, 1.0 / kDeg);
    if (r.options.nongeometric.any()) {
      e["approach"] = p.approach;
      e["time_s"] = p.time_s;
    }
    poses.push_back(e);
  }
  if (r.options.nongeometric.any())
    j["nongeometric"] = nlohmann::ordered_json::parse(nongeometric_to_json(r.options.nongeometric));
  j["poses"] = poses;
  return j.dump(1) + "\n";
}

}  // namespace pdcal

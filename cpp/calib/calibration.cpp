// The calibration file (JSON, format "pdcal-calibration", version 1), the pose-error metric
// and its statistics.
#include "pdcal/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>


namespace pdcal {

using json = nlohmann::ordered_json;

std::vector<std::string> Calibration::identified_names() const {
  std::vector<std::string> v;
  for (int i = 0; i < kNumErrors; ++i)
    if (identified[i]) v.push_back(error_table()[i].name);
  return v;
}
std::vector<std::string> Calibration::fixed_names() const {
  std::vector<std::string> v;
  for (int i = 0; i < kNumErrors; ++i)
    if (!identified[i]) v.push_back(error_table()[i].name);
  return v;
}

// ---- statistics -----------------------------------------------------------------------------
void tool_pose_error(const Vec6& reached, const Vec6& target, double* dp_mm, double* dom_deg, double* dab_deg) {
  *dp_mm = (reached.head<3>() - target.head<3>()).norm();
  Vec3 d;
  for (int k = 0; k < 3; ++k) d[k] = std::remainder(reached[3 + k] - target[3 + k], 2 * kPi);
  *dom_deg = d.norm() / kDeg;
  *dab_deg = d.head<2>().norm() / kDeg;
}

ErrorStats error_stats(const PoseErrors& e, const std::string& set) {
  ErrorStats s;
  int n = 0;
  for (std::size_t i = 0; i < e.set.size(); ++i) {
    if (!set.empty() && e.set[i] != set) continue;
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    ++n;
    s.mean_position_mm += e.position_mm[k];
    s.mean_orientation_deg += e.orientation_deg[k];
    s.mean_alpha_beta_deg += e.alpha_beta_deg[k];
    s.max_position_mm = std::max(s.max_position_mm, e.position_mm[k]);
    s.max_orientation_deg = std::max(s.max_orientation_deg, e.orientation_deg[k]);
    s.max_alpha_beta_deg = std::max(s.max_alpha_beta_deg, e.alpha_beta_deg[k]);
  }
  if (n > 0) {
    s.mean_position_mm /= n;
    s.mean_orientation_deg /= n;
    s.mean_alpha_beta_deg /= n;
  }
  return s;
}

// ---- the calibration file ------------------------------------------------------------------------
namespace {
double file_scale(int i) { return error_table()[i].angle ? 1.0 / kDeg : 1.0; }

json stats_json(const ErrorStats& s) {
  return json{{"mean_position_mm", s.mean_position_mm},     {"max_position_mm", s.max_position_mm},
              {"mean_orientation_deg", s.mean_orientation_deg}, {"max_orientation_deg", s.max_orientation_deg},
              {"mean_alpha_beta_deg", s.mean_alpha_beta_deg},   {"max_alpha_beta_deg", s.max_alpha_beta_deg}};
}
json pose_errors_json(const PoseErrors& e) {
  json j;
  j["set"] = e.set;
  j["config"] = e.config;
  j["position_mm"] = std::vector<double>(e.position_mm.data(), e.position_mm.data() + e.position_mm.size());
  j["orientation_deg"] =
      std::vector<double>(e.orientation_deg.data(), e.orientation_deg.data() + e.orientation_deg.size());
  j["alpha_beta_deg"] = std::vector<double>(e.alpha_beta_deg.data(), e.alpha_beta_deg.data() + e.alpha_beta_deg.size());
  j["identify"] = stats_json(error_stats(e, "identify"));
  j["verify"] = stats_json(error_stats(e, "verify"));
  return j;
}
json matrix_json(const Eigen::MatrixXd& M) {
  json a = json::array();
  for (Eigen::Index r = 0; r < M.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index c = 0; c < M.cols(); ++c) row.push_back(M(r, c));
    a.push_back(row);
  }
  return a;
}
}  // namespace

std::string calibration_to_json(const Calibration& c) {
  json j;
  j["format"] = "pdcal-calibration";
  j["version"] = c.second_stage.empty() ? 1 : 2;
  j["structural_model"] = to_string(c.model);
  j["method"] = c.method;
  json errs, ident, sd;
  for (int i = 0; i < kNumErrors; ++i) {
    errs[error_key(i)] = c.errors[i] * file_scale(i);
    ident[error_key(i)] = c.identified[i];
    sd[error_key(i)] = c.stddev[i] * file_scale(i);
  }
  j["errors"] = errs;
  j["identified"] = ident;
  j["stddev"] = sd;
  std::vector<std::string> keys;
  Eigen::MatrixXd covf = c.covariance;
  for (std::size_t a = 0; a < c.identified_indices.size(); ++a) {
    keys.push_back(error_key(c.identified_indices[a]));
    for (std::size_t b = 0; b < c.identified_indices.size(); ++b)
      if (static_cast<Eigen::Index>(a) < covf.rows() && static_cast<Eigen::Index>(b) < covf.cols())
        covf(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) *=
            file_scale(c.identified_indices[a]) * file_scale(c.identified_indices[b]);
  }
  j["covariance"] = {{"keys", keys}, {"matrix", matrix_json(covf)}, {"correlation", matrix_json(c.correlation)}};
  j["tracker_to_base"] = matrix_json(c.tracker_to_base.matrix());
  json res;
  res["rank"] = c.rank;
  res["registration_rms_mm"] = c.registration_rms_mm;
  res["rms_point_residual_mm"] = c.rms_point_residual_mm;
  res["n_rejected_repeats"] = c.n_rejected;
  res["point_residuals_mm"] = matrix_json(c.point_residuals_mm);
  res["repeat_spread_mm"] =
      std::vector<double>(c.repeat_spread_mm.data(), c.repeat_spread_mm.data() + c.repeat_spread_mm.size());
  res["before"] = pose_errors_json(c.before);
  res["after"] = pose_errors_json(c.after);
  res["predicted_sd"] = pose_errors_json(c.predicted_sd);
  j["residuals"] = res;
  j["solver"] = {{"method", c.summary.method},         {"iterations", c.summary.iterations},
                 {"initial_cost", c.summary.initial_cost}, {"final_cost", c.summary.final_cost},
                 {"termination", c.summary.termination},   {"converged", c.summary.converged},
                 {"time_s", c.summary.time_s}};
  json prov;
  prov["input_sha256"] = c.input_sha256;
  prov["pdcal_version"] = PDCAL_VERSION;
  prov["options"] = c.options_json.empty() ? json::object() : json::parse(c.options_json);
  j["provenance"] = prov;
  j["mechanism"] = c.mechanism_json.empty() ? json::object() : json::parse(c.mechanism_json);
  if (!c.second_stage.empty()) j["second_stage"] = json::parse(second_stage_to_json(c.second_stage));
  return j.dump(1) + "\n";
}

namespace {
struct Reader {
  std::string source;
  [[noreturn]] void fail(const std::string& key, const std::string& why) const {
    throw Error(source + ": key '" + key + "': " + why);
  }
  const json& at(const json& j, const std::string& name, const std::string& key) const {
    if (!j.is_object()) fail(key, "expected an object");
    auto it = j.find(name);
    if (it == j.end()) fail(key.empty() ? name : key + "." + name, "missing");
    return *it;
  }
  double num(const json& j, const std::string& key) const {
    if (!j.is_number()) fail(key, "expected a number");
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(key, "not a finite number");
    return v;
  }
  Eigen::MatrixXd matrix(const json& j, const std::string& key, Eigen::Index rows = -1, Eigen::Index cols = -1) const {
    if (!j.is_array()) fail(key, "expected an array of rows");
    const Eigen::Index r = static_cast<Eigen::Index>(j.size());
    if (rows >= 0 && r != rows) fail(key, "expected " + std::to_string(rows) + " rows");
    Eigen::Index c = cols;
    if (r > 0) {
      if (!j[0].is_array()) fail(key, "expected an array of rows");
      if (c < 0) c = static_cast<Eigen::Index>(j[0].size());
    }
    if (c < 0) c = 0;
    Eigen::MatrixXd M(r, c);
    for (Eigen::Index a = 0; a < r; ++a) {
      const json& row = j[static_cast<std::size_t>(a)];
      if (!row.is_array() || static_cast<Eigen::Index>(row.size()) != c)
        fail(key, "row " + std::to_string(a) + ": expected " + std::to_string(c) + " numbers");
      for (Eigen::Index b = 0; b < c; ++b)
        M(a, b) = num(row[static_cast<std::size_t>(b)], key + "[" + std::to_string(a) + "][" + std::to_string(b) + "]");
    }
    return M;
  }
  Eigen::VectorXd vec(const json& j, const std::string& key) const {
    if (!j.is_array()) fail(key, "expected an array of numbers");
    Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
    for (std::size_t i = 0; i < j.size(); ++i) v[static_cast<Eigen::Index>(i)] = num(j[i], key + "[" + std::to_string(i) + "]");
    return v;
  }
  PoseErrors pose_errors(const json& j, const std::string& key) const {
    PoseErrors e;
    const json& s = at(j, "set", key);
    const json& c = at(j, "config", key);
    if (!s.is_array()) fail(key + ".set", "expected an array of set names");
    if (!c.is_array()) fail(key + ".config", "expected an array of integers");
    for (const auto& x : s) {
      if (!x.is_string()) fail(key + ".set", "expected set names");
      e.set.push_back(x.get<std::string>());
    }
    for (const auto& x : c) {
      if (!x.is_number_integer()) fail(key + ".config", "expected integers");
      e.config.push_back(x.get<int>());
    }
    e.position_mm = vec(at(j, "position_mm", key), key + ".position_mm");
    e.orientation_deg = vec(at(j, "orientation_deg", key), key + ".orientation_deg");
    e.alpha_beta_deg = vec(at(j, "alpha_beta_deg", key), key + ".alpha_beta_deg");
    const std::size_t n = e.set.size();
    if (e.config.size() != n || static_cast<std::size_t>(e.position_mm.size()) != n ||
        static_cast<std::size_t>(e.orientation_deg.size()) != n || static_cast<std::size_t>(e.alpha_beta_deg.size()) != n)
      fail(key, "arrays of different lengths");
    return e;
  }
};
}  // namespace

namespace {

// format, version, structural_model, method.
void read_head(const Reader& rd, const json& j, Calibration* c) {
  const json& fmtj = rd.at(j, "format", "");
  if (!fmtj.is_string() || fmtj.get<std::string>() != "pdcal-calibration")
    rd.fail("format", "expected \"pdcal-calibration\"");
  const json& ver = rd.at(j, "version", "");
  if (!ver.is_number_integer() || (ver.get<int>() != 1 && ver.get<int>() != 2))
    rd.fail("version", "expected 1 or 2 (the versions this pdcal reads)");
  const json& model = rd.at(j, "structural_model", "");
  if (!model.is_string()) rd.fail("structural_model", "expected a string");
  try {
    c->model = structural_model_from_string(model.get<std::string>());
  } catch (const Error& ex) {
    rd.fail("structural_model", ex.what());
  }
  const json& meth = rd.at(j, "method", "");
  if (!meth.is_string()) rd.fail("method", "expected a string");
  c->method = meth.get<std::string>();
}

// errors, identified, stddev: objects keyed by the 44 error keys.
void read_errors(const Reader& rd, const json& j, Calibration* c) {
  const json& errs = rd.at(j, "errors", "");
  const json& ident = rd.at(j, "identified", "");
  const json& sd = rd.at(j, "stddev", "");
  for (const json* o : {&errs, &ident, &sd}) {
    const std::string nm = o == &errs ? "errors" : o == &ident ? "identified" : "stddev";
    if (!o->is_object()) rd.fail(nm, "expected an object keyed by error (g1_mm, ...)");
    for (auto it = o->begin(); it != o->end(); ++it) {
      bool known = false;
      for (int i = 0; i < kNumErrors; ++i) known = known || error_key(i) == it.key();
      if (!known) rd.fail(nm + "." + it.key(), "not one of the 44 errors");
    }
  }
  for (int i = 0; i < kNumErrors; ++i) {
    const std::string k = error_key(i);
    c->errors[i] = rd.num(rd.at(errs, k, "errors"), "errors." + k) / file_scale(i);
    const json& f = rd.at(ident, k, "identified");
    if (!f.is_boolean()) rd.fail("identified." + k, "expected true or false");
    c->identified[i] = f.get<bool>();
    c->stddev[i] = rd.num(rd.at(sd, k, "stddev"), "stddev." + k) / file_scale(i);
    if (c->stddev[i] < 0) rd.fail("stddev." + k, "must not be negative");
    if (c->identified[i]) c->identified_indices.push_back(i);
  }
}

void read_tracker_to_base(const Reader& rd, const json& j, Calibration* c) {
  const Eigen::MatrixXd T = rd.matrix(rd.at(j, "tracker_to_base", ""), "tracker_to_base", 4, 4);
  const Mat3 R = T.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Mat3::Identity()).norm() > 1e-6 || R.determinant() < 0)
    rd.fail("tracker_to_base", "the upper-left 3x3 block is not a rotation");
  if (std::abs(T(3, 0)) + std::abs(T(3, 1)) + std::abs(T(3, 2)) + std::abs(T(3, 3) - 1) > 1e-12)
    rd.fail("tracker_to_base", "the last row must be 0 0 0 1");
  c->tracker_to_base.matrix() = T;
}

void read_covariance(const Reader& rd, const json& cj, Calibration* c) {
  const std::size_t k = c->identified_indices.size();
  const json& keys = rd.at(cj, "keys", "covariance");
  if (!keys.is_array() || keys.size() != k) rd.fail("covariance.keys", "expected the keys of the identified errors");
  for (std::size_t a = 0; a < k; ++a)
    if (!keys[a].is_string() || keys[a].get<std::string>() != error_key(c->identified_indices[a]))
      rd.fail("covariance.keys", "expected the identified errors in index order");
  const Eigen::Index kk = static_cast<Eigen::Index>(k);
  c->covariance = rd.matrix(rd.at(cj, "matrix", "covariance"), "covariance.matrix", kk, kk);
  for (Eigen::Index a = 0; a < kk; ++a)
    for (Eigen::Index b = 0; b < kk; ++b)
      c->covariance(a, b) /= file_scale(c->identified_indices[a]) * file_scale(c->identified_indices[b]);
  c->correlation = rd.matrix(rd.at(cj, "correlation", "covariance"), "covariance.correlation", kk, kk);
}

// An optional integer r[name] into *v.
void read_int(const Reader& rd, const json& r, const std::string& name, const std::string& key, int* v) {
  if (!r.contains(name)) return;
  if (!r[name].is_number_integer()) rd.fail(key, "expected an integer");
  *v = r[name].get<int>();
}

void read_residuals(const Reader& rd, const json& r, Calibration* c) {
  read_int(rd, r, "rank", "residuals.rank", &c->rank);
  if (r.contains("registration_rms_mm")) c->registration_rms_mm = rd.num(r["registration_rms_mm"], "residuals.registration_rms_mm");
  if (r.contains("rms_point_residual_mm"))
    c->rms_point_residual_mm = rd.num(r["rms_point_residual_mm"], "residuals.rms_point_residual_mm");
  read_int(rd, r, "n_rejected_repeats", "residuals.n_rejected_repeats", &c->n_rejected);
  if (r.contains("point_residuals_mm")) {
    const json& pr = r["point_residuals_mm"];
    c->point_residuals_mm = pr.is_array() && pr.empty() ? Eigen::MatrixXd(0, 3)
                                                       : rd.matrix(pr, "residuals.point_residuals_mm", -1, 3);
  }
  if (r.contains("repeat_spread_mm")) c->repeat_spread_mm = rd.vec(r["repeat_spread_mm"], "residuals.repeat_spread_mm");
  if (r.contains("before")) c->before = rd.pose_errors(r["before"], "residuals.before");
  if (r.contains("after")) c->after = rd.pose_errors(r["after"], "residuals.after");
  if (r.contains("predicted_sd")) c->predicted_sd = rd.pose_errors(r["predicted_sd"], "residuals.predicted_sd");
}

void read_solver(const Reader& rd, const json& s, Calibration* c) {
  if (!s.is_object()) rd.fail("solver", "expected an object");
  if (s.contains("method") && s["method"].is_string()) c->summary.method = s["method"].get<std::string>();
  read_int(rd, s, "iterations", "solver.iterations", &c->summary.iterations);
  if (s.contains("initial_cost")) c->summary.initial_cost = rd.num(s["initial_cost"], "solver.initial_cost");
  if (s.contains("final_cost")) c->summary.final_cost = rd.num(s["final_cost"], "solver.final_cost");
  if (s.contains("termination")) {
    if (!s["termination"].is_string()) rd.fail("solver.termination", "expected a string");
    c->summary.termination = s["termination"].get<std::string>();
  }
  if (s.contains("converged")) {
    if (!s["converged"].is_boolean()) rd.fail("solver.converged", "expected true or false");
    c->summary.converged = s["converged"].get<bool>();
  }
  if (s.contains("time_s")) c->summary.time_s = rd.num(s["time_s"], "solver.time_s");
}

void read_provenance(const Reader& rd, const json& p, Calibration* c) {
  if (p.contains("input_sha256")) {
    if (!p["input_sha256"].is_string()) rd.fail("provenance.input_sha256", "expected a string");
    c->input_sha256 = p["input_sha256"].get<std::string>();
  }
  if (p.contains("options")) c->options_json = p["options"].dump();
}

// The embedded mechanism, checked by parsing it.
void read_mechanism(const Reader& rd, const json& mj, Calibration* c) {
  if (!mj.is_object() || mj.empty()) return;
  c->mechanism_json = mj.dump(2) + "\n";
  try {
    Mechanism::from_json(c->mechanism_json, rd.source + " (key 'mechanism')");
  } catch (const Error& ex) {
    rd.fail("mechanism", ex.what());
  }
}

}  // namespace

Calibration calibration_from_json(const std::string& text, const std::string& source) {
  json j;
  try {
    j = json::parse(text);
  } catch (const std::exception& ex) {
    throw Error(source + ": not valid JSON: " + ex.what());
  }
  Reader rd{source};
  if (!j.is_object()) throw Error(source + ": expected a JSON object (a pdcal calibration)");
  Calibration c;
  read_head(rd, j, &c);
  read_errors(rd, j, &c);
  read_tracker_to_base(rd, j, &c);
  if (j.contains("covariance")) read_covariance(rd, j["covariance"], &c);
  if (j.contains("residuals")) read_residuals(rd, j["residuals"], &c);
  if (j.contains("solver")) read_solver(rd, j["solver"], &c);
  if (j.contains("provenance")) read_provenance(rd, j["provenance"], &c);
  if (j.contains("mechanism")) read_mechanism(rd, j["mechanism"], &c);
  if (j.contains("second_stage")) {
    if (j["version"].get<int>() < 2) rd.fail("second_stage", "needs version 2");
    c.second_stage = second_stage_from_json(j["second_stage"].dump(), source);
  }
  return c;
}

Calibration read_calibration(const std::string& path) { return calibration_from_json(read_file(path), path); }

}  // namespace pdcal

// The calibration file of a described mechanism (JSON, format "pdcal-described-calibration",
// version 1): pdcal/described_calibration.hpp.
#include "pdcal/described_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "core/json.hpp"
#include "pdcal/described_errors.hpp"
#include "pdcal/described_second_stage.hpp"
#include "pdcal/rotation.hpp"

namespace pdcal {

using json = nlohmann::ordered_json;

namespace {

constexpr const char* kFormat = "pdcal-described-calibration";

// File units from engine units: the names carry them (<joint>.drx_deg, <joint>.offset_mm).
double file_scale(const std::string& name) {
  return name.size() > 4 && name.compare(name.size() - 4, 4, "_deg") == 0 ? 1.0 / kDeg : 1.0;
}

json stats_json(const DescribedErrorStats& s) {
  return {{"n", s.n}, {"mean_position_mm", s.mean_position_mm}, {"max_position_mm", s.max_position_mm},
          {"mean_orientation_deg", s.mean_orientation_deg}, {"max_orientation_deg", s.max_orientation_deg}};
}

// The tracker pose's covariance in file units (x y z mm, rx ry rz deg).
Eigen::Matrix<double, 6, 6> tracker_scale() {
  Eigen::Matrix<double, 6, 1> f;
  f << 1, 1, 1, 1 / kDeg, 1 / kDeg, 1 / kDeg;
  return f.asDiagonal();
}

struct Reader : JsonReader {
  std::string str(const json& j, const std::string& key) const {
    if (!j.is_string()) fail(key, "expected a string");
    return j.get<std::string>();
  }
  DescribedErrorStats stats(const json& j, const std::string& key) const {
    only(j, key, {"n", "mean_position_mm", "max_position_mm", "mean_orientation_deg", "max_orientation_deg"});
    DescribedErrorStats s;
    s.n = static_cast<int>(num(at(j, "n", key), child(key, "n"), 0, 1e9));
    s.mean_position_mm = num(at(j, "mean_position_mm", key), child(key, "mean_position_mm"), 0, 1e12);
    s.max_position_mm = num(at(j, "max_position_mm", key), child(key, "max_position_mm"), 0, 1e12);
    s.mean_orientation_deg = num(at(j, "mean_orientation_deg", key), child(key, "mean_orientation_deg"), 0, 1e12);
    s.max_orientation_deg = num(at(j, "max_orientation_deg", key), child(key, "max_orientation_deg"), 0, 1e12);
    return s;
  }
};

void read_errors(const Reader& rd, const json& j, DescribedCalibration* c) {
  const json& errs = rd.at(j, "errors", "");
  if (!errs.is_object() || errs.empty()) rd.fail("errors", "expected an object keyed by error name (<joint>.dx_mm, ...)");
  const auto n = static_cast<Eigen::Index>(errs.size());
  c->errors.resize(n);
  c->stddev.setZero(n);
  c->identified.assign(static_cast<std::size_t>(n), 0);
  Eigen::Index i = 0;
  for (auto it = errs.begin(); it != errs.end(); ++it, ++i) {
    c->error_names.push_back(it.key());
    c->errors[i] = rd.num(it.value(), "errors." + it.key()) / file_scale(it.key());
  }
  const json& ident = rd.at(j, "identified", "");
  if (!ident.is_array()) rd.fail("identified", "expected an array of error names");
  std::vector<int> order;
  for (std::size_t a = 0; a < ident.size(); ++a) {
    const std::string name = rd.str(ident[a], JsonReader::item("identified", a));
    Eigen::Index k = 0;
    while (k < n && c->error_names[static_cast<std::size_t>(k)] != name) ++k;
    if (k == n) rd.fail(JsonReader::item("identified", a), "'" + name + "' is not one of the errors");
    if (c->identified[static_cast<std::size_t>(k)]) rd.fail(JsonReader::item("identified", a), "'" + name + "' given twice");
    c->identified[static_cast<std::size_t>(k)] = 1;
    order.push_back(static_cast<int>(k));
  }
  for (std::size_t a = 1; a < order.size(); ++a)
    if (order[a] < order[a - 1]) rd.fail("identified", "expected the names in the order of errors");
  const json& sd = rd.at(j, "stddev", "");
  if (sd.is_null()) return;
  if (!sd.is_object()) rd.fail("stddev", "expected an object keyed by identified error, or null");
  for (auto it = sd.begin(); it != sd.end(); ++it) {
    Eigen::Index k = 0;
    while (k < n && c->error_names[static_cast<std::size_t>(k)] != it.key()) ++k;
    if (k == n || !c->identified[static_cast<std::size_t>(k)])
      rd.fail("stddev." + it.key(), "not an identified error");
    c->stddev[k] = rd.num(it.value(), "stddev." + it.key(), 0, 1e12) / file_scale(it.key());
  }
}

void read_covariance(const Reader& rd, const json& j, DescribedCalibration* c) {
  const json& cj = rd.at(j, "covariance", "");
  if (cj.is_null()) return;
  const std::vector<std::string> ids = c->identified_names();
  const auto k = static_cast<Eigen::Index>(ids.size());
  c->covariance = rd.matrix(cj, "covariance", k, k);
  for (Eigen::Index a = 0; a < k; ++a)
    for (Eigen::Index b = 0; b < k; ++b)
      c->covariance(a, b) /= file_scale(ids[static_cast<std::size_t>(a)]) * file_scale(ids[static_cast<std::size_t>(b)]);
  if ((c->covariance - c->covariance.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (1 + c->covariance.cwiseAbs().maxCoeff()))
    rd.fail("covariance", "not symmetric");
}

}  // namespace

void described_pose_error(const Description& d, const Eigen::VectorXd& reached, const Eigen::VectorXd& target,
                          double* dp_mm, double* dom_deg) {
  double p2 = 0, a2 = 0;
  for (std::size_t i = 0; i < d.commanded.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    const double e = reached[k] - target[k];
    if (d.commanded[i] < 3)
      p2 += e * e;
    else
      a2 += wrap_angle(e) * wrap_angle(e);
  }
  *dp_mm = std::sqrt(p2);
  *dom_deg = std::sqrt(a2) / kDeg;
}

DescribedErrorStats described_error_stats(const std::vector<double>& dp_mm, const std::vector<double>& dom_deg) {
  DescribedErrorStats s;
  s.n = static_cast<int>(dp_mm.size());
  for (std::size_t i = 0; i < dp_mm.size(); ++i) {
    s.mean_position_mm += dp_mm[i] / s.n;
    s.max_position_mm = std::max(s.max_position_mm, dp_mm[i]);
    s.mean_orientation_deg += dom_deg[i] / s.n;
    s.max_orientation_deg = std::max(s.max_orientation_deg, dom_deg[i]);
  }
  return s;
}

DescriptionFingerprint description_fingerprint(const Description& d) { return {d.name, d.urdf_sha256, d.yaml_sha256}; }

std::string describe_fingerprint(const DescriptionFingerprint& f) {
  return f.name + " (urdf sha256 " + f.urdf_sha256.substr(0, 12) + "..., yaml sha256 " + f.yaml_sha256.substr(0, 12) +
         "...)";
}

std::vector<std::string> DescribedCalibration::identified_names() const {
  std::vector<std::string> v;
  for (std::size_t i = 0; i < error_names.size() && i < identified.size(); ++i)
    if (identified[i]) v.push_back(error_names[i]);
  return v;
}

std::string described_calibration_to_json(const DescribedCalibration& c) {
  json j;
  j["format"] = kFormat;
  j["version"] = 1;
  j["mechanism"] = {{"name", c.mechanism.name}, {"urdf_sha256", c.mechanism.urdf_sha256},
                    {"yaml_sha256", c.mechanism.yaml_sha256}};
  j["method"] = c.method;
  j["error_set"] = c.error_set;
  json errs = json::object(), sd = json::object();
  std::vector<std::string> ids;
  for (std::size_t i = 0; i < c.error_names.size(); ++i) {
    const std::string& n = c.error_names[i];
    errs[n] = c.errors[static_cast<Eigen::Index>(i)] * file_scale(n);
    if (c.identified[i]) {
      ids.push_back(n);
      sd[n] = c.stddev[static_cast<Eigen::Index>(i)] * file_scale(n);
    }
  }
  j["errors"] = errs;
  j["identified"] = ids;
  const bool have_cov = c.covariance.size() > 0;
  j["stddev"] = have_cov ? sd : json(nullptr);
  if (have_cov) {
    Eigen::MatrixXd f = c.covariance;
    for (Eigen::Index a = 0; a < f.rows(); ++a)
      for (Eigen::Index b = 0; b < f.cols(); ++b)
        f(a, b) *= file_scale(ids[static_cast<std::size_t>(a)]) * file_scale(ids[static_cast<std::size_t>(b)]);
    j["covariance"] = matrix_json(f);
  } else {
    j["covariance"] = nullptr;
  }
  j["tracker_to_base"] = matrix_json(c.tracker_to_base.matrix());
  j["tracker_covariance"] = matrix_json(tracker_scale() * c.tracker_covariance * tracker_scale());
  j["noise_model"] = c.noise_model_json.empty() ? json(nullptr) : parse_json(c.noise_model_json, "noise model");
  j["residuals"] = {{"rms_point_mm", c.rms_point_residual_mm}, {"points", c.n_points},
                    {"rejected_points", c.n_rejected_points}};
  j["verification"] = {{"identify_before", stats_json(c.identify_before)}, {"identify_after", stats_json(c.identify_after)},
                       {"verify_before", stats_json(c.verify_before)}, {"verify_after", stats_json(c.verify_after)},
                       {"predicted_verify_position_mm", c.predicted_verify_position_mm}};
  if (c.drift_estimated) {
    const auto v3 = [](const Vec3& v) { return std::vector<double>{v.x(), v.y(), v.z()}; };
    j["drift"] = {{"translation_mm_per_h", v3(c.drift_translation_mm_per_h)},
                  {"rotation_rad_per_h", v3(c.drift_rotation_rad_per_h)},
                  {"max_displacement_mm", c.drift_max_displacement_mm}, {"warning", c.drift_warning}};
  }
  j["solver"] = {{"iterations", c.iterations}, {"converged", c.converged}};
  j["provenance"] = {{"input_sha256", c.input_sha256},
                     {"options", c.options_json.empty() ? json::object() : parse_json(c.options_json, "options")},
                     {"pdcal_version", PDCAL_VERSION}};
  j["warnings"] = c.warnings;
  if (!c.second_stage.empty()) j["second_stage"] = json::parse(described_second_stage_to_json(c.second_stage));
  return j.dump(1) + "\n";
}

bool is_described_calibration(const std::string& text) {
  const std::size_t at = text.find("\"format\"");
  return at != std::string::npos && text.find(kFormat, at) != std::string::npos &&
         text.find(kFormat, at) < at + 40;
}

DescribedCalibration described_calibration_from_json(const std::string& text, const std::string& source) {
  const json j = parse_json(text, source);
  Reader rd;
  rd.source = source;
  if (!j.is_object()) rd.fail("", "expected a JSON object");
  rd.only(j, "", {"format", "version", "mechanism", "method", "error_set", "errors", "identified", "stddev",
                  "covariance", "tracker_to_base", "tracker_covariance", "noise_model", "residuals", "verification",
                  "drift", "solver", "provenance", "warnings", "second_stage"});
  if (rd.str(rd.at(j, "format", ""), "format") != kFormat)
    rd.fail("format", std::string("expected \"") + kFormat + "\" (a calibration of the reference mechanism is read "
            "with --mechanism's reference kind)");
  if (rd.num(rd.at(j, "version", ""), "version") != 1) rd.fail("version", "expected 1");
  DescribedCalibration c;
  const json& m = rd.at(j, "mechanism", "");
  rd.only(m, "mechanism", {"name", "urdf_sha256", "yaml_sha256"});
  c.mechanism.name = rd.str(rd.at(m, "name", "mechanism"), "mechanism.name");
  c.mechanism.urdf_sha256 = rd.str(rd.at(m, "urdf_sha256", "mechanism"), "mechanism.urdf_sha256");
  c.mechanism.yaml_sha256 = rd.str(rd.at(m, "yaml_sha256", "mechanism"), "mechanism.yaml_sha256");
  c.method = rd.str(rd.at(j, "method", ""), "method");
  c.error_set = rd.str(rd.at(j, "error_set", ""), "error_set");
  read_errors(rd, j, &c);
  read_covariance(rd, j, &c);
  c.tracker_to_base = rd.rigid_transform(rd.at(j, "tracker_to_base", ""), "tracker_to_base");
  c.tracker_covariance = tracker_scale().inverse() * rd.matrix(rd.at(j, "tracker_covariance", ""), "tracker_covariance", 6, 6) *
                         tracker_scale().inverse();
  if (j.contains("noise_model") && !j["noise_model"].is_null()) c.noise_model_json = j["noise_model"].dump();
  if (j.contains("residuals")) {
    const json& r = j["residuals"];
    rd.only(r, "residuals", {"rms_point_mm", "points", "rejected_points"});
    c.rms_point_residual_mm = rd.num(rd.at(r, "rms_point_mm", "residuals"), "residuals.rms_point_mm", 0, 1e12);
    c.n_points = static_cast<int>(rd.num(rd.at(r, "points", "residuals"), "residuals.points", 0, 1e9));
    c.n_rejected_points = static_cast<int>(rd.num(rd.at(r, "rejected_points", "residuals"), "residuals.rejected_points", 0, 1e9));
  }
  if (j.contains("verification")) {
    const json& v = j["verification"];
    rd.only(v, "verification", {"identify_before", "identify_after", "verify_before", "verify_after",
                                "predicted_verify_position_mm"});
    c.identify_before = rd.stats(rd.at(v, "identify_before", "verification"), "verification.identify_before");
    c.identify_after = rd.stats(rd.at(v, "identify_after", "verification"), "verification.identify_after");
    c.verify_before = rd.stats(rd.at(v, "verify_before", "verification"), "verification.verify_before");
    c.verify_after = rd.stats(rd.at(v, "verify_after", "verification"), "verification.verify_after");
    c.predicted_verify_position_mm = rd.num(rd.at(v, "predicted_verify_position_mm", "verification"),
                                            "verification.predicted_verify_position_mm", 0, 1e12);
  }
  if (j.contains("drift")) {
    const json& dj = j["drift"];
    rd.only(dj, "drift", {"translation_mm_per_h", "rotation_rad_per_h", "max_displacement_mm", "warning"});
    c.drift_estimated = true;
    const Eigen::VectorXd u = rd.vec(rd.at(dj, "translation_mm_per_h", "drift"), "drift.translation_mm_per_h");
    const Eigen::VectorXd w = rd.vec(rd.at(dj, "rotation_rad_per_h", "drift"), "drift.rotation_rad_per_h");
    if (u.size() != 3 || w.size() != 3) rd.fail("drift", "expected rates of 3 numbers");
    c.drift_translation_mm_per_h = u;
    c.drift_rotation_rad_per_h = w;
    c.drift_max_displacement_mm = rd.num(rd.at(dj, "max_displacement_mm", "drift"), "drift.max_displacement_mm", 0, 1e12);
    const json& warn = rd.at(dj, "warning", "drift");
    if (!warn.is_boolean()) rd.fail("drift.warning", "expected true or false");
    c.drift_warning = warn.get<bool>();
  }
  if (j.contains("solver")) {
    const json& s = j["solver"];
    c.iterations = static_cast<int>(rd.num(rd.at(s, "iterations", "solver"), "solver.iterations", 0, 1e9));
    const json& conv = rd.at(s, "converged", "solver");
    if (!conv.is_boolean()) rd.fail("solver.converged", "expected true or false");
    c.converged = conv.get<bool>();
  }
  if (j.contains("provenance")) {
    const json& p = j["provenance"];
    if (p.contains("input_sha256")) c.input_sha256 = rd.str(p["input_sha256"], "provenance.input_sha256");
    if (p.contains("options")) c.options_json = p["options"].dump();
  }
  if (j.contains("warnings")) {
    const json& w = j["warnings"];
    if (!w.is_array()) rd.fail("warnings", "expected an array of strings");
    for (std::size_t i = 0; i < w.size(); ++i) c.warnings.push_back(rd.str(w[i], JsonReader::item("warnings", i)));
  }
  if (j.contains("second_stage")) c.second_stage = described_second_stage_from_json(j["second_stage"].dump(), source);
  return c;
}

DescribedCalibration read_described_calibration(const std::string& path) {
  return described_calibration_from_json(read_file(path), path);
}

namespace {

// The second stage's tables and field name the description's actuators and commanded coordinates.
void check_second_stage_for(const DescribedSecondStage& s, const Description& d, const std::string& source) {
  if (!s.tables.empty()) {
    if (s.tables.size() != d.actuated.size())
      throw Error(source + ": key 'second_stage.tables': expected " + std::to_string(d.actuated.size()) + " tables (" +
                  d.name + "'s actuated joints), got " + std::to_string(s.tables.size()));
    for (std::size_t i = 0; i < s.tables.size(); ++i)
      if (s.actuators[i] != actuator_column(d, static_cast<int>(i)))
        throw Error(source + ": key 'second_stage.tables[" + std::to_string(i) + "].actuator': expected \"" +
                    actuator_column(d, static_cast<int>(i)) + "\", got \"" + s.actuators[i] + "\"");
  }
  if (!s.field.empty()) {
    std::vector<std::string> cols;
    for (int k : d.commanded) cols.push_back(pose_column(k));
    if (s.coordinates != cols)
      throw Error(source + ": key 'second_stage.field.coordinates': expected " + d.name + "'s commanded coordinates (" +
                  cols.front() + " ... " + cols.back() + ")");
  }
}

}  // namespace

void check_calibration_for(const DescribedCalibration& c, const Description& d, const std::string& source) {
  const DescriptionFingerprint f = description_fingerprint(d);
  if (c.mechanism == f) {
    check_second_stage_for(c.second_stage, d, source);
    return;
  }
  std::string why = c.mechanism.name != f.name ? "another mechanism"
                    : c.mechanism.urdf_sha256 != f.urdf_sha256 ? "another version of its URDF"
                                                                : "another version of its closures YAML";
  throw Error(source + ": a calibration of " + describe_fingerprint(c.mechanism) + ", not of " +
              describe_fingerprint(f) + " (" + d.urdf_path + ", " + d.yaml_path + "): made for " + why);
}

Eigen::VectorXd calibration_errors_for(const DescribedCalibration& c, const Description& d, const std::string& source) {
  check_calibration_for(c, d, source);
  const std::vector<std::string> names = described_error_names(d);
  if (names != c.error_names)
    throw Error(source + ": errors: expected the " + std::to_string(names.size()) + " generic errors of " + d.name +
                " in their order (" + names.front() + " ... " + names.back() + ")");
  return c.errors;
}

}  // namespace pdcal

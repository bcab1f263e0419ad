// The tracker's point noise model (pdcal/identification.hpp): isotropic a + b * distance, or a
// radial (range) and a transverse (angle) part, each a constant plus a part per metre; its
// covariance, square root and whitening at a point, its JSON and its checks. No Ceres: the
// simulator and the readers use it too.
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "pdcal/identification.hpp"

namespace pdcal {

using json = nlohmann::ordered_json;

std::string to_string(NoiseModelKind k) { return k == NoiseModelKind::Isotropic ? "isotropic" : "anisotropic"; }
NoiseModelKind noise_model_from_string(const std::string& s) {
  if (s == "isotropic") return NoiseModelKind::Isotropic;
  if (s == "anisotropic") return NoiseModelKind::Anisotropic;
  throw Error("noise model '" + s + "': expected isotropic or anisotropic");
}

double TrackerNoise::radial_sigma(double d) const {
  return kind == NoiseModelKind::Isotropic ? a_mm + b_mm_per_m * d / 1000.0 : radial_a_mm + radial_b_mm_per_m * d / 1000.0;
}
double TrackerNoise::transverse_sigma(double d) const {
  return kind == NoiseModelKind::Isotropic ? a_mm + b_mm_per_m * d / 1000.0
                                           : transverse_a_mm + transverse_b_mm_per_m * d / 1000.0;
}
double TrackerNoise::sigma(double d) const {
  const double sr = radial_sigma(d), st = transverse_sigma(d);
  return kind == NoiseModelKind::Isotropic ? sr : std::sqrt((sr * sr + 2.0 * st * st) / 3.0);
}

namespace {
// s_r u u^T + s_t (I - u u^T) with the powers of (s_r, s_t) given: 2 = Sigma, 1 = L, -1 = L^-1.
Mat3 radial_transverse(const TrackerNoise& n, const Vec3& x, double power) {
  const double d = x.norm();
  const double sr = std::pow(n.radial_sigma(d), power), st = std::pow(n.transverse_sigma(d), power);
  if (!(d > 0)) return st * Mat3::Identity();
  const Vec3 u = x / d;
  const Mat3 uu = u * u.transpose();
  return sr * uu + st * (Mat3::Identity() - uu);
}
}  // namespace

Mat3 TrackerNoise::covariance(const Vec3& x) const { return radial_transverse(*this, x, 2.0); }
Mat3 TrackerNoise::sqrt_covariance(const Vec3& x) const { return radial_transverse(*this, x, 1.0); }
Mat3 TrackerNoise::whitening(const Vec3& x) const { return radial_transverse(*this, x, -1.0); }

namespace {
json noise_to_json(const TrackerNoise& n) {
  json j;
  j["kind"] = to_string(n.kind);
  if (n.kind == NoiseModelKind::Isotropic) {
    j["a_mm"] = n.a_mm;
    j["b_mm_per_m"] = n.b_mm_per_m;
  } else {
    j["transverse_a_mm"] = n.transverse_a_mm;
    j["transverse_b_mm_per_m"] = n.transverse_b_mm_per_m;
    j["radial_a_mm"] = n.radial_a_mm;
    j["radial_b_mm_per_m"] = n.radial_b_mm_per_m;
  }
  return j;
}
}  // namespace

std::string tracker_noise_json(const TrackerNoise& n) { return noise_to_json(n).dump(); }

std::string describe_tracker_noise(const TrackerNoise& n) {
  if (n.kind == NoiseModelKind::Isotropic)
    return "isotropic " + format_double(n.a_mm) + " mm + " + format_double(n.b_mm_per_m) + " mm/m";
  return "transverse " + format_double(n.transverse_a_mm) + " mm + " + format_double(n.transverse_b_mm_per_m) +
         " mm/m, radial " + format_double(n.radial_a_mm) + " mm + " + format_double(n.radial_b_mm_per_m) + " mm/m";
}

TrackerNoise calibration_noise_model(const Calibration& c, const std::string& source) {
  if (c.noise_model_json.empty()) throw Error(source + ": the calibration has no noise_model (identify it again)");
  const json j = json::parse(c.noise_model_json);
  const auto num = [&](const char* k) {
    if (!j.contains(k) || !j[k].is_number()) throw Error(source + ": key 'noise_model." + k + "': expected a number");
    return j[k].get<double>();
  };
  TrackerNoise n;
  if (!j.contains("kind") || !j["kind"].is_string()) throw Error(source + ": key 'noise_model.kind': expected a string");
  n.kind = noise_model_from_string(j["kind"].get<std::string>());
  if (n.kind == NoiseModelKind::Isotropic) {
    n.a_mm = num("a_mm");
    n.b_mm_per_m = num("b_mm_per_m");
  } else {
    n.transverse_a_mm = num("transverse_a_mm");
    n.transverse_b_mm_per_m = num("transverse_b_mm_per_m");
    n.radial_a_mm = num("radial_a_mm");
    n.radial_b_mm_per_m = num("radial_b_mm_per_m");
  }
  validate_tracker_noise(n, source + ": noise_model");
  return n;
}

std::string describe_noise_estimate(const NoiseEstimate& n) {
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "tracker noise%s: radial %.1f µm (datasheet %.1f), transverse %.1f µm (datasheet %.1f) at %.2f m; "
                "global test %s (variance factor %.2f on %.0f dof%s)",
                n.estimated ? "" : " (fixed)", 1000 * n.radial_mm, 1000 * n.datasheet_radial_mm, 1000 * n.transverse_mm,
                1000 * n.datasheet_transverse_mm, n.mean_distance_mm / 1000, n.global_test_passed ? "passed" : "failed",
                n.variance_factor, n.redundancy,
                n.estimated ? (n.datasheet_test_passed ? "; the datasheet's: passed" : "; the datasheet's: failed") : "");
  return buf;
}

void validate_tracker_noise(const TrackerNoise& n, const std::string& what) {
  const auto positive = [&](double v, const char* name) {
    if (!(v > 0) || !std::isfinite(v))
      throw Error(what + " " + name + ": must be a positive number of mm, got " + format_double(v));
  };
  const auto non_negative = [&](double v, const char* name) {
    if (!(v >= 0) || !std::isfinite(v))
      throw Error(what + " " + name + ": must be a non-negative number of mm per m, got " + format_double(v));
  };
  positive(n.a_mm, "a_mm");
  non_negative(n.b_mm_per_m, "b_mm_per_m");
  positive(n.transverse_a_mm, "transverse_a_mm");
  positive(n.radial_a_mm, "radial_a_mm");
  non_negative(n.transverse_b_mm_per_m, "transverse_b_mm_per_m");
  non_negative(n.radial_b_mm_per_m, "radial_b_mm_per_m");
}

}  // namespace pdcal

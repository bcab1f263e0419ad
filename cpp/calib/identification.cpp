// Identification of the geometric errors from laser-tracker measurements: options, provenance
// and the dispatch to the three methods (paper_linear.cpp, linear.cpp, bundle.cpp).
//
// Frames. The tracker measures reflector points in its own frame. The base frame {O1'} of a
// calibration is defined by its registration: x_base = T x_tracker with T the SVD fit of the
// measured tool positions of the identification set to their nominal positions (paper Eq. 39;
// the nominal tool pose of a configuration is the tool pose of nominal FK at its commands,
// i.e. its target). The errors x0..c0 then say where the model frame {O1} lies in that
// registered frame. paper-linear and linear identify the errors in this frame with T fixed.
// The bundle frees T: the base errors are then the same unknown as T, so they are held at the
// linear values; whatever else the identifiability analysis of the problem as posed finds
// redundant is held fixed as well (calib/gauge.hpp).
#include "pdcal/identification.hpp"

#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>

#include "calib/covariance.hpp"
#include "calib/methods.hpp"
#include "calib/prior.hpp"
#include "calib/residuals.hpp"
#include "core/sha256.hpp"

namespace pdcal {

using json = nlohmann::ordered_json;

std::string to_string(IdentifyMethod m) {
  switch (m) {
    case IdentifyMethod::PaperLinear: return "paper-linear";
    case IdentifyMethod::Linear: return "linear";
    case IdentifyMethod::Bundle: return "bundle";
  }
  return "bundle";
}
IdentifyMethod identify_method_from_string(const std::string& s) {
  if (s == "paper-linear") return IdentifyMethod::PaperLinear;
  if (s == "linear") return IdentifyMethod::Linear;
  if (s == "bundle") return IdentifyMethod::Bundle;
  throw Error("identification method '" + s + "': expected paper-linear, linear or bundle");
}

double outlier_threshold(double p) {
  if (!(p > 0 && p < 1)) throw Error("outlier probability must be in (0, 1), got " + format_double(p));
  // Survival of the chi-square with 3 dof: erfc(sqrt(x/2)) + sqrt(2x/pi) exp(-x/2); bisection on x.
  auto q = [](double x) { return std::erfc(std::sqrt(x / 2.0)) + std::sqrt(2.0 * x / M_PI) * std::exp(-x / 2.0); };
  double lo = 0, hi = 1000;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (q(mid) > p ? lo : hi) = mid;
  }
  return std::sqrt(0.5 * (lo + hi));
}

namespace {

json options_to_json(const IdentifyOptions& o) {
  json j;
  j["model"] = to_string(o.model);
  j["method"] = to_string(o.method);
  j["tracker_noise"] = json::parse(tracker_noise_json(o.noise));
  j["noise_model"] = o.estimate_noise ? "estimated" : "fixed";
  j["reject_outliers"] = o.reject_outliers;
  j["outlier_p"] = o.outlier_p;
  j["fit"] = to_string(effective_fit(o.fit, o.method));
  if (!o.prior.empty()) j["prior"] = o.prior.source;
  j["robust_loss"] = o.robust_loss;
  j["robust_scale"] = o.robust_scale;
  j["triangle_tolerance_mm"] = o.triangle_tolerance_mm;
  j["drop_bad_triangles"] = o.drop_bad_triangles;
  j["max_iterations"] = o.max_iterations;
  j["step_tolerance"] = o.step_tolerance;
  j["identify_only"] = o.identify_only;
  j["threads"] = o.threads;
  if (!o.compute_covariance) j["compute_covariance"] = false;
  if (o.drift.rotation || o.drift.warning_mm != DriftOptions{}.warning_mm)
    j["drift"] = {{"rotation", o.drift.rotation}, {"warning_mm", o.drift.warning_mm}};
  return j;
}

void validate_options(const IdentifyOptions& o) {
  validate_tracker_noise(o.noise, "option tracker noise");
  outlier_threshold(o.outlier_p);  // throws on a bad probability
  if (o.robust_loss != "none" && o.robust_loss != "huber" && o.robust_loss != "cauchy")
    throw Error("option robust_loss '" + o.robust_loss + "': expected none, huber or cauchy");
  if (!(o.robust_scale > 0) || !std::isfinite(o.robust_scale))
    throw Error("option robust_scale: must be a positive number of sigmas, got " + format_double(o.robust_scale));
  if (o.max_iterations < 1) throw Error("option max_iterations: must be at least 1");
  if (!(o.step_tolerance > 0)) throw Error("option step_tolerance: must be positive");
  if (o.threads < 0) throw Error("option threads: must not be negative");
  if (!o.prior.empty() && o.method != IdentifyMethod::Bundle)
    throw Error("option prior (" + o.prior.source + "): only the bundle method takes a prior");
}

// Provenance of a table: SHA-256 of its canonical binary form (per row: set, config, repeat,
// then target, q, points as IEEE doubles in memory order). The file-level commands replace it
// with the SHA-256 of the file's bytes.
std::string table_sha256(const MeasurementTable& table) {
  std::string bytes;
  bytes.reserve(table.rows.size() * 200);
  for (const auto& r : table.rows) {
    bytes += r.set;
    bytes.push_back('\0');
    bytes.append(reinterpret_cast<const char*>(&r.config), sizeof r.config);
    bytes.append(reinterpret_cast<const char*>(&r.repeat), sizeof r.repeat);
    bytes.append(reinterpret_cast<const char*>(r.target.data()), 5 * sizeof(double));
    bytes.append(reinterpret_cast<const char*>(r.q.data()), 5 * sizeof(double));
    bytes.append(reinterpret_cast<const char*>(r.points.data()), 9 * sizeof(double));
  }
  return sha256_hex(bytes);
}

// The calibration before any method ran: options, provenance, registration, "before" errors.
Calibration start_calibration(const Mechanism& m, const MeasurementTable& table, const IdentifyOptions& o,
                              const detail::Prepared& p) {
  Calibration cal;
  cal.model = o.model;
  cal.method = to_string(o.method);
  cal.options_json = options_to_json(o).dump();
  cal.mechanism_json = m.to_json();
  cal.input_sha256 = table_sha256(table);
  for (const auto& c : p.cm) cal.n_rejected += c.n_rejected;
  cal.registration_rms_mm = p.registration_rms_mm;
  cal.observations = p.observations;
  cal.noise_model_json = tracker_noise_json(o.noise);
  detail::residuals_before(p, &cal);
  return cal;
}

// What the method left out of the observations, and why.
void note_left_out(const detail::Prepared& p, const detail::MethodResult& r, Observations* ob) {
  const bool bundle = p.options->method == IdentifyMethod::Bundle;
  if (!bundle && ob->rows_incomplete > 0)
    ob->notes.push_back(to_string(p.options->method) + ": left out " + std::to_string(ob->rows_incomplete) +
                        " identify rows with a reflector not observed (no complete triangle)" +
                        (ob->configs_without_triangle > 0
                             ? ", and so " + std::to_string(ob->configs_without_triangle) + " whole configurations"
                             : std::string()));
  if (bundle && ob->rows_incomplete > 0)
    ob->notes.push_back("bundle: used every observed point (" + std::to_string(ob->points_observed) + " of " +
                        std::to_string(ob->points_expected) + ")");
  if (!r.outliers.empty())
    ob->notes.push_back("bundle: rejected " + std::to_string(r.outliers.size()) +
                        " points as gross outliers (normalised residual above " + format_double(r.outlier_threshold) +
                        " sigmas)");
  if (r.kept_gross > 0)
    ob->notes.push_back("bundle: kept " + std::to_string(r.kept_gross) + " points beyond the outlier threshold " +
                        format_double(outlier_threshold(p.options->outlier_p)) +
                        " sigmas (--keep-outliers); left out of the noise estimate and the global test");
}

// The noise model of the solution, its estimate and global test, and what the user should know.
void record_noise(const IdentifyOptions& o, const detail::MethodResult& r, Calibration* cal) {
  if (o.method != IdentifyMethod::Bundle) {
    if (o.estimate_noise)
      cal->observations.notes.push_back(to_string(o.method) +
                                        ": the tracker noise is estimated by the bundle only; used as given");
    return;
  }
  cal->noise_model_json = tracker_noise_json(r.noise_used);
  cal->noise = r.noise;
  const NoiseEstimate& n = r.noise;
  if (n.datasheet_off)
    cal->warnings.push_back("the tracker's noise differs from its datasheet by more than 1.5x (" +
                            describe_noise_estimate(n) + ")");
  if (!n.global_test_passed)
    cal->warnings.push_back("the global test failed: a posteriori variance factor " + format_double(n.variance_factor) +
                            " on " + format_double(n.redundancy) + " degrees of freedom" +
                            (n.estimated ? "" : " (the noise model is fixed: --noise-model estimated estimates it)"));
}

// The prior's provenance, the combinations and the tolerance check (calib/prior.hpp).
void report_accuracy(const IdentifyOptions& o, Calibration* cal) {
  if (!o.prior.empty()) {
    cal->prior_source = o.prior.source.empty() ? "(given)" : o.prior.source;
    cal->prior_sigma = o.prior.sigma;
    cal->prior_mean = o.prior.mean;
  }
  const ErrorVector sizes = detail::tolerance_sizes(o.prior);
  cal->combinations = detail::error_combinations(*cal, sizes);
  // Without a prior an error of a redundant group is one representative of it: no check.
  if (!o.prior.empty()) cal->tolerance_check = detail::tolerance_check(*cal, sizes);
}

detail::MethodResult run_method(const detail::Prepared& p) {
  switch (p.options->method) {
    case IdentifyMethod::PaperLinear: return detail::identify_paper_linear(p);
    case IdentifyMethod::Linear: return detail::identify_linear(p);
    case IdentifyMethod::Bundle: break;
  }
  return detail::identify_bundle(p);
}

}  // namespace

Calibration identify(const Mechanism& m, const MeasurementTable& table, const IdentifyOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  validate_options(o);
  const DriftEstimate drift = estimate_drift(table, o.drift, o.noise);
  const detail::Prepared p = detail::prepare(m, drift.estimated ? remove_drift(table, drift) : table, o);
  Calibration cal = start_calibration(m, table, o, p);
  cal.drift = drift;
  detail::MethodResult r = run_method(p);
  if (!o.compute_covariance) {
    r.cov.resize(0, 0);
    r.joint_cov.resize(0, 0);
    r.covariance_failure = "the covariance was not computed (--no-covariance)";
  }
  cal.summary = r.summary;
  cal.rank = r.rank;
  detail::store_result(r, &cal);
  cal.outliers = r.outliers;
  record_noise(o, r, &cal);
  cal.outlier_threshold_sigmas = r.outlier_threshold;
  note_left_out(p, r, &cal.observations);
  // After: prediction of the identified model against the measurement, both sets.
  std::vector<int> all(p.cm.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  const detail::MachineEval fin = detail::evaluate_machine(r.e, p, all, p.X_nom, true, "identified");
  detail::predict_sd(p, r, fin, &cal);
  report_accuracy(o, &cal);
  detail::residuals_after(p, r, fin, &cal);
  cal.summary.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return cal;
}

}  // namespace pdcal

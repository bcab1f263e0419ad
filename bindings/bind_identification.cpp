// Identification: options, the pose errors and their statistics, the calibration (result and
// file), identify from a file, CSV text or a table, and the `identify` command.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <utility>

#include "app/commands_identify.hpp"
#include "core/sha256.hpp"
#include "pdcal/identification.hpp"
#include "convert.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;
using namespace pdcal_py;

namespace {

void BindNoiseEstimate(py::module_& m) {
  using NE = NoiseEstimate;
  py::class_<NE>(m, "NoiseEstimate", "The tracker's noise estimated from the campaign and the global test.")
      .def_readonly("available", &NE::available, "false: not the bundle")
      .def_readonly("estimated", &NE::estimated, "false: the model was fixed")
      .def_readonly("datasheet_json", &NE::datasheet_json)
      .def_readonly("radial_a_mm", &NE::radial_a_mm)
      .def_readonly("radial_b_mm_per_m", &NE::radial_b_mm_per_m)
      .def_readonly("transverse_a_mm", &NE::transverse_a_mm)
      .def_readonly("transverse_b_mm_per_m", &NE::transverse_b_mm_per_m)
      .def_readonly("per_metre", &NE::per_metre, "constant and per-metre parts estimated apart")
      .def_readonly("iterations", &NE::iterations, "bundle solves")
      .def_readonly("min_distance_mm", &NE::min_distance_mm)
      .def_readonly("mean_distance_mm", &NE::mean_distance_mm)
      .def_readonly("max_distance_mm", &NE::max_distance_mm)
      .def_readonly("radial_mm", &NE::radial_mm, "at the mean distance")
      .def_readonly("transverse_mm", &NE::transverse_mm, "at the mean distance")
      .def_readonly("datasheet_radial_mm", &NE::datasheet_radial_mm)
      .def_readonly("datasheet_transverse_mm", &NE::datasheet_transverse_mm)
      .def_readonly("redundancy_radial", &NE::redundancy_radial)
      .def_readonly("redundancy_transverse", &NE::redundancy_transverse)
      .def_readonly("repeat_radial_mm", &NE::repeat_radial_mm, "repeatability")
      .def_readonly("repeat_transverse_mm", &NE::repeat_transverse_mm, "repeatability")
      .def_readonly("repeat_dof", &NE::repeat_dof)
      .def_readonly("omega", &NE::omega, "sum of squared whitened residuals")
      .def_readonly("redundancy", &NE::redundancy)
      .def_readonly("variance_factor", &NE::variance_factor, "a posteriori")
      .def_readonly("chi2_lower", &NE::chi2_lower)
      .def_readonly("chi2_upper", &NE::chi2_upper)
      .def_readonly("global_test_passed", &NE::global_test_passed)
      .def_readonly("datasheet_variance_factor", &NE::datasheet_variance_factor)
      .def_readonly("datasheet_test_passed", &NE::datasheet_test_passed)
      .def_readonly("datasheet_off", &NE::datasheet_off, "off by more than 1.5x in a component")
      .def("describe", &describe_noise_estimate);
}

void BindIdentifyOptions(py::module_& m) {
  pdcal_py::bind_choice<IdentifyMethod>(
      m, "IdentifyMethod", "Identification method.",
      {{"PaperLinear", IdentifyMethod::PaperLinear}, {"Linear", IdentifyMethod::Linear}, {"Bundle", IdentifyMethod::Bundle}},
      &identify_method_from_string);
  pdcal_py::bind_choice<ParameterSet>(m, "ParameterSet", "Parameter set of the identification.",
                                     {{"Auto", ParameterSet::Auto}, {"Physical", ParameterSet::Physical}, {"Paper", ParameterSet::Paper}},
                                     &parameter_set_from_string);
  py::class_<ErrorPrior>(m, "ErrorPrior", "A Gaussian prior on the errors (manufacturing tolerances), engine units.")
      .def(py::init<>())
      .def_readwrite("sigma", &ErrorPrior::sigma, "per error: its tolerance (0 = no prior)")
      .def_readwrite("mean", &ErrorPrior::mean, "per error: the prior mean")
      .def_readwrite("source", &ErrorPrior::source, "the tolerances file")
      .def("empty", &ErrorPrior::empty, "no tolerance given");
  m.def("read_tolerances", &read_tolerances, py::arg("path"), "Reads a tolerances file (pdcal-tolerances).");
  pdcal_py::bind_choice<NoiseModelKind>(m, "NoiseModelKind", "Shape of the tracker's point noise.",
                                        {{"Isotropic", NoiseModelKind::Isotropic},
                                         {"Anisotropic", NoiseModelKind::Anisotropic}},
                                        &noise_model_from_string);
  using N = TrackerNoise;
  py::class_<N>(m, "TrackerNoise", "The tracker's point noise: isotropic a + b*d, or radial/transverse parts.")
      .def(py::init<>())
      .def_readwrite("kind", &N::kind, "isotropic or anisotropic (default)")
      .def_readwrite("a_mm", &N::a_mm, "isotropic: constant part (mm)")
      .def_readwrite("b_mm_per_m", &N::b_mm_per_m, "isotropic: part proportional to the distance (mm per m)")
      .def_readwrite("transverse_a_mm", &N::transverse_a_mm, "anisotropic: across the line of sight, constant (mm)")
      .def_readwrite("transverse_b_mm_per_m", &N::transverse_b_mm_per_m, "anisotropic: across, per m (mm/m)")
      .def_readwrite("radial_a_mm", &N::radial_a_mm, "anisotropic: along the line of sight, constant (mm)")
      .def_readwrite("radial_b_mm_per_m", &N::radial_b_mm_per_m, "anisotropic: along, per m (mm/m)")
      .def("sigma", &N::sigma, py::arg("distance_mm"), "RMS sigma (mm) of a coordinate at a distance (mm)")
      .def("covariance", &N::covariance, py::arg("x_tracker"), "3x3 covariance (mm^2) of a point (tracker frame)")
      .def("whitening", &N::whitening, py::arg("x_tracker"), "Sigma^-1/2 of a point");
  m.def("outlier_threshold", &outlier_threshold, py::arg("p") = 1e-6,
        "sigmas of the chi (3 dof) quantile of 1 - p: the gross-outlier threshold");
  py::class_<DriftOptions>(m, "DriftOptions", "How the tracker's drift is estimated from the drift set.")
      .def(py::init<>())
      .def_readwrite("rotation", &DriftOptions::rotation, "also estimate the rotation rate")
      .def_readwrite("warning_mm", &DriftOptions::warning_mm, "warn above this drift over the campaign (mm)");
  py::class_<DriftEstimate>(m, "DriftEstimate", "The tracker's drift, estimated from the reference repeats and removed.")
      .def_readonly("estimated", &DriftEstimate::estimated, "false: the campaign has no drift set")
      .def_readonly("time_basis", &DriftEstimate::time_basis, "time_s or order")
      .def_readonly("translation_mm_per_h", &DriftEstimate::translation_mm_per_h)
      .def_readonly("rotation_rad_per_h", &DriftEstimate::rotation_rad_per_h)
      .def_readonly("centre_mm", &DriftEstimate::centre_mm)
      .def_readonly("max_displacement_mm", &DriftEstimate::max_displacement_mm, "over the campaign")
      .def_readonly("time_s", &DriftEstimate::time_s, "the reference repeats' times")
      .def_readonly("displacement_mm", &DriftEstimate::displacement_mm)
      .def_readonly("residual_mm", &DriftEstimate::residual_mm, "after the correction")
      .def_readonly("warning_mm", &DriftEstimate::warning_mm)
      .def_readonly("warning", &DriftEstimate::warning);
  BindNoiseEstimate(m);
  using O = IdentifyOptions;
  py::class_<O>(m, "IdentifyOptions", "Options of the identification (defaults: the engine's).")
      .def(py::init<>())
      .def_readwrite("model", &O::model, "structural model of the PUU limb")
      .def_readwrite("method", &O::method, "paper-linear, linear or bundle")
      .def_readwrite("fit", &O::fit, "parameter set: auto (physical for bundle, paper for linear), physical or paper")
      .def_readwrite("prior", &O::prior, "bundle: the prior (maximum a posteriori)")
      .def_readwrite("noise", &O::noise, "the tracker's noise model: the datasheet (fixed, or start and prior)")
      .def_readwrite("estimate_noise", &O::estimate_noise,
                     "bundle: estimate the radial and transverse components (default True)")
      .def_readwrite("robust_loss", &O::robust_loss, "bundle: none, huber or cauchy")
      .def_readwrite("robust_scale", &O::robust_scale, "bundle: scale of the robust loss, in sigmas")
      .def_readwrite("reject_outliers", &O::reject_outliers, "bundle: reject gross outliers (default True)")
      .def_readwrite("outlier_p", &O::outlier_p, "bundle: tail probability of the outlier threshold")
      .def_readwrite("triangle_tolerance_mm", &O::triangle_tolerance_mm, "reflector triangle check (mm)")
      .def_readwrite("drop_bad_triangles", &O::drop_bad_triangles, "leave out repeats failing the check")
      .def_readwrite("max_iterations", &O::max_iterations, "iterations of the iterated methods")
      .def_readwrite("step_tolerance", &O::step_tolerance, "Gauss-Newton: stop below this scaled step")
      .def_readwrite("identify_only", &O::identify_only, "names of the errors to identify (empty: by QR)")
      .def_readwrite("threads", &O::threads, "0 = all cores")
      .def_readwrite("drift", &O::drift, "the tracker's drift estimate (from a drift set)")
      .def_readwrite("compute_covariance", &O::compute_covariance, "false: covariance null in the calibration");
}

// ErrorStats fields, by name: the attributes and as_dict() read this one list.
const std::pair<const char*, double ErrorStats::*> kStatFields[] = {
    {"mean_position_mm", &ErrorStats::mean_position_mm},       {"max_position_mm", &ErrorStats::max_position_mm},
    {"mean_orientation_deg", &ErrorStats::mean_orientation_deg}, {"max_orientation_deg", &ErrorStats::max_orientation_deg},
    {"mean_alpha_beta_deg", &ErrorStats::mean_alpha_beta_deg}, {"max_alpha_beta_deg", &ErrorStats::max_alpha_beta_deg}};

void BindPoseErrors(py::module_& m) {
  using P = PoseErrors;
  py::class_<P>(m, "PoseErrors", "Per configuration: errors of the tool pose against its target.")
      .def(py::init([](std::vector<std::string> set, std::vector<int> config, Eigen::VectorXd p, Eigen::VectorXd o,
                       Eigen::VectorXd ab) { return P{std::move(set), std::move(config), p, o, ab}; }),
           py::arg("set"), py::arg("config"), py::arg("position_mm"), py::arg("orientation_deg"),
           py::arg("alpha_beta_deg"))
      .def_readonly("set", &P::set, "identify or verify, per configuration")
      .def_readonly("config", &P::config)
      .def_readonly("position_mm", &P::position_mm, "|dp|")
      .def_readonly("orientation_deg", &P::orientation_deg, "the paper's |dOmega| (incl. gamma)")
      .def_readonly("alpha_beta_deg", &P::alpha_beta_deg, "over the commanded alpha, beta alone");
  py::class_<ErrorStats> stats(m, "ErrorStats", "Mean and max of the pose errors over a set.");
  stats.def(py::init<>());
  for (const auto& [name, field] : kStatFields) stats.def_readonly(name, field);
  stats.def("as_dict", [](const ErrorStats& s) {
    py::dict d;
    for (const auto& [name, field] : kStatFields) d[name] = s.*field;
    return d;
  });
  m.def("error_stats", &error_stats, py::arg("errors"), py::arg("set") = "",
        "Mean and max over a set (identify, verify or '' for all).");
  py::class_<SolverSummary>(m, "SolverSummary", "How the solver ran.")
      .def_readonly("method", &SolverSummary::method)
      .def_readonly("iterations", &SolverSummary::iterations)
      .def_readonly("initial_cost", &SolverSummary::initial_cost)
      .def_readonly("final_cost", &SolverSummary::final_cost)
      .def_readonly("termination", &SolverSummary::termination, "e.g. CONVERGENCE")
      .def_readonly("converged", &SolverSummary::converged)
      .def_readonly("time_s", &SolverSummary::time_s);
}

void BindObservations(py::module_& m) {
  py::class_<Observations>(m, "Observations", "What of the identify set was observed, and what was left out.")
      .def_readonly("rows", &Observations::rows)
      .def_readonly("rows_incomplete", &Observations::rows_incomplete, "rows with a reflector not observed")
      .def_readonly("points_expected", &Observations::points_expected)
      .def_readonly("points_observed", &Observations::points_observed)
      .def_readonly("configs_without_triangle", &Observations::configs_without_triangle)
      .def_readonly("notes", &Observations::notes, "one line per thing left out and why");
  py::class_<OutlierPoint>(m, "OutlierPoint", "A reflector point rejected as a gross outlier.")
      .def_readonly("set", &OutlierPoint::set)
      .def_readonly("config", &OutlierPoint::config)
      .def_readonly("repeat", &OutlierPoint::repeat)
      .def_readonly("reflector", &OutlierPoint::reflector, "1..3")
      .def_readonly("line", &OutlierPoint::line)
      .def_readonly("sigmas", &OutlierPoint::sigmas, "normalised residual at the robust solution");
}

void BindAccuracy(py::module_& m) {
  py::class_<ErrorCombination>(m, "ErrorCombination", "A determined combination of errors (units of the tolerances).")
      .def_readonly("sigma", &ErrorCombination::sigma, "its standard deviation, in tolerances")
      .def_readonly("terms", &ErrorCombination::terms, "largest terms: (bare name, coefficient)")
      .def_readonly("text", &ErrorCombination::text, "e.g. 0.71 g1 - 0.70 b1x");
  py::class_<ToleranceFlag>(m, "ToleranceFlag", "An error beyond its tolerance with 95 % confidence (engine units).")
      .def_readonly("index", &ToleranceFlag::index)
      .def_readonly("value", &ToleranceFlag::value)
      .def_readonly("stddev", &ToleranceFlag::stddev)
      .def_readonly("tolerance", &ToleranceFlag::tolerance);
}

void BindCalibration(py::module_& m) {
  BindObservations(m);
  BindAccuracy(m);
  using C = Calibration;
  py::class_<C>(m, "Calibration", "The identified machine, also the calibration file (engine units).")
      .def_readonly("model", &C::model)
      .def_readonly("method", &C::method)
      .def_readonly("errors", &C::errors, "the 44 errors")
      .def_readonly("identified", &C::identified, "44 flags")
      .def_property_readonly(
          "fixed_source",
          [](const C& c) { return std::vector<std::string>(c.fixed_source.begin(), c.fixed_source.end()); },
          "44: where a fixed error's value comes from (registration, linear, nominal; '' if identified)")
      .def_readonly("stddev", &C::stddev, "44 standard deviations, 0 where fixed")
      .def_readonly("covariance", &C::covariance, "over the identified errors, index order")
      .def_readonly("correlation", &C::correlation)
      .def_readonly("identified_indices", &C::identified_indices)
      .def_property_readonly("tracker_to_base", [](const C& c) { return Eigen::Matrix4d(c.tracker_to_base.matrix()); },
                             "4 x 4: x_base = T x_tracker")
      .def_readonly("point_residuals_mm", &C::point_residuals_mm, "(3 n_identify) x 3, config-major")
      .def_readonly("rms_point_residual_mm", &C::rms_point_residual_mm)
      .def_readonly("registration_rms_mm", &C::registration_rms_mm)
      .def_readonly("rank", &C::rank, "rank of the problem as posed")
      .def_readonly("repeat_spread_mm", &C::repeat_spread_mm)
      .def_readonly("n_rejected", &C::n_rejected, "repeats left out for a failed triangle check")
      .def_readonly("input_sha256", &C::input_sha256)
      .def_readonly("options_json", &C::options_json)
      .def_readonly("mechanism_json", &C::mechanism_json)
      .def_readonly("before", &C::before, "measured vs target (after registration)")
      .def_readonly("after", &C::after, "measured vs the identified model's prediction")
      .def_readonly("predicted_sd", &C::predicted_sd, "the covariance propagated to each predicted tool pose")
      .def_readonly("summary", &C::summary)
      .def_readonly("observations", &C::observations)
      .def_readonly("outliers", &C::outliers, "points rejected as gross outliers")
      .def_readonly("outlier_threshold_sigmas", &C::outlier_threshold_sigmas, "0: no rejection")
      .def_readonly("noise_model_json", &C::noise_model_json)
      .def_readonly("noise", &C::noise, "the noise estimated and the global test (bundle)")
      .def_readonly("drift", &C::drift, "the tracker's drift, estimated and removed (estimated false: none)")
      .def_readonly("covariance_available", &C::covariance_available, "false: covariance null, no sigmas")
      .def_readonly("warnings", &C::warnings, "what the user should know about this calibration")
      .def_readonly("predicted_mean", &C::predicted_mean, "per configuration: E|dp|, E|dOmega| of the prediction")
      .def_readonly("prior_source", &C::prior_source, "tolerances file of a MAP bundle ('': none)")
      .def_readonly("prior_sigma", &C::prior_sigma, "44 tolerances of the prior (0: none)")
      .def_readonly("scaled_rank", &C::scaled_rank, "rank with columns scaled by the tolerances (with a prior)")
      .def_readonly("combinations", &C::combinations, "eigenvectors of the covariance, best determined first")
      .def_readonly("tolerance_check", &C::tolerance_check, "errors beyond tolerance with 95 % confidence")
      .def("stats",
           [](const C& c, const std::string& which, const std::string& set) {
             if (which != "before" && which != "after") throw Error("stats: which must be 'before' or 'after'");
             return error_stats(which == "before" ? c.before : c.after, set);
           },
           py::arg("which"), py::arg("set") = "")
      .def("to_json", &calibration_to_json)
      .def("summary_text", &format_calibration_summary);
  m.def("calibration_from_json", &calibration_from_json, py::arg("text"), py::arg("source"));
  m.def("read_calibration", &read_calibration, py::arg("path"));
  m.def("write_calibration",
        [](const Calibration& c, const std::string& path) { write_file_atomic(path, calibration_to_json(c)); },
        py::arg("calibration"), py::arg("path"));
}

void BindIdentify(py::module_& m) {
  m.def("identify_file",
        [](const Mechanism& mech, const std::string& path, const IdentifyOptions& o) {
          py::gil_scoped_release nogil;
          const std::string text = read_file(path);
          Calibration c = identify(mech, parse_measurements(text, path), o);
          c.input_sha256 = sha256_hex(text);
          return c;
        },
        py::arg("mechanism"), py::arg("path"), py::arg("options") = IdentifyOptions(),
        "identify from a measurement CSV file (input_sha256: the file's bytes)");
  m.def("identify_text",
        [](const Mechanism& mech, const std::string& text, const std::string& source, const IdentifyOptions& o) {
          py::gil_scoped_release nogil;
          Calibration c = identify(mech, parse_measurements(text, source), o);
          c.input_sha256 = sha256_hex(text);
          return c;
        },
        py::arg("mechanism"), py::arg("text"), py::arg("source"), py::arg("options") = IdentifyOptions());
  m.def("identify", &identify, py::arg("mechanism"), py::arg("table"), py::arg("options") = IdentifyOptions(),
        py::call_guard<py::gil_scoped_release>(), "identify from a measurement table");
  m.def("sha256_hex", [](const py::bytes& b) { return sha256_hex(std::string(b)); }, py::arg("data"));
}

void BindIdentification(py::module_& m) {
  BindIdentifyOptions(m);
  BindPoseErrors(m);
  BindCalibration(m);
  BindIdentify(m);
}

pdcal_py::Register reg(50, &BindIdentification);
}  // namespace

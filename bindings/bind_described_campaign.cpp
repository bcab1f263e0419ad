// The campaign on a described mechanism: simulate, identify and study (pdcal/described_simulation.hpp,
// described_identification.hpp, described_study.hpp), methods of DescribedMechanism; is_description.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <optional>

#include "app/commands.hpp"
#include "pdcal/described_errors.hpp"
#include "pdcal/described_identifiability.hpp"
#include "pdcal/described_study.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;

namespace {

py::dict stats_dict(const DescribedErrorStats& s) {
  using namespace pybind11::literals;
  return py::dict("n"_a = s.n, "mean_position_mm"_a = s.mean_position_mm, "max_position_mm"_a = s.max_position_mm,
                  "mean_orientation_deg"_a = s.mean_orientation_deg, "max_orientation_deg"_a = s.max_orientation_deg);
}

Eigen::MatrixXd targets_or_grid(const DescribedModel& d, const std::optional<Eigen::MatrixXd>& given, const Eigen::MatrixXd& rnd,
                                Eigen::Index first, Eigen::Index n) {
  return given ? *given : Eigen::MatrixXd(rnd.middleRows(first, n));
}

py::dict simulate_dict(const DescribedModel& d, const std::optional<Eigen::VectorXd>& errors, const std::string& tolerances,
                       const std::string& error_set, const std::optional<Eigen::MatrixXd>& identify,
                       const std::optional<Eigen::MatrixXd>& verify, int n_identify, int n_verify, std::uint64_t seed,
                       int repeats, const std::string& noise, const std::optional<Eigen::Matrix4d>& tracker_pose,
                       double missing_fraction, int outliers, double outlier_mm, const std::string& nongeometric) {
  const Description& desc = d.description();
  Eigen::VectorXd e = errors ? *errors : Eigen::VectorXd::Zero(static_cast<Eigen::Index>(described_errors(desc).size()));
  if (!tolerances.empty())
    e += random_described_errors(read_described_tolerances(desc, tolerances).sigma, seed);
  else if (!errors)
    e = random_described_errors(default_described_tolerances(d, error_set), seed);
  const int n_rand = (identify ? 0 : n_identify) + (verify ? 0 : n_verify);
  if (n_rand < 0) throw Error("n_identify, n_verify: must be >= 0");
  const Eigen::MatrixXd rnd = n_rand > 0 ? random_described_configurations(d, n_rand, seed) : Eigen::MatrixXd();
  DescribedSimulationOptions o;
  o.noise = noise_kind_from_string(noise);
  o.repeats = repeats;
  o.seed = seed;
  if (tracker_pose) o.tracker_pose_in_base.matrix() = *tracker_pose;
  o.missing_fraction = missing_fraction;
  o.outliers = outliers;
  o.outlier_mm = outlier_mm;
  if (!nongeometric.empty())
    o.actuator_errors = nongeometric.find('{') != std::string::npos
                            ? described_actuator_errors_from_json(desc, nongeometric, "<nongeometric>")
                            : described_actuator_errors_from_json(desc, read_file(nongeometric), nongeometric);
  const DescribedSimulation s = simulate_described(d, e, targets_or_grid(d, identify, rnd, 0, identify ? 0 : n_identify),
                                                   targets_or_grid(d, verify, rnd, identify ? 0 : n_identify, n_verify), o);
  using namespace pybind11::literals;
  return py::dict("measurements"_a = format_described_measurements(desc, s.table), "truth"_a = described_truth_to_json(d, s),
                  "errors"_a = s.errors, "set"_a = s.set, "config"_a = s.config, "targets"_a = s.targets,
                  "reached"_a = s.reached, "actuators"_a = s.actuators, "identify_before"_a = stats_dict(s.identify_before),
                  "verify_before"_a = stats_dict(s.verify_before), "missing"_a = s.n_missing, "outliers"_a = s.outliers);
}

DescribedIdentifyOptions identify_options(const DescribedModel& d, const std::string& error_set, const std::string& noise_model,
                                          bool keep_outliers, int max_iterations, const std::string& prior, int threads) {
  DescribedIdentifyOptions o;
  o.error_set = error_set;
  if (noise_model != "estimated" && noise_model != "fixed" && noise_model != "anisotropic" && noise_model != "isotropic")
    throw Error("noise_model: expected estimated, fixed, anisotropic or isotropic, got '" + noise_model + "'");
  o.estimate_noise = noise_model == "estimated";
  if (noise_model == "isotropic") o.noise.kind = NoiseModelKind::Isotropic;
  o.reject_outliers = !keep_outliers;
  o.max_iterations = max_iterations;
  o.threads = threads > 0 ? threads : 1;
  if (!prior.empty()) {
    const DescribedPrior p = read_described_tolerances(d.description(), prior);
    o.prior_sigma = p.sigma;
    o.prior_source = p.source;
  }
  return o;
}

py::dict calibration_dict(const DescribedCalibration& c, const DescribedIdentifyReport& r) {
  using namespace pybind11::literals;
  py::dict errors, stddev;
  for (std::size_t i = 0; i < c.error_names.size(); ++i) {
    const std::string& n = c.error_names[i];
    const double f = n.size() > 4 && n.compare(n.size() - 4, 4, "_deg") == 0 ? 1 / kDeg : 1.0;
    errors[py::str(n)] = c.errors[static_cast<Eigen::Index>(i)] * f;
    if (c.identified[i]) stddev[py::str(n)] = c.stddev[static_cast<Eigen::Index>(i)] * f;
  }
  return py::dict("calibration"_a = described_calibration_to_json(c), "errors"_a = errors, "stddev"_a = stddev,
                  "identified"_a = c.identified_names(), "held"_a = r.redundant, "outliers"_a = r.outliers,
                  "tracker_to_base"_a = Eigen::Matrix4d(c.tracker_to_base.matrix()), "converged"_a = c.converged,
                  "rms_point_residual_mm"_a = c.rms_point_residual_mm, "variance_factor"_a = r.variance_factor,
                  "noise_scale"_a = r.noise_scale, "identify_before"_a = stats_dict(c.identify_before),
                  "identify_after"_a = stats_dict(c.identify_after), "verify_before"_a = stats_dict(c.verify_before),
                  "verify_after"_a = stats_dict(c.verify_after),
                  "predicted_verify_position_mm"_a = c.predicted_verify_position_mm, "time_s"_a = r.time_s,
                  "summary"_a = described_identify_summary(c, r));
}

py::dict identify_dict(const DescribedModel& d, const std::string& measurements, const std::string& error_set,
                       const std::string& noise_model, bool keep_outliers, int max_iterations, const std::string& prior,
                       int threads) {
  const DescribedMeasurementTable t = measurements.find('\n') != std::string::npos
                                          ? parse_described_measurements(d.description(), measurements, "<measurements>")
                                          : read_described_measurements(d.description(), measurements);
  DescribedIdentifyReport r;
  const DescribedCalibration c =
      identify_described(d, t, identify_options(d, error_set, noise_model, keep_outliers, max_iterations, prior, threads), &r);
  if (!c.converged)  // as the CLI: no calibration from a solve that did not converge
    throw Error("identify: " + t.source + ": the bundle did not converge in " + std::to_string(c.iterations) +
                " iterations (raise max_iterations, or check the data)");
  return calibration_dict(c, r);
}

py::dict study_dict(const DescribedModel& d, int runs, std::uint64_t seed, int n_identify, int n_verify, int repeats,
                    const std::string& error_set, const std::optional<Eigen::MatrixXd>& identify, const std::string& tolerances) {
  DescribedStudyOptions o;
  o.seeds = runs;
  o.first_seed = seed;
  o.n_identify = n_identify;
  o.n_verify = n_verify;
  o.simulation.repeats = repeats;
  o.error_set = error_set;
  if (identify) o.identify = *identify;
  if (!tolerances.empty()) o.tolerance = read_described_tolerances(d.description(), tolerances).sigma;
  const DescribedStudy s = run_described_study(d, o);
  using namespace pybind11::literals;
  py::list cases;
  for (const DescribedStudyCase& c : s.cases)
    cases.append(py::dict("seed"_a = c.seed, "before_mm"_a = c.before_mm, "verify_mm"_a = c.verify_mm,
                          "predicted_mm"_a = c.predicted_mm, "errors"_a = c.calibration.errors));
  return py::dict("mechanism"_a = s.mechanism, "cases"_a = cases, "mean_before_mm"_a = s.mean_before_mm,
                  "mean_verify_mm"_a = s.mean_verify_mm, "mean_predicted_mm"_a = s.mean_predicted_mm, "ratio"_a = s.ratio,
                  "summary"_a = described_study_summary(s));
}

py::dict compensation_check_dict(const DescribedModel& d, const std::string& calibration, const Eigen::VectorXd& errors,
                                 const Eigen::MatrixXd& targets, const Eigen::MatrixXd& actuators,
                                 const std::optional<Eigen::Matrix4d>& tracker_pose) {
  DescribedSimulation sim;
  sim.errors = errors;
  sim.targets = targets;
  sim.actuators = actuators;
  if (targets.rows() != actuators.rows()) throw Error("compensation_check: targets and actuators: different row counts");
  for (Eigen::Index i = 0; i < targets.rows(); ++i) {
    sim.set.push_back("verify");
    sim.config.push_back(static_cast<int>(i));
  }
  if (tracker_pose) sim.options.tracker_pose_in_base.matrix() = *tracker_pose;
  const DescribedCalibration c = calibration.find('{') != std::string::npos
                                     ? described_calibration_from_json(calibration, "<calibration>")
                                     : read_described_calibration(calibration);
  const DescribedCompensationCheck r = described_compensation_check(d, sim, c);
  using namespace pybind11::literals;
  return py::dict("before_mm"_a = r.before_mm, "after_mm"_a = r.after_mm, "before_deg"_a = r.before_deg,
                  "after_deg"_a = r.after_deg, "before"_a = stats_dict(r.before), "after"_a = stats_dict(r.after));
}

void BindDescribedCampaign(py::module_& m) {
  m.def("is_description", &is_description, py::arg("mechanism"),
        "True when a --mechanism value names a description (a .urdf path or a shipped short name).");
  auto cls = py::reinterpret_borrow<py::class_<DescribedModel>>(m.attr("DescribedMechanism"));
  cls.def("simulate", &simulate_dict, py::arg("errors") = std::nullopt, py::arg("tolerances") = "",
          py::arg("error_set") = "full", py::arg("identify") = std::nullopt, py::arg("verify") = std::nullopt,
          py::arg("n_identify") = 30, py::arg("n_verify") = 20, py::arg("seed") = 1, py::arg("repeats") = 3,
          py::arg("noise") = "point", py::arg("tracker_pose") = std::nullopt, py::arg("missing_fraction") = 0.0,
          py::arg("outliers") = 0, py::arg("outlier_mm") = 1.0, py::arg("nongeometric") = "",
          "The virtual prototype, as `pdcal simulate --mechanism`: the true machine's errors (every error_names() value, "
          "mm and rad; and/or drawn within a tolerances file; by default drawn within 0.2 mm on the error set's joint "
          "origins and offsets), identify / verify targets (N x commanded, mm and rad; by default drawn from the grid), "
          "the tracker's point noise; nongeometric: the actuators' lead errors and backlash (--nongeometric's JSON, a "
          "path or its text). A dict: measurements (the CSV text), truth (JSON text), errors, set, config, "
          "targets, reached, actuators, identify_before, verify_before, missing, outliers.")
      .def("identify", &identify_dict, py::arg("measurements"), py::arg("error_set") = "full",
           py::arg("noise_model") = "estimated", py::arg("keep_outliers") = false, py::arg("max_iterations") = 50,
           py::arg("prior") = "", py::arg("threads") = 1,
           "The bundle identification, as `pdcal identify --mechanism`: measurements is a measurement CSV's path or its "
           "text. A dict: calibration (the file's JSON text), errors and stddev (file units), identified, held, outliers, "
           "tracker_to_base, converged, rms_point_residual_mm, variance_factor, noise_scale, the before/after "
           "statistics, predicted_verify_position_mm, time_s and summary.")
      .def("compensation_check", &compensation_check_dict, py::arg("calibration"), py::arg("errors"), py::arg("targets"),
           py::arg("actuators"), py::arg("tracker_pose") = std::nullopt,
           "A calibration's compensation judged on a simulated true machine (errors: its every error, mm and rad): "
           "each target (N x commanded) compensated, commanded on the true machine, seen through the tracker "
           "(tracker_pose: the simulation's, 4 x 4; default the default one) in the calibration's frame; before: "
           "the nominal readings (N x actuators) on it. calibration: a file's path or its JSON text. A dict of "
           "before_mm, after_mm, before_deg, after_deg (per target) and before, after (statistics).")
      .def("study", &study_dict, py::arg("runs") = 20, py::arg("seed") = 1, py::arg("n_identify") = 40,
           py::arg("n_verify") = 20, py::arg("repeats") = 3, py::arg("error_set") = "full", py::arg("identify") = std::nullopt,
           py::arg("tolerances") = "",
           "The accuracy study, as `pdcal study --mechanism`: per seed simulate, identify and judge on the true machine. "
           "A dict: mechanism, cases (seed, before_mm, verify_mm, predicted_mm, errors), mean_before_mm, mean_verify_mm, "
           "mean_predicted_mm, ratio and summary.");
}

pdcal_py::Register reg(14, &BindDescribedCampaign);
}  // namespace

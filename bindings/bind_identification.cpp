// Identification: options, the calibration (result and file), identify from a file, CSV text
// or arrays, and the `identify` command.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "app/commands_identify.hpp"
#include "core/sha256.hpp"
#include "pdcal/identification.hpp"
#include "convert.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;
using pdcal_py::pose_errors_dict;

namespace {

py::dict stats_to_dict(const ErrorStats& s) {
  py::dict d;
  d["mean_position_mm"] = s.mean_position_mm;
  d["max_position_mm"] = s.max_position_mm;
  d["mean_orientation_deg"] = s.mean_orientation_deg;
  d["max_orientation_deg"] = s.max_orientation_deg;
  d["mean_alpha_beta_deg"] = s.mean_alpha_beta_deg;
  d["max_alpha_beta_deg"] = s.max_alpha_beta_deg;
  return d;
}

MeasurementTable table_from_arrays(const std::vector<std::string>& sets, const Eigen::VectorXi& config,
                                   const Eigen::VectorXi& repeat, const MatrixXdR& target, const MatrixXdR& q,
                                   const MatrixXdR& points, const std::string& source) {
  const std::size_t n = sets.size();
  auto bad = [&](const std::string& what) { throw Error(source + ": " + what); };
  if (static_cast<std::size_t>(config.size()) != n || static_cast<std::size_t>(repeat.size()) != n)
    bad("set, config and repeat must have the same length");
  if (static_cast<std::size_t>(target.rows()) != n || target.cols() != 5) bad("target: expected an N x 5 array");
  if (static_cast<std::size_t>(q.rows()) != n || q.cols() != 5) bad("q: expected an N x 5 array");
  if (static_cast<std::size_t>(points.rows()) != n || points.cols() != 9)
    bad("points: expected an N x 9 array (m1x m1y m1z m2x ... m3z)");
  MeasurementTable t;
  t.source = source;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    MeasurementRow r;
    r.set = sets[i];
    r.config = config[k];
    r.repeat = repeat[k];
    if (r.config < 0 || r.repeat < 0) bad("row " + std::to_string(i) + ": config and repeat must not be negative");
    r.target = target.row(k).transpose();
    r.q = q.row(k).transpose();
    for (int p = 0; p < 3; ++p)
      for (int c = 0; c < 3; ++c) r.points(c, p) = points(k, 3 * p + c);
    t.rows.push_back(r);
  }
  // The same checks as the file (duplicates, inconsistent repeats, sets) by a round trip
  // through the parser: the formatted text reads back exactly.
  return parse_measurements(format_measurements(t), source);
}

void BindIdentification(py::module_& m) {
  py::class_<IdentifyOptions>(m, "IdentifyOptions")
      .def(py::init<>())
      .def_property("model", [](const IdentifyOptions& o) { return to_string(o.model); },
                    [](IdentifyOptions& o, const std::string& s) { o.model = structural_model_from_string(s); })
      .def_property("method", [](const IdentifyOptions& o) { return to_string(o.method); },
                    [](IdentifyOptions& o, const std::string& s) { o.method = identify_method_from_string(s); })
      .def_property("noise_a_mm", [](const IdentifyOptions& o) { return o.noise.a_mm; },
                    [](IdentifyOptions& o, double v) { o.noise.a_mm = v; })
      .def_property("noise_b_mm_per_m", [](const IdentifyOptions& o) { return o.noise.b_mm_per_m; },
                    [](IdentifyOptions& o, double v) { o.noise.b_mm_per_m = v; })
      .def_readwrite("robust_loss", &IdentifyOptions::robust_loss)
      .def_readwrite("robust_scale", &IdentifyOptions::robust_scale)
      .def_readwrite("triangle_tolerance_mm", &IdentifyOptions::triangle_tolerance_mm)
      .def_readwrite("drop_bad_triangles", &IdentifyOptions::drop_bad_triangles)
      .def_readwrite("max_iterations", &IdentifyOptions::max_iterations)
      .def_readwrite("step_tolerance", &IdentifyOptions::step_tolerance)
      .def_readwrite("identify_only", &IdentifyOptions::identify_only)
      .def_readwrite("threads", &IdentifyOptions::threads);

  py::class_<Calibration>(m, "Calibration")
      .def_property_readonly("model", [](const Calibration& c) { return to_string(c.model); })
      .def_readonly("method", &Calibration::method)
      .def_property_readonly("errors", [](const Calibration& c) { return Eigen::VectorXd(c.errors); })
      .def_property_readonly("identified",
                             [](const Calibration& c) { return std::vector<bool>(c.identified.begin(), c.identified.end()); })
      .def_property_readonly("stddev", [](const Calibration& c) { return Eigen::VectorXd(c.stddev); })
      .def_readonly("covariance", &Calibration::covariance)
      .def_readonly("correlation", &Calibration::correlation)
      .def_readonly("identified_indices", &Calibration::identified_indices)
      .def_property_readonly("tracker_to_base", [](const Calibration& c) { return Eigen::Matrix4d(c.tracker_to_base.matrix()); })
      .def_readonly("point_residuals_mm", &Calibration::point_residuals_mm)
      .def_readonly("rms_point_residual_mm", &Calibration::rms_point_residual_mm)
      .def_readonly("registration_rms_mm", &Calibration::registration_rms_mm)
      .def_readonly("rank", &Calibration::rank)
      .def_readonly("repeat_spread_mm", &Calibration::repeat_spread_mm)
      .def_readonly("n_rejected", &Calibration::n_rejected)
      .def_readonly("input_sha256", &Calibration::input_sha256)
      .def_readonly("options_json", &Calibration::options_json)
      .def_readonly("mechanism_json", &Calibration::mechanism_json)
      .def_property_readonly("before", [](const Calibration& c) { return pose_errors_dict(c.before); })
      .def_property_readonly("after", [](const Calibration& c) { return pose_errors_dict(c.after); })
      .def_property_readonly("predicted_sd", [](const Calibration& c) { return pose_errors_dict(c.predicted_sd); })
      .def_property_readonly("summary",
                             [](const Calibration& c) {
                               py::dict d;
                               d["method"] = c.summary.method;
                               d["iterations"] = c.summary.iterations;
                               d["initial_cost"] = c.summary.initial_cost;
                               d["final_cost"] = c.summary.final_cost;
                               d["termination"] = c.summary.termination;
                               d["converged"] = c.summary.converged;
                               d["time_s"] = c.summary.time_s;
                               return d;
                             })
      .def("stats",
           [](const Calibration& c, const std::string& which, const std::string& set) {
             if (which != "before" && which != "after") throw Error("stats: which must be 'before' or 'after'");
             return stats_to_dict(error_stats(which == "before" ? c.before : c.after, set));
           },
           py::arg("which"), py::arg("set") = "")
      .def("to_json", &calibration_to_json)
      .def("summary_text", &format_calibration_summary);

  m.def("identify_file",
        [](const Mechanism& mech, const std::string& path, const IdentifyOptions& o) {
          py::gil_scoped_release nogil;
          const std::string text = read_file(path);
          Calibration c = identify(mech, parse_measurements(text, path), o);
          c.input_sha256 = sha256_hex(text);
          return c;
        },
        py::arg("mechanism"), py::arg("path"), py::arg("options"),
        "identify from a measurement CSV file (input_sha256: the file's bytes)");
  m.def("identify_text",
        [](const Mechanism& mech, const std::string& text, const std::string& source, const IdentifyOptions& o) {
          py::gil_scoped_release nogil;
          Calibration c = identify(mech, parse_measurements(text, source), o);
          c.input_sha256 = sha256_hex(text);
          return c;
        },
        py::arg("mechanism"), py::arg("text"), py::arg("source"), py::arg("options"));
  m.def("identify_arrays",
        [](const Mechanism& mech, const std::vector<std::string>& sets, const Eigen::VectorXi& config,
           const Eigen::VectorXi& repeat, const MatrixXdR& target, const MatrixXdR& q, const MatrixXdR& points,
           const std::string& source, const IdentifyOptions& o) {
          const MeasurementTable t = table_from_arrays(sets, config, repeat, target, q, points, source);
          py::gil_scoped_release nogil;
          return identify(mech, t, o);
        },
        py::arg("mechanism"), py::arg("sets"), py::arg("config"), py::arg("repeat"), py::arg("target"), py::arg("q"),
        py::arg("points"), py::arg("source"), py::arg("options"),
        "identify from arrays: target N x 5 (mm, rad), q N x 5 (mm), points N x 9 (tracker frame, mm)");
  m.def("calibration_from_json", &calibration_from_json, py::arg("text"), py::arg("source"));
  m.def("read_calibration", &read_calibration, py::arg("path"));
  m.def("write_calibration",
        [](const Calibration& c, const std::string& path) { write_file_atomic(path, calibration_to_json(c)); },
        py::arg("calibration"), py::arg("path"));
  m.def("sha256_hex", [](const py::bytes& b) { return sha256_hex(std::string(b)); }, py::arg("data"));
  m.def("command_identify",
        [](const std::string& mech, const std::string& model, int threads, const std::string& measurements,
           const std::string& method, const std::string& robust, double robust_scale, bool drop_bad_triangles,
           double triangle_tolerance_mm, double noise_a_mm, double noise_b_mm_per_m, int max_iterations,
           const std::string& output) {
          CommonOptions o;
          o.mechanism = mech;
          o.model = model;
          o.threads = threads;
          IdentifyCommandOptions io;
          io.method = method;
          io.robust = robust;
          io.robust_scale = robust_scale;
          io.drop_bad_triangles = drop_bad_triangles;
          io.triangle_tolerance_mm = triangle_tolerance_mm;
          io.noise_a_mm = noise_a_mm;
          io.noise_b_mm_per_m = noise_b_mm_per_m;
          io.max_iterations = max_iterations;
          py::gil_scoped_release nogil;
          return command_identify(o, measurements, io, output);
        },
        py::arg("mechanism"), py::arg("model"), py::arg("threads"), py::arg("measurements"), py::arg("method"),
        py::arg("robust"), py::arg("robust_scale"), py::arg("drop_bad_triangles"), py::arg("triangle_tolerance_mm"),
        py::arg("noise_a_mm"), py::arg("noise_b_mm_per_m"), py::arg("max_iterations"), py::arg("output"));
}

pdcal_py::Register reg(50, &BindIdentification);
}  // namespace

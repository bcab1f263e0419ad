// Measurement processing: the measurement CSV, reflectors -> tool pose, repeats, registration.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "pdcal/measurement.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;

namespace {

Mat3 points_of(const Eigen::VectorXd& p9) {
  if (p9.size() != 9) throw Error("points: expected 9 values (M1 M2 M3, x y z each)");
  Mat3 P;
  for (int k = 0; k < 3; ++k) P.col(k) = p9.segment<3>(3 * k);
  return P;
}

// The table as arrays: set (list), config, repeat, target N x 5 (mm, rad), q N x 5, points N x 9, line.
py::dict table_dict(const MeasurementTable& t) {
  const Eigen::Index n = static_cast<Eigen::Index>(t.rows.size());
  std::vector<std::string> sets;
  Eigen::VectorXi config(n), repeat(n), line(n);
  MatrixXdR target(n, 5), q(n, 5), points(n, 9);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& r = t.rows[i];
    sets.push_back(r.set);
    config[i] = r.config;
    repeat[i] = r.repeat;
    line[i] = r.line;
    target.row(i) = r.target.transpose();
    q.row(i) = r.q.transpose();
    for (int k = 0; k < 3; ++k) points.block<1, 3>(i, 3 * k) = r.points.col(k).transpose();
  }
  py::dict d;
  d["source"] = t.source;
  d["set"] = sets;
  d["config"] = config;
  d["repeat"] = repeat;
  d["line"] = line;
  d["target"] = target;
  d["q"] = q;
  d["points"] = points;
  return d;
}

void BindMeasurement(py::module_& m) {
  m.def("read_measurements", [](const std::string& path) { return table_dict(read_measurements(path)); },
        py::arg("path"), "Reads a measurement CSV (errors name file, line and column) into arrays.");
  m.def("parse_measurements", [](const std::string& text, const std::string& source) {
        return table_dict(parse_measurements(text, source));
      }, py::arg("text"), py::arg("source") = "<text>");
  m.def("reference_reflector_layout", &reference_reflector_layout);
  m.def("tool_pose_from_reflectors", [](const Eigen::VectorXd& p9, const Mat3& layout) {
        return Eigen::Matrix4d(tool_pose_from_reflectors(points_of(p9), layout).matrix());
      }, py::arg("points"), py::arg("layout"),
      "Eq. (38): the 4x4 pose of {O3} in the tracker frame from M1 M2 M3 (9 values) and the layout (3x3 columns).");
  m.def("check_triangle", [](const Eigen::VectorXd& p9, const Mat3& layout, double tol) {
        TriangleCheck c = check_triangle(points_of(p9), layout, tol);
        return py::make_tuple(c.sides_measured, c.sides_nominal, c.max_deviation_mm, c.ok);
      }, py::arg("points"), py::arg("layout"), py::arg("tolerance_mm"));
  m.def("average_repeats", [](const std::string& path, const Mat3& layout, double tol, bool drop) {
        const auto cms = average_repeats(read_measurements(path), layout, tol, drop);
        py::list out;
        for (const auto& c : cms) {
          py::dict d;
          d["set"] = c.set;
          d["config"] = c.config;
          d["target"] = c.target;
          d["q"] = c.q;
          d["n_repeats"] = c.n_repeats;
          d["n_rejected"] = c.n_rejected;
          d["mean_points"] = c.mean_points;
          d["tool_pose_tracker"] = Eigen::Matrix4d(c.tool_pose_tracker.matrix());
          d["spread_mm"] = c.spread_mm;
          d["lines"] = c.lines;
          std::vector<double> dev;
          for (const auto& ch : c.checks) dev.push_back(ch.max_deviation_mm);
          d["triangle_deviation_mm"] = dev;
          out.append(d);
        }
        return out;
      }, py::arg("path"), py::arg("layout"), py::arg("triangle_tolerance_mm") = 0.5,
      py::arg("drop_bad_triangles") = false);
  m.def("register_points", [](const Eigen::Matrix3Xd& tracker, const Eigen::Matrix3Xd& base) {
        Registration r = register_points(tracker, base);
        return py::make_tuple(Eigen::Matrix4d(r.T.matrix()), r.residuals_mm, r.rms_mm, r.max_mm);
      }, py::arg("tracker_points"), py::arg("base_points"),
      "SVD registration (Eqs. 39-44): 4x4 T with x_base = T x_tracker (det +1), residuals, rms, max.");
}
pdcal_py::Register reg(15, &BindMeasurement);
}  // namespace

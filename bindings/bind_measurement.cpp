// Measurement processing: the measurement table (CSV or arrays), reflectors -> tool pose,
// repeats, registration.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "pdcal/identification.hpp"
#include "pdcal/import_points.hpp"
#include "pdcal/measurement.hpp"
#include "convert.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;
using namespace pdcal_py;

namespace {

Mat3 points_of(const Eigen::VectorXd& p9) {
  if (p9.size() != 9) throw Error("points: expected 9 values (M1 M2 M3, x y z each)");
  Mat3 P;
  for (int k = 0; k < 3; ++k) P.col(k) = p9.segment<3>(3 * k);
  return P;
}

// A table from arrays: target N x 5 (mm, rad), q N x 5 (mm), points N x 9 (tracker frame, mm).
MeasurementTable table_from_arrays(const std::vector<std::string>& sets, const Eigen::VectorXi& config,
                                   const Eigen::VectorXi& repeat, const RowsRef& target, const RowsRef& q,
                                   const RowsRef& points, const std::string& source) {
  const Eigen::Index n = static_cast<Eigen::Index>(sets.size());
  auto bad = [&](const std::string& what) { throw Error(source + ": " + what); };
  if (config.size() != n || repeat.size() != n) bad("set, config and repeat must have the same length");
  const RowsRef t = rows(target, 5, source + ": target"), c = rows(q, 5, source + ": q");
  const RowsRef p = rows(points, 9, source + ": points (m1x m1y m1z m2x ... m3z)");
  if (t.rows() != n || c.rows() != n || p.rows() != n) bad("target, q and points must have one row per set entry");
  MeasurementTable tab;
  tab.source = source;
  for (Eigen::Index k = 0; k < n; ++k) {
    MeasurementRow r;
    r.set = sets[static_cast<std::size_t>(k)];
    r.config = config[k];
    r.repeat = repeat[k];
    if (r.config < 0 || r.repeat < 0) bad("row " + std::to_string(k) + ": config and repeat must not be negative");
    r.target = t.row(k).transpose();
    r.q = c.row(k).transpose();
    r.points = points_of(p.row(k).transpose());
    tab.rows.push_back(r);
  }
  // The same checks as the file (duplicates, inconsistent repeats, sets) by a round trip
  // through the parser: the formatted text reads back exactly.
  return parse_measurements(format_measurements(tab), source);
}

// A column of the table's rows as an array.
Eigen::VectorXi table_ints(const MeasurementTable& t, int MeasurementRow::*f) {
  Eigen::VectorXi out(static_cast<Eigen::Index>(t.rows.size()));
  for (std::size_t i = 0; i < t.rows.size(); ++i) out[static_cast<Eigen::Index>(i)] = t.rows[i].*f;
  return out;
}
template <int K, class F>
MatrixXdR table_column(const MeasurementTable& t, F f) {
  MatrixXdR out(static_cast<Eigen::Index>(t.rows.size()), K);
  for (std::size_t i = 0; i < t.rows.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = f(t.rows[i]);
  return out;
}

void BindMeasurementTable(py::module_& m) {
  using T = MeasurementTable;
  using R = MeasurementRow;
  py::class_<T>(m, "MeasurementTable", "A measurement table: one row per configuration and repeat.")
      .def_static("from_arrays", &table_from_arrays, py::arg("set"), py::arg("config"), py::arg("repeat"),
                  py::arg("target"), py::arg("q"), py::arg("points"), py::arg("source") = "<arrays>",
                  "target N x 5 (mm, rad), q N x 5 (mm), points N x 9 (tracker frame, mm); checked as a file is")
      .def_readonly("source", &T::source, "file name or label used in error messages")
      .def_property_readonly("set", [](const T& t) {
        std::vector<std::string> v;
        for (const auto& r : t.rows) v.push_back(r.set);
        return v;
      }, "identify or verify, per row")
      .def_property_readonly("config", [](const T& t) { return table_ints(t, &R::config); })
      .def_property_readonly("repeat", [](const T& t) { return table_ints(t, &R::repeat); })
      .def_property_readonly("line", [](const T& t) { return table_ints(t, &R::line); })
      .def_property_readonly("target", [](const T& t) { return table_column<5>(t, [](const R& r) { return r.target.transpose(); }); },
                             "N x 5: x y z (mm) alpha beta (rad) of {O2}")
      .def_property_readonly("q", [](const T& t) { return table_column<5>(t, [](const R& r) { return r.q.transpose(); }); },
                             "N x 5 commands (mm)")
      .def_property_readonly("points", [](const T& t) {
        return table_column<9>(t, [](const R& r) { return Eigen::Map<const Eigen::Matrix<double, 1, 9>>(r.points.data()); });
      }, "N x 9 reflector centres M1 M2 M3 (tracker frame, mm)")
      .def_property_readonly("sigma", [](const T& t) {
        return table_column<9>(t, [](const R& r) { return Eigen::Map<const Eigen::Matrix<double, 1, 9>>(r.sigma.data()); });
      }, "N x 9 the points' own sigma per axis (m1x..m3z, mm; NaN: none given)")
      .def_readonly("notes", &T::notes, "what the reader noted (tracker imports)")
      .def("to_csv", &format_measurements, "the measurement CSV text");
  m.def("read_measurements", &read_measurements, py::arg("path"),
        "Reads a measurement CSV (errors name file, line and column).");
  m.def("parse_measurements", &parse_measurements, py::arg("text"), py::arg("source") = "<text>");
  m.def("import_points", [](const std::string& points, const std::string& plan, const std::string& pattern,
                            const std::string& units, bool allow_missing, const Mat3& layout, const std::string& order,
                            int repeats) {
    ImportPointsOptions o;
    o.pattern = pattern;
    o.units = units;
    o.allow_missing = allow_missing;
    o.layout = layout;
    o.order = order;
    o.repeats = repeats;
    return read_import_points(points, plan, o);
  }, py::arg("points"), py::arg("plan"), py::arg("pattern") = ImportPointsOptions{}.pattern, py::arg("units") = "",
        py::arg("allow_missing") = false, py::arg("layout") = reference_reflector_layout(),
        py::arg("order") = ImportPointsOptions{}.order, py::arg("repeats") = 0,
        "A tracker's point list (name, x, y, z [, time [s]] [, sigma]; a Leica CSV export, a SpatialAnalyzer "
        "export or a plain x,y,z list) measured on a plan -> a measurement table (its notes: what the reader noted).");
  m.def("environment", [](const MeasurementTable& t) {
    Eigen::MatrixXd v(static_cast<Eigen::Index>(t.rows.size()), 3);
    for (std::size_t i = 0; i < t.rows.size(); ++i) v.row(static_cast<Eigen::Index>(i)) = t.rows[i].environment.transpose();
    return v;
  }, py::arg("table"), "N x 3: the rows' temperature (C), pressure (hPa), humidity (%); NaN: not recorded");
  m.def("time_s", [](const MeasurementTable& t) {
    std::vector<double> v;
    for (const auto& r : t.rows) v.push_back(r.time_s);
    return v;
  }, py::arg("table"), "the rows' time stamps (s; -1: none)");
}

void BindReflectors(py::module_& m) {
  py::class_<TriangleCheck>(m, "TriangleCheck", "Side lengths of a measured reflector triangle against the layout's.")
      .def_readonly("sides_measured", &TriangleCheck::sides_measured, "|M2-M3|, |M3-M1|, |M1-M2| (mm)")
      .def_readonly("sides_nominal", &TriangleCheck::sides_nominal, "the same for the layout (mm)")
      .def_readonly("max_deviation_mm", &TriangleCheck::max_deviation_mm, "max |measured - nominal|")
      .def_readonly("ok", &TriangleCheck::ok, "within the tolerance");
  m.def("reference_reflector_layout", &reference_reflector_layout);
  m.def("tool_pose_from_reflectors", [](const Eigen::VectorXd& p9, const Mat3& layout) {
        return Eigen::Matrix4d(tool_pose_from_reflectors(points_of(p9), layout).matrix());
      }, py::arg("points"), py::arg("layout"),
      "Eq. (38): the 4x4 pose of {O3} in the tracker frame from M1 M2 M3 (9 values) and the layout (3x3 columns).");
  m.def("check_triangle", [](const Eigen::VectorXd& p9, const Mat3& layout, double tol) {
        return check_triangle(points_of(p9), layout, tol);
      }, py::arg("points"), py::arg("layout"), py::arg("tolerance_mm"));
}

void BindRepeatsAndRegistration(py::module_& m) {
  using C = ConfigMeasurement;
  py::class_<C>(m, "ConfigMeasurement", "One configuration with its repeats averaged.")
      .def_readonly("set", &C::set)
      .def_readonly("config", &C::config)
      .def_readonly("target", &C::target, "x y z (mm) alpha beta (rad)")
      .def_readonly("q", &C::q, "commands (mm)")
      .def_readonly("n_repeats", &C::n_repeats, "repeats used in the mean")
      .def_readonly("n_rejected", &C::n_rejected, "repeats left out for a failed triangle check")
      .def_readonly("mean_points", &C::mean_points, "3 x 3, columns M1..M3, tracker frame")
      .def_property_readonly("tool_pose_tracker", [](const C& c) { return Eigen::Matrix4d(c.tool_pose_tracker.matrix()); },
                             "4 x 4 pose of {O3} in the tracker frame")
      .def_readonly("spread_mm", &C::spread_mm, "max distance of a used repeat's point from the mean")
      .def_readonly("lines", &C::lines, "file lines of the repeats")
      .def_readonly("checks", &C::checks, "the triangle check of each line");
  m.def("average_repeats", [](const std::string& path, const Mat3& layout, double tol, bool drop) {
        return average_repeats(read_measurements(path), layout, tol, drop);
      }, py::arg("path"), py::arg("layout"), py::arg("triangle_tolerance_mm") = IdentifyOptions().triangle_tolerance_mm,
      py::arg("drop_bad_triangles") = false);
  py::class_<Registration>(m, "Registration", "A rigid registration of the tracker frame.")
      .def_property_readonly("T", [](const Registration& r) { return Eigen::Matrix4d(r.T.matrix()); },
                             "4 x 4, x_base = T x_tracker (det +1)")
      .def_readonly("residuals_mm", &Registration::residuals_mm, "per point |T x_tracker - x_base|")
      .def_readonly("rms_mm", &Registration::rms_mm)
      .def_readonly("max_mm", &Registration::max_mm);
  m.def("register_points", &register_points, py::arg("tracker_points"), py::arg("base_points"),
        "SVD registration (Eqs. 39-44) of corresponding points (3 x N each).");
}

void BindMeasurement(py::module_& m) {
  BindMeasurementTable(m);
  BindReflectors(m);
  BindRepeatsAndRegistration(m);
}
pdcal_py::Register reg(15, &BindMeasurement);
}  // namespace

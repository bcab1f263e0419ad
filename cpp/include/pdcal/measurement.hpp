// Laser-tracker measurements: the measurement CSV (reading, checking, writing), the
// tool pose from the three reflector centres (paper Eq. 38), averaging of repeated
// measurements, and the SVD registration of the tracker frame to the base frame
// (paper Eqs. 39-44, with the sign of the rotation fixed so that det(R) = +1).
//
// Units: engine mm and radians; the file says its units in the column names
// (x_mm, alpha_deg, ...), and only those units are accepted.
#pragma once
#include <array>
#include <limits>
#include <string>
#include <vector>

#include "pdcal/common.hpp"

namespace pdcal {

// ---- the measurement CSV ------------------------------------------------------

// One row of the file: one configuration measured once.
struct MeasurementRow {
  std::string set;  // "identify", "verify" or "drift" (the repeated reference, home-pose, configuration)
  int config = 0;   // index of the configuration within its set (>= 0)
  int repeat = 0;   // index of the repeat (>= 0)
  Vec5 target = Vec5::Zero();  // target X' of {O2} in {O1}: x, y, z mm, alpha, beta rad
  Vec5 q = Vec5::Zero();       // actuator commands g1..g5, mm
  Mat3 points = Mat3::Zero();  // columns M1, M2, M3: reflector centres in the tracker frame, mm; NaN column: not observed
  // Optional columns approach_g1..approach_g5: the direction each actuator approached from
  // (+1 from below, -1 from above; 0: not recorded, the file order then decides).
  std::array<int, 5> approach{};
  int line = 0;                // 1-based line number in the source text (0: not from a file)
  double time_s = kNoTime;     // optional column time_s: seconds since the campaign's start
  static constexpr double kNoTime = -1;  // time_s of a row without a time stamp
  // Optional columns temperature_c, pressure_hpa, humidity_pct: the air at the tracker (a
  // tracker export's weather station; NaN: not recorded).
  Vec3 environment = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  // Optional columns m1x_sigma_mm .. m3z_sigma_mm: each point's own standard uncertainty per
  // axis of the tracker frame (a tracker export's U(95) / 1.96, or its sigma column); the bundle
  // adds it to the tracker noise model's covariance at the point. NaN column: none given.
  Mat3 sigma = Mat3::Constant(std::numeric_limits<double>::quiet_NaN());
};
// The names of the optional environment columns, in MeasurementRow::environment's order.
const std::array<std::string, 3>& environment_columns();
// The names of the optional per-point uncertainty columns: m1x_sigma_mm, m1y_sigma_mm, ..., m3z_sigma_mm
// (reflector k, axis a at 3 k + a).
const std::array<std::string, 9>& sigma_columns();

// The rows of a measurement file.
struct MeasurementTable {
  std::string source;  // file name (or any label) used in error messages
  std::vector<MeasurementRow> rows;  // in file order
  std::vector<std::string> notes;    // what a reader noted but did not refuse (tracker imports: "FILE:LINE: ...")
};

// The columns of the file, in the order format_measurements writes them:
// set, config, repeat, x_mm, y_mm, z_mm, alpha_deg, beta_deg, g1_mm..g5_mm,
// m1x_mm, m1y_mm, m1z_mm, m2x_mm, ..., m3z_mm; then time_s when a row has a time stamp.
const std::vector<std::string>& measurement_columns();

// Parses the CSV text: blank lines are skipped, fields split at every comma (no quoting, no
// comments) and trimmed of spaces, tabs, \r, \f and \v (the engine's one CSV rule). The first
// line is the header; columns may come in any order. Throws Error "SOURCE:LINE: column NAME:
// ..." on: a missing column (all missing ones named), an unknown or duplicated column, a
// column with a wrong unit (x_m, alpha_rad, ...: the message says the unit expected), a wrong
// number of fields, a non-number, NaN or inf, a set other than identify/verify, a negative or
// non-integer config/repeat, a negative time_s (the optional column), a duplicated (set, config, repeat), repeats of one (set, config)
// whose target or commands differ, and a file with no data rows.
// A reflector's three cells may all be empty (not observed: a NaN column of points); one or
// two empty is an error naming the line and the column.
MeasurementTable parse_measurements(const std::string& text, const std::string& source);
// read_file + parse_measurements, with the path as the source.
MeasurementTable read_measurements(const std::string& path);

// Writes the table with the columns of measurement_columns(), one row per line, in
// table order. Numbers use format_double; angles go back to degrees choosing, among
// the doubles next to alpha/kDeg, the shortest one that parses back to the same
// radian value, so parse(format(t)) == t exactly for every table parse produced.
// Write it with write_file_atomic.
std::string format_measurements(const MeasurementTable& table);

// Throws Error "SOURCE:LINE: column gJ_mm: command V mm is below/above the stroke
// limit L mm of actuator gJ" for the first command outside [lo, hi] (mm, g1..g5).
void check_actuator_limits(const MeasurementTable& table, const std::array<double, 5>& lo,
                           const std::array<double, 5>& hi);

// ---- tool pose from the reflectors (paper Eq. 38) ------------------------------

// The frame of a reflector triangle, columns M1, M2, M3 of `points`: origin the
// centroid, r_x = (M2 - M3)/|M2 - M3|, r_y along M1 - (M2 + M3)/2 made orthogonal to
// r_x (r_z = r_x x r_y normalised, then r_y = r_z x r_x), so the rotation is proper
// even with noise. Throws Error when the triangle is degenerate or not finite.
Eigen::Isometry3d triangle_frame(const Mat3& points);

// Pose of the tool frame {O3} in the frame the points are measured in, for reflector
// centres `layout` (columns M1..M3 in {O3}): triangle_frame(measured) *
// triangle_frame(layout)^-1. For the reference layout triangle_frame(layout) = I.
Eigen::Isometry3d tool_pose_from_reflectors(const Mat3& measured_points, const Mat3& layout);

// The reference mechanism's reflector layout, Nominal().reflectors (columns M1..M3 in {O3};
// docs/reference-mechanism.md): an equilateral triangle of circumradius 80 mm in z = 0, M1 on +y.
Mat3 reference_reflector_layout();

// Side lengths of the measured triangle against the layout's.
struct TriangleCheck {
  Vec3 sides_measured = Vec3::Zero();  // |M2-M3|, |M3-M1|, |M1-M2|, mm
  Vec3 sides_nominal = Vec3::Zero();   // the same for the layout, mm
  double max_deviation_mm = 0;         // max |measured - nominal| over the sides
  bool ok = true;                      // max_deviation_mm <= tolerance_mm
};
// The side check of one measured triangle against the layout with tolerance_mm.
TriangleCheck check_triangle(const Mat3& measured, const Mat3& layout, double tolerance_mm);

// ---- averaging repeats ----------------------------------------------------------

// One configuration with its repeats averaged.
struct ConfigMeasurement {
  std::string set;
  int config = 0;
  Vec5 target = Vec5::Zero();  // as in the rows (x, y, z mm, alpha, beta rad)
  Vec5 q = Vec5::Zero();       // mm
  int n_repeats = 0;           // repeats used in the mean
  int n_rejected = 0;          // repeats left out for a failed triangle check
  int n_incomplete = 0;        // repeats with a reflector not observed (no triangle; not in the mean)
  Mat3 mean_points = Mat3::Zero();  // mean of the used repeats, columns M1..M3, tracker frame
  Eigen::Isometry3d tool_pose_tracker = Eigen::Isometry3d::Identity();  // {O3} in the tracker frame, from mean_points
  double spread_mm = 0;  // max distance of a used repeat's point from the mean point
  std::vector<int> lines;                 // file lines of all repeats, in repeat order
  std::vector<TriangleCheck> checks;      // the check of each of those lines (same order)
};

// Groups the rows by (set, config), identify first, then verify, each by config.
// Each repeat's triangle is checked against `layout` with `triangle_tolerance_mm`.
// A failed check: with drop_bad_triangles the repeat is left out (n_rejected), and a
// configuration left with none is an Error naming it and its lines; without, the
// failed check is an Error naming file, line and deviation. Repeats with a reflector not
// observed are left out of the mean (n_incomplete); a configuration with no complete repeat
// is kept with n_repeats = 0 and NaN mean_points (only point-level methods can use it).
std::vector<ConfigMeasurement> average_repeats(const MeasurementTable& table, const Mat3& layout,
                                               double triangle_tolerance_mm, bool drop_bad_triangles);

// ---- registration of the tracker frame to the base frame (Eqs. 39-44) --------

// The rigid transform of the tracker frame to the base frame, with its residuals.
struct Registration {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  // x_base = T * x_tracker; det(R) = +1
  Eigen::VectorXd residuals_mm;  // per point |T x_tracker - x_base|
  double rms_mm = 0;             // sqrt(mean residual^2)
  double max_mm = 0;
};

// Least-squares rigid transform from corresponding points (columns). With centred
// points, z = sum b_i t_i^T = U S V^T and R = U diag(1, 1, det(U V^T)) V^T, so R is
// always a rotation; p = mean(b) - R mean(t). Throws Error on different counts, fewer
// than 3 points, non-finite input, and collinear (or coincident) points.
Registration register_points(const Eigen::Matrix3Xd& tracker_points, const Eigen::Matrix3Xd& base_points);

// ---- the campaign's defaults ----------------------------------------------------

// Measurements per configuration unless a campaign says otherwise (the simulation's and the
// plan's).
constexpr int kDefaultRepeats = 3;

// x_mm, y_mm, z_mm, a_deg, b_deg, c_deg (R = rot_xyz(a, b, c)) -> the pose (engine units in,
// i.e. mm and rad).
Eigen::Isometry3d pose_from_xyzabc(const Vec6& xyzabc_rad);
// Where the tracker of data/tracker-sim-A stands: about 3.2 m from the base, translation
// (2500, -1800, 900) mm, rotation rot_xyz(0.3, -0.2, 2.4) rad (data/tracker-sim-A/truth.json).
Eigen::Isometry3d default_tracker_pose();

}  // namespace pdcal

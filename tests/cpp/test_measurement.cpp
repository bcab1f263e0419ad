// Tests of the measurement area: the CSV, the tool pose from the reflectors, the
// averaging of repeats and the SVD registration.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "pdcal/measurement.hpp"

using namespace pdcal;

namespace {

const std::string kSharedCsv = PDCAL_SOURCE_DIR "/data/tracker-sim-A/measurements.csv";

const std::string& shared_text() {
  static const std::string text = read_file(kSharedCsv);
  return text;
}

// Splits text into lines (without the line ends; the shared file has CRLF) and
// lines into fields.
std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string l;
  while (std::getline(in, l)) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
    out.push_back(l);
  }
  return out;
}
std::vector<std::string> fields_of(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream in(line);
  std::string f;
  while (std::getline(in, f, ',')) out.push_back(f);
  return out;
}
std::string join_fields(const std::vector<std::string>& f) {
  std::string s;
  for (std::size_t i = 0; i < f.size(); ++i) s += (i ? "," : "") + f[i];
  return s;
}

// The header and the first `n` data lines of the shared file.
std::string shared_head(std::size_t n) {
  auto ls = lines_of(shared_text());
  std::string s;
  for (std::size_t i = 0; i <= n && i < ls.size(); ++i) s += ls[i] + "\n";
  return s;
}

// Replaces field `col` (by header name) of data line `row` (1-based data row) of `text`.
std::string with_field(const std::string& text, const std::string& col, std::size_t row, const std::string& value) {
  auto ls = lines_of(text);
  auto header = fields_of(ls[0]);
  auto it = std::find(header.begin(), header.end(), col);
  if (it == header.end()) {
    ADD_FAILURE() << "no column " << col;
    return text;
  }
  auto f = fields_of(ls[row]);
  f[static_cast<std::size_t>(it - header.begin())] = value;
  ls[row] = join_fields(f);
  std::string s;
  for (auto& l : ls) s += l + "\n";
  return s;
}

// Expects parse_measurements to throw an Error whose message holds every substring.
void expect_parse_error(const std::string& text, std::initializer_list<std::string> parts) {
  try {
    parse_measurements(text, "m.csv");
    ADD_FAILURE() << "no error for:\n" << text.substr(0, 400);
  } catch (const Error& e) {
    std::string msg = e.what();
    for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
  }
}

void expect_same_rows(const MeasurementTable& a, const MeasurementTable& b, bool compare_lines = true) {
  ASSERT_EQ(a.rows.size(), b.rows.size());
  for (std::size_t i = 0; i < a.rows.size(); ++i) {
    const auto &x = a.rows[i], &y = b.rows[i];
    EXPECT_EQ(x.set, y.set) << i;
    EXPECT_EQ(x.config, y.config) << i;
    EXPECT_EQ(x.repeat, y.repeat) << i;
    EXPECT_TRUE(x.target == y.target) << i << "\n" << x.target.transpose() << "\n" << y.target.transpose();
    EXPECT_TRUE(x.q == y.q) << i;
    EXPECT_TRUE(x.points == y.points) << i;
    if (compare_lines) {
      EXPECT_EQ(x.line, y.line) << i;
    }
  }
}

Eigen::Isometry3d random_pose(std::mt19937& rng, double translation) {
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::Quaterniond qr(u(rng), u(rng), u(rng), u(rng));
  qr.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = qr.toRotationMatrix();
  T.translation() = translation * Vec3(u(rng), u(rng), u(rng));
  return T;
}

Mat3 transform(const Eigen::Isometry3d& T, const Mat3& p) {
  Mat3 out;
  for (int i = 0; i < 3; ++i) out.col(i) = T * Vec3(p.col(i));
  return out;
}

double rotation_angle(const Mat3& a, const Mat3& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

}  // namespace

// ---- the CSV --------------------------------------------------------------------

TEST(MeasurementCsv, ReadsSharedData) {
  MeasurementTable t = read_measurements(kSharedCsv);
  EXPECT_EQ(t.source, kSharedCsv);
  ASSERT_EQ(t.rows.size(), 150u);
  int n_identify = 0, n_verify = 0;
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const auto& r = t.rows[i];
    EXPECT_EQ(r.line, static_cast<int>(i) + 2);
    EXPECT_GE(r.repeat, 0);
    EXPECT_LE(r.repeat, 2);
    (r.set == "identify" ? n_identify : n_verify)++;
  }
  EXPECT_EQ(n_identify, 90);
  EXPECT_EQ(n_verify, 60);
  // First row: identify,0,0,-85.714286,542.307692,550.909091,2,4,260.122158,...,3515.554785,...
  const auto& r0 = t.rows[0];
  EXPECT_EQ(r0.set, "identify");
  EXPECT_DOUBLE_EQ(r0.target(0), -85.714286);
  EXPECT_DOUBLE_EQ(r0.target(3), 2.0 * kDeg);
  EXPECT_DOUBLE_EQ(r0.target(4), 4.0 * kDeg);
  EXPECT_DOUBLE_EQ(r0.q(0), 260.122158);
  EXPECT_DOUBLE_EQ(r0.q(4), 228.280356);
  EXPECT_DOUBLE_EQ(r0.points(0, 0), 3515.554785);  // m1x
  EXPECT_DOUBLE_EQ(r0.points(2, 2), -387.879040);  // m3z
  EXPECT_DOUBLE_EQ(r0.points(1, 1), 227.742530);   // m2y

  auto configs = average_repeats(t, reference_reflector_layout(), 0.5, false);
  ASSERT_EQ(configs.size(), 50u);
  for (std::size_t i = 0; i < configs.size(); ++i) {
    EXPECT_EQ(configs[i].set, i < 30 ? "identify" : "verify");
    EXPECT_EQ(configs[i].config, static_cast<int>(i < 30 ? i : i - 30));
    EXPECT_EQ(configs[i].n_repeats, 3);
  }
}

TEST(MeasurementCsv, ShuffledColumnsGiveSameTable) {
  const MeasurementTable ref = parse_measurements(shared_text(), "a");
  auto ls = lines_of(shared_text());
  const std::size_t nf = fields_of(ls[0]).size();
  std::vector<std::size_t> perm(nf);
  for (std::size_t i = 0; i < nf; ++i) perm[i] = i;
  std::mt19937 rng(7);
  std::shuffle(perm.begin(), perm.end(), rng);
  // Shuffled columns, padding spaces, CRLF line ends and empty lines inserted after
  // the header: the data lines move down by one.
  std::string text;
  for (std::size_t l = 0; l < ls.size(); ++l) {
    auto f = fields_of(ls[l]);
    std::vector<std::string> g;
    for (std::size_t k : perm) g.push_back((l % 2 ? "  " : "") + f[k] + (l % 3 ? " \t" : ""));
    text += join_fields(g) + "\r\n";
    if (l == 0) text += "   \r\n";
  }
  text += "\n\n";
  MeasurementTable t = parse_measurements(text, "b");
  EXPECT_EQ(t.source, "b");
  expect_same_rows(ref, t, false);
  for (std::size_t i = 0; i < t.rows.size(); ++i) EXPECT_EQ(t.rows[i].line, ref.rows[i].line + 1);
}

TEST(MeasurementCsv, RoundTripIsExact) {
  // The shared file: parse -> format -> parse gives the same table, and formatting
  // again the same text.
  const MeasurementTable t = parse_measurements(shared_text(), "s");
  const std::string f1 = format_measurements(t);
  const MeasurementTable t2 = parse_measurements(f1, "s");
  expect_same_rows(t, t2);
  EXPECT_EQ(format_measurements(t2), f1);
  // Degrees come back in their short form.
  EXPECT_NE(f1.find("identify,0,0,-85.714286,542.307692,550.909091,2,4,"), std::string::npos) << f1.substr(0, 300);

  // Full-precision random values (degrees written with 17 digits).
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1000, 1000), ua(-5, 5);
  std::string text = join_fields(measurement_columns()) + "\n";
  char buf[64];
  for (int c = 0; c < 20; ++c) {
    std::vector<std::string> common;
    for (int k = 0; k < 10; ++k) {
      std::snprintf(buf, sizeof buf, "%.17g", (k == 3 || k == 4) ? ua(rng) : u(rng));
      common.push_back(buf);
    }
    for (int r = 0; r < 2; ++r) {
      std::vector<std::string> f{c % 2 ? "verify" : "identify", std::to_string(c), std::to_string(r)};
      f.insert(f.end(), common.begin(), common.end());
      for (int k = 0; k < 9; ++k) {
        std::snprintf(buf, sizeof buf, "%.17g", u(rng) * 3.7);
        f.push_back(buf);
      }
      text += join_fields(f) + "\n";
    }
  }
  const MeasurementTable r1 = parse_measurements(text, "r");
  const MeasurementTable r2 = parse_measurements(format_measurements(r1), "r");
  expect_same_rows(r1, r2);
}

TEST(MeasurementCsv, FormatWritesAtomicallyAndReadsBack) {
  const MeasurementTable t = parse_measurements(shared_head(6), "h");
  const std::string path = ::testing::TempDir() + "pdcal_measurement_roundtrip.csv";
  write_file_atomic(path, format_measurements(t));
  const MeasurementTable back = read_measurements(path);
  EXPECT_EQ(back.source, path);
  expect_same_rows(t, back);
  std::remove(path.c_str());
}

TEST(MeasurementCsv, HeaderErrors) {
  const std::string good = shared_head(3);
  auto header_with = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  // Missing columns: all of them named.
  {
    auto ls = lines_of(good);
    std::string s;
    for (auto& l : ls) {
      auto f = fields_of(l);
      f.erase(f.begin() + 14);  // m1y_mm
      f.erase(f.begin() + 8);   // g1_mm
      s += join_fields(f) + "\n";
    }
    expect_parse_error(s, {"m.csv:1:", "missing columns", "g1_mm", "m1y_mm"});
  }
  // Wrong units say what is expected.
  expect_parse_error(header_with("x_mm", "x_m"), {"m.csv:1:", "column x_m", "wrong unit", "expected x_mm"});
  expect_parse_error(header_with("alpha_deg", "alpha_rad"), {"column alpha_rad", "expected alpha_deg", "degrees"});
  expect_parse_error(header_with("m2z_mm", "m2z_in"), {"column m2z_in", "expected m2z_mm", "millimetres"});
  expect_parse_error(header_with("g3_mm", "g3"), {"column g3", "no unit", "expected g3_mm"});
  // Unknown columns named; duplicated columns.
  {
    auto ls = lines_of(good);
    std::string s;
    for (std::size_t i = 0; i < ls.size(); ++i) s += ls[i] + (i == 0 ? ",temperature_C,operator" : ",21.5,bob") + "\n";
    expect_parse_error(s, {"m.csv:1:", "unknown columns", "temperature_C", "operator"});
  }
  {
    auto ls = lines_of(good);
    std::string s;
    for (std::size_t i = 0; i < ls.size(); ++i) s += ls[i] + (i == 0 ? ",y_mm" : ",1") + "\n";
    expect_parse_error(s, {"m.csv:1:", "column y_mm", "twice"});
  }
  // Empty file, header only.
  expect_parse_error("", {"m.csv", "empty file"});
  expect_parse_error("\n  \n", {"m.csv", "empty file"});
  expect_parse_error(lines_of(good)[0] + "\n", {"m.csv:1:", "no data rows"});
}

TEST(MeasurementCsv, FieldErrorsNameLineAndColumn) {
  const std::string good = shared_head(6);
  EXPECT_NO_THROW(parse_measurements(good, "m.csv"));
  expect_parse_error(with_field(good, "y_mm", 2, "abc"), {"m.csv:3:", "column y_mm", "'abc' is not a number"});
  expect_parse_error(with_field(good, "m2x_mm", 4, ""), {"m.csv:5:", "column m2x_mm", "empty"});
  expect_parse_error(with_field(good, "m2x_mm", 4, "3382.4mm"), {"m.csv:5:", "column m2x_mm", "not a number"});
  expect_parse_error(with_field(good, "g2_mm", 1, "nan"), {"m.csv:2:", "column g2_mm", "not finite"});
  expect_parse_error(with_field(good, "m3z_mm", 6, "-inf"), {"m.csv:7:", "column m3z_mm", "not finite"});
  expect_parse_error(with_field(good, "z_mm", 3, "1e999"), {"m.csv:4:", "column z_mm", "range"});
  expect_parse_error(with_field(good, "set", 2, "train"), {"m.csv:3:", "column set", "identify or verify"});
  expect_parse_error(with_field(good, "config", 5, "-1"), {"m.csv:6:", "column config", "negative"});
  expect_parse_error(with_field(good, "repeat", 5, "1.5"), {"m.csv:6:", "column repeat", "not an integer"});
  expect_parse_error(with_field(good, "repeat", 5, "one"), {"m.csv:6:", "column repeat", "not an integer"});
  // Wrong number of fields (one missing, one extra trailing comma).
  {
    auto ls = lines_of(good);
    ls[3] = ls[3].substr(0, ls[3].rfind(','));
    std::string s;
    for (auto& l : ls) s += l + "\n";
    expect_parse_error(s, {"m.csv:4:", "wrong number of fields", "expected 22", "found 21"});
    ls = lines_of(good);
    ls[2] += ",";
    s.clear();
    for (auto& l : ls) s += l + "\n";
    expect_parse_error(s, {"m.csv:3:", "expected 22", "found 23"});
  }
  // Duplicated (set, config, repeat): data row 2 becomes repeat 0 again.
  expect_parse_error(with_field(good, "repeat", 2, "0"), {"m.csv:3:", "repeat 0", "duplicates line 2"});
  // Integer-valued forms of an index are accepted.
  EXPECT_NO_THROW(parse_measurements(with_field(good, "repeat", 3, "2.0"), "m.csv"));
}

TEST(MeasurementCsv, InconsistentRepeatsAreErrors) {
  const std::string good = shared_head(6);
  // Data rows 1-3 are identify config 0; row 3 with another target or command.
  expect_parse_error(with_field(good, "x_mm", 3, "-85.7"),
                     {"m.csv:4:", "column x_mm", "inconsistent repeats", "line 2"});
  expect_parse_error(with_field(good, "beta_deg", 2, "4.5"), {"m.csv:3:", "column beta_deg", "4.5", "inconsistent"});
  expect_parse_error(with_field(good, "g5_mm", 2, "228.28"), {"m.csv:3:", "column g5_mm", "inconsistent"});
  // Another config with the same target is fine (it is another configuration).
  EXPECT_NO_THROW(parse_measurements(with_field(good, "config", 3, "7"), "m.csv"));
}

TEST(MeasurementCsv, ActuatorLimits) {
  const MeasurementTable t = read_measurements(kSharedCsv);
  // The reference strokes.
  const std::array<double, 5> lo{0, 280, 280, 140, 140}, hi{460, 640, 640, 300, 300};
  EXPECT_NO_THROW(check_actuator_limits(t, lo, hi));
  // g4 of the first row is 211.158188: an upper limit of 211 stops there.
  std::array<double, 5> hi2 = hi;
  hi2[3] = 211;
  try {
    check_actuator_limits(t, lo, hi2);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    std::string m = e.what();
    EXPECT_NE(m.find(kSharedCsv + ":2:"), std::string::npos) << m;
    EXPECT_NE(m.find("g4"), std::string::npos) << m;
    EXPECT_NE(m.find("above the upper stroke limit 211 mm"), std::string::npos) << m;
  }
  std::array<double, 5> lo2 = lo;
  lo2[0] = 261;  // g1 of the first row is 260.122158
  try {
    check_actuator_limits(t, lo2, hi);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    std::string m = e.what();
    EXPECT_NE(m.find(":2: column g1_mm"), std::string::npos) << m;
    EXPECT_NE(m.find("below the lower stroke limit 261 mm"), std::string::npos) << m;
  }
  std::array<double, 5> bad = hi;
  bad[1] = 100;
  EXPECT_THROW(check_actuator_limits(t, lo, bad), Error);
}

// ---- tool pose from the reflectors ---------------------------------------------

TEST(MeasurementTriangle, ReferenceLayoutFrameIsIdentity) {
  const Mat3 L = reference_reflector_layout();
  EXPECT_NEAR(L(0, 1), 69.282032, 1e-6);
  const Eigen::Isometry3d T = triangle_frame(L);
  EXPECT_LT((T.matrix() - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-14);
  const TriangleCheck c = check_triangle(L, L, 1e-9);
  EXPECT_TRUE(c.ok);
  EXPECT_NEAR(c.sides_nominal(0), 138.56406460551017, 1e-12);
  EXPECT_NEAR(c.sides_nominal(1), 138.56406460551017, 1e-12);
  EXPECT_NEAR(c.sides_nominal(2), 138.56406460551017, 1e-12);
}

TEST(MeasurementTriangle, ToolPoseRecoveredFromTransformedLayout) {
  std::mt19937 rng(42);
  Mat3 irregular;  // an asymmetric layout whose centroid is not the tool origin
  irregular.col(0) = Vec3(5, 90, 3);
  irregular.col(1) = Vec3(60, -30, -2);
  irregular.col(2) = Vec3(-75, -45, 10);
  for (const Mat3& L : {reference_reflector_layout(), irregular}) {
    for (int k = 0; k < 20; ++k) {
      const Eigen::Isometry3d T = random_pose(rng, 3000);
      const Eigen::Isometry3d est = tool_pose_from_reflectors(transform(T, L), L);
      EXPECT_LT((est.linear() - T.linear()).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_LT((est.translation() - T.translation()).norm(), 1e-9);
      EXPECT_NEAR(est.linear().determinant(), 1.0, 1e-12);
    }
  }
  // With noise the rotation stays proper (orthonormal, det +1).
  std::normal_distribution<double> n(0, 0.05);
  Mat3 noisy = reference_reflector_layout();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) noisy(i, j) += n(rng);
  const Eigen::Isometry3d F = triangle_frame(noisy);
  EXPECT_LT((F.linear().transpose() * F.linear() - Mat3::Identity()).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_NEAR(F.linear().determinant(), 1.0, 1e-14);
}

TEST(MeasurementTriangle, CheckFlagsPointMovedBy1mm) {
  std::mt19937 rng(5);
  const Mat3 L = reference_reflector_layout();
  const Eigen::Isometry3d T = random_pose(rng, 2000);
  Mat3 P = transform(T, L);
  EXPECT_TRUE(check_triangle(P, L, 0.1).ok);
  EXPECT_LT(check_triangle(P, L, 0.1).max_deviation_mm, 1e-9);
  // M1 moved 1 mm away from the centroid: |M3-M1| and |M1-M2| grow by ~0.87 mm.
  P.col(0) += T.linear() * Vec3(0, 1, 0);
  const TriangleCheck c = check_triangle(P, L, 0.1);
  EXPECT_FALSE(c.ok);
  EXPECT_NEAR(c.max_deviation_mm, 0.866, 0.01);
  EXPECT_NEAR(c.sides_measured(0), c.sides_nominal(0), 1e-9);  // |M2-M3| unchanged
}

TEST(MeasurementTriangle, DegenerateTrianglesThrow) {
  Mat3 P = reference_reflector_layout();
  P.col(2) = P.col(1);
  EXPECT_THROW(triangle_frame(P), Error);
  Mat3 Q;
  Q.col(0) = Vec3(0, 0, 0);
  Q.col(1) = Vec3(1, 1, 1);
  Q.col(2) = Vec3(-2, -2, -2);
  EXPECT_THROW(triangle_frame(Q), Error);
  Mat3 N = reference_reflector_layout();
  N(0, 0) = std::nan("");
  EXPECT_THROW(triangle_frame(N), Error);
}

// ---- averaging repeats ---------------------------------------------------------

TEST(MeasurementRepeats, SharedDataAverageSpreadAndSides) {
  const MeasurementTable t = read_measurements(kSharedCsv);
  const Mat3 L = reference_reflector_layout();
  const auto configs = average_repeats(t, L, 0.1, false);  // no repeat fails at 0.1 mm
  ASSERT_EQ(configs.size(), 50u);
  double max_spread = 0, max_side_dev = 0;
  for (const auto& c : configs) {
    EXPECT_EQ(c.n_repeats, 3);
    EXPECT_EQ(c.n_rejected, 0);
    ASSERT_EQ(c.lines.size(), 3u);
    ASSERT_EQ(c.checks.size(), 3u);
    EXPECT_LT(c.spread_mm, 0.1) << c.set << " " << c.config;
    max_spread = std::max(max_spread, c.spread_mm);
    for (const auto& chk : c.checks) {
      EXPECT_TRUE(chk.ok);
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(chk.sides_measured(i), 138.564, 0.1);
      max_side_dev = std::max(max_side_dev, chk.max_deviation_mm);
    }
    const TriangleCheck mean_chk = check_triangle(c.mean_points, L, 0.1);
    EXPECT_TRUE(mean_chk.ok);
    // The pose is the one of the mean points, a proper rotation.
    const Eigen::Isometry3d P = tool_pose_from_reflectors(c.mean_points, L);
    EXPECT_TRUE(P.isApprox(c.tool_pose_tracker));
    EXPECT_NEAR(c.tool_pose_tracker.linear().determinant(), 1.0, 1e-12);
  }
  // Lines of identify config 0 are 2, 3, 4 (rows in file order).
  EXPECT_EQ(configs[0].lines, (std::vector<int>{2, 3, 4}));
  EXPECT_GT(max_spread, 0.005);  // there is noise
  EXPECT_GT(max_side_dev, 0.01);

  // Identify config 0 in the base frame, with the true tracker pose of truth.json,
  // lands on the true tool pose within the tracker noise.
  Eigen::Matrix4d Tb;
  Tb << -0.7226949353121465, -0.6619988878205272, -0.19866933079506122, 2500.0,  //
      0.6885875996447678, -0.6648021384636392, -0.28962947762551555, -1800.0,    //
      0.05965859610843474, -0.3461149942122663, 0.9362933635841992, 900.0,       //
      0, 0, 0, 1;
  const Eigen::Isometry3d tracker_in_base(Tb);
  const Eigen::Isometry3d tool_base = tracker_in_base * configs[0].tool_pose_tracker;
  const Vec3 p_true(-80.23699278110861, 540.0756935894702, 631.4795155981726);
  const Mat3 R_true = (Eigen::AngleAxisd(1.645951977659398 * kDeg, Vec3::UnitX()) *
                       Eigen::AngleAxisd(3.8440911211458313 * kDeg, Vec3::UnitY()) *
                       Eigen::AngleAxisd(0.2925636229074808 * kDeg, Vec3::UnitZ()))
                          .toRotationMatrix();
  EXPECT_LT((tool_base.translation() - p_true).norm(), 0.05);
  EXPECT_LT(rotation_angle(tool_base.linear(), R_true), 0.05 * kDeg);
}

TEST(MeasurementRepeats, OrderedIdentifyThenVerifyByConfig) {
  // Rows deliberately out of order: verify first, configs descending.
  const std::string h = join_fields(measurement_columns()) + "\n";
  std::string text = h;
  const Mat3 L = reference_reflector_layout();
  auto row = [&](const std::string& set, int config, int repeat) {
    std::string s = set + "," + std::to_string(config) + "," + std::to_string(repeat) + ",1,2,3,0.5,-0.5,10,20,30,40,50";
    for (int m = 0; m < 3; ++m)
      for (int k = 0; k < 3; ++k) s += "," + format_double(L(k, m) + 1000 * k);
    return s + "\n";
  };
  text += row("verify", 2, 0) + row("identify", 5, 1) + row("verify", 0, 0) + row("identify", 5, 0) +
          row("identify", 1, 0);
  const auto c = average_repeats(parse_measurements(text, "o"), L, 0.1, false);
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c[0].set + std::to_string(c[0].config), "identify1");
  EXPECT_EQ(c[1].set + std::to_string(c[1].config), "identify5");
  EXPECT_EQ(c[2].set + std::to_string(c[2].config), "verify0");
  EXPECT_EQ(c[3].set + std::to_string(c[3].config), "verify2");
  EXPECT_EQ(c[1].n_repeats, 2);
  EXPECT_EQ(c[1].lines, (std::vector<int>{5, 3}));  // repeat order
  EXPECT_NEAR(c[1].target(3), 0.5 * kDeg, 1e-15);
  EXPECT_LT((c[1].tool_pose_tracker.translation() - Vec3(0, 1000, 2000)).norm(), 1e-9);
  EXPECT_EQ(c[1].spread_mm, 0.0);
}

TEST(MeasurementRepeats, BadTrianglesFlaggedDroppedOrErrors) {
  MeasurementTable t = parse_measurements(shared_head(9), "m.csv");  // identify configs 0, 1, 2
  const Mat3 L = reference_reflector_layout();
  // Repeat 1 of config 1 (line 6): M3 moved by 1 mm along M3 - M1.
  MeasurementRow& r = t.rows[4];
  ASSERT_EQ(r.line, 6);
  r.points.col(2) += (r.points.col(2) - r.points.col(0)).normalized();
  try {
    average_repeats(t, L, 0.1, false);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    std::string m = e.what();
    EXPECT_NE(m.find("m.csv:6:"), std::string::npos) << m;
    EXPECT_NE(m.find("config 1 repeat 1"), std::string::npos) << m;
    EXPECT_NE(m.find("deviates 0.99"), std::string::npos) << m;  // 1 mm move, less noise
    EXPECT_NE(m.find("tolerance 0.1000 mm"), std::string::npos) << m;
  }
  auto c = average_repeats(t, L, 0.1, true);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[1].n_repeats, 2);
  EXPECT_EQ(c[1].n_rejected, 1);
  EXPECT_EQ(c[1].lines, (std::vector<int>{5, 6, 7}));
  EXPECT_TRUE(c[1].checks[0].ok);
  EXPECT_FALSE(c[1].checks[1].ok);
  EXPECT_NEAR(c[1].checks[1].max_deviation_mm, 1.0, 0.1);
  EXPECT_TRUE(c[1].mean_points.isApprox(0.5 * (t.rows[3].points + t.rows[5].points), 1e-15));
  EXPECT_LT(c[1].spread_mm, 0.1);
  // A looser tolerance accepts it.
  EXPECT_EQ(average_repeats(t, L, 2.0, false)[1].n_repeats, 3);
  // Every repeat of config 2 bad: an error naming the configuration and its lines.
  for (int i = 6; i < 9; ++i) t.rows[i].points.col(0) *= 1.01;
  try {
    average_repeats(t, L, 0.1, true);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    std::string m = e.what();
    EXPECT_NE(m.find("identify config 2"), std::string::npos) << m;
    EXPECT_NE(m.find("lines 8, 9, 10"), std::string::npos) << m;
  }
  EXPECT_THROW(average_repeats(t, L, -1, true), Error);
}

// ---- registration ----------------------------------------------------------------

TEST(MeasurementRegistration, RecoversRandomTransformExactly) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-300, 300);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::Isometry3d T = random_pose(rng, 3000);
    const int n = 3 + trial * 5;
    Eigen::Matrix3Xd tr(3, n), base(3, n);
    for (int i = 0; i < n; ++i) {
      tr.col(i) = Vec3(u(rng), u(rng), u(rng)) + Vec3(3000, 0, 0);
      base.col(i) = T * Vec3(tr.col(i));
    }
    const Registration reg = register_points(tr, base);
    EXPECT_LT((reg.T.linear() - T.linear()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((reg.T.translation() - T.translation()).norm(), 1e-8);
    EXPECT_NEAR(reg.T.linear().determinant(), 1.0, 1e-12);
    EXPECT_LT(reg.rms_mm, 1e-8);
    EXPECT_LT(reg.max_mm, 1e-8);
    EXPECT_EQ(reg.residuals_mm.size(), n);
  }
}

TEST(MeasurementRegistration, NoiseGivesRmsNearNoiseLevel) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-150, 150);
  const double sigma = 0.015;  // mm per coordinate, like the tracker
  std::normal_distribution<double> noise(0, sigma);
  const Eigen::Isometry3d T = random_pose(rng, 3000);
  const int n = 300;
  Eigen::Matrix3Xd tr(3, n), base(3, n);
  for (int i = 0; i < n; ++i) {
    tr.col(i) = Vec3(u(rng), u(rng) + 550, u(rng) + 500);
    base.col(i) = T * Vec3(tr.col(i)) + Vec3(noise(rng), noise(rng), noise(rng));
  }
  const Registration reg = register_points(tr, base);
  // Per-point residual rms ~ sigma sqrt(3) (less the 6 fitted degrees of freedom).
  const double expected = sigma * std::sqrt(3.0 * (1.0 - 6.0 / (3.0 * n)));
  EXPECT_NEAR(reg.rms_mm, expected, 0.15 * expected);
  EXPECT_GE(reg.max_mm, reg.rms_mm);
  EXPECT_NEAR(reg.rms_mm, std::sqrt(reg.residuals_mm.squaredNorm() / n), 1e-15);
  EXPECT_LT(rotation_angle(reg.T.linear(), T.linear()), 1e-4);
  EXPECT_LT((reg.T.translation() - T.translation()).norm(), 0.05);
}

TEST(MeasurementRegistration, ReflectionCasesGiveProperRotation) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-200, 200);
  // (a) Coplanar points: z has rank 2, its third singular vectors have a free sign.
  {
    const Eigen::Isometry3d T = random_pose(rng, 1000);
    const int n = 8;
    Eigen::Matrix3Xd tr(3, n), base(3, n);
    for (int i = 0; i < n; ++i) {
      tr.col(i) = Vec3(u(rng), u(rng), 0);
      base.col(i) = T * Vec3(tr.col(i));
    }
    const Registration reg = register_points(tr, base);
    EXPECT_NEAR(reg.T.linear().determinant(), 1.0, 1e-12);
    EXPECT_LT((reg.T.linear() - T.linear()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT(reg.max_mm, 1e-9);
    // The three-point minimum is coplanar too.
    const Registration reg3 = register_points(tr.leftCols(3), base.leftCols(3));
    EXPECT_NEAR(reg3.T.linear().determinant(), 1.0, 1e-12);
    EXPECT_LT(reg3.max_mm, 1e-9);
  }
  // (b) A mirrored noisy set: the plain SVD solution U V^T is a reflection.
  {
    const int n = 20;
    Eigen::Matrix3Xd tr(3, n), base(3, n);
    std::normal_distribution<double> noise(0, 0.1);
    for (int i = 0; i < n; ++i) {
      tr.col(i) = Vec3(u(rng), u(rng), u(rng));
      base.col(i) = Vec3(tr(0, i), tr(1, i), -tr(2, i)) + Vec3(noise(rng), noise(rng), noise(rng));
    }
    const Eigen::Matrix3Xd ct = tr.colwise() - Vec3(tr.rowwise().mean());
    const Eigen::Matrix3Xd cb = base.colwise() - Vec3(base.rowwise().mean());
    Eigen::JacobiSVD<Mat3> svd(cb * ct.transpose(), Eigen::ComputeFullU | Eigen::ComputeFullV);
    ASSERT_LT((svd.matrixU() * svd.matrixV().transpose()).determinant(), 0);  // the plain answer reflects
    const Registration reg = register_points(tr, base);
    EXPECT_NEAR(reg.T.linear().determinant(), 1.0, 1e-12);
    EXPECT_LT((reg.T.linear().transpose() * reg.T.linear() - Mat3::Identity()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_GT(reg.rms_mm, 1.0);  // a rotation cannot fit a mirror image
  }
}

TEST(MeasurementRegistration, BadInputThrows) {
  auto expect_msg = [](const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b, const std::string& part) {
    try {
      register_points(a, b);
      ADD_FAILURE() << "no error, expected " << part;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  Eigen::Matrix3Xd line(3, 5), plane(3, 5);
  for (int i = 0; i < 5; ++i) {
    line.col(i) = Vec3(1, 2, 3) + i * Vec3(10, -5, 2);
    plane.col(i) = Vec3(i * i, 3 * i - i * i, 1);
  }
  expect_msg(line, plane, "rank-deficient: the tracker points are collinear");
  expect_msg(plane, line, "rank-deficient: the base points are collinear");
  Eigen::Matrix3Xd same(3, 4);
  same.colwise() = Vec3(1, 2, 3);
  expect_msg(same, plane.leftCols(4), "coincide");
  expect_msg(plane.leftCols(2), plane.leftCols(2), "at least 3");
  expect_msg(plane, plane.leftCols(4), "5 tracker points but 4 base points");
  Eigen::Matrix3Xd bad = plane;
  bad(1, 2) = std::nan("");
  expect_msg(bad, plane, "tracker point 2 is not finite");
  bad = plane;
  bad(0, 4) = HUGE_VAL;
  expect_msg(plane, bad, "base point 4 is not finite");
  EXPECT_NO_THROW(register_points(plane, plane));
}

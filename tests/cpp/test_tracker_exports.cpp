// Tests of the tracker exports read as they come (issue 24; calib/tracker_exports.cpp): the
// Leica CSV export of data/tracker-sim-B imports to that campaign's measurements and
// calibration; a SpatialAnalyzer export and a plain x,y,z list give the same table; the
// faults of real exports (Delete, a repeated time stamp, a U(95) outlier, mixed units, a
// missing column) are notes or errors with their line.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "pdcal/identification.hpp"
#include "pdcal/import_points.hpp"
#include "test_util.hpp"

using namespace pdcal;

namespace {

const std::string kSimB = PDCAL_SOURCE_DIR "/data/tracker-sim-B";

const std::string& leica_text() {
  static const std::string t = read_file(kSimB + "/leica-export.csv");
  return t;
}
const std::string& plan_text() {
  static const std::string t = read_file(kSimB + "/plan.csv");
  return t;
}
MeasurementTable import_text(const std::string& points, const ImportPointsOptions& o = ImportPointsOptions()) {
  return import_points(points, "export.csv", plan_text(), "plan.csv", o);
}
ImportPointsOptions allow_missing() {
  ImportPointsOptions o;
  o.allow_missing = true;
  return o;
}

// The identify and drift rows of the campaign's own measurement file.
MeasurementTable campaign_rows() {
  MeasurementTable t = read_measurements(kSimB + "/measurements.csv");
  MeasurementTable out;
  for (const auto& r : t.rows)
    if (r.set != "verify") out.rows.push_back(r);
  return out;
}

void expect_same_rows(const MeasurementTable& a, const MeasurementTable& b) {
  ASSERT_EQ(a.rows.size(), b.rows.size());
  for (std::size_t i = 0; i < a.rows.size(); ++i) {
    const MeasurementRow &x = a.rows[i], &y = b.rows[i];
    EXPECT_EQ(x.set, y.set) << i;
    EXPECT_EQ(x.config, y.config) << i;
    EXPECT_EQ(x.repeat, y.repeat) << i;
    EXPECT_LT((x.target - y.target).norm(), 1e-12) << i;
    EXPECT_LT((x.q - y.q).norm(), 1e-12) << i;
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(x.points.col(k).allFinite(), y.points.col(k).allFinite()) << i;
      if (x.points.col(k).allFinite()) EXPECT_EQ(x.points.col(k), y.points.col(k)) << i << " " << k;
    }
  }
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> out;
  std::size_t a = 0;
  while (a < text.size()) {
    const std::size_t b = text.find('\n', a);
    out.push_back(text.substr(a, b == std::string::npos ? std::string::npos : b - a));
    if (b == std::string::npos) break;
    a = b + 1;
  }
  return out;
}
std::string join_lines(const std::vector<std::string>& l) {
  std::string s;
  for (const auto& x : l) s += x + "\n";
  return s;
}
std::vector<std::string> fields(const std::string& line) {
  std::vector<std::string> f;
  std::size_t a = 0;
  for (;;) {
    const std::size_t b = line.find(',', a);
    f.push_back(line.substr(a, b == std::string::npos ? std::string::npos : b - a));
    if (b == std::string::npos) return f;
    a = b + 1;
  }
}

std::string error_of(const std::string& points, const ImportPointsOptions& o = allow_missing()) {
  try {
    import_text(points, o);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(TrackerExports, LeicaExportImportsToTheCampaignsMeasurements) {
  const MeasurementTable t = import_text(leica_text(), allow_missing());
  expect_same_rows(t, campaign_rows());
  const MeasurementTable ref = campaign_rows();
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    EXPECT_NEAR(t.rows[i].time_s, ref.rows[i].time_s, 1e-5) << i;  // from the time stamps
    EXPECT_TRUE(std::isfinite(t.rows[i].environment[0]));
    EXPECT_NEAR(t.rows[i].environment[1], 1013.2, 1e-9);
  }
  EXPECT_NEAR(t.rows.back().environment[0] - t.rows.front().environment[0], 1.3, 0.05);
  // The notes: the deleted shot (line 11), the three points not measured, the unused columns.
  bool deleted = false, unused = false;
  int not_measured = 0;
  for (const auto& n : t.notes) {
    deleted = deleted || n == "export.csv:11: row flagged Delete = TRUE: skipped";
    unused = unused || n.find("columns not used by pdcal (ignored): Tilt  [deg], Q0, Q1, Q2, Q3, Image RMS  [µm]") !=
                           std::string::npos;
    not_measured += n.find("the point was not measured") != std::string::npos ? 1 : 0;
  }
  EXPECT_TRUE(deleted);
  EXPECT_TRUE(unused);
  EXPECT_EQ(not_measured, 3);
  // The environment survives the measurement file.
  const MeasurementTable back = parse_measurements(format_measurements(t), "meas.csv");
  EXPECT_EQ(back.rows[5].environment, t.rows[5].environment);
  // Without --allow-missing the points not measured are an error.
  EXPECT_NE(error_of(leica_text(), ImportPointsOptions()).find("missing point of plan row"), std::string::npos);
}

TEST(TrackerExports, LeicaExportIdentifiesToTheSameCalibration) {
  IdentifyOptions o;
  o.compute_covariance = false;
  MeasurementTable ref = read_measurements(kSimB + "/measurements.csv");
  const Calibration plain = identify(Mechanism(), ref, o);
  // The export's U(95) X/Y/Z (0.0139 mm) are the points' own sigmas: the measurement file with
  // the same sigmas gives the same calibration, to the last digits.
  for (auto& r : ref.rows) r.sigma.setConstant(0.0139 / 1.959963984540054);
  const Calibration a = identify(Mechanism(), ref, o);
  const Calibration b = identify(Mechanism(), import_text(leica_text(), allow_missing()), o);
  EXPECT_LT((a.errors - b.errors).norm(), 1e-9);
  EXPECT_EQ(a.outliers.size(), b.outliers.size());
  EXPECT_NEAR(a.drift.translation_mm_per_h.norm(), b.drift.translation_mm_per_h.norm(), 1e-9);
  EXPECT_NEAR(a.noise.transverse_mm, b.noise.transverse_mm, 1e-9);
  // Against the file without sigmas: the same calibration but for the weights (the estimated
  // components take up the rest), its verification error within 3 % (the export has no verify set:
  // the measurement file with the export's sigmas stands for it).
  const double ep = error_stats(plain.after, "verify").mean_position_mm, eb = error_stats(a.after, "verify").mean_position_mm;
  EXPECT_NEAR(eb, ep, 0.03 * ep);
  EXPECT_EQ(plain.outliers.size(), b.outliers.size());
}

TEST(TrackerExports, SpatialAnalyzerAndPlainListsGiveTheSameTable) {
  const std::vector<std::string> lines = split_lines(leica_text());
  std::string sa = "Collection,Group,Point Name,X (mm),Y (mm),Z (mm)\n", xyz;
  int n = 0;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    if (lines[i].empty() || lines[i].find(",TRUE\r") != std::string::npos) continue;  // the deleted shot
    const std::vector<std::string> f = fields(lines[i]);
    const int row = n / 9, rep = n / 3 % 3, k = n % 3;
    ++n;
    if (f[0].empty()) continue;  // not measured
    sa += "A::campaign,run," + ("C" + std::to_string(row) + "_R" + std::to_string(rep) + "_P" + std::to_string(k + 1)) +
          "," + f[0] + "," + f[1] + "," + f[2] + "\n";
    xyz += f[0] + "," + f[1] + "," + f[2] + "\n";
  }
  expect_same_rows(import_text(sa, allow_missing()), campaign_rows());
  // The plain list has no placeholders for the 3 points not measured: it is short of them.
  EXPECT_NE(error_of(xyz).find("do not fill the plan's 41 rows x 3 reflectors"), std::string::npos) << error_of(xyz);
  ImportPointsOptions o = allow_missing();
  o.order = "names";
  EXPECT_NE(error_of(xyz, o).find("has no point names"), std::string::npos);
}

TEST(TrackerExports, FaultsOfRealExportsNameTheirLine) {
  const std::vector<std::string> lines = split_lines(leica_text());
  auto with = [&](std::size_t line, const std::string& text) {
    std::vector<std::string> l = lines;
    l[line - 1] = text;
    return join_lines(l);
  };
  auto replace_field = [&](std::size_t line, std::size_t field, const std::string& v) {
    std::vector<std::string> f = fields(lines[line - 1]);
    f[field] = v;
    std::string s;
    for (std::size_t i = 0; i < f.size(); ++i) s += (i ? "," : "") + f[i];
    return with(line, s);
  };
  // A repeated time stamp.
  const std::string stamp = fields(lines[1])[17];
  EXPECT_NE(error_of(replace_field(3, 17, stamp)).find("export.csv:3: column Time Stamp: the same time stamp as line 2"),
            std::string::npos)
      << error_of(replace_field(3, 17, stamp));
  // Mixed units, a missing column, a bad time stamp, a short row.
  std::string h = lines[0];
  EXPECT_NE(error_of(with(1, h.replace(h.find("Y  [mm]"), 7, "Y  [m]"))).find("mixed units: column Y is in m"),
            std::string::npos);
  h = lines[0];
  EXPECT_NE(error_of(with(1, h.replace(h.find("Z  [mm]"), 7, "Zeta  [mm]"))).find("missing column Z"), std::string::npos);
  EXPECT_NE(error_of(replace_field(4, 17, "'31.13.2022 15:00:00")).find("export.csv:4: column Time Stamp"),
            std::string::npos);
  EXPECT_NE(error_of(with(5, "1,2,3")).find("export.csv:5: expected 20 fields, found 3"), std::string::npos);
  // A U(95) far above the others: flagged, the point kept.
  const MeasurementTable t = import_text(replace_field(6, 4, "0.4"), allow_missing());
  bool flagged = false;
  for (const auto& n : t.notes) flagged = flagged || n.find("export.csv:6: U(95) ") != std::string::npos;
  EXPECT_TRUE(flagged);
  expect_same_rows(t, campaign_rows());
}

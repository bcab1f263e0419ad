// Tracker exports (import-points), the campaign clock, drift checks and the drift's estimate.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <regex>

#include "app/commands_campaign.hpp"
#include "app/commands_plan.hpp"
#include "core/table.hpp"
#include "pdcal/import_points.hpp"
#include "pdcal/simulation.hpp"
#include "test_util.hpp"

using namespace pdcal;

namespace {

std::string tmp() { return pdcal_test::scratch_dir("tracker_import"); }

// A timed campaign with drift checks every 5 configurations (61 configurations, about 2.2 h).
SimulationResult campaign(const Vec3& drift_mm_per_h, std::uint64_t seed = 11) {
  const Mechanism m = Mechanism::reference();
  SimulationOptions so;
  so.seed = seed;
  so.seconds_per_config = 110;
  so.seconds_per_repeat = 10;
  so.drift_check_every = 5;
  so.drift_translation_mm_per_h = drift_mm_per_h;
  const MatrixXdR c = random_grid_configurations(m, 50, seed);
  return simulate_campaign(m, random_errors(static_cast<unsigned>(seed)), c.topRows(30), c.bottomRows(20), so);
}

// The plan of a simulated table (its configurations in run order) and its point list.
void export_campaign(const MeasurementTable& t, const std::string& units, double scale, std::string* plan,
                     std::string* points) {
  std::map<std::pair<std::string, int>, int> row_of;
  Table p;
  p.columns = {"x_mm", "y_mm", "z_mm", "alpha_deg", "beta_deg", "g1_mm", "g2_mm", "g3_mm", "g4_mm", "g5_mm", "drift_check"};
  std::vector<Eigen::Matrix<double, 1, 11>> rows;
  *points = "name,x [" + units + "],y [" + units + "],z [" + units + "],time [s]\n";
  for (const auto& r : t.rows) {
    auto key = std::make_pair(r.set, r.config);
    if (!row_of.count(key)) {
      row_of[key] = static_cast<int>(rows.size());
      Eigen::Matrix<double, 1, 11> v;
      v << r.target.head<3>().transpose(), r.target.tail<2>().transpose() / kDeg, r.q.transpose(), r.set == "drift";
      rows.push_back(v);
    }
    for (int k = 0; k < 3; ++k)
      *points += "C" + std::to_string(row_of[key]) + "_R" + std::to_string(r.repeat) + "_P" + std::to_string(k + 1) +
                 "," + format_double(r.points(0, k) / scale) + "," + format_double(r.points(1, k) / scale) + "," +
                 format_double(r.points(2, k) / scale) + "," + format_double(r.time_s) + "\n";
  }
  p.data.resize(static_cast<Eigen::Index>(rows.size()), 11);
  for (std::size_t i = 0; i < rows.size(); ++i) p.data.row(static_cast<Eigen::Index>(i)) = rows[i];
  *plan = format_table(p);
}

MeasurementTable identify_only_rows(const MeasurementTable& t) {
  MeasurementTable o;
  o.source = t.source;
  for (const auto& r : t.rows)
    if (r.set != "verify") o.rows.push_back(r);
  return o;
}

double verify_error(const SimulationResult& sim) {
  IdentifyOptions io;
  const StudyCaseResult r = run_study_case(Mechanism::reference(), sim, io);
  return error_stats(r.after_model, "verify").mean_position_mm;
}

}  // namespace

TEST(TrackerImport, RoundTripReproducesTheMeasurementFile) {
  const SimulationResult sim = campaign(Vec3(0.012, -0.016, 0));
  const MeasurementTable want = identify_only_rows(sim.table);
  std::string plan, points;
  export_campaign(want, "mm", 1.0, &plan, &points);
  const MeasurementTable got = import_points(points, "p.csv", plan, "plan.csv", ImportPointsOptions{});
  EXPECT_EQ(format_measurements(got), format_measurements(want));
}

TEST(TrackerImport, MetresAndInchesFromTheHeaderOrTheOption) {
  const MeasurementTable want = identify_only_rows(campaign(Vec3::Zero()).table);
  for (auto [u, s] : {std::pair<const char*, double>{"m", 1000.0}, {"in", 25.4}}) {
    std::string plan, points;
    export_campaign(want, u, s, &plan, &points);
    const MeasurementTable got = import_points(points, "p.csv", plan, "plan.csv", ImportPointsOptions{});
    ASSERT_EQ(got.rows.size(), want.rows.size());
    for (std::size_t i = 0; i < got.rows.size(); ++i) EXPECT_LT((got.rows[i].points - want.rows[i].points).norm(), 1e-9);
    // No unit in the header: read as mm, the triangles are 1000x (25.4x) too small: a clear error.
    const std::string bare = "name,x,y,z,time" + points.substr(points.find('\n'));
    try {
      import_points(bare, "p.csv", plan, "plan.csv", ImportPointsOptions{});
      ADD_FAILURE() << "no error for a point list in " << u;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("other units"), std::string::npos) << e.what();
    }
    ImportPointsOptions o;
    o.units = u;
    EXPECT_EQ(import_points(bare, "p.csv", plan, "plan.csv", o).rows.size(), want.rows.size());
  }
}

TEST(TrackerImport, NamingPatternUnknownDuplicateAndMissingNames) {
  const MeasurementTable want = identify_only_rows(campaign(Vec3::Zero()).table);
  std::string plan, points;
  export_campaign(want, "mm", 1.0, &plan, &points);
  auto error_of = [&](const std::string& pts, const ImportPointsOptions& o) {
    try {
      import_points(pts, "p.csv", plan, "plan.csv", o);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // another pattern: pt-<reflector>-<config>.<repeat>
  std::string other = points;
  std::regex re(R"(C(\d+)_R(\d+)_P(\d))");
  other = std::regex_replace(other, re, "pt-$3-$1.$2");
  ImportPointsOptions po;
  po.pattern = "pt-{reflector}-{config}.{repeat}";
  EXPECT_EQ(format_measurements(import_points(other, "p.csv", plan, "plan.csv", po)), format_measurements(want));
  EXPECT_NE(error_of(other, ImportPointsOptions{}).find("p.csv:2: point 'pt-1-0.0' does not match"), std::string::npos);
  // line 2 repeated as line 3: a duplicate naming both lines
  const std::size_t l2 = points.find('\n') + 1, l3 = points.find('\n', l2) + 1;
  std::string dup = points;
  dup.replace(l3, points.find('\n', l3) + 1 - l3, points.substr(l2, l3 - l2));
  EXPECT_NE(error_of(dup, ImportPointsOptions{}).find("p.csv:3: point 'C0_R0_P1' duplicates line 2"), std::string::npos);
  // a configuration beyond the plan
  std::string beyond = points + "C999_R0_P1,1,2,3,0\n";
  EXPECT_NE(error_of(beyond, ImportPointsOptions{}).find("names configuration 999"), std::string::npos);
  // a fuzz finding: an index past an int (std::stoi threw out_of_range)
  std::string huge = points + "C77777777777777777777777_R0_P1,1,2,3,0\n";
  EXPECT_NE(error_of(huge, ImportPointsOptions{}).find("names configuration 77777777777777777777777: too large"),
            std::string::npos);
  // line 3 removed: missing, or empty cells with allow_missing
  std::string miss = points;
  miss.erase(l3, points.find('\n', l3) + 1 - l3);
  EXPECT_NE(error_of(miss, ImportPointsOptions{}).find("missing point of plan row 0 (drift config 0) repeat 0 reflector 2"),
            std::string::npos);
  ImportPointsOptions am;
  am.allow_missing = true;
  const std::string csv = format_measurements(import_points(miss, "p.csv", plan, "plan.csv", am));
  const std::string row1 = csv.substr(csv.find('\n') + 1, csv.find('\n', csv.find('\n') + 1) - csv.find('\n') - 1);
  EXPECT_NE(row1.find(",,,"), std::string::npos) << row1;  // m2x, m2y, m2z empty
}

TEST(TrackerImport, CliWritesNothingOnBadInput) {
  const std::string d = tmp();
  const MeasurementTable want = identify_only_rows(campaign(Vec3::Zero()).table);
  std::string plan, points, err;
  export_campaign(want, "m", 1000.0, &plan, &points);
  pdcal_test::write_text(d + "/plan.csv", plan);
  pdcal_test::write_text(d + "/pts.csv", points);
  std::remove((d + "/meas.csv").c_str());
  ASSERT_EQ(pdcal_test::run_cli(d, "import-points '" + d + "/pts.csv' --plan '" + d + "/plan.csv' -o '" + d +
                                       "/meas.csv'", &err), 0) << err;
  EXPECT_EQ(read_file(d + "/meas.csv"), format_measurements(import_points(points, d + "/pts.csv", plan, "", {})));
  std::remove((d + "/meas2.csv").c_str());
  EXPECT_EQ(pdcal_test::run_cli(d, "import-points '" + d + "/pts.csv' --plan '" + d + "/plan.csv' --units mm -o '" +
                                       d + "/meas2.csv'", &err), 2);
  EXPECT_NE(err.find("the header says m, --units says mm"), std::string::npos) << err;
  EXPECT_NE(pdcal_test::run_cli(d, "import-points '" + d + "/pts.csv' --plan '" + d + "/plan.csv' --pattern 'X{config}' -o '" +
                                       d + "/meas2.csv'", &err), 0);
  EXPECT_FALSE(std::ifstream(d + "/meas2.csv").good());
}

TEST(DriftChecks, PlanInsertsTheHomePoseEveryK) {
  EXPECT_EQ(drift_check_positions(12, 5), (std::vector<int>{0, 5, 10, 12}));
  EXPECT_EQ(drift_check_positions(10, 5), (std::vector<int>{0, 5, 10}));
  EXPECT_TRUE(drift_check_positions(10, 0).empty());
  const Mechanism m = Mechanism::reference();
  Table p;
  p.columns = {"step", "selection_order", "candidate", "x_mm", "y_mm", "z_mm", "alpha_deg", "beta_deg", "gamma_deg",
               "g1_mm", "g2_mm", "g3_mm", "g4_mm", "g5_mm"};
  p.data = MatrixXdR::Ones(7, 14);
  const Table t = parse_table(plan_with_drift_checks(format_table(p), m, 3), "plan");
  ASSERT_EQ(t.data.rows(), 7 + 4);  // before 0, 3, 6 and after the last
  const int dc = t.column("drift_check");
  for (int i : {0, 4, 8, 10}) {
    EXPECT_EQ(t.data(i, dc), 1) << i;
    EXPECT_NEAR(t.data(i, t.column("y_mm")), m.home()[1], 1e-12);
    EXPECT_EQ(t.data(i, t.column("candidate")), -1);
  }
  for (int i = 0; i < 11; ++i) EXPECT_EQ(t.data(i, t.column("step")), i + 1);
}

TEST(DriftChecks, SimulatedDriftIsEstimatedAndCorrected) {
  const Vec3 drift(0.012, -0.016, 0);  // 20 um/h
  const SimulationResult with = campaign(drift), without = campaign(Vec3::Zero());
  double t_end = 0;
  for (const auto& r : with.table.rows) t_end = std::max(t_end, r.time_s);
  EXPECT_GT(t_end, 2 * 3600.0);
  EXPECT_LT(t_end, 2.3 * 3600.0);
  const Calibration cal = identify(Mechanism::reference(), with.table, IdentifyOptions{});
  ASSERT_TRUE(cal.drift.estimated);
  // The rate's standard error is about 6 um/h here: the default anisotropic tracker noise is about
  // 30 um across the line of sight at 2.5 m, with 7 reference configurations of 3 repeats.
  EXPECT_LT((cal.drift.translation_mm_per_h - drift).norm(), 0.012);
  EXPECT_TRUE(cal.drift.warning);
  EXPECT_NEAR(cal.drift.max_displacement_mm, 0.020 * t_end / 3600, 0.025);
  // The calibration file keeps the section.
  const Calibration back = calibration_from_json(calibration_to_json(cal), "cal.json");
  EXPECT_EQ(back.drift.time_s, cal.drift.time_s);
  EXPECT_EQ(back.drift.translation_mm_per_h, cal.drift.translation_mm_per_h);
  // Verification error with the correction within 10 % of the drift-free campaign's.
  const double e_free = verify_error(without), e_corr = verify_error(with);
  SimulationResult uncorrected = with;  // the same campaign without its reference repeats
  auto& rows = uncorrected.table.rows;
  rows.erase(std::remove_if(rows.begin(), rows.end(), [](const MeasurementRow& r) { return r.set == "drift"; }),
             rows.end());
  const double e_unc = verify_error(uncorrected);
  std::printf("verify mean |dp|: drift not corrected %.5f mm\n", e_unc);
  RecordProperty("verify_free_mm", format_double(e_free));
  RecordProperty("verify_corrected_mm", format_double(e_corr));
  std::printf("verify mean |dp|: drift-free %.5f mm, drift corrected %.5f mm\n", e_free, e_corr);
  EXPECT_LT(std::abs(e_corr - e_free), 0.10 * e_free);
}

TEST(DriftChecks, NoDriftSetMeansNoDriftBlock) {
  const SimulationResult sim = simulate_campaign(Mechanism::reference(), random_errors(3),
                                                 random_grid_configurations(Mechanism::reference(), 20, 3),
                                                 MatrixXdR(0, 5), SimulationOptions{});
  const Calibration cal = identify(Mechanism::reference(), sim.table, IdentifyOptions{});
  EXPECT_FALSE(cal.drift.estimated);
  EXPECT_EQ(calibration_to_json(cal).find("\"drift\""), std::string::npos);
}

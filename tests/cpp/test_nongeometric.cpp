// Tests of the non-geometric errors of the virtual prototype (nongeometric.hpp): the file
// reader's errors, each effect's model, the approach directions in the outputs, and that a
// machine without them simulates exactly as before.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "app/commands_campaign.hpp"
#include "pdcal/nongeometric.hpp"
#include "pdcal/simulation.hpp"
#include "test_util.hpp"

using namespace pdcal;

namespace {

std::string tmp_dir() {
  static const std::string d = pdcal_test::scratch_dir("nongeometric");
  return d;
}
int run_cli(const std::string& args, std::string* err) { return pdcal_test::run_cli(tmp_dir(), args, err); }

const std::string kHead = R"("format": "pdcal-nongeometric", "version": 1)";
NonGeometric parse(const std::string& body) { return nongeometric_from_json("{" + kHead + body + "}", "ng.json"); }

std::string error_of(const std::string& body) {
  try {
    parse(body);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

SimulationResult sim_with(const NonGeometric& n, int n_id = 8, int n_ve = 4, std::uint64_t seed = 4) {
  Mechanism m;
  MatrixXdR c = random_grid_configurations(m, n_id + n_ve, seed);
  SimulationOptions o;
  o.noise = NoiseKind::None;
  o.seed = seed;
  o.repeats = 1;
  o.nongeometric = n;
  return simulate_campaign(m, random_errors(static_cast<unsigned>(seed)), c.topRows(n_id), c.bottomRows(n_ve), o);
}

double max_tool_difference(const SimulationResult& a, const SimulationResult& b) {
  double d = 0;
  for (std::size_t i = 0; i < a.poses.size(); ++i) d = std::max(d, (a.poses[i].tool - b.poses[i].tool).head<3>().norm());
  return d;
}

}  // namespace

TEST(NonGeometricFile, EachEffectOffUnlessNamed) {
  const NonGeometric n = parse("");
  EXPECT_FALSE(n.any());
  EXPECT_TRUE(parse(R"(, "backlash": {"lost_motion_mm": 0.05})").backlash.on);
  EXPECT_FALSE(parse(R"(, "backlash": {"lost_motion_mm": 0.05})").gravity.on);
  const NonGeometric g = parse(R"(, "gravity": {"mass_kg": 20, "compliance_mm_per_N": [1e-4, 2e-4, 3e-4, 4e-4, 5e-4]})");
  EXPECT_TRUE(g.gravity.on);
  EXPECT_DOUBLE_EQ(g.gravity.compliance_mm_per_N[4], 5e-4);
  const NonGeometric l = parse(R"(, "lead_screw": {"phase_deg": 90, "period_mm": [1, 2, 3, 4, 5]})");
  EXPECT_NEAR(l.lead_screw.phase_rad[2], kPi / 2, 1e-15);
  EXPECT_DOUBLE_EQ(l.lead_screw.period_mm[3], 4);
  const NonGeometric t = parse(R"(, "thermal": {"rise_K": 2, "time_constant_min": 30})");
  EXPECT_DOUBLE_EQ(t.thermal.time_constant_s, 1800);
}

TEST(NonGeometricFile, ErrorsNameTheFileAndKey) {
  EXPECT_NE(error_of(R"(, "gravity": {"mass_kg": 20, "compliance_mm_per_N": 1e-4, "stiffness": 3})")
                .find("ng.json: key 'gravity.stiffness': unknown key"),
            std::string::npos);
  EXPECT_NE(error_of(R"(, "wind": {})").find("key 'wind': unknown key"), std::string::npos);
  EXPECT_NE(error_of(R"(, "gravity": {"compliance_mm_per_N": 1e-4})").find("key 'gravity.mass_kg': missing"),
            std::string::npos);
  EXPECT_NE(error_of(R"(, "backlash": {"lost_motion_mm": [0.1, 0.1]})").find("key 'backlash.lost_motion_mm'"),
            std::string::npos);
  EXPECT_NE(error_of(R"(, "backlash": {"lost_motion_mm": -0.1})").find("outside"), std::string::npos);
  EXPECT_NE(error_of(R"(, "lead_screw": {"period_mm": [5, 5, "x", 5, 5]})").find("lead_screw.period_mm[2]"),
            std::string::npos);
  try {
    nongeometric_from_json(R"({"format": "pdcal-nongeometric", "version": 2})", "v.json");
    ADD_FAILURE() << "version 2 accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("v.json: key 'version'"), std::string::npos);
  }
  EXPECT_THROW(read_nongeometric(tmp_dir() + "/missing.json"), Error);
  EXPECT_THROW(read_nongeometric("paper-experimen"), Error);
}

TEST(NonGeometricFile, PresetIsTheShippedFileAndRoundTrips) {
  const std::string shipped = read_file(std::string(PDCAL_SOURCE_DIR) + "/data/nongeometric/paper-experiment.json");
  EXPECT_EQ(nlohmann::json::parse(shipped), nlohmann::json::parse(nongeometric_preset_json("paper-experiment")));
  const NonGeometric p = read_nongeometric("paper-experiment");
  EXPECT_TRUE(p.gravity.on && p.lead_screw.on && p.backlash.on && p.thermal.on && p.quantisation.on);
  EXPECT_GT(p.geometric_error_scale, 1);
  const NonGeometric q = nongeometric_from_json(nongeometric_to_json(p), "round trip");
  EXPECT_EQ(nongeometric_to_json(q), nongeometric_to_json(p));
}

TEST(NonGeometricModel, ActuatorEffects) {
  NonGeometric n;
  EXPECT_EQ(actuator_error_mm(n, 2, 400.123, 1, 1000, 280), 0.0);
  // backlash: the two approach directions differ by the lost motion, the mean by none
  n.backlash.on = true;
  n.backlash.lost_motion_mm = {0.01, 0.02, 0.04, 0.08, 0.16};
  EXPECT_NEAR(actuator_error_mm(n, 2, 400, -1, 0, 280) - actuator_error_mm(n, 2, 400, 1, 0, 280), 0.04, 1e-15);
  EXPECT_EQ(actuator_error_mm(n, 2, 400, 0, 0, 280), 0.0);
  n.backlash.on = false;
  // lead screw: slope times travel plus the periodic part
  n.lead_screw.on = true;
  n.lead_screw.pitch_error_mm_per_m[1] = 0.2;
  EXPECT_NEAR(actuator_error_mm(n, 1, 780, 1, 0, 280), 0.1, 1e-12);
  n.lead_screw.periodic_amplitude_mm[1] = 0.003;
  n.lead_screw.period_mm[1] = 4;
  EXPECT_NEAR(actuator_error_mm(n, 1, 281, 1, 0, 280), 0.2e-3 + 0.003 * std::sin(2 * kPi * 281 / 4), 1e-12);
  n.lead_screw.on = false;
  // thermal: nothing at the start, growing with the clock towards alpha * rise * travel
  n.thermal.on = true;
  n.thermal.rise_K = 2;
  n.thermal.time_constant_s = 600;
  EXPECT_EQ(actuator_error_mm(n, 0, 300, 1, 0, 0), 0.0);
  const double e1 = actuator_error_mm(n, 0, 300, 1, 600, 0), e2 = actuator_error_mm(n, 0, 300, 1, 6000, 0);
  EXPECT_GT(e2, e1);
  EXPECT_GT(e1, 0);
  EXPECT_NEAR(e2, n.thermal.expansion_per_K * 2 * 300 * (1 - std::exp(-10.0)), 1e-12);
  n.thermal.on = false;
  // quantisation: within half a count, on the encoder's grid
  n.quantisation.on = true;
  n.quantisation.resolution_mm.fill(0.005);
  for (double q : {300.0011, 300.0026, 299.9987}) {
    const double e = actuator_error_mm(n, 3, q, 1, 0, 0);
    EXPECT_LE(std::abs(e), 0.0025 + 1e-12);
    EXPECT_NEAR(std::remainder(q + e, 0.005), 0.0, 1e-9);
  }
}

TEST(NonGeometricModel, GravityDeflectionIsLinearInLoadAndFollowsTheJacobian) {
  Mechanism m;
  NonGeometric n;
  n.gravity.on = true;
  n.gravity.mass_kg = 50;
  n.gravity.com_mm = Vec3(0, 0, 60);
  n.gravity.compliance_mm_per_N.fill(2e-4);
  const ErrorVector e = random_errors(3);
  NonGeometricMachine a(m, e, StructuralModel::Paper, n);
  n.gravity.mass_kg = 100;
  NonGeometricMachine b(m, e, StructuralModel::Paper, n);
  n.gravity.gravity_m_per_s2 = -n.gravity.gravity_m_per_s2;
  NonGeometricMachine c(m, e, StructuralModel::Paper, n);
  Vec6 X1, X2;
  X1 << 50, 600, 520, 3 * kDeg, -2 * kDeg, 0;
  X2 << -80, 470, 430, -4 * kDeg, 4 * kDeg, 0;
  const Vec5 d1 = a.gravity_deflection(X1), d2 = a.gravity_deflection(X2);
  EXPECT_GT(d1.norm(), 1e-3);
  EXPECT_LT(d1.norm(), 1.0);
  EXPECT_GT((d1 - d2).norm(), 1e-4);  // configuration dependent
  EXPECT_NEAR((b.gravity_deflection(X1) - 2 * d1).norm(), 0, 1e-9);
  EXPECT_NEAR((c.gravity_deflection(X1) + 2 * d1).norm(), 0, 1e-9);
  // virtual work: the actuator forces f = dq / c do the work of gravity along every motion
  const Vec5 f = d1 / 2e-4;
  const Geometry& g = a.kinematics().geometry();
  for (int k = 0; k < 5; ++k) {
    const double h = 1e-4;
    Vec5 xa = X1.head<5>(), xb = X1.head<5>();
    xa[k] += h;
    xb[k] -= h;
    IkSolution sa, sb;
    ASSERT_TRUE(ik_solve(g, xa, StructuralModel::Paper, &sa, nullptr, nullptr).ok());
    ASSERT_TRUE(ik_solve(g, xb, StructuralModel::Paper, &sb, nullptr, nullptr).ok());
    const Vec3 Pa = xa.head<3>() + rot_xyz(xa[3], xa[4], sa.gamma) * Vec3(0, 0, 60);
    const Vec3 Pb = xb.head<3>() + rot_xyz(xb[3], xb[4], sb.gamma) * Vec3(0, 0, 60);
    const double work_gravity = (50 * Vec3(0, 0, -9.80665)).dot(Pa - Pb);
    const double work_actuators = f.dot(sa.q - sb.q);
    EXPECT_NEAR(work_gravity, work_actuators, 1e-6 * std::max(1.0, std::abs(work_gravity)));
  }
}

TEST(NonGeometricSimulation, NoEffectsIsTheGeometricSimulationExactly) {
  const SimulationResult a = sim_with(NonGeometric{});
  Mechanism m;
  MatrixXdR c = random_grid_configurations(m, 12, 4);
  SimulationOptions o;
  o.noise = NoiseKind::None;
  o.seed = 4;
  o.repeats = 1;
  const SimulationResult b = simulate_campaign(m, random_errors(4), c.topRows(8), c.bottomRows(4), o);
  EXPECT_EQ(format_measurements(a.table), format_measurements(b.table));
  EXPECT_EQ(truth_to_json(a), truth_to_json(b));
  EXPECT_EQ(format_measurements(a.table).find("approach"), std::string::npos);
}

TEST(NonGeometricSimulation, EachEffectMovesTheToolAndTheApproachIsRecorded) {
  const SimulationResult base = sim_with(NonGeometric{});
  for (const char* body : {R"(, "gravity": {"mass_kg": 40, "compliance_mm_per_N": 3e-4})",
                           R"(, "lead_screw": {"pitch_error_mm_per_m": 0.3})", R"(, "backlash": {"lost_motion_mm": 0.05})",
                           R"(, "thermal": {"rise_K": 5, "minutes_per_configuration": 10, "time_constant_min": 30})",
                           R"(, "quantisation": {"resolution_mm": 0.01})"}) {
    const SimulationResult r = sim_with(parse(body));
    const double d = max_tool_difference(r, base);
    EXPECT_GT(d, 1e-4) << body;
    EXPECT_LT(d, 1.0) << body;
    // the approach directions: +1 from the strokes' lower ends at first, then the run order
    for (int k = 0; k < 5; ++k) EXPECT_EQ(r.poses[0].approach[k], 1);
    for (std::size_t i = 1; i < r.poses.size(); ++i)
      for (int k = 0; k < 5; ++k) {
        const double diff = r.poses[i].q[k] - r.poses[i - 1].q[k];
        EXPECT_EQ(r.poses[i].approach[k], diff > 0 ? 1 : -1) << i << " " << k;
      }
    // in the measurement file (read back) and the truth
    const MeasurementTable t = parse_measurements(format_measurements(r.table), "m.csv");
    for (std::size_t i = 0; i < t.rows.size(); ++i) EXPECT_EQ(t.rows[i].approach, r.table.rows[i].approach);
    const auto tj = nlohmann::json::parse(truth_to_json(r));
    EXPECT_EQ(tj["poses"][1]["approach"].get<std::vector<int>>(),
              std::vector<int>(r.poses[1].approach.begin(), r.poses[1].approach.end()));
    EXPECT_TRUE(tj.contains("nongeometric"));
  }
}

TEST(NonGeometricSimulation, BacklashSeesTheExplicitApproach) {
  Mechanism m;
  MatrixXdR c = random_grid_configurations(m, 3, 9);
  MatrixXdR id(2, 5);
  id.row(0) = c.row(0);
  id.row(1) = c.row(0);
  SimulationOptions o;
  o.noise = NoiseKind::None;
  o.repeats = 1;
  o.nongeometric = parse(R"(, "backlash": {"lost_motion_mm": 0.1})");
  o.identify_approach = {1, -1};
  const SimulationResult r = simulate_campaign(m, random_errors(9), id, c.bottomRows(1), o);
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(r.poses[0].approach[k], 1);
    EXPECT_EQ(r.poses[1].approach[k], -1);
  }
  EXPECT_GT((r.poses[0].tool - r.poses[1].tool).head<3>().norm(), 0.01);
  o.identify_approach = {1, 2};
  EXPECT_THROW(simulate_campaign(m, random_errors(9), id, c.bottomRows(1), o), Error);
  o.identify_approach = {1};
  EXPECT_THROW(simulate_campaign(m, random_errors(9), id, c.bottomRows(1), o), Error);
}

TEST(NonGeometricSimulation, CommandLine) {
  const std::string d = tmp_dir();
  std::string err;
  pdcal_test::write_text(d + "/bad.json", "{" + kHead + R"(, "backlash": {"lost_motion": 0.1}})");
  EXPECT_EQ(run_cli("simulate --n-identify 5 --n-verify 2 --nongeometric '" + d + "/bad.json' -o '" + d + "/m.csv'", &err), 2);
  EXPECT_NE(err.find("bad.json: key 'backlash.lost_motion': unknown key"), std::string::npos) << err;
  ASSERT_EQ(run_cli("simulate --n-identify 5 --n-verify 2 --seed 2 --nongeometric paper-experiment -o '" + d +
                        "/a.csv' --truth '" + d + "/a.json'",
                    &err),
            0)
      << err;
  ASSERT_EQ(run_cli("simulate --n-identify 5 --n-verify 2 --seed 2 --nongeometric paper-experiment -o '" + d +
                        "/b.csv'",
                    &err),
            0)
      << err;
  EXPECT_EQ(read_file(d + "/a.csv"), read_file(d + "/b.csv"));  // deterministic for a seed
  EXPECT_NE(read_file(d + "/a.csv").find("approach_g5"), std::string::npos);
  const auto tj = nlohmann::json::parse(read_file(d + "/a.json"));
  EXPECT_TRUE(tj["poses"][0].contains("approach"));
  // the preset's geometric errors are the random ones scaled
  const ErrorVector e = errors_from_json(nlohmann::json{{"errors", tj["errors"]}}.dump(), "truth");
  const NonGeometric p = read_nongeometric("paper-experiment");
  EXPECT_NEAR(e[0], random_errors(2)[0] * p.geometric_error_scale, 1e-9);
  EXPECT_NEAR(e[err::phi1], random_errors(2)[err::phi1] * p.geometric_error_scale, 1e-12);
  EXPECT_TRUE(scaled_random_errors(p, 2).isApprox(e, 1e-12));
}

TEST(NonGeometricSimulation, MeasurementApproachColumnsAreChecked) {
  NonGeometric n;
  n.backlash.on = true;
  n.backlash.lost_motion_mm.fill(0.05);
  const std::string csv = format_measurements(sim_with(n, 3, 1).table);
  const std::size_t eol = csv.find('\n');
  std::string bad = csv;
  const std::size_t last_comma = bad.rfind(',', bad.find('\n', eol + 1));
  bad.replace(last_comma + 1, bad.find('\n', eol + 1) - last_comma - 1, "2");
  try {
    parse_measurements(bad, "m.csv");
    ADD_FAILURE() << "approach 2 accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("m.csv:2: column approach_g5: '2'"), std::string::npos) << e.what();
  }
  std::string twice = csv;
  twice.insert(eol, ",approach_g1");
  EXPECT_THROW(parse_measurements(twice, "m.csv"), Error);
}

TEST(NonGeometricSimulation, ThermalGrowthRunsOnTheCampaignClock) {
  // the file's minutes_per_configuration is the campaign clock's default; the thermal
  // section's own key (before the one clock) reads as the same, a different value is refused
  const NonGeometric a = parse(R"(, "minutes_per_configuration": 10, "thermal": {"rise_K": 5, "time_constant_min": 30})");
  const NonGeometric b = parse(R"(, "thermal": {"rise_K": 5, "time_constant_min": 30, "minutes_per_configuration": 10})");
  EXPECT_DOUBLE_EQ(a.seconds_per_config, 600);
  EXPECT_EQ(nongeometric_to_json(a), nongeometric_to_json(b));
  EXPECT_NE(error_of(R"(, "minutes_per_configuration": 10, "thermal": {"rise_K": 5, "minutes_per_configuration": 2})")
                .find("key 'thermal.minutes_per_configuration': differs from minutes_per_configuration"),
            std::string::npos);
  EXPECT_LT(parse(R"(, "thermal": {"rise_K": 5})").seconds_per_config, 0);  // none: the campaign's, else 0
  Mechanism m;
  MatrixXdR c = random_grid_configurations(m, 8, 4);
  SimulationOptions o;
  o.noise = NoiseKind::None;
  o.repeats = 3;
  o.nongeometric = a;
  auto run = [&] { return simulate_campaign(m, random_errors(4), c.topRows(6), c.bottomRows(2), o); };
  const SimulationResult file_clock = run();
  EXPECT_DOUBLE_EQ(campaign_seconds_per_config(o), 600);
  for (std::size_t i = 0; i < file_clock.poses.size(); ++i) {
    EXPECT_DOUBLE_EQ(file_clock.poses[i].time_s, 600.0 * static_cast<double>(i));
    for (int r = 0; r < 3; ++r) EXPECT_DOUBLE_EQ(file_clock.table.rows[3 * i + r].time_s, 600.0 * static_cast<double>(i));
  }
  // the campaign's own clock wins, repeats included: the machine moves at its time
  o.seconds_per_config = 1200;
  o.seconds_per_repeat = 100;
  const SimulationResult own = run();
  for (std::size_t i = 0; i < own.poses.size(); ++i) {
    EXPECT_DOUBLE_EQ(own.poses[i].time_s, 1400.0 * static_cast<double>(i));
    EXPECT_DOUBLE_EQ(own.table.rows[3 * i + 2].time_s, 1400.0 * static_cast<double>(i) + 200);
  }
  EXPECT_GT(max_tool_difference(own, file_clock), 1e-5);  // a faster clock: more growth
  // the growth at the last pose is the model's at the campaign's time
  const TruthPose& last = own.poses.back();
  NonGeometric cold = a;
  cold.thermal.on = false;
  o.nongeometric = cold;
  const SimulationResult none = run();
  const double grown = (last.tool - none.poses.back().tool).head<3>().norm();
  EXPECT_GT(grown, 0.5 * a.thermal.expansion_per_K * thermal_rise_K(a, last.time_s) * 10);
  // a clock of 0: no growth at all
  o.nongeometric = a;
  o.seconds_per_config = 0;
  o.seconds_per_repeat = 0;
  EXPECT_LT(max_tool_difference(run(), none), 1e-12);
  o.seconds_per_config = -1;
  EXPECT_THROW(run(), Error);
}

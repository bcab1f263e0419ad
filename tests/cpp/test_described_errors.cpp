// The generic error model of described mechanisms (pdcal/described_errors.hpp) and its
// identifiability (pdcal/described_identifiability.hpp): the names and sets, the identification
// Jacobian against central differences of FK on the perturbed machine, first order against random
// errors, and the identifiable counts of the shipped descriptions.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "pdcal/described_identifiability.hpp"
#include "pdcal/described_validation.hpp"

using namespace pdcal;

namespace {

// The outputs the Jacobian differentiates: the tool pose (6), then the reflectors' positions (3K).
Eigen::VectorXd outputs(const DescribedModel& m, const DescribedData& data) {
  const auto& d = m.description();
  Eigen::VectorXd y(6 + 3 * d.reflectors.size());
  y.head<6>() = m.tool_pose(data);
  for (std::size_t k = 0; k < d.reflectors.size(); ++k) y.segment<3>(6 + 3 * k) = data.oMl[d.tool_link] * d.reflectors[k];
  return y;
}

// FK of the machine with `errors` at the nominal solution's actuators, seeded there.
Eigen::VectorXd perturbed_outputs(const DescribedModel& nominal, const Eigen::VectorXd& errors, const Eigen::VectorXd& q0) {
  const DescribedModel m(apply_described_errors(nominal.description(), errors));
  DescribedData data = m.make_data();
  Eigen::VectorXd q = q0;
  const DescribedSolve s = m.fk(nominal.actuators(q0), q, data);
  EXPECT_TRUE(s.converged) << s.residual;
  return outputs(m, data);
}

// A few grid configurations of the model, solved by IK from home.
std::vector<Eigen::VectorXd> grid_solutions(const DescribedModel& m, int count) {
  const Eigen::MatrixXd grid = described_workspace_grid(m);
  std::vector<Eigen::VectorXd> qs;
  DescribedData data = m.make_data();
  for (int i = 0; i < count; ++i) {
    Eigen::VectorXd q = m.home();
    const Eigen::Index row = (grid.rows() - 1) * (2 * i + 1) / (2 * count);
    EXPECT_TRUE(m.ik(grid.row(row).transpose(), q, data).converged);
    qs.push_back(q);
  }
  return qs;
}

Eigen::MatrixXd stacked(const DescribedErrorJacobian& J) {
  Eigen::MatrixXd X(J.tool.rows() + J.points.rows(), J.tool.cols());
  X << J.tool, J.points;
  return X;
}

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// The message of the Error that reading the hexapod with `sets` in place of its error_sets gives.
std::string hexapod_error_sets_error(const std::string& sets) {
  const std::string urdf = resolve_mechanism("hexapod");
  std::string yaml = read_text(urdf.substr(0, urdf.size() - 5) + ".yaml");
  yaml = yaml.substr(0, yaml.find("  error_sets:")) + sets;
  try {
    parse_description(read_text(urdf), yaml, "hexapod.urdf", "hexapod.yaml");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(DescribedErrors, NamesOrderAndSets) {
  const DescribedModel hexapod = load_described("hexapod");
  const auto& d = hexapod.description();
  const auto names = described_error_names(d);
  ASSERT_EQ(d.joints.size(), 28u);  // 6 x (u_x, u_y, leg), s1_x..s1_z, platform_joint, tool_joint, anchor2..6
  ASSERT_EQ(names.size(), 6 * 28u + 6);
  EXPECT_EQ(names[0], "u1_x.dx_mm");
  EXPECT_EQ(names[5], "u1_x.drz_deg");
  EXPECT_EQ(names[6], "u1_y.dx_mm");
  EXPECT_EQ(names[168], "leg1.offset_mm");
  EXPECT_EQ(names.back(), "leg6.offset_mm");
  EXPECT_EQ(described_error_set(d, "full").size(), names.size());
  const auto classic = described_error_set(d, "classic");
  ASSERT_EQ(classic.size(), 42u);
  EXPECT_EQ(names[classic[0]], "u1_x.dx_mm");
  EXPECT_THROW(described_error_set(d, "nope"), Error);
  const DescribedModel ur5 = load_described("ur5");
  EXPECT_EQ(described_error_names(ur5.description()).back(), "wrist_3_joint.offset_deg");
}

TEST(DescribedErrors, BadErrorSetsNameTheFileAndTheEntry) {
  EXPECT_EQ(hexapod_error_sets_error("  error_sets:\n    mine: [leg1.offset]\n"), "");
  EXPECT_NE(hexapod_error_sets_error("  error_sets:\n    mine: [u9_x.translation]\n")
                .find("hexapod.yaml: pdcal.error_sets.mine: 'u9_x.translation': no joint 'u9_x' in hexapod.urdf"),
            std::string::npos);
  EXPECT_NE(hexapod_error_sets_error("  error_sets:\n    mine: [u1_x.dq_mm]\n").find("'u1_x.dq_mm': unknown error"),
            std::string::npos);
  EXPECT_NE(hexapod_error_sets_error("  error_sets:\n    mine: [u1_x.offset]\n").find("is not actuated"), std::string::npos);
  EXPECT_NE(hexapod_error_sets_error("  error_sets:\n    full: [leg1.offset]\n").find("'full' is reserved"),
            std::string::npos);
  EXPECT_NE(hexapod_error_sets_error("  error_sets:\n    mine: []\n").find("non-empty list"), std::string::npos);
}

// The identification Jacobian against central differences of FK on the perturbed machine, on the
// three shipped descriptions, every error the loops can take up.
TEST(DescribedErrors, JacobianMatchesCentralDifferences) {
  for (const std::string name : {"hexapod", "ur5", "5bar_linkage"}) {
    const DescribedModel m = load_described(name);
    const int n = static_cast<int>(described_error_names(m.description()).size());
    DescribedData data = m.make_data();
    double worst = 0;
    for (const Eigen::VectorXd& q : grid_solutions(m, 2)) {
      const DescribedErrorJacobian J = described_error_jacobian(m, q, data);
      const Eigen::MatrixXd X = stacked(J);
      for (int i = 0; i < n; ++i) {
        if (std::find(J.breaks_closure.begin(), J.breaks_closure.end(), i) != J.breaks_closure.end()) continue;
        const bool angle = described_errors(m.description())[i].angular;
        const double h = angle ? 1e-6 : 1e-4;
        Eigen::VectorXd e = Eigen::VectorXd::Zero(n);
        e[i] = h;
        const Eigen::VectorXd plus = perturbed_outputs(m, e, q), minus = perturbed_outputs(m, -e, q);
        const Eigen::VectorXd fd = (plus - minus) / (2 * h);
        const double scale = std::max(X.col(i).cwiseAbs().maxCoeff(), angle ? kDescribedRotScale : 1.0);
        const double rel = (fd - X.col(i)).cwiseAbs().maxCoeff() / scale;
        worst = std::max(worst, rel);
        EXPECT_LT(rel, 1e-6) << name << " " << described_error_names(m.description())[i];
      }
    }
    char text[32];
    std::snprintf(text, sizeof text, "%.2e", worst);
    RecordProperty(name + "_worst_relative", text);
  }
}

// Small random errors: the change of FK matches J p to first order.
TEST(DescribedErrors, RandomErrorsToFirstOrder) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (const std::string name : {"hexapod", "ur5", "5bar_linkage"}) {
    const DescribedModel m = load_described(name);
    const auto errors = described_errors(m.description());
    const int n = static_cast<int>(errors.size());
    DescribedData data = m.make_data();
    for (const Eigen::VectorXd& q : grid_solutions(m, 2)) {
      const DescribedErrorJacobian J = described_error_jacobian(m, q, data);
      Eigen::VectorXd p(n);
      for (int i = 0; i < n; ++i) p[i] = u(rng) * (errors[i].angular ? 1e-5 : 1e-3);  // rad, mm
      for (int i : J.breaks_closure) p[i] = 0;
      m.placements(q, data);
      const Eigen::VectorXd dy = perturbed_outputs(m, p, q) - outputs(m, data);
      const Eigen::VectorXd lin = stacked(J) * p;
      EXPECT_LT((dy - lin).norm(), 1e-3 * lin.norm()) << name << ": |dy| " << dy.norm() << ", |J p| " << lin.norm();
    }
  }
}

// The planar five-bar closed by a 6d pair: an out-of-plane error cannot be taken up by the loop,
// and the machine that has one does not assemble.
TEST(DescribedErrors, OutOfPlaneErrorsBreakTheFiveBarsClosure) {
  const DescribedModel m = load_described("5bar_linkage");
  DescribedData data = m.make_data();
  const DescribedErrorJacobian J = described_error_jacobian(m, m.home(), data);
  ASSERT_FALSE(J.breaks_closure.empty());
  Eigen::VectorXd e = Eigen::VectorXd::Zero(J.tool.cols());
  e[J.breaks_closure[0]] = 1e-3;
  EXPECT_THROW(DescribedModel(apply_described_errors(m.description(), e)), Error);
  EXPECT_TRUE(load_described("hexapod").description().closures.size() == 5);
  EXPECT_TRUE(described_error_jacobian_at(load_described("hexapod"), Eigen::VectorXd::Zero(6)).breaks_closure.empty());
}

// The textbook count: a 6-UPS hexapod's 42 classic errors less the 6 of the base frame.
TEST(DescribedIdentifiability, HexapodClassicIs36) {
  const DescribedModel m = load_described("hexapod");
  DescribedIdentifiabilityOptions o;
  o.error_set = "classic";
  const DescribedIdentifiability r = described_identifiability(m, o);
  EXPECT_EQ(r.n_configurations, 60);
  EXPECT_EQ(r.errors.size(), 42u);
  EXPECT_EQ(r.identifiable.size(), 36u);
  ASSERT_EQ(r.redundant.size(), 6u);
  for (const auto& red : r.redundant) {
    EXPECT_FALSE(red.zero_column) << red.name;
    EXPECT_NE(red.reason().find("tracker."), std::string::npos) << red.reason();  // the base frame's motion
  }
  EXPECT_TRUE(r.breaks_closure.empty());
  // --order by names or groups: u6_x's centre first, so it is kept and others fall redundant
  o.order = {"u6_x.translation"};
  const DescribedIdentifiability r6 = described_identifiability(m, o);
  EXPECT_EQ(r6.errors[0], "u6_x.dx_mm");
  EXPECT_EQ(r6.identifiable.size(), 36u);
  EXPECT_NE(std::find(r6.identifiable.begin(), r6.identifiable.end(), "u6_x.dz_mm"), r6.identifiable.end());
}

// validate-model on a description: the identification Jacobian's first-order prediction against
// the exact FK of the machine with errors. Within 1 % at the usual error sizes, and the deviation
// is second order: ten times the errors, about a hundred times the deviation.
TEST(DescribedValidation, LinearModelWithinAPercentAndSecondOrder) {
  const DescribedModel m = load_described("hexapod");
  DescribedValidationOptions o;
  o.error_set = "classic";
  o.n = 20;
  const DescribedValidation v = validate_described_model(m, o);
  EXPECT_EQ(v.rows.size(), 20u);
  EXPECT_EQ(v.error_names.size(), 42u);
  EXPECT_GT(v.mean_dp_exact, 0.1);  // the errors move the tool: the comparison is not of zeros
  EXPECT_LT(v.max_dp_percent, 1.0);
  EXPECT_LT(v.max_dOmega_percent, 1.0);
  o.length_mm *= 10;
  o.angle_deg *= 10;
  const DescribedValidation big = validate_described_model(m, o);
  const double ratio = big.max_dp_vector_deviation / v.max_dp_vector_deviation;
  EXPECT_GT(ratio, 50) << ratio;
  EXPECT_LT(ratio, 200) << ratio;
  // the same seed, the same numbers
  EXPECT_EQ(validate_described_model(m, o).max_dp_vector_deviation, big.max_dp_vector_deviation);
}

// The five-bar's out-of-plane errors break its 6d closure: they are not drawn, the rest is checked.
TEST(DescribedValidation, ErrorsTheLoopsCannotTakeUpAreNotDrawn) {
  const DescribedValidation v = validate_described_model(load_described("5bar_linkage"));
  EXPECT_EQ(v.left_out.size(), 18u);
  EXPECT_EQ(v.error_names.size(), 26u);
  EXPECT_EQ(v.rows.size(), 25u);  // the whole grid
  EXPECT_LT(v.max_dp_percent, 1.0);
}

// A tolerance prior over the generic names: the data's analysis unchanged, the redundant errors
// told apart into those a tolerance holds and those nothing determines; bad files name the key.
TEST(DescribedIdentifiability, PriorHoldsTheRedundantErrorsWithATolerance) {
  const DescribedModel m = load_described("hexapod");
  const std::string text = R"({"format": "pdcal-tolerances", "version": 1, "tolerances":
      {"leg1.dx_mm": 0.05, "leg1.dy_mm": 0.05, "u1_x.rotation": 0.01, "leg2.offset_mm": 0.1, "u1_x.dx_mm": 0.2}})";
  const DescribedPrior p = described_tolerances_from_json(m.description(), text, "tol.json");
  DescribedIdentifiabilityOptions o;
  o.prior_sigma = p.sigma;
  o.prior_source = "tol.json";
  const DescribedIdentifiability r = described_identifiability(m, o);
  const DescribedIdentifiability plain = described_identifiability(m, DescribedIdentifiabilityOptions{});
  EXPECT_EQ(r.identifiable, plain.identifiable);  // u1_x.dx_mm is identifiable: not "held"
  std::vector<std::string> held;
  for (const auto& [name, sigma] : r.held_by_prior) held.push_back(name);
  std::sort(held.begin(), held.end());
  const std::vector<std::string> want = {"leg1.dx_mm", "leg1.dy_mm", "leg2.offset_mm", "u1_x.drx_deg", "u1_x.dry_deg",
                                         "u1_x.drz_deg"};
  EXPECT_EQ(held, want);
  EXPECT_EQ(r.undetermined.size(), plain.redundant.size() - 6);
  for (const auto& [name, sigma] : r.held_by_prior) EXPECT_DOUBLE_EQ(sigma, name[0] == 'u' ? 0.01 : name[3] == '2' ? 0.1 : 0.05);
  auto message = [&](const std::string& t) {
    try {
      described_tolerances_from_json(m.description(), t, "tol.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string head = R"({"format": "pdcal-tolerances", "version": 1, "tolerances": )";
  EXPECT_NE(message(head + R"({"leg9.dx_mm": 0.1}})").find("no joint 'leg9'"), std::string::npos);
  EXPECT_NE(message(head + R"({"leg1.dx_mm": -1}})").find("key 'tolerances.leg1.dx_mm'"), std::string::npos);
  EXPECT_NE(message(head + R"({"leg1.dx_mm": 0}})").find("no positive tolerance"), std::string::npos);
  EXPECT_NE(message(R"({"format": "x"})").find("key 'format'"), std::string::npos);
}

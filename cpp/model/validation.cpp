#include "pdcal/validation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "model/validation_table.hpp"

namespace pdcal {

std::vector<std::array<double, 2>> paper_validation_orientations() {
  return {{0.0, 0.0}, {5 * kDeg, -5 * kDeg}, {-5 * kDeg, 5 * kDeg}};
}

std::vector<Vec3> validation_positions(const Mechanism& m) {
  const auto& g = m.nominal().grid;
  auto at = [](const GridAxis& a, double f) { return a.lo + (a.hi - a.lo) * f; };
  const double xf[5] = {0.1, 0.3, 0.5, 0.7, 0.9};
  // (y, z) fractions: the four corners of the inner 80 % box, turned a little per x level
  // so that the 20 positions do not sit in only four (y, z) lines.
  const double yz[4][2] = {{0.1, 0.1}, {0.9, 0.1}, {0.9, 0.9}, {0.1, 0.9}};
  std::vector<Vec3> p;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j) {
      const double shift = 0.1 * (i - 2);  // -0.2 .. 0.2
      double fy = yz[j][0] + (yz[j][0] < 0.5 ? 1 : -1) * std::abs(shift);
      double fz = yz[j][1] + (yz[j][1] < 0.5 ? 1 : -1) * std::abs(shift) * 0.5;
      p.emplace_back(at(g[0], xf[i]), at(g[1], fy), at(g[2], fz));
    }
  return p;
}

void fill_deviations(ValidationRow& r) {
  r.dp_exact = r.exact.head<3>().norm();
  r.dp_linear = r.linear.head<3>().norm();
  r.dOmega_exact = r.exact.tail<3>().norm();
  r.dOmega_linear = r.linear.tail<3>().norm();
  r.dp_deviation = std::abs(r.dp_exact - r.dp_linear);
  r.dOmega_deviation = std::abs(r.dOmega_exact - r.dOmega_linear);
  r.dp_percent = r.dp_exact > 0 ? 100 * r.dp_deviation / r.dp_exact : 0;
  r.dOmega_percent = r.dOmega_exact > 0 ? 100 * r.dOmega_deviation / r.dOmega_exact : 0;
  r.dp_vector_deviation = (r.exact.head<3>() - r.linear.head<3>()).norm();
  r.dOmega_vector_deviation = (r.exact.tail<3>() - r.linear.tail<3>()).norm();
}

const std::vector<std::string>& validation_error_columns() {
  static const std::vector<std::string> cols = {
      "dx_exact_mm", "dy_exact_mm", "dz_exact_mm", "dalpha_exact_deg", "dbeta_exact_deg", "dgamma_exact_deg",
      "dx_linear_mm", "dy_linear_mm", "dz_linear_mm", "dalpha_linear_deg", "dbeta_linear_deg",
      "dgamma_linear_deg", "dp_exact_mm", "dp_linear_mm", "dp_deviation_mm", "dp_deviation_percent",
      "dOmega_exact_deg", "dOmega_linear_deg", "dOmega_deviation_deg", "dOmega_deviation_percent",
      "dp_vector_deviation_mm", "dOmega_vector_deviation_deg"};
  return cols;
}

std::vector<double> validation_error_values(const ValidationRow& r) {
  std::vector<double> v;
  for (int a = 0; a < 6; ++a) v.push_back(a < 3 ? r.exact[a] : r.exact[a] / kDeg);
  for (int a = 0; a < 6; ++a) v.push_back(a < 3 ? r.linear[a] : r.linear[a] / kDeg);
  for (double x : {r.dp_exact, r.dp_linear, r.dp_deviation, r.dp_percent}) v.push_back(x);
  for (double x : {r.dOmega_exact / kDeg, r.dOmega_linear / kDeg, r.dOmega_deviation / kDeg}) v.push_back(x);
  v.push_back(r.dOmega_percent);
  v.push_back(r.dp_vector_deviation);
  v.push_back(r.dOmega_vector_deviation / kDeg);
  return v;
}

namespace {

void fill_case(ValidationCase* c, const MatrixXdR& targets, const std::vector<Vec6>& exact, const MatrixXdR& J,
               const ErrorVector& e, int n_positions, const std::vector<std::array<double, 2>>& orient) {
  const int n = static_cast<int>(targets.rows());
  c->rows.resize(n);
  for (int i = 0; i < n; ++i) {
    ValidationRow& r = c->rows[i];
    r.pose = i / n_positions + 1;
    r.position = i % n_positions + 1;
    r.target = targets.row(i).transpose();
    r.exact = exact[i];
    r.linear = J.block(6 * i, 0, 6, kNumErrors) * e;
    fill_deviations(r);
  }
  c->per_pose.clear();
  for (size_t p = 0; p < orient.size(); ++p) {
    ValidationPoseMax mx;
    mx.pose = static_cast<int>(p) + 1;
    mx.alpha = orient[p][0];
    mx.beta = orient[p][1];
    for (const auto& r : c->rows) {
      if (r.pose != mx.pose) continue;
      mx.dp_deviation = std::max(mx.dp_deviation, r.dp_deviation);
      mx.dp_percent = std::max(mx.dp_percent, r.dp_percent);
      mx.dOmega_deviation = std::max(mx.dOmega_deviation, r.dOmega_deviation);
      mx.dOmega_percent = std::max(mx.dOmega_percent, r.dOmega_percent);
      mx.dp_vector_deviation = std::max(mx.dp_vector_deviation, r.dp_vector_deviation);
      mx.dOmega_vector_deviation = std::max(mx.dOmega_vector_deviation, r.dOmega_vector_deviation);
    }
    c->max_dp_percent = std::max(c->max_dp_percent, mx.dp_percent);
    c->max_dOmega_percent = std::max(c->max_dOmega_percent, mx.dOmega_percent);
    c->per_pose.push_back(mx);
  }
}

}  // namespace

ValidationResult validate_model(const Mechanism& m, const ValidationOptions& o) {
  const auto orient = o.orientations.empty() ? paper_validation_orientations() : o.orientations;
  const auto pos = o.positions.empty() ? validation_positions(m) : o.positions;
  if (pos.empty()) throw Error("validate-model: no positions");
  for (const auto& a : orient)
    if (!std::isfinite(a[0]) || !std::isfinite(a[1])) throw Error("validate-model: non-finite orientation");
  for (const auto& p : pos)
    if (!p.allFinite()) throw Error("validate-model: non-finite position");
  const int np = static_cast<int>(pos.size());
  const int n = np * static_cast<int>(orient.size());
  MatrixXdR targets(n, 5);
  for (size_t p = 0; p < orient.size(); ++p)
    for (int i = 0; i < np; ++i) {
      const int row = static_cast<int>(p) * np + i;
      targets.row(row) << pos[i][0], pos[i][1], pos[i][2], orient[p][0], orient[p][1];
    }

  ValidationResult res;
  res.model = to_string(o.model);
  res.seed = o.seed;
  res.errors = random_errors(o.seed, o.length_mm, o.angle_deg);

  KinematicsOptions ko;
  ko.model = o.model;
  ko.threads = o.threads;
  ko.check_limits = false;  // the commands are the nominal IK's, within the strokes; actual may differ by the offsets
  Kinematics nominal(m, ErrorVector::Zero(), ko);
  Kinematics actual(m, res.errors, ko);
  // Nominal configuration and tool pose, then the exact machine's pose from the same commands.
  std::vector<Vec6> exact(n);
  for (int i = 0; i < n; ++i) {
    const std::string what = "validation configuration " + std::to_string(i + 1);
    const Vec5 t = targets.row(i).transpose();
    const IkSolution s = nominal.ik(t, what);
    Vec6 X0;
    X0 << t, s.gamma;
    const Vec6 tool0 = nominal.tool_pose(X0);
    const Kinematics::FkResult fk = actual.fk(s.q, &X0, what);
    exact[i] = actual.tool_pose(fk.X) - tool0;
  }

  auto add_case = [&](const std::string& name, const std::string& desc, StructuralModel jm, JacobianMethod meth) {
    ValidationCase c;
    c.name = name;
    c.description = desc;
    c.machine = to_string(o.model);
    c.linear = meth == JacobianMethod::Paper ? "paper analytic J" : "exact J (" + to_string(jm) + ")";
    const MatrixXdR J = identification_jacobians(m, targets, jm, meth, {}, o.threads);
    fill_case(&c, targets, exact, J, res.errors, np, orient);
    res.cases.push_back(std::move(c));
  };
  if (o.model == StructuralModel::Paper) {
    add_case("paper", "exact paper-model machine vs the paper's linear model (analytic J)", StructuralModel::Paper,
             JacobianMethod::Paper);
    add_case("paper-exact-J", "exact paper-model machine vs its exact linear model (exact J: nonlinearity only)",
             StructuralModel::Paper, JacobianMethod::Exact);
  } else {
    add_case("joint-axes", "exact joint-axes machine vs its own linear model (exact J)", StructuralModel::JointAxes,
             JacobianMethod::Exact);
    add_case("joint-axes-vs-paper-model", "exact joint-axes machine vs the paper's linear model (analytic J)",
             StructuralModel::Paper, JacobianMethod::Paper);
  }
  return res;
}

std::string ValidationResult::summary() const {
  std::ostringstream out;
  char buf[512];
  std::snprintf(buf, sizeof buf, "model validation: machine %s, errors random_errors(seed %u) in the paper's ranges\n",
                model.c_str(), seed);
  out << buf;
  for (const auto& c : cases) {
    out << "\n" << c.description << " [" << c.name << "]\n";
    out << "  pose  alpha  beta  | max D|dp| mm   %      | max D|dOmega| deg  %     | max |dp-dp_lin| mm  "
           "|dO-dO_lin| deg\n";
    for (const auto& p : c.per_pose) {
      std::snprintf(buf, sizeof buf, "  %4d  %5.1f  %4.1f  | %11.3e  %6.3f  | %11.3e  %6.3f       | %11.3e  %11.3e\n",
                    p.pose, p.alpha / kDeg, p.beta / kDeg, p.dp_deviation, p.dp_percent, p.dOmega_deviation / kDeg,
                    p.dOmega_percent, p.dp_vector_deviation, p.dOmega_vector_deviation / kDeg);
      out << buf;
    }
    double mean_dp = 0, mean_do = 0;
    for (const auto& r : c.rows) {
      mean_dp += r.dp_exact;
      mean_do += r.dOmega_exact;
    }
    mean_dp /= std::max<size_t>(1, c.rows.size());
    mean_do /= std::max<size_t>(1, c.rows.size());
    std::snprintf(buf, sizeof buf,
                  "  mean simulated |dp| %.4f mm, |dOmega| %.5f deg; max deviation %.3f %% (position), %.3f %% "
                  "(orientation); paper: <= 0.6 %% -> %s\n",
                  mean_dp, mean_do / kDeg, c.max_dp_percent, c.max_dOmega_percent,
                  std::max(c.max_dp_percent, c.max_dOmega_percent) <= 0.6 ? "met" : "NOT met");
    out << buf;
  }
  return out.str();
}

Table validation_case_table(const ValidationCase& c) {
  Table t;
  t.source = c.name;
  t.columns = {"pose", "position", "x_mm", "y_mm", "z_mm", "alpha_deg", "beta_deg"};
  const auto& err_cols = validation_error_columns();
  t.columns.insert(t.columns.end(), err_cols.begin(), err_cols.end());
  const int n = static_cast<int>(c.rows.size());
  t.data.resize(n, static_cast<int>(t.columns.size()));
  for (int i = 0; i < n; ++i) {
    const ValidationRow& r = c.rows[i];
    int k = 0;
    auto put = [&](double v) { t.data(i, k++) = v; };
    put(r.pose);
    put(r.position);
    for (int a = 0; a < 5; ++a) put(a < 3 ? r.target[a] : r.target[a] / kDeg);
    for (double v : validation_error_values(r)) put(v);
  }
  return t;
}

std::string validation_case_csv(const ValidationCase& c) { return format_table(validation_case_table(c)); }

std::string validation_to_json(const ValidationResult& r) {
  nlohmann::ordered_json j;
  j["model"] = r.model;
  j["seed"] = r.seed;
  nlohmann::ordered_json cases = nlohmann::ordered_json::array();
  for (const auto& c : r.cases) {
    nlohmann::ordered_json cj;
    cj["name"] = c.name;
    cj["description"] = c.description;
    cj["machine"] = c.machine;
    cj["linear_model"] = c.linear;
    cj["n_configurations"] = c.rows.size();
    cj["max_dp_deviation_percent"] = c.max_dp_percent;
    cj["max_dOmega_deviation_percent"] = c.max_dOmega_percent;
    nlohmann::ordered_json poses = nlohmann::ordered_json::array();
    for (const auto& p : c.per_pose) {
      nlohmann::ordered_json pj;
      pj["pose"] = p.pose;
      pj["alpha_deg"] = p.alpha / kDeg;
      pj["beta_deg"] = p.beta / kDeg;
      pj["max_dp_deviation_mm"] = p.dp_deviation;
      pj["max_dp_deviation_percent"] = p.dp_percent;
      pj["max_dOmega_deviation_deg"] = p.dOmega_deviation / kDeg;
      pj["max_dOmega_deviation_percent"] = p.dOmega_percent;
      pj["max_dp_vector_deviation_mm"] = p.dp_vector_deviation;
      pj["max_dOmega_vector_deviation_deg"] = p.dOmega_vector_deviation / kDeg;
      poses.push_back(pj);
    }
    cj["per_pose"] = poses;
    cases.push_back(cj);
  }
  j["cases"] = cases;
  j["errors"] = nlohmann::ordered_json::parse(errors_to_json(r.errors))["errors"];
  return j.dump(2) + "\n";
}

}  // namespace pdcal

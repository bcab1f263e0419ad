// The generic error model of a described mechanism against its exact perturbed kinematics.
#include "pdcal/described_validation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/random.hpp"
#include "core/table.hpp"
#include "pdcal/rotation.hpp"

namespace pdcal {

namespace {

// The set's errors that the loops can take up (breaks_closure at home left out), and their draw.
void draw_errors(const DescribedModel& model, const DescribedValidationOptions& o, DescribedValidation* v,
                 Eigen::VectorXd* full) {
  const Description& d = model.description();
  const std::vector<DescribedError> errors = described_errors(d);
  DescribedData data = model.make_data();
  const DescribedErrorJacobian J0 = described_error_jacobian(model, model.home(), data);
  std::vector<bool> breaks(errors.size(), false);
  for (int e : J0.breaks_closure) breaks[e] = true;
  Rng rng = Rng::unmixed(o.seed);
  full->setZero(static_cast<Eigen::Index>(errors.size()));
  std::vector<double> drawn;
  for (int e : described_error_set(d, o.error_set)) {
    if (breaks[e]) {
      v->left_out.push_back(errors[e].name);
      continue;
    }
    const double half = errors[e].angular ? o.angle_deg * kDeg : o.length_mm;
    (*full)[e] = (2 * rng.uniform() - 1) * half;
    v->error_names.push_back(errors[e].name);
    drawn.push_back((*full)[e]);
  }
  v->errors = Eigen::Map<const Eigen::VectorXd>(drawn.data(), static_cast<Eigen::Index>(drawn.size()));
}

}  // namespace

DescribedValidation validate_described_model(const DescribedModel& model, const DescribedValidationOptions& o) {
  const Description& d = model.description();
  DescribedValidation v;
  v.mechanism = d.name;
  v.error_set = o.error_set.empty() ? "full" : o.error_set;
  v.seed = o.seed;
  for (int c : d.commanded) v.pose_columns.push_back(pose_column(c));
  Eigen::VectorXd e;
  draw_errors(model, o, &v, &e);
  const DescribedModel truth(apply_described_errors(d, e));
  const std::vector<Eigen::VectorXd> qs = described_configurations(model, Eigen::MatrixXd(), o.n, o.seed, &v.poses);
  DescribedData data = model.make_data(), tdata = truth.make_data();
  for (std::size_t i = 0; i < qs.size(); ++i) {
    model.placements(qs[i], data);
    const Vec6 nominal = model.tool_pose(data);
    const Eigen::VectorXd a = model.actuators(qs[i]);
    Eigen::VectorXd q = qs[i];
    const DescribedSolve s = truth.fk(a, q, tdata);
    if (!s.converged)
      throw Error(d.name + ": validation: FK of the machine with errors did not converge at configuration " +
                  std::to_string(i + 1) + " (residual " + format_double(s.residual) + " mm)");
    ValidationRow r;
    r.position = static_cast<int>(i) + 1;
    r.exact = truth.tool_pose(tdata) - nominal;
    for (int k = 3; k < 6; ++k) r.exact[k] = wrap_angle(r.exact[k]);
    r.linear = described_error_jacobian(model, qs[i], data).tool * e;
    fill_deviations(r);
    v.max_dp_percent = std::max(v.max_dp_percent, r.dp_percent);
    v.max_dOmega_percent = std::max(v.max_dOmega_percent, r.dOmega_percent);
    v.max_dp_vector_deviation = std::max(v.max_dp_vector_deviation, r.dp_vector_deviation);
    v.max_dOmega_vector_deviation = std::max(v.max_dOmega_vector_deviation, r.dOmega_vector_deviation);
    v.mean_dp_exact += r.dp_exact / qs.size();
    v.mean_dOmega_exact += r.dOmega_exact / qs.size();
    v.rows.push_back(r);
  }
  return v;
}

std::string described_validation_summary(const DescribedValidation& v) {
  std::ostringstream out;
  char buf[400];
  out << "validate-model: " << v.mechanism << ", error set " << v.error_set << ": " << v.error_names.size()
      << " errors drawn (seed " << v.seed << "), " << v.rows.size() << " configurations\n";
  if (!v.left_out.empty())
    out << "  not drawn (the loops cannot take them up): " << v.left_out.size() << " errors\n";
  std::snprintf(buf, sizeof buf,
                "  exact tool-pose error: mean |dp| %.4f mm, mean |dOmega| %.5f deg\n"
                "  linear model against it: |dp| within %.3f %% (vector %.2e mm), |dOmega| within %.3f %% (vector "
                "%.2e deg)\n",
                v.mean_dp_exact, v.mean_dOmega_exact / kDeg, v.max_dp_percent, v.max_dp_vector_deviation,
                v.max_dOmega_percent, v.max_dOmega_vector_deviation / kDeg);
  out << buf;
  return out.str();
}

std::string described_validation_csv(const DescribedValidation& v) {
  Table t;
  t.source = v.mechanism;
  t.columns = v.pose_columns;
  const auto& err_cols = validation_error_columns();
  t.columns.insert(t.columns.end(), err_cols.begin(), err_cols.end());
  t.data.resize(static_cast<Eigen::Index>(v.rows.size()), static_cast<Eigen::Index>(t.columns.size()));
  for (std::size_t i = 0; i < v.rows.size(); ++i) {
    Eigen::Index k = 0;
    for (Eigen::Index c = 0; c < v.poses.cols(); ++c)
      t.data(i, k++) = v.pose_columns[c].find("_deg") != std::string::npos ? v.poses(i, c) / kDeg : v.poses(i, c);
    for (double x : validation_error_values(v.rows[i])) t.data(i, k++) = x;
  }
  return format_table(t);
}

std::string described_validation_to_json(const DescribedValidation& v) {
  nlohmann::ordered_json j;
  j["mechanism"] = v.mechanism;
  j["error_set"] = v.error_set;
  j["seed"] = v.seed;
  nlohmann::ordered_json errs = nlohmann::ordered_json::object();
  for (std::size_t i = 0; i < v.error_names.size(); ++i) {
    const std::string& n = v.error_names[i];
    errs[n] = n.find("_deg") != std::string::npos ? v.errors[i] / kDeg : v.errors[i];
  }
  j["errors"] = errs;
  j["not_drawn"] = v.left_out;
  j["n_configurations"] = v.rows.size();
  j["mean_dp_exact_mm"] = v.mean_dp_exact;
  j["mean_dOmega_exact_deg"] = v.mean_dOmega_exact / kDeg;
  j["max_dp_deviation_percent"] = v.max_dp_percent;
  j["max_dOmega_deviation_percent"] = v.max_dOmega_percent;
  j["max_dp_vector_deviation_mm"] = v.max_dp_vector_deviation;
  j["max_dOmega_vector_deviation_deg"] = v.max_dOmega_vector_deviation / kDeg;
  return j.dump(1) + "\n";
}

}  // namespace pdcal

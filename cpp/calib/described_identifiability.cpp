// Identifiability of a described mechanism's generic errors from the tracker's reflector points.
#include "pdcal/described_identifiability.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "calib/tolerances_document.hpp"
#include "core/decompositions.hpp"

namespace pdcal {

namespace {

// A column is zero (moves nothing at first order) when its RMS effect per mm, or per mrad, is below
// this (mm): the analytic columns of a second-order error are round-off, some 1e-13 mm.
constexpr double kZeroColumnMm = 1e-9;
// A kept column is named in a redundant one's dependency from this weight on (relative to the largest).
constexpr double kSignificantWeight = 0.05;

bool is_angle(const std::string& name) { return name.size() > 4 && name.compare(name.size() - 4, 4, "_deg") == 0; }

// A rotation of a joint's origin about the joint's own axis, or a translation along a prismatic
// joint's axis, is the joint's own motion.
std::string classic_reason(const Description& d, const DescribedError& e) {
  if (e.kind == DescribedErrorKind::Offset) return "";
  const DescribedJoint& j = d.joints[e.joint];
  const int k = static_cast<int>(e.kind) % 3;
  const bool rotation = e.rotation();
  bool actuated = false;
  for (int a : d.actuated) actuated = actuated || a == e.joint;
  if (rotation && j.type == JointType::Spherical) return "a rotation of " + j.name + "'s origin: the spherical joint takes it up";
  const bool along = std::abs(std::abs(j.axis[k]) - 1.0) < 1e-9;
  if (!along || (rotation ? j.type != JointType::Revolute : j.type != JointType::Prismatic)) return "";
  const std::string what = rotation ? "a rotation of " + j.name + "'s origin about its own axis"
                                    : "a translation of " + j.name + "'s origin along its own axis";
  return what + (actuated ? ": the same as " + j.name + (rotation ? ".offset_deg" : ".offset_mm")
                          : ": the joint variable of " + j.name + " absorbs it");
}

// The stacked Jacobian of the errors `cols` (and the tracker's 6 columns in front) over qs.
Eigen::MatrixXd stack(const DescribedModel& model, const std::vector<Eigen::VectorXd>& qs, const std::vector<int>& cols,
                      std::set<int>* breaks) {
  const int K = static_cast<int>(model.description().reflectors.size());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3 * K * static_cast<int>(qs.size()), 6 + cols.size());
  DescribedData data = model.make_data();
  for (std::size_t c = 0; c < qs.size(); ++c) {
    const DescribedErrorJacobian J = described_error_jacobian(model, qs[c], data);
    breaks->insert(J.breaks_closure.begin(), J.breaks_closure.end());
    for (int k = 0; k < K; ++k) {
      auto rows = H.middleRows(3 * (K * c + k), 3);
      const Vec3 p = data.oMl[model.description().tool_link] * model.description().reflectors[k];
      rows.leftCols(3).setIdentity();  // a small motion of the base frame in the tracker's
      for (int a = 0; a < 3; ++a) rows.col(3 + a) = Vec3::Unit(a).cross(p);
      for (std::size_t i = 0; i < cols.size(); ++i) rows.col(6 + i) = J.points.middleRows(3 * k, 3).col(cols[i]);
    }
  }
  return H;
}

// The redundant columns' reasons: zero, classic, and their null vectors in the kept columns.
std::vector<DescribedRedundancy> reasons(const Description& d, const Eigen::MatrixXd& H, const IdentifiabilityResult& r,
                                         const std::vector<DescribedError>& errors, const std::vector<int>& cols,
                                         const std::vector<bool>& zero) {
  const auto& kept = r.identifiable_indices;
  Eigen::MatrixXd Kn(H.rows(), kept.size());
  for (std::size_t i = 0; i < kept.size(); ++i) Kn.col(i) = H.col(kept[i]).normalized();
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Kn);
  std::vector<DescribedRedundancy> out;
  for (int j : r.redundant_indices) {
    if (j < 6) continue;  // a tracker column behind dependent errors (only with --order putting errors first)
    DescribedRedundancy red;
    red.name = r.column_names[j];
    red.classic = classic_reason(d, errors[cols[j - 6]]);
    red.zero_column = zero[j];
    if (!red.zero_column) {
      const Eigen::VectorXd c = qr.solve(Eigen::VectorXd(H.col(j).normalized()));
      const double cmax = c.cwiseAbs().maxCoeff();
      for (std::size_t i = 0; i < kept.size(); ++i)
        if (std::abs(c[i]) >= kSignificantWeight * cmax) red.depends_on.push_back({r.column_names[kept[i]], c[i]});
      std::sort(red.depends_on.begin(), red.depends_on.end(),
                [](const auto& a, const auto& b) { return std::abs(a.weight) > std::abs(b.weight); });
    }
    out.push_back(red);
  }
  return out;
}

}  // namespace

std::string DescribedRedundancy::reason() const {
  std::string s = zero_column ? "moves no reflector at first order" : "";
  if (!classic.empty()) s += (s.empty() ? "" : "; ") + classic;
  if (!depends_on.empty()) {
    s += (s.empty() ? "" : "; ") + std::string("dependent on");
    const std::size_t shown = std::min<std::size_t>(depends_on.size(), 6);
    for (std::size_t i = 0; i < shown; ++i) {
      char w[32];
      std::snprintf(w, sizeof w, " (%.2f)", depends_on[i].weight);
      s += (i ? ", " : " ") + depends_on[i].name + w;
    }
    if (depends_on.size() > shown) s += " and " + std::to_string(depends_on.size() - shown) + " more";
  }
  return s;
}

DescribedPrior described_tolerances_from_json(const Description& d, const std::string& text, const std::string& source) {
  const nlohmann::ordered_json j = detail::tolerances_document(text, source);
  if (!j["tolerances"].is_object()) throw Error(source + ": key 'tolerances': expected an object");
  const std::vector<DescribedError> errors = described_errors(d);
  DescribedPrior p;
  p.source = source;
  p.sigma = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(errors.size()));
  for (const auto& [key, value] : j["tolerances"].items()) {
    const std::string where = source + ": key 'tolerances." + key + "'";
    if (!value.is_number() || !std::isfinite(value.get<double>()) || value.get<double>() < 0)
      throw Error(where + ": expected a finite number >= 0 (mm, or deg for angles)");
    for (int e : expand_error_entries(d, {key}, source + ": tolerances"))
      p.sigma[e] = value.get<double>() * (errors[e].angular ? kDeg : 1.0);
  }
  if (!(p.sigma.array() > 0).any()) throw Error(source + ": key 'tolerances': no positive tolerance given");
  return p;
}

DescribedPrior read_described_tolerances(const Description& d, const std::string& path) {
  return described_tolerances_from_json(d, read_file(path), path);
}

const std::vector<std::string>& tracker_pose_names() {
  static const std::vector<std::string> names{"tracker.x_mm",   "tracker.y_mm",   "tracker.z_mm",
                                              "tracker.rx_deg", "tracker.ry_deg", "tracker.rz_deg"};
  return names;
}

DescribedIdentifiability described_identifiability(const DescribedModel& model, const DescribedIdentifiabilityOptions& o) {
  const Description& d = model.description();
  const std::vector<DescribedError> errors = described_errors(d);
  std::vector<int> set = described_error_set(d, o.error_set);
  std::vector<std::string> set_names;
  for (int e : set) set_names.push_back(errors[e].name);
  std::vector<std::string> order;  // the entries as error sets read them: names or a joint's group
  for (const std::string& entry : o.order)
    for (int e : expand_error_entries(d, {entry}, "order")) order.push_back(errors[e].name);
  std::vector<int> cols;
  for (int i : column_order_from_names(order, set_names)) cols.push_back(set[i]);
  DescribedIdentifiability out;
  out.mechanism = d.name;
  out.error_set = o.error_set.empty() ? "full" : o.error_set;
  out.n_reflectors = static_cast<int>(d.reflectors.size());
  const std::vector<Eigen::VectorXd> qs = described_configurations(model, o.poses, o.n, o.seed, &out.configurations);
  out.n_configurations = static_cast<int>(qs.size());
  std::set<int> breaks;
  const Eigen::MatrixXd H_all = stack(model, qs, cols, &breaks);
  // the errors that the loops cannot take up leave the analysis
  std::vector<int> analysed, kept_columns{0, 1, 2, 3, 4, 5};
  for (std::size_t i = 0; i < cols.size(); ++i) {
    if (breaks.count(cols[i])) {
      out.breaks_closure.push_back(errors[cols[i]].name);
    } else {
      analysed.push_back(cols[i]);
      kept_columns.push_back(static_cast<int>(6 + i));
    }
  }
  Eigen::MatrixXd H(H_all.rows(), kept_columns.size());
  for (std::size_t j = 0; j < kept_columns.size(); ++j) H.col(j) = H_all.col(kept_columns[j]);
  std::vector<std::string> names = tracker_pose_names();
  std::vector<bool> zero(H.cols(), false);
  for (Eigen::Index j = 0; j < H.cols(); ++j) {
    if (j >= 6) names.push_back(errors[analysed[j - 6]].name);
    const double per_unit = (is_angle(names[j]) ? 1e-3 : 1.0) * H.col(j).norm() / std::sqrt(double(H.rows()));
    if (per_unit < kZeroColumnMm) {
      zero[j] = true;
      H.col(j).setZero();  // round-off, not a direction: unit scaling would blow it up
    }
  }
  for (std::size_t j = 6; j < names.size(); ++j) out.errors.push_back(names[j]);
  IdentifiabilityOptions ao = o.analysis;
  if (ao.scaling == ColumnScaling::Expected && ao.expected_sizes.empty())
    for (const auto& n : names) ao.expected_sizes.push_back(is_angle(n) ? ao.expected_angle_deg * kDeg : ao.expected_length_mm);
  out.result = analyze_identifiability(H, names, ao);
  for (int j : out.result.identifiable_indices)
    if (j >= 6) out.identifiable.push_back(names[j]);
  out.redundant = reasons(d, H, out.result, errors, analysed, zero);
  if (o.prior_sigma.size()) {
    if (o.prior_sigma.size() != static_cast<Eigen::Index>(errors.size()))
      throw Error("prior: expected " + std::to_string(errors.size()) + " tolerances, got " +
                  std::to_string(o.prior_sigma.size()));
    out.prior_source = o.prior_source;
    std::map<std::string, int> index;
    for (std::size_t i = 0; i < errors.size(); ++i) index[errors[i].name] = static_cast<int>(i);
    for (const auto& red : out.redundant) {
      const int e = index.at(red.name);
      if (o.prior_sigma[e] > 0)
        out.held_by_prior.emplace_back(red.name, o.prior_sigma[e] / (errors[e].angular ? kDeg : 1.0));
      else
        out.undetermined.push_back(red.name);
    }
  }
  return out;
}

std::string described_identifiability_summary(const DescribedIdentifiability& r) {
  std::ostringstream s;
  const std::size_t n_set = r.errors.size() + r.breaks_closure.size();
  s << "identifiability of " << r.mechanism << ", error set " << r.error_set << ": " << n_set << " errors, "
    << r.n_configurations << " configurations, " << r.n_reflectors << " reflector" << (r.n_reflectors == 1 ? "" : "s")
    << "; the tracker's pose (6 columns) first\n";
  s << "  identifiable: " << r.identifiable.size() << " of " << n_set << "\n";
  s << "  redundant: " << r.redundant.size() << "\n";
  for (const auto& red : r.redundant) s << "    " << red.name << ": " << red.reason() << "\n";
  if (!r.breaks_closure.empty()) {
    s << "  breaking the closures (the loops cannot take them up; left out): " << r.breaks_closure.size() << "\n   ";
    for (const auto& n : r.breaks_closure) s << " " << n;
    s << "\n";
  }
  if (!r.prior_source.empty()) {
    s << "  with the prior " << r.prior_source << ": " << r.held_by_prior.size()
      << " redundant errors held by their tolerance alone, " << r.undetermined.size() << " undetermined\n";
    for (const auto& [name, sigma] : r.held_by_prior) s << "    " << name << ": the prior's +-" << sigma << "\n";
  }
  s << "  identifiable errors:";
  for (std::size_t i = 0; i < r.identifiable.size(); ++i) s << (i % 6 == 0 ? "\n    " : " ") << r.identifiable[i];
  s << "\n";
  char buf[256];
  const IdentifiabilityResult& a = r.result;
  std::snprintf(buf, sizeof buf,
                "  plain QR rank %d of %d columns (scaling %s; smallest kept |R_jj|/|h_j| %.3e, largest dropped %.3e)\n"
                "  SVD rank %d, gap %.3e, condition number %.3e\n",
                a.rank, a.n_columns, a.scaling.c_str(), a.qr_smallest_kept, a.qr_largest_dropped, a.svd_rank, a.gap,
                a.condition_number);
  s << buf;
  return s.str();
}

std::string described_identifiability_to_json(const DescribedIdentifiability& r) {
  ModelIdentifiability mi;
  mi.model = r.mechanism;
  mi.method = "generic";
  mi.n_configurations = r.n_configurations;
  mi.result = r.result;
  nlohmann::ordered_json j = nlohmann::ordered_json::parse(identifiability_to_json(mi));
  j["mechanism"] = r.mechanism;
  j["error_set"] = r.error_set;
  j["n_errors"] = r.errors.size() + r.breaks_closure.size();
  j["n_identifiable"] = r.identifiable.size();
  j["identifiable_errors"] = r.identifiable;
  nlohmann::ordered_json reds = nlohmann::ordered_json::array();
  for (const auto& red : r.redundant) {
    nlohmann::ordered_json e;
    e["name"] = red.name;
    e["reason"] = red.reason();
    e["zero_column"] = red.zero_column;
    e["classic"] = red.classic;
    nlohmann::ordered_json deps = nlohmann::ordered_json::array();
    for (const auto& dep : red.depends_on) deps.push_back({{"name", dep.name}, {"weight", dep.weight}});
    e["depends_on"] = deps;
    reds.push_back(e);
  }
  j["redundant_errors"] = reds;
  j["breaks_closure"] = r.breaks_closure;
  if (!r.prior_source.empty()) {
    j["prior"] = r.prior_source;
    nlohmann::ordered_json held = nlohmann::ordered_json::object();
    for (const auto& [name, sigma] : r.held_by_prior) held[name] = sigma;
    j["held_by_prior"] = held;
    j["undetermined"] = r.undetermined;
  }
  return j.dump(2) + "\n";
}

}  // namespace pdcal

#include "pdcal/identifiability.hpp"

#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "model/grid_sampling.hpp"
#include "pdcal/kinematics.hpp"
#include "pdcal/mechanism.hpp"
#include "core/decompositions.hpp"

namespace pdcal {

std::string to_string(ColumnScaling s) {
  switch (s) {
    case ColumnScaling::None: return "none";
    case ColumnScaling::Unit: return "unit";
    case ColumnScaling::Expected: return "expected";
  }
  return "none";
}

ColumnScaling column_scaling_from_string(const std::string& s) {
  if (s == "none") return ColumnScaling::None;
  if (s == "unit") return ColumnScaling::Unit;
  if (s == "expected") return ColumnScaling::Expected;
  throw Error("scaling: unknown value '" + s + "' (expected none, unit or expected)");
}

namespace {

std::string bare_name(const std::string& name) {
  for (const char* suffix : {"_mm", "_deg"}) {
    const std::string s(suffix);
    if (name.size() > s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0)
      return name.substr(0, name.size() - s.size());
  }
  return name;
}

// "b1y" or "b1y_mm" / "phi1_deg" -> the error index, or -1.
int error_index_or_none(const std::string& name) {
  const std::string bare = bare_name(name);
  const auto& t = error_table();
  for (int i = 0; i < kNumErrors; ++i)
    if (bare == t[i].name) return i;
  return -1;
}

void check_input(const Eigen::MatrixXd& H, const std::vector<std::string>& column_names,
                 const IdentifiabilityOptions& o) {
  const int m = static_cast<int>(H.rows()), k = static_cast<int>(H.cols());
  if (k < 1 || m < 1) throw Error("identifiability: the Jacobian is empty");
  if (static_cast<int>(column_names.size()) != k)
    throw Error("identifiability: " + std::to_string(column_names.size()) + " column names for " + std::to_string(k) +
                " columns");
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < m; ++i)
      if (!std::isfinite(H(i, j)))
        throw Error("identifiability: non-finite entry in row " + std::to_string(i) + ", column '" + column_names[j] +
                    "'");
  if (o.relative_tolerance < 0 || !std::isfinite(o.relative_tolerance))
    throw Error("identifiability: relative tolerance must be >= 0");
  if (o.expected_length_mm <= 0 || o.expected_angle_deg <= 0)
    throw Error("identifiability: expected error sizes must be > 0");
}

// The multiplier of each column (options.scaling).
std::vector<double> column_scales(const Eigen::MatrixXd& H, const std::vector<std::string>& column_names,
                                  const IdentifiabilityOptions& o) {
  const int k = static_cast<int>(H.cols());
  std::vector<double> scale(k, 1.0);
  if (o.scaling == ColumnScaling::Unit) {
    for (int j = 0; j < k; ++j) {
      const double nj = H.col(j).norm();
      scale[j] = nj > 0 ? 1.0 / nj : 1.0;
    }
  } else if (o.scaling == ColumnScaling::Expected && !o.expected_sizes.empty()) {
    if (static_cast<int>(o.expected_sizes.size()) != k)
      throw Error("identifiability: " + std::to_string(o.expected_sizes.size()) + " expected sizes for " +
                  std::to_string(k) + " columns");
    for (int j = 0; j < k; ++j) {
      if (!(o.expected_sizes[j] > 0) || !std::isfinite(o.expected_sizes[j]))
        throw Error("identifiability: expected size of column '" + column_names[j] + "' must be > 0");
      scale[j] = o.expected_sizes[j];
    }
  } else if (o.scaling == ColumnScaling::Expected) {
    for (int j = 0; j < k; ++j) {
      const int e = error_index_or_none(column_names[j]);
      if (e < 0)
        throw Error("identifiability: expected scaling needs a size for column '" + column_names[j] +
                    "' (not an error name)");
      scale[j] = error_table()[e].angle ? o.expected_angle_deg * kDeg : o.expected_length_mm;
    }
  }
  return scale;
}

// One pass of the plain QR (Householder, no pivoting) on the scaled H, the paper's method.
// Column by column in the given order; a column found dependent gets no Householder
// reflector (in exact arithmetic its reflector is the identity; in floating point it would be
// a reflection about a rounding-noise direction that disturbs the later diagonals). |R_jj| is
// then the distance of h_j from the span of the columns before it, for every j. Pass 0 uses
// the column-norm criterion only; pass 1 also r.tolerance (from pass 0's max_i |R_ii|).
void plain_qr_pass(const Eigen::MatrixXd& H, double rtol, int pass, IdentifiabilityResult* r) {
  const int m = static_cast<int>(H.rows()), k = static_cast<int>(H.cols());
  const double max_norm = *std::max_element(r->column_norms.begin(), r->column_norms.end());
  const double tiny = std::numeric_limits<double>::min();
  r->zero_columns.clear();
  r->zero_diagonal_columns.clear();
  r->redundant_indices.clear();
  r->redundant.clear();
  r->identifiable_indices.clear();
  r->identifiable.clear();
  Eigen::MatrixXd A = H;
  int p = 0;  // next pivot row
  r->r_diagonal.assign(k, 0.0);
  r->r_relative.assign(k, 0.0);
  double kept_min = std::numeric_limits<double>::infinity(), dropped_max = 0;
  for (int j = 0; j < k; ++j) {
    const double nj = r->column_norms[j];
    const double rjj = p < m ? A.col(j).segment(p, m - p).norm() : 0.0;
    r->r_diagonal[j] = rjj;
    r->r_relative[j] = nj > tiny ? rjj / nj : 0.0;
    const bool zero_col = nj == 0 || nj <= rtol * max_norm;
    const bool zero = p >= m || zero_col || rjj <= rtol * nj || (pass == 1 && rjj <= r->tolerance);
    if (zero_col) r->zero_columns.push_back(j + 1);
    if (zero) {
      r->zero_diagonal_columns.push_back(j + 1);
      r->redundant_indices.push_back(j);
      r->redundant.push_back(r->column_names[j]);
      dropped_max = std::max(dropped_max, r->r_relative[j]);
      continue;
    }
    r->identifiable_indices.push_back(j);
    r->identifiable.push_back(r->column_names[j]);
    kept_min = std::min(kept_min, r->r_relative[j]);
    // Householder reflector for rows p..m-1 of column j, applied to the columns after it.
    Eigen::VectorXd v = A.col(j).segment(p, m - p);
    const double alpha = v[0] >= 0 ? -rjj : rjj;
    v[0] -= alpha;
    const double vv = v.squaredNorm();
    if (vv > 0 && j + 1 < k) {
      auto block = A.block(p, j + 1, m - p, k - j - 1);
      const Eigen::RowVectorXd w = (v.transpose() * block) * (2.0 / vv);
      block.noalias() -= v * w;
    }
    ++p;
  }
  r->qr_smallest_kept = std::isfinite(kept_min) ? kept_min : 0.0;
  r->qr_largest_dropped = dropped_max;
}

// Column-pivoted QR rank and order.
void pivoted_qr(const Eigen::MatrixXd& H, double rtol, IdentifiabilityResult* r) {
  const int m = static_cast<int>(H.rows()), k = static_cast<int>(H.cols());
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> cp(H);
  cp.setThreshold(rtol);
  r->pivoted_rank = static_cast<int>(cp.rank());
  const auto& perm = cp.colsPermutation().indices();
  for (int j = 0; j < k; ++j) r->pivot_order.push_back(perm[j]);
  for (int j = 0; j < std::min(m, k); ++j) r->pivoted_diagonal.push_back(std::abs(cp.matrixQR()(j, j)));
}

// The singular values, the SVD rank, the gap at it and the condition number. H = Q R: the
// singular values of H are those of the k x k triangle R (one-sided Jacobi: accurate small
// singular values, which the gap needs).
void svd_rank(const Eigen::MatrixXd& H, double rtol, IdentifiabilityResult* r) {
  const int m = static_cast<int>(H.rows()), k = static_cast<int>(H.cols());
  Eigen::VectorXd s;
  if (m >= k) {
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(H);
    const Eigen::MatrixXd R = qr.matrixQR().topRows(k).triangularView<Eigen::Upper>();
    s = Eigen::JacobiSVD<Eigen::MatrixXd>(R).singularValues();
  } else {
    s = Eigen::JacobiSVD<Eigen::MatrixXd>(H).singularValues();
  }
  r->singular_values.assign(s.data(), s.data() + s.size());
  const double smax = s.size() ? s[0] : 0.0;
  r->svd_tolerance = rtol * smax;
  int sr = 0;
  for (int i = 0; i < s.size(); ++i)
    if (s[i] > r->svd_tolerance) ++sr;
  r->svd_rank = sr;
  if (sr == 0) {
    r->gap = 0;
    r->condition_number = std::numeric_limits<double>::infinity();
  } else {
    // The next singular value: a missing one (k > m, or full rank) counts as zero.
    const double next = sr < s.size() ? s[sr] : 0.0;
    r->gap = next > 0 ? s[sr - 1] / next : std::numeric_limits<double>::infinity();
    r->condition_number = s[0] / s[sr - 1];
  }
}

}  // namespace

std::vector<int> column_order_from_names(const std::vector<std::string>& order, const std::vector<std::string>& names) {
  std::vector<int> idx;
  std::vector<bool> used(names.size(), false);
  for (const auto& o : order) {
    int found = -1;
    for (size_t j = 0; j < names.size(); ++j)
      if (names[j] == o || bare_name(names[j]) == bare_name(o)) {
        found = static_cast<int>(j);
        break;
      }
    if (found < 0) throw Error("order: unknown column name '" + o + "'");
    if (used[found]) throw Error("order: column name '" + o + "' given twice");
    used[found] = true;
    idx.push_back(found);
  }
  for (size_t j = 0; j < names.size(); ++j)
    if (!used[j]) idx.push_back(static_cast<int>(j));
  return idx;
}

IdentifiabilityResult analyze_identifiability(const Eigen::MatrixXd& H_in, const std::vector<std::string>& column_names,
                                              const IdentifiabilityOptions& o) {
  check_input(H_in, column_names, o);
  const int k = static_cast<int>(H_in.cols());
  IdentifiabilityResult r;
  r.n_rows = static_cast<int>(H_in.rows());
  r.n_columns = k;
  r.column_names = column_names;
  const double rtol = o.relative_tolerance > 0 ? o.relative_tolerance : 1e-9;
  r.relative_tolerance = rtol;
  r.column_scales = column_scales(H_in, column_names, o);
  r.scaling = to_string(o.scaling);
  Eigen::MatrixXd H = H_in;
  for (int j = 0; j < k; ++j) H.col(j) *= r.column_scales[j];
  r.column_norms.resize(k);
  for (int j = 0; j < k; ++j) r.column_norms[j] = H.col(j).norm();
  r.tolerance = 0;
  plain_qr_pass(H, rtol, 0, &r);
  r.tolerance = rtol * *std::max_element(r.r_diagonal.begin(), r.r_diagonal.end());
  plain_qr_pass(H, rtol, 1, &r);
  r.rank = static_cast<int>(r.identifiable_indices.size());
  pivoted_qr(H, rtol, &r);
  svd_rank(H, rtol, &r);
  return r;
}

std::string IdentifiabilityResult::summary() const {
  std::ostringstream out;
  char buf[512];
  std::snprintf(buf, sizeof buf, "identification Jacobian: %d rows x %d columns\n", n_rows, n_columns);
  out << buf;
  std::snprintf(buf, sizeof buf,
                "plain QR (column order as used): rank %d, %zu zero diagonals (|R_jj| <= %.1e * |h_j| or <= %.3e)\n",
                rank, zero_diagonal_columns.size(), relative_tolerance, tolerance);
  out << buf;
  out << "   #  column          |R_jj|     |R_jj|/|h_j|   status\n";
  for (int j = 0; j < n_columns; ++j) {
    const bool red = std::find(redundant_indices.begin(), redundant_indices.end(), j) != redundant_indices.end();
    std::snprintf(buf, sizeof buf, "  %2d  %-12s  %11.4e  %11.4e   %s\n", j + 1, column_names[j].c_str(), r_diagonal[j],
                  r_relative[j], red ? "zero diagonal (redundant)" : "identifiable");
    out << buf;
  }
  out << "zero diagonals at columns:";
  for (int c : zero_diagonal_columns) out << " " << c;
  out << "\nredundant:";
  for (const auto& n : redundant) out << " " << n;
  out << "\n";
  std::snprintf(buf, sizeof buf, "QR margin: smallest kept |R_jj|/|h_j| %.3e, largest dropped %.3e\n", qr_smallest_kept,
                qr_largest_dropped);
  out << buf;
  std::snprintf(buf, sizeof buf, "column-pivoted QR rank: %d (threshold %.1e relative)\n", pivoted_rank,
                relative_tolerance);
  out << buf;
  std::snprintf(buf, sizeof buf, "SVD rank: %d (sigma > %.3e), gap sigma_%d/sigma_%d = %.3e, condition number %.3e\n",
                svd_rank, svd_tolerance, svd_rank, svd_rank + 1, gap, condition_number);
  out << buf;
  out << "singular values:";
  for (size_t i = 0; i < singular_values.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s%.4e", i % 6 == 0 ? "\n  " : "  ", singular_values[i]);
    out << buf;
  }
  out << "\n";
  return out.str();
}

MatrixXdR random_grid_poses(const Mechanism& m, int n, unsigned seed) {
  Rng rng = Rng::unmixed(seed);
  return sample_grid(m, n, rng, IndexDraw::Modulo, 1);
}

std::vector<std::string> error_names() {
  std::vector<std::string> v;
  for (const auto& e : error_table()) v.emplace_back(e.name);
  return v;
}

std::vector<int> paper_qr_order() {
  std::vector<int> o;
  for (int i = 0; i < kNumErrors; ++i) o.push_back(i);
  // l2 l3 l4 l5 -> l4 l5 l2 l3 ; l6 l7 l8 l9 -> l8 l9 l6 l7
  o[err::l2] = err::l4;
  o[err::l3] = err::l5;
  o[err::l4] = err::l2;
  o[err::l5] = err::l3;
  o[err::l6] = err::l8;
  o[err::l7] = err::l9;
  o[err::l8] = err::l6;
  o[err::l9] = err::l7;
  return o;
}

std::vector<std::string> paper_reordered_names() {
  std::vector<std::string> v;
  for (int i : paper_qr_order()) v.emplace_back(error_table()[i].name);
  return v;
}

ModelIdentifiability model_identifiability(const Mechanism& m, const MatrixXdR& poses,
                                           const ModelIdentifiabilityOptions& o) {
  if (poses.rows() < 1 || poses.cols() != 5) throw Error("identifiability: poses must be N x 5 with N >= 1");
  ModelIdentifiability out;
  out.model = to_string(o.model);
  JacobianMethod method;
  if (o.method == "auto")
    method = o.model == StructuralModel::Paper ? JacobianMethod::Paper : JacobianMethod::Exact;
  else
    method = jacobian_method_from_string(o.method);
  out.method = to_string(method);
  out.n_configurations = static_cast<int>(poses.rows());
  const std::vector<std::string> names = error_names();
  out.order = column_order_from_names(o.order, names);
  MatrixXdR H = identification_jacobians(m, poses, o.model, method, out.order, o.threads);
  std::vector<std::string> cols;
  for (int j : out.order) cols.push_back(names[j]);
  out.result = analyze_identifiability(H, cols, o.analysis);
  return out;
}

namespace {
nlohmann::ordered_json finite_or_null(double v) {
  if (std::isfinite(v)) return v;
  return nullptr;
}
}  // namespace

std::string identifiability_to_json(const ModelIdentifiability& mi) {
  const IdentifiabilityResult& r = mi.result;
  nlohmann::ordered_json j;
  j["model"] = mi.model;
  j["method"] = mi.method;
  j["n_configurations"] = mi.n_configurations;
  j["n_rows"] = r.n_rows;
  j["n_columns"] = r.n_columns;
  j["order"] = r.column_names;
  j["rank"] = r.rank;
  j["zero_diagonal_columns"] = r.zero_diagonal_columns;
  j["zero_columns"] = r.zero_columns;
  j["redundant"] = r.redundant;
  j["identifiable"] = r.identifiable;
  j["scaling"] = r.scaling;
  j["scaling_column_factors"] = r.column_scales;
  j["r_diagonal"] = r.r_diagonal;
  j["r_relative"] = r.r_relative;
  j["relative_tolerance"] = r.relative_tolerance;
  j["tolerance"] = r.tolerance;
  j["qr_smallest_kept_relative"] = r.qr_smallest_kept;
  j["qr_largest_dropped_relative"] = r.qr_largest_dropped;
  j["pivoted_rank"] = r.pivoted_rank;
  std::vector<std::string> piv;
  for (int p : r.pivot_order) piv.push_back(r.column_names[p]);
  j["pivot_order"] = piv;
  j["svd_rank"] = r.svd_rank;
  j["svd_tolerance"] = r.svd_tolerance;
  j["gap"] = finite_or_null(r.gap);
  j["condition_number"] = finite_or_null(r.condition_number);
  j["singular_values"] = r.singular_values;
  return j.dump(2) + "\n";
}

}  // namespace pdcal

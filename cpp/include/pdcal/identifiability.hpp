// Identifiability of the parameters of a stacked identification Jacobian H (m x k):
//  - plain QR in the given column order (the paper's method, Section 3.2): a column whose
//    diagonal |R_jj| is (numerically) zero is linearly dependent on the columns before it,
//    so it is redundant; the others are identifiable;
//  - column-pivoted QR and the singular-value spectrum, with the tolerance used and the
//    gap at which the rank is decided.
// Works on any stacked Jacobian (the 44 kinematic errors, a subset, or kinematic errors plus
// other blocks such as a 6-column tracker pose). Column scaling (before the analysis):
//  - None: as given (mm and rad for the error model; mixed units, as the paper);
//  - Unit: every column scaled to unit norm (the rank decisions no longer depend on the units);
//  - Expected: every column multiplied by the expected size of its parameter (0.2 mm for
//    lengths, 0.02 deg for angles; other columns need sizes), so that H d has the units of
//    the pose error for a typical error: the spectrum speaks of pose errors in mm and rad.
// Exact linear dependencies (the redundant set) do not depend on the scaling; the numbers
// (|R_jj|, singular values, the gap, the pivot order) do, and so does any decision about a
// nearly-dependent column.
#pragma once
#include <string>
#include <vector>

#include "pdcal/errormodel.hpp"

namespace pdcal {

// How the columns are scaled before the analysis (see above).
enum class ColumnScaling { None, Unit, Expected };
// "none", "unit" or "expected".
std::string to_string(ColumnScaling s);
// The scaling named "none", "unit" or "expected"; throws Error otherwise.
ColumnScaling column_scaling_from_string(const std::string& s);

// Options of analyze_identifiability().
struct IdentifiabilityOptions {
  ColumnScaling scaling = ColumnScaling::None;
  // Expected scaling: the expected size of each column's parameter (engine units). Empty:
  // derived from the column names, which then must be error names ("b1y", or keys "b1y_mm");
  // 0.2 mm for lengths and 0.02 deg for angles (expected_length_mm, expected_angle_deg).
  std::vector<double> expected_sizes;
  double expected_length_mm = 0.2;
  double expected_angle_deg = 0.02;
  // Relative tolerance rtol (0: the default 1e-9). Plain QR: column j has a zero diagonal
  // when |R_jj| <= rtol * ||h_j|| (its own scaled column norm: the part of h_j outside the
  // span of the columns before it is negligible) or |R_jj| <= rtol * max_i |R_ii|.
  // Pivoted QR and SVD: |R_ii| or sigma_i <= rtol * the largest one.
  double relative_tolerance = 0;
};

// The rank decisions, diagonals and spectrum of one analysis.
struct IdentifiabilityResult {
  int n_rows = 0, n_columns = 0;
  std::vector<std::string> column_names;  // in the order used (as given)
  std::string scaling = "none";           // none | unit | expected
  std::vector<double> column_scales;      // multiplier applied to each column (1 for None)
  std::vector<double> column_norms;       // norms of the scaled columns
  // Plain QR (no pivoting), the paper's method.
  int rank = 0;                            // number of non-zero diagonals
  std::vector<double> r_diagonal;          // |R_jj| in the order used
  std::vector<double> r_relative;          // |R_jj| / max(||h_j||, tiny): 1 for an independent column
  std::vector<int> zero_diagonal_columns;  // 1-based, in the order used
  std::vector<int> zero_columns;           // 1-based: columns that are all zero (no effect at all)
  std::vector<int> redundant_indices;      // 0-based, in the order used (= zero_diagonal_columns - 1)
  std::vector<int> identifiable_indices;   // 0-based
  std::vector<std::string> redundant, identifiable;
  double relative_tolerance = 0;  // rtol used
  double tolerance = 0;           // absolute tolerance on |R_jj| from max_i |R_ii|: rtol * max |R_ii|
  // The QR decision's margin: the smallest relative diagonal kept and the largest dropped.
  double qr_smallest_kept = 0, qr_largest_dropped = 0;
  // Column-pivoted QR.
  int pivoted_rank = 0;
  std::vector<int> pivot_order;  // 0-based column indices in pivot order
  std::vector<double> pivoted_diagonal;
  // Singular values (descending), the SVD rank, tolerance and the gap at the rank.
  std::vector<double> singular_values;
  int svd_rank = 0;
  double svd_tolerance = 0;  // rtol * sigma_max
  double gap = 0;            // sigma_rank / sigma_{rank+1} (inf when the matrix has full column rank)
  double condition_number = 0;  // sigma_1 / sigma_rank
  std::string summary() const;  // a table for the terminal
};

// Analyses H (m x k, m >= 1). column_names: k names. Throws Error on a size mismatch,
// NaN/inf in H, or (Expected scaling) a column without a known size.
IdentifiabilityResult analyze_identifiability(const Eigen::MatrixXd& H, const std::vector<std::string>& column_names,
                                              const IdentifiabilityOptions& options = {});

// The column permutation for an order given by names: every name must be one of `names`
// (bare error names or keys; "b1y" matches "b1y" or "b1y_mm"); names not listed follow in
// their original order. Throws Error naming an unknown or repeated name. Returns indices
// into `names`.
std::vector<int> column_order_from_names(const std::vector<std::string>& order, const std::vector<std::string>& names);

// ---- the 44-error model of the mechanism ---------------------------------------------
// n distinct configurations of the mechanism's workspace grid (N x 5: x y z alpha beta),
// drawn with the seed (deterministic: std::mt19937_64, no distribution objects). n must be
// in [1, grid size].
MatrixXdR random_grid_poses(const Mechanism& m, int n, unsigned seed);

// The paper's 44 errors by bare name, in the paper's order ("g1", "c1x", ...).
std::vector<std::string> error_names();
// The paper's reordering (Section 3.2) as error indices: the column order in which plain QR
// leaves the redundant set b1y, b2y, l2, l3, b3y, l6, l7, ty, y0: l4, l5 before l2, l3 and
// l8, l9 before l6, l7, everything else as in the paper's order.
std::vector<int> paper_qr_order();
// The names of paper_qr_order().
std::vector<std::string> paper_reordered_names();

// Options of model_identifiability().
struct ModelIdentifiabilityOptions {
  StructuralModel model = StructuralModel::Paper;
  // Jacobian: "auto" = the paper's analytic J for the paper model, the exact one for
  // joint-axes; "paper" or "exact" to force one.
  std::string method = "auto";
  std::vector<std::string> order;  // column order by names (see column_order_from_names); empty: paper's
  IdentifiabilityOptions analysis;
  int threads = 0;
};
// The analysis of the 44-error model at some configurations.
struct ModelIdentifiability {
  std::string model, method;
  int n_configurations = 0;
  std::vector<int> order;  // 0-based error indices, the column order used
  IdentifiabilityResult result;
};
// Stacks the 44-column identification Jacobian at the nominal machine over the poses
// (N x 5) in the given column order and analyses it.
ModelIdentifiability model_identifiability(const Mechanism& m, const MatrixXdR& poses,
                                           const ModelIdentifiabilityOptions& o);
// The JSON report (keys model, method, rank, n_configurations, zero_diagonal_columns,
// redundant, identifiable, singular_values, tolerance, ...).
std::string identifiability_to_json(const ModelIdentifiability& r);

}  // namespace pdcal

// The identifiable set and the gauge (internal to cpp/calib): which columns of an
// identification problem the data determine, what the generic (structural) problem leaves
// redundant, and the base frame of a bundle solution.
#pragma once
#include <vector>

#include "calib/problem.hpp"

namespace pdcal {
namespace detail {

// The rows of a rank analysis: pose level (exact Jacobian, rotation rows x 100; or the paper's
// analytic Jacobian) or point level ([tracker pose (6), 44 errors], calib/bundle.hpp).
enum class Level { PoseExact, PosePaper, Point };

// Redundant columns (sorted) of the generic problem at `level`, in column order `order`:
// the nominal machine at generic configurations of the grid. Cached per mechanism, model,
// level and order (thread-safe).
std::vector<int> structural_redundant(const Mechanism& m, StructuralModel model, Level level,
                                      const std::vector<int>& order);

// Free (identifiable) error indices, sorted: those of options.identify_only, or all minus the
// redundant ones of the data's QR of H in `order`. Columns below `offset` are not errors
// (the tracker pose); `excluded` errors are never free. The data must determine everything
// the generic problem determines (structural_red); else Error. *rank: the data's QR rank.
std::vector<int> choose_free(const Eigen::MatrixXd& H, const std::vector<int>& order, int offset,
                             const std::vector<int>& structural_red, const IdentifyOptions& o, int n_config,
                             const std::vector<int>& excluded, int* rank);

// The bundle's gauge: moves the base errors x0..c0 of r.e and r.T (the tracker pose) together
// so that the predicted tool positions of the identify set best fit their nominal positions
// (as the registration, Eq. 39); every predicted tracker-frame point is unchanged.
// base_to_tracker: the bundle's solved pose; X: FK starts of the identify set.
void fix_bundle_gauge(const Prepared& p, const Eigen::Isometry3d& base_to_tracker, const std::vector<Vec6>& X,
                      MethodResult* r);

}  // namespace detail
}  // namespace pdcal

// The candidate matrix as the planning searches read it (planning.hpp): one row-major (6N x k)
// matrix, block i (rows 6i..6i+5) the 6 x k identification Jacobian of candidate i, viewed in
// place, never copied.
#pragma once
#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "pdcal/planning.hpp"

namespace pdcal::detail {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

using BlockMap = Eigen::Map<const MatrixXdR, 0, Eigen::OuterStride<>>;

// A view of the (6N x k) candidate matrix.
struct BlocksView {
  const double* data;
  Eigen::Index stride;
  int n_candidates;
  int k;
  // Rows of candidates first .. first+count-1.
  BlockMap rows(int first, int count) const {
    return BlockMap(data + static_cast<Eigen::Index>(6) * first * stride, 6 * count, k,
                    Eigen::OuterStride<>(stride));
  }
  BlockMap block(int i) const { return rows(i, 1); }
};

inline BlocksView view_of(const Eigen::Ref<const MatrixXdR>& blocks) {
  return BlocksView{blocks.data(), blocks.outerStride(), static_cast<int>(blocks.rows() / 6),
                    static_cast<int>(blocks.cols())};
}

// The blocks of `set` (in order) stacked, and candidate `extra` below them when >= 0.
inline Eigen::MatrixXd stack(const BlocksView& v, const std::vector<int>& set, int extra = -1) {
  const int m = static_cast<int>(set.size()) + (extra >= 0 ? 1 : 0);
  Eigen::MatrixXd H(6 * m, v.k);
  for (std::size_t i = 0; i < set.size(); ++i) H.middleRows(6 * i, 6) = v.block(set[i]);
  if (extra >= 0) H.bottomRows(6) = v.block(extra);
  return H;
}

// Throws Error naming `what` when `set` holds an index outside [0, n_candidates).
inline void check_indices(const std::vector<int>& set, int n_candidates, const char* what) {
  for (int c : set)
    if (c < 0 || c >= n_candidates)
      throw Error(std::string("planning: ") + what + " holds candidate index " + std::to_string(c) +
                  ", outside [0, " + std::to_string(n_candidates) + ")");
}

}  // namespace pdcal::detail

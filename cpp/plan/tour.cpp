// The run order of a plan (tour.hpp).
#include "plan/tour.hpp"

#include <algorithm>
#include <limits>

namespace pdcal {

double path_length(const MatrixXdR& q, const Vec5& start, const std::vector<int>& order) {
  double len = 0;
  Vec5 prev = start;
  for (int i : order) {
    const Vec5 cur = q.row(i).transpose();
    len += (cur - prev).norm();
    prev = cur;
  }
  return len;
}

std::vector<int> actuator_tour(const MatrixXdR& q, const Vec5& start) {
  const int n = static_cast<int>(q.rows());
  if (q.cols() != 5) throw Error("actuator_tour: commands must be n x 5");
  std::vector<int> order;
  std::vector<char> used(n, 0);
  Vec5 cur = start;
  for (int step = 0; step < n; ++step) {
    int best = -1;
    double bd = std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; ++i) {
      if (used[i]) continue;
      const double d = (q.row(i).transpose() - cur).norm();
      if (d < bd) {
        bd = d;
        best = i;
      }
    }
    used[best] = 1;
    order.push_back(best);
    cur = q.row(best).transpose();
  }
  // 2-opt on the open path with the start (home) fixed: node 0 is the start.
  auto pt = [&](int pos) -> Vec5 { return pos < 0 ? start : Vec5(q.row(order[pos]).transpose()); };
  bool improved = true;
  for (int pass = 0; improved && pass < 100; ++pass) {
    improved = false;
    for (int i = 0; i < n - 1; ++i) {
      for (int j = i + 1; j < n; ++j) {
        // Reverse order[i..j]: edges (i-1, i) and (j, j+1) become (i-1, j) and (i, j+1).
        const Vec5 a = pt(i - 1), b = pt(i), c = pt(j);
        double before = (b - a).norm(), after = (c - a).norm();
        if (j + 1 < n) {
          const Vec5 d = pt(j + 1);
          before += (d - c).norm();
          after += (d - b).norm();
        }
        if (after < before - 1e-9) {
          std::reverse(order.begin() + i, order.begin() + j + 1);
          improved = true;
        }
      }
    }
  }
  return order;
}

}  // namespace pdcal

// The run order of a plan (tour.hpp).
#include "plan/tour.hpp"

#include <algorithm>
#include <limits>

namespace pdcal {

namespace {

// The path's points: row 0 the start, row 1 + i command i.
MatrixXdR path_points(const MatrixXdR& q, const Eigen::VectorXd& start) {
  if (start.size() != q.cols())
    throw Error("actuator_tour: the start has " + std::to_string(start.size()) + " actuators, the commands " +
                std::to_string(q.cols()));
  MatrixXdR p(q.rows() + 1, q.cols());
  p.row(0) = start.transpose();
  p.bottomRows(q.rows()) = q;
  return p;
}

}  // namespace

double path_length(const MatrixXdR& q, const Eigen::VectorXd& start, const std::vector<int>& order) {
  const MatrixXdR p = path_points(q, start);
  double len = 0;
  int prev = 0;
  for (int i : order) {
    len += (p.row(1 + i) - p.row(prev)).norm();
    prev = 1 + i;
  }
  return len;
}

std::vector<int> actuator_tour(const MatrixXdR& q, const Eigen::VectorXd& start) {
  const int n = static_cast<int>(q.rows());
  const MatrixXdR p = path_points(q, start);
  auto dist = [&](int a, int b) { return (p.row(a) - p.row(b)).norm(); };  // rows of p
  std::vector<int> order;
  std::vector<char> used(n, 0);
  int cur = 0;
  for (int step = 0; step < n; ++step) {
    int best = -1;
    double bd = std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; ++i) {
      if (used[i]) continue;
      const double d = dist(1 + i, cur);
      if (d < bd) {
        bd = d;
        best = i;
      }
    }
    used[best] = 1;
    order.push_back(best);
    cur = 1 + best;
  }
  // 2-opt on the open path with the start (home) fixed: position -1 is the start.
  auto pt = [&](int pos) { return pos < 0 ? 0 : 1 + order[pos]; };
  bool improved = true;
  for (int pass = 0; improved && pass < 100; ++pass) {
    improved = false;
    for (int i = 0; i < n - 1; ++i) {
      for (int j = i + 1; j < n; ++j) {
        // Reverse order[i..j]: edges (i-1, i) and (j, j+1) become (i-1, j) and (i, j+1).
        const int a = pt(i - 1), b = pt(i), c = pt(j);
        double before = dist(b, a), after = dist(c, a);
        if (j + 1 < n) {
          const int d = pt(j + 1);
          before += dist(d, c);
          after += dist(d, b);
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

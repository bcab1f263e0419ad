// Space-filling plans (space_filling.hpp): greedy maximin over the candidates, the actuator
// tour of plan/tour.hpp, both approach directions.
#include "plan/space_filling.hpp"

#include <cmath>
#include <limits>

#include "plan/tour.hpp"

namespace pdcal {

namespace {
// Coordinates scaled to [0, 1] by the workspace grid's ranges.
MatrixXdR scaled(const Mechanism& m, const MatrixXdR& poses) {
  const auto& grid = m.nominal().grid;
  MatrixXdR s(poses.rows(), 5);
  for (int k = 0; k < 5; ++k) {
    const double span = grid[k].hi - grid[k].lo;
    s.col(k) = (poses.col(k).array() - grid[k].lo) / (span > 0 ? span : 1.0);
  }
  return s;
}
}  // namespace

std::vector<int> maximin_configurations(const Mechanism& m, const MatrixXdR& candidates, int n) {
  const Eigen::Index N = candidates.rows();
  if (candidates.cols() != 5) throw Error("maximin: candidates must be N x 5");
  if (n < 1 || n > N)
    throw Error("n: must be in 1.." + std::to_string(N) + " (the number of candidates), got " + std::to_string(n));
  const MatrixXdR s = scaled(m, candidates);
  std::vector<int> chosen;
  Eigen::VectorXd d2(N);
  // the candidate nearest the centre of the workspace
  Eigen::Index first = 0;
  (s.rowwise() - Eigen::RowVectorXd::Constant(5, 0.5)).rowwise().squaredNorm().minCoeff(&first);
  chosen.push_back(static_cast<int>(first));
  d2 = (s.rowwise() - s.row(first)).rowwise().squaredNorm();
  while (static_cast<int>(chosen.size()) < n) {
    Eigen::Index best = 0;
    d2.maxCoeff(&best);  // the first of equal maxima
    chosen.push_back(static_cast<int>(best));
    d2 = d2.cwiseMin((s.rowwise() - s.row(best)).rowwise().squaredNorm());
  }
  return chosen;
}

double min_scaled_distance(const Mechanism& m, const MatrixXdR& poses) {
  const MatrixXdR s = scaled(m, poses);
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < s.rows(); ++i)
    for (Eigen::Index j = i + 1; j < s.rows(); ++j) best = std::min(best, (s.row(i) - s.row(j)).norm());
  return s.rows() < 2 ? 0.0 : best;
}

SpaceFillingPlan plan_space_filling(const Mechanism& m, const MatrixXdR* candidates, int n, bool both_directions,
                                    StructuralModel model) {
  const MatrixXdR grid = candidates ? MatrixXdR() : workspace_grid(m);
  const MatrixXdR& cand = candidates ? *candidates : grid;
  const std::vector<int> chosen = maximin_configurations(m, cand, n);
  KinematicsOptions ko;
  ko.model = model;
  ko.check_limits = true;
  const Kinematics kin(m, ErrorVector::Zero(), ko);
  MatrixXdR q(n, 5), ik(n, 6);
  for (int i = 0; i < n; ++i) {
    const IkSolution s = kin.ik(cand.row(chosen[i]).transpose(), "candidate " + std::to_string(chosen[i]));
    ik(i, 0) = s.gamma;
    ik.row(i).tail<5>() = s.q.transpose();
    q.row(i) = s.q.transpose();
  }
  const Vec5 home_q = kin.ik(m.home(), "home pose").q;
  const std::vector<int> order = actuator_tour(q, home_q);
  SpaceFillingPlan p;
  p.travel_mm = path_length(q, home_q, order);
  const int reps = both_directions ? 2 : 1;
  p.poses.resize(n * reps, 5);
  p.ik.resize(n * reps, 6);
  MatrixXdR sel(n, 5);
  for (int i = 0; i < n; ++i) {
    sel.row(i) = cand.row(chosen[order[i]]);
    for (int r = 0; r < reps; ++r) {
      p.poses.row(i * reps + r) = cand.row(chosen[order[i]]);
      p.ik.row(i * reps + r) = ik.row(order[i]);
      p.candidate.push_back(chosen[order[i]]);
      p.approach.push_back(both_directions ? (r == 0 ? 1 : -1) : 0);
    }
  }
  p.min_distance = min_scaled_distance(m, sel);
  return p;
}

std::string space_filling_to_csv(const SpaceFillingPlan& p) {
  Table t;
  t.source = "plan";
  const Eigen::Index n = p.poses.rows();
  MatrixXdR idx(n, 2), ap(n, 1);
  for (Eigen::Index i = 0; i < n; ++i) {
    idx(i, 0) = static_cast<double>(i + 1);
    idx(i, 1) = p.candidate[static_cast<std::size_t>(i)];
    ap(i, 0) = p.approach[static_cast<std::size_t>(i)];
  }
  set_table_columns(&t, {"step", "candidate"}, idx);
  set_table_columns(&t, pose5_columns(), p.poses);
  std::vector<std::string> qc{"gamma_deg"};
  for (auto& c : q_columns()) qc.push_back(c);
  set_table_columns(&t, qc, p.ik);
  set_table_columns(&t, {"approach"}, ap);
  return format_table(t);
}

std::vector<int> read_plan_approach(const Table& t) {
  const int c = t.column("approach");
  if (c < 0) return {};
  std::vector<int> a;
  for (Eigen::Index i = 0; i < t.data.rows(); ++i) {
    const double v = t.data(i, c);
    if (v != -1 && v != 0 && v != 1)
      throw Error(t.source + ": data row " + std::to_string(i + 1) + ": column approach: " + format_double(v) +
                  " is not an approach direction, expected 1, -1 or 0");
    a.push_back(static_cast<int>(v));
  }
  return a;
}

}  // namespace pdcal

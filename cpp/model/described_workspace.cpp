// The workspace grid of a described mechanism and its check (pdcal/described_kinematics.hpp).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "pdcal/described_kinematics.hpp"
#include "core/random.hpp"

namespace pdcal {

Eigen::MatrixXd described_workspace_grid(const DescribedModel& model) {
  const Description& d = model.description();
  DescribedData data = model.make_data();
  model.placements(model.home(), data);
  const Vec6 home = model.tool_pose(data);
  // one axis per commanded coordinate: its workspace entry, or its value at home
  const int nc = model.num_commanded();
  std::vector<std::vector<double>> axes(nc);
  long long n = 1;
  for (int i = 0; i < nc; ++i) {
    const int c = d.commanded[i];
    axes[i] = {home[c]};
    for (const DescribedAxis& a : d.workspace)
      if (a.coordinate == c) {
        axes[i].resize(a.count);
        for (int k = 0; k < a.count; ++k) axes[i][k] = a.count == 1 ? a.lo : a.lo + (a.hi - a.lo) * k / (a.count - 1);
      }
    n *= static_cast<long long>(axes[i].size());
  }
  if (n > 10000000)
    throw Error(d.yaml_path + ": pdcal.workspace: " + std::to_string(n) + " configurations (at most 10,000,000)");
  Eigen::MatrixXd grid(n, nc);
  for (long long r = 0; r < n; ++r) {
    long long rest = r;
    for (int i = nc - 1; i >= 0; --i) {  // the last coordinate varies fastest
      const long long size = static_cast<long long>(axes[i].size());
      grid(r, i) = axes[i][rest % size];
      rest /= size;
    }
  }
  return grid;
}

namespace {

bool within(const Description& d, const Eigen::VectorXd& act) {
  for (Eigen::Index i = 0; i < act.size(); ++i) {
    const auto& lim = d.actuator_limits[i];
    if (!(lim[0] == 0.0 && lim[1] == 0.0) && (act[i] < lim[0] || act[i] > lim[1])) return false;
  }
  return true;
}

std::string describe_pose(const Description& d, const Eigen::VectorXd& x) {
  std::string s;
  char buf[64];
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const int c = d.commanded[i];
    std::snprintf(buf, sizeof buf, "%s%s %.6g %s", i ? ", " : "", pose_coordinate_names()[c],
                  c < 3 ? x[i] : x[i] / kDeg, c < 3 ? "mm" : "deg");
    s += buf;
  }
  return s;
}

}  // namespace

DescribedWorkspaceCheck check_described_workspace(const DescribedModel& model) {
  const Description& d = model.description();
  const Eigen::MatrixXd grid = described_workspace_grid(model);
  const int nc = model.num_commanded(), na = model.num_actuators();
  DescribedWorkspaceCheck w;
  w.n = grid.rows();
  w.table.setZero(w.n, nc + na + 2);
  w.actuator_min = Eigen::VectorXd::Constant(na, std::numeric_limits<double>::infinity());
  w.actuator_max = -w.actuator_min;
  DescribedData data = model.make_data();
  Eigen::VectorXd q(model.nv());
  std::vector<double> conds;
  for (Eigen::Index r = 0; r < grid.rows(); ++r) {
    const Eigen::VectorXd x = grid.row(r).transpose();
    q = model.home();
    const DescribedSolve s = model.ik(x, q, data);
    w.table.row(r).head(nc) = x.transpose();
    if (!s.converged) {
      ++w.failed;
      if (w.first_failure.empty())
        w.first_failure = "row " + std::to_string(r + 1) + " (" + describe_pose(d, x) +
                          "): IK did not converge from home (residual " + std::to_string(s.residual) + ")";
      w.table(r, nc + na + 1) = 2;  // actuators and condition number 0
      continue;
    }
    ++w.reachable;
    const Eigen::VectorXd act = model.actuators(q);
    const double cond = model.ik_condition(q, data);
    w.table.row(r).segment(nc, na) = act.transpose();
    const bool ok = within(d, act);
    w.within_limits += ok;
    w.actuator_min = w.actuator_min.cwiseMin(act);
    w.actuator_max = w.actuator_max.cwiseMax(act);
    if (std::isfinite(cond)) {
      w.table(r, nc + na) = cond;
      w.table(r, nc + na + 1) = ok ? 0 : 1;
      conds.push_back(cond);
    } else {
      ++w.singular;
      w.table(r, nc + na + 1) = 3;  // condition number 0
    }
  }
  if (!conds.empty()) {
    std::sort(conds.begin(), conds.end());
    w.cond_min = conds.front();
    w.cond_max = conds.back();
    w.cond_median = conds[conds.size() / 2];
  } else {
    w.actuator_min.setZero();
    w.actuator_max.setZero();
  }
  return w;
}

std::vector<Eigen::VectorXd> described_configurations(const DescribedModel& model, const Eigen::MatrixXd& poses, int n,
                                                     unsigned seed, Eigen::MatrixXd* poses_used) {
  const bool given = poses.size() > 0;
  const Eigen::MatrixXd grid = given ? poses : described_workspace_grid(model);
  if (grid.cols() != model.num_commanded())
    throw Error("configurations: expected N x " + std::to_string(model.num_commanded()) + " commanded coordinates");
  if (!given && n < 1) throw Error("n: at least one configuration is needed");
  std::vector<Eigen::Index> order(grid.rows());
  for (Eigen::Index i = 0; i < grid.rows(); ++i) order[i] = i;
  if (!given) {
    Rng rng = Rng::unmixed(seed);
    for (std::size_t i = 0; i + 1 < order.size(); ++i) std::swap(order[i], order[i + rng.below(order.size() - i)]);
  }
  const std::size_t want = given ? order.size() : static_cast<std::size_t>(n);
  DescribedData data = model.make_data();
  std::vector<Eigen::VectorXd> qs;
  std::vector<Eigen::Index> used;
  for (std::size_t k = 0; k < order.size() && qs.size() < want; ++k) {
    Eigen::VectorXd q = model.home();
    const DescribedSolve s = model.ik(grid.row(order[k]).transpose(), q, data);
    if (!s.converged) {
      if (given) throw Error("configurations: row " + std::to_string(order[k] + 1) + ": IK did not converge from home");
      continue;
    }
    qs.push_back(q);
    used.push_back(order[k]);
  }
  if (qs.empty()) throw Error(model.description().name + ": no reachable configuration in the workspace grid");
  poses_used->resize(used.size(), grid.cols());
  for (std::size_t i = 0; i < used.size(); ++i) poses_used->row(i) = grid.row(used[i]);
  return qs;
}

}  // namespace pdcal

// FK of the described mechanisms (docs/mechanisms.md): solves per second from home, on one thread,
// and the mean number of Newton iterations, over IK solutions of random workspace poses; each
// also as a ratio against the built-in FK of the reference mechanism run in the same process
// (this machine's clock varies from run to run; the ratio much less).
#include <algorithm>
#include <chrono>
#include <iostream>
#include <random>
#include "pdcal/described_kinematics.hpp"
#include "pdcal/kinematics.hpp"
using namespace pdcal;

// The baselines: the built-in FK and IK of the reference mechanism (nominal, one thread), solves/s.
struct Baseline {
  double fk = 0, ik = 0;
};
static Baseline builtin_rates() {
  Mechanism m;
  KinematicsOptions o;
  o.threads = 1;
  Kinematics k(m, ErrorVector::Zero(), o);
  const MatrixXdR grid = workspace_grid(m);
  const MatrixXdR poses = grid.topRows(std::min<Eigen::Index>(grid.rows(), 20000));
  const MatrixXdR q = k.ik_batch(poses).rightCols(5);
  Baseline b;
  for (int rep = 0; rep < 5; ++rep) {
    auto t0 = std::chrono::steady_clock::now();
    const MatrixXdR X = k.fk_batch(q);
    b.fk = std::max(b.fk, q.rows() / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    t0 = std::chrono::steady_clock::now();
    const MatrixXdR Q = k.ik_batch(poses);
    b.ik = std::max(b.ik, poses.rows() / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  return b;
}

int main() {
  const Baseline base_rates = builtin_rates();
  const double base = base_rates.fk;
  std::cout << "baseline: the reference mechanism's built-in FK " << base << " solves/s, IK " << base_rates.ik
            << " solves/s (best of 5 passes)\n";
  for (const char* name : {"reference", "hexapod", "ur5", "5bar_linkage"}) {
    DescribedModel m = load_described(name);
    const Description& d = m.description();
    DescribedData data = m.make_data();
    std::mt19937 rng(3);
    const int n = 400;
    std::vector<Eigen::VectorXd> acts, targets;
    Eigen::VectorXd q(m.nv());
    for (int t = 0; t < n; ++t) {
      Eigen::VectorXd x(m.num_commanded());
      for (int i = 0; i < m.num_commanded(); ++i) x[i] = std::uniform_real_distribution<double>(d.workspace[i].lo, d.workspace[i].hi)(rng);
      q = m.home(); m.ik(x, q, data); acts.push_back(m.actuators(q)); targets.push_back(x);
    }
    // IK from home of the same poses, against the built-in IK
    auto ti = std::chrono::steady_clock::now();
    int ik_ok = 0;
    for (int rep = 0; rep < 5; ++rep)
      for (int t = 0; t < n; ++t) { q = m.home(); ik_ok += m.ik(targets[t], q, data).converged; }
    const double ik_rate = 5 * n / std::chrono::duration<double>(std::chrono::steady_clock::now() - ti).count();
    std::cout << name << ": IK from home " << ik_rate << " solves/s (" << ik_rate / base_rates.ik
              << " x the built-in IK), converged " << ik_ok << "/" << 5 * n << "\n";
    int iters = 0, ok = 0;
    auto t0 = std::chrono::steady_clock::now();
    for (int rep = 0; rep < 5; ++rep)
      for (int t = 0; t < n; ++t) { q = m.home(); auto s = m.fk(acts[t], q, data); iters += s.iterations; ok += s.converged; }
    double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << name << ": FK from home " << 5 * n / dt << " solves/s (" << 5 * n / dt / base << " x the baseline), mean "
              << double(iters) / (5 * n) << " Newton iterations, converged " << ok << "/" << 5 * n << "\n";
    // A controller's case: FK every servo cycle along a path, seeded with the previous cycle's
    // solution. The path: straight lines between the random poses above, 200 cycles each.
    std::vector<Eigen::VectorXd> path;
    for (int t = 0; t + 1 < 40; ++t)
      for (int k = 0; k < 200; ++k) path.push_back(acts[t] + (acts[t + 1] - acts[t]) * (k / 200.0));
    // This machine's clock varies from run to run (up to 1.6x here): the best of 9 passes.
    iters = ok = 0;
    double best = 0;
    for (int rep = 0; rep < 9; ++rep) {
      q = m.home();
      m.fk(path[0], q, data);
      t0 = std::chrono::steady_clock::now();
      for (const auto& a : path) { auto s = m.fk(a, q, data); iters += s.iterations; ok += s.converged; }
      dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      best = std::max(best, path.size() / dt);
    }
    const double nw = 9.0 * path.size();
    std::cout << name << ": FK seeded with the previous cycle's solution " << best << " solves/s (best of 9 passes; "
              << best / base << " x the baseline), mean "
              << iters / nw << " Newton iterations, converged " << ok << "/" << nw << "\n";
  }
}

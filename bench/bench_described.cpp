// FK of the described mechanisms (docs/mechanisms.md): solves per second from home, on one thread,
// and the mean number of Newton iterations, over IK solutions of random workspace poses.
#include <algorithm>
#include <chrono>
#include <iostream>
#include <random>
#include "pdcal/described_kinematics.hpp"
using namespace pdcal;
int main() {
  for (const char* name : {"hexapod", "ur5", "5bar_linkage"}) {
    DescribedModel m = load_described(name);
    const Description& d = m.description();
    DescribedData data = m.make_data();
    std::mt19937 rng(3);
    const int n = 400;
    std::vector<Eigen::VectorXd> acts;
    Eigen::VectorXd q(m.nv());
    for (int t = 0; t < n; ++t) {
      Eigen::VectorXd x(m.num_commanded());
      for (int i = 0; i < m.num_commanded(); ++i) x[i] = std::uniform_real_distribution<double>(d.workspace[i].lo, d.workspace[i].hi)(rng);
      q = m.home(); m.ik(x, q, data); acts.push_back(m.actuators(q));
    }
    int iters = 0, ok = 0;
    auto t0 = std::chrono::steady_clock::now();
    for (int rep = 0; rep < 5; ++rep)
      for (int t = 0; t < n; ++t) { q = m.home(); auto s = m.fk(acts[t], q, data); iters += s.iterations; ok += s.converged; }
    double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << name << ": FK from home " << 5 * n / dt << " solves/s, mean " << double(iters) / (5 * n) << " Newton iterations, converged " << ok << "/" << 5 * n << "\n";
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
    std::cout << name << ": FK seeded with the previous cycle's solution " << best << " solves/s (best of 9 passes), mean "
              << iters / nw << " Newton iterations, converged " << ok << "/" << nw << "\n";
  }
}

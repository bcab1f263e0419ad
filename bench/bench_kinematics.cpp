// Kinematics speed: IK poses per second and FK solves per second on one core, the whole
// grid check on all cores; ratios against baselines run in the same process (FK with a
// Jet-autodiff Jacobian instead of the analytic one; the grid check on one thread).
#include <ceres/jet.h>

#include <Eigen/LU>
#include <chrono>
#include <cstdio>
#include <random>

#include "pdcal/kinematics.hpp"
#include "core/parallel.hpp"

using namespace pdcal;
using Clock = std::chrono::steady_clock;

static double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Baseline FK: Newton with the Jacobian from Jets (what one would write without the analytic rows).
static Vec6 fk_jets(const Geometry& g, const GeometryT<ceres::Jet<double, 6>>& gj, const Vec5& q, Vec6 X) {
  using J6 = ceres::Jet<double, 6>;
  for (int it = 0; it < 50; ++it) {
    J6 Xj[6], F[6];
    for (int i = 0; i < 6; ++i) Xj[i] = J6(X[i], i);
    constraint_residuals(gj, Xj, q.data(), StructuralModel::Paper, F);
    Mat6 J;
    Vec6 f;
    for (int r = 0; r < 6; ++r) {
      f[r] = F[r].a;
      J.row(r) = F[r].v.transpose();
    }
    if (f.cwiseAbs().maxCoeff() < 1e-11) break;
    X -= J.partialPivLu().solve(f);
  }
  (void)g;
  return X;
}

int main() {
  Mechanism m;
  const ErrorVector e = random_errors(1);
  KinematicsOptions o;
  o.threads = 1;
  Kinematics k(m, e, o);
  MatrixXdR grid = workspace_grid(m);
  const int N = 200000;
  std::mt19937 rng(1);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(grid.rows()) - 1);
  MatrixXdR poses(N, 5);
  for (int i = 0; i < N; ++i) poses.row(i) = grid.row(pick(rng));

  auto t0 = Clock::now();
  MatrixXdR q6 = k.ik_batch(poses);
  double t_ik = seconds_since(t0);
  MatrixXdR q = q6.rightCols(5);

  t0 = Clock::now();
  MatrixXdR X = k.fk_batch(q);
  double t_fk = seconds_since(t0);

  using J6 = ceres::Jet<double, 6>;
  std::array<J6, kNumErrors> ej;
  for (int i = 0; i < kNumErrors; ++i) ej[i] = J6(e[i]);
  GeometryT<J6> gj = make_geometry_t<J6>(m.nominal(), ej.data());
  const int Nb = N / 4;
  t0 = Clock::now();
  double chk = 0;
  for (int i = 0; i < Nb; ++i) chk += fk_jets(k.geometry(), gj, q.row(i).transpose(), k.start_pose())[0];
  double t_fk_jets = seconds_since(t0) * (double(N) / Nb);
  double maxdiff = 0;
  for (int i = 0; i < 100; ++i)
    maxdiff = std::max(maxdiff, (fk_jets(k.geometry(), gj, q.row(i).transpose(), k.start_pose()) - X.row(i).transpose()).norm());

  t0 = Clock::now();
  WorkspaceCheck w1 = check_workspace(m, StructuralModel::Paper, 1);
  double t_grid1 = seconds_since(t0);
  t0 = Clock::now();
  WorkspaceCheck wn = check_workspace(m, StructuralModel::Paper, 0);
  double t_gridn = seconds_since(t0);

  std::printf("IK (closed form), one core:       %10.0f poses/s\n", N / t_ik);
  std::printf("FK (Newton, analytic J), one core: %10.0f solves/s\n", N / t_fk);
  std::printf("FK (Newton, Jet J) baseline:       %10.0f solves/s  -> analytic is %.2fx faster (max |dX| %.1e)\n",
              N / t_fk_jets, t_fk_jets / t_fk, maxdiff);
  std::printf("grid check (%lld configurations): %.3f s on one thread, %.3f s on %d threads (%.2fx)\n",
              static_cast<long long>(wn.summary.n), t_grid1, t_gridn, resolve_threads(0), t_grid1 / t_gridn);
  std::printf("(checksum %.3f, %lld within limits)\n", chk, static_cast<long long>(w1.summary.within_limits));
  return 0;
}

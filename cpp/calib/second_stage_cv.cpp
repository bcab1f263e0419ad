// The second stage's shared fitting pieces (second_stage_cv.hpp).
#include "calib/second_stage_cv.hpp"

#include <nlohmann/json.hpp>

namespace pdcal {
namespace stage_cv {

namespace {

// A^T A with a relative ridge of 1e-9 on its diagonal.
Eigen::MatrixXd ridge_normal(const Eigen::MatrixXd& A) {
  Eigen::MatrixXd N = A.transpose() * A;
  const double lam = 1e-9 * std::max(N.trace() / std::max<Eigen::Index>(1, N.rows()), 1e-300);
  N.diagonal().array() += lam;
  return N;
}

}  // namespace

Eigen::VectorXd solve_ls(const Eigen::MatrixXd& A, const Eigen::VectorXd& b) {
  return ridge_normal(A).ldlt().solve(A.transpose() * b);
}

Eigen::MatrixXd solve_ridge(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
  return ridge_normal(A).ldlt().solve(A.transpose() * B);
}

void hat(double q, double lo, double hi, int K, double* phi) {
  for (int k = 0; k < K; ++k) phi[k] = 0;
  const double h = (hi - lo) / (K - 1);
  double s = h > 0 ? (q - lo) / h : 0;
  s = std::min(std::max(s, 0.0), static_cast<double>(K - 1));
  int k = std::min(static_cast<int>(std::floor(s)), K - 2);
  const double w = s - k;
  phi[k] = 1 - w;
  phi[k + 1] = w;
}

double rms(const MatrixXdR& R) {
  return R.rows() ? std::sqrt(R.squaredNorm() / (static_cast<double>(R.cols()) * R.rows())) : 0.0;
}

Eigen::VectorXd cv_errors_field(const Eigen::MatrixXd& A, const MatrixXdR& R, int degree, int folds) {
  const Eigen::Index n = R.rows();
  Eigen::VectorXd e(n);
  if (degree < 0) {
    for (Eigen::Index j = 0; j < n; ++j) e[j] = R.row(j).squaredNorm();
    return e;
  }
  for (int f = 0; f < folds; ++f) {
    std::vector<Eigen::Index> train;
    for (Eigen::Index j = 0; j < n; ++j)
      if (j % folds != f) train.push_back(j);
    Eigen::MatrixXd At(static_cast<Eigen::Index>(train.size()), A.cols());
    Eigen::MatrixXd Rt(static_cast<Eigen::Index>(train.size()), R.cols());
    for (std::size_t t = 0; t < train.size(); ++t) {
      At.row(static_cast<Eigen::Index>(t)) = A.row(train[t]);
      Rt.row(static_cast<Eigen::Index>(t)) = R.row(train[t]);
    }
    const Eigen::MatrixXd C = solve_ridge(At, Rt);
    for (Eigen::Index j = f; j < n; j += folds) e[j] = (R.row(j) - A.row(j) * C).squaredNorm();
  }
  return e;
}

std::size_t one_se_choice(std::vector<CvCandidate>& c, const std::vector<Eigen::VectorXd>& err, int outputs) {
  std::size_t best = 0;
  const double no = static_cast<double>(outputs);
  std::vector<double> mean(c.size()), se(c.size());
  for (std::size_t k = 0; k < c.size(); ++k) {
    const Eigen::VectorXd& e = err[k];
    const double n = static_cast<double>(e.size());
    mean[k] = e.mean();
    se[k] = std::sqrt((e.array() - mean[k]).square().sum() / std::max(1.0, n - 1) / n);
    c[k].cv_rms = std::sqrt(mean[k] / no);
    c[k].cv_se = se[k] / (2 * std::max(c[k].cv_rms * no, 1e-300)) * no;  // delta method on the RMS scale
    if (mean[k] < mean[best]) best = k;
  }
  std::size_t pick = best;
  for (std::size_t k = 0; k < c.size(); ++k)
    if (c[k].parameters < c[pick].parameters && mean[k] <= mean[best] + se[best]) pick = k;
  for (std::size_t k = 0; k < c.size(); ++k)
    if (c[k].parameters == c[pick].parameters && mean[k] < mean[pick] && mean[k] <= mean[best] + se[best]) pick = k;
  c[pick].chosen = true;
  return pick;
}

// Throws Error on options out of their ranges.
void check_options(const SecondStageOptions& o) {
  if (o.folds < 2 || o.folds > 20) throw Error("second stage: folds must be in 2..20, got " + std::to_string(o.folds));
  if (!(o.angle_weight_mm > 0)) throw Error("second stage: angle_weight_mm must be > 0");
  for (int K : o.table_nodes)
    if (K < 2 || K > 64) throw Error("second stage: table node counts must be in 2..64, got " + std::to_string(K));
  if (o.max_degree < 0 || o.max_degree > 4) throw Error("second stage: max_degree must be in 0..4");
}

}  // namespace stage_cv
}  // namespace pdcal

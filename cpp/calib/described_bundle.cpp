// The bundle adjustment of a described mechanism on Ceres: calib/described_bundle.hpp.
#include "calib/described_bundle.hpp"

#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <ceres/normal_prior.h>
#include <ceres/product_manifold.h>

#include <cmath>
#include <memory>
#include <mutex>

#include "calib/bundle.hpp"
#include "pdcal/described_errors.hpp"
#include "pdcal/rotation.hpp"

namespace pdcal {
namespace detail {

namespace {

// The machine with one error vector, shared by every configuration of an evaluation.
struct MachineCache {
  std::mutex mu;
  Eigen::VectorXd e;
  std::shared_ptr<const DescribedModel> model;
};

// One configuration on the machine of one error vector.
struct ConfigCache {
  std::mutex mu;
  Eigen::VectorXd e;            // the errors of xb (and of J when has_jac)
  bool valid = false, has_jac = false;
  Eigen::VectorXd q;            // the last FK solution (the next seed)
  Eigen::Matrix3Xd xb;          // 3 x K base-frame reflector positions
  Eigen::MatrixXd J;            // 3K x free: d xb / d free errors
  DescribedData data;
};

struct Shared {
  const DescribedBundleInput* in = nullptr;
  MachineCache machine;
  std::vector<std::unique_ptr<ConfigCache>> configs;

  Eigen::VectorXd errors(const double* free) const {
    Eigen::VectorXd e = in->e0;
    for (std::size_t i = 0; i < in->free.size(); ++i) e[in->free[i]] = free[i];
    return e;
  }
  std::shared_ptr<const DescribedModel> model_at(const Eigen::VectorXd& e) {
    std::lock_guard<std::mutex> lk(machine.mu);
    if (machine.model && machine.e.size() == e.size() && machine.e == e) return machine.model;
    try {
      machine.model = std::make_shared<const DescribedModel>(apply_described_errors(in->nominal->description(), e));
      machine.e = e;
    } catch (const Error&) {
      return nullptr;  // the loops do not close with these errors: Ceres takes a shorter step
    }
    return machine.model;
  }
  // The configuration j on the machine e, under its lock; false when its FK fails there. (An
  // evaluation's points all ask for the same e, so the cache read after it is of that e.)
  bool evaluate(std::size_t j, const Eigen::VectorXd& e, bool need_jac) {
    ConfigCache& c = *configs[j];
    std::lock_guard<std::mutex> lk(c.mu);  // then the machine's lock (model_at): always in this order
    if (!(c.valid && c.e == e)) {
      const auto model = model_at(e);
      if (!model) return false;
      const DescribedBundleConfig& cfg = in->configs[j];
      if (!model->fk(cfg.actuators, c.q, c.data).converged) {
        c.q = cfg.q0;
        if (!model->fk(cfg.actuators, c.q, c.data).converged) return false;
      }
      model->placements(c.q, c.data);
      const Description& d = model->description();
      const Eigen::Isometry3d& T = c.data.oMl[d.tool_link];
      for (std::size_t k = 0; k < d.reflectors.size(); ++k) c.xb.col(static_cast<Eigen::Index>(k)) = T * d.reflectors[k];
      c.e = e;
      c.valid = true;
      c.has_jac = false;
    }
    if (need_jac && !c.has_jac) {
      const auto model = model_at(e);
      if (!model) return false;
      const DescribedErrorJacobian J = described_error_jacobian(*model, c.q, c.data);
      for (std::size_t i = 0; i < in->free.size(); ++i) c.J.col(static_cast<Eigen::Index>(i)) = J.points.col(in->free[i]);
      c.has_jac = true;
    }
    return true;
  }
};

// One reflector point of one repeat: r = W (R_bt x_b + t_bt - m).
class PointCost final : public ceres::CostFunction {
 public:
  PointCost(Shared* sh, std::size_t config, int k, const Vec3& measured, const Mat3& whitening)
      : sh_(sh), config_(config), k_(k), m_(measured), W_(whitening) {
    set_num_residuals(3);
    if (!sh->in->free.empty()) mutable_parameter_block_sizes()->push_back(static_cast<int>(sh->in->free.size()));
    mutable_parameter_block_sizes()->push_back(7);
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const bool has_free = !sh_->in->free.empty();
    const double* pose = parameters[has_free ? 1 : 0];
    const Eigen::VectorXd e = has_free ? sh_->errors(parameters[0]) : sh_->in->e0;
    if (!e.allFinite()) return false;
    const bool need_jac = jacobians != nullptr && has_free && jacobians[0] != nullptr;
    if (!sh_->evaluate(config_, e, need_jac)) return false;
    ConfigCache& c = *sh_->configs[config_];
    std::lock_guard<std::mutex> lk(c.mu);
    const Eigen::Quaterniond qt(pose[3], pose[0], pose[1], pose[2]);
    const Mat3 Rbt = qt.normalized().toRotationMatrix();
    const Vec3 xb = c.xb.col(k_);
    Eigen::Map<Vec3> res(residuals);
    res = W_ * (Rbt * xb + Vec3(pose[4], pose[5], pose[6]) - m_);
    if (need_jac) {
      Eigen::Map<Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>> J(jacobians[0], 3, c.J.cols());
      J = W_ * Rbt * c.J.middleRows(3 * k_, 3);
    }
    double* jp = jacobians ? jacobians[has_free ? 1 : 0] : nullptr;
    if (jp) {
      Eigen::Map<Eigen::Matrix<double, 3, 7, Eigen::RowMajor>> J(jp);
      J.leftCols<4>() = W_ * quaternion_rotation_jacobian(pose, xb);
      J.rightCols<3>() = W_;
    }
    return true;
  }

 private:
  Shared* sh_;
  std::size_t config_;
  int k_;
  Vec3 m_;
  Mat3 W_;
};

struct Problem {
  Shared sh;
  std::vector<double> free;  // the free errors' block
  double pose[7] = {0, 0, 0, 1, 0, 0, 0};
  std::unique_ptr<ceres::Problem> problem;
  std::vector<double*> blocks;  // [free (when any), pose]
};

void build(const DescribedBundleInput& in, Problem* p, DescribedBundleOutput* out) {
  p->sh.in = &in;
  const int K = static_cast<int>(in.nominal->description().reflectors.size());
  for (const DescribedBundleConfig& c : in.configs) {
    auto cache = std::make_unique<ConfigCache>();
    cache->q = c.q0;
    cache->xb.resize(3, K);
    cache->J.resize(3 * K, static_cast<Eigen::Index>(in.free.size()));
    cache->data = in.nominal->make_data();
    p->sh.configs.push_back(std::move(cache));
  }
  for (int f : in.free) p->free.push_back(in.e0[f]);
  const Eigen::Quaterniond q0(in.base_to_tracker0.linear());
  const Vec3 t0 = in.base_to_tracker0.translation();
  const double pose[7] = {q0.x(), q0.y(), q0.z(), q0.w(), t0[0], t0[1], t0[2]};
  std::copy(pose, pose + 7, p->pose);
  ceres::Problem::Options po;
  p->problem = std::make_unique<ceres::Problem>(po);
  if (!p->free.empty()) {
    p->blocks.push_back(p->free.data());
    p->problem->AddParameterBlock(p->free.data(), static_cast<int>(p->free.size()));
  }
  p->blocks.push_back(p->pose);
  p->problem->AddParameterBlock(p->pose, 7,
                                new ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>>());
  for (std::size_t j = 0; j < in.configs.size(); ++j)
    for (const Eigen::Matrix3Xd& rep : in.configs[j].repeats)
      for (int k = 0; k < K; ++k) {
        if (!rep.col(k).allFinite()) continue;
        ceres::LossFunction* loss = in.robust_loss == "cauchy" ? new ceres::CauchyLoss(in.robust_scale) : nullptr;
        p->problem->AddResidualBlock(new PointCost(&p->sh, j, k, rep.col(k), point_whitening(in.noise, rep.col(k), Vec3::Constant(std::nan("")))),
                                     loss, p->blocks);
        ++out->n_points;
      }
  // the prior: (e_i - 0) / sigma_i for each free error with a tolerance
  std::vector<int> rows;
  for (std::size_t i = 0; i < in.free.size(); ++i)
    if (in.prior_sigma.size() > 0 && in.prior_sigma[in.free[i]] > 0) rows.push_back(static_cast<int>(i));
  if (!rows.empty()) {
    ceres::Matrix A = ceres::Matrix::Zero(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(in.free.size()));
    for (std::size_t r = 0; r < rows.size(); ++r)
      A(static_cast<Eigen::Index>(r), rows[r]) = 1.0 / in.prior_sigma[in.free[static_cast<std::size_t>(rows[r])]];
    p->problem->AddResidualBlock(new ceres::NormalPrior(A, ceres::Vector::Zero(static_cast<Eigen::Index>(in.free.size()))),
                                 nullptr, p->free.data());
  }
  out->n_prior = static_cast<int>(rows.size());
  if (in.gauge.rows() > 0) {
    p->problem->AddResidualBlock(new ceres::NormalPrior(kGaugeWeight * in.gauge, ceres::Vector::Zero(in.gauge.cols())),
                                 nullptr, p->free.data());
    out->n_prior += static_cast<int>(in.gauge.rows());
  }
  const int unknowns = static_cast<int>(in.free.size()) + 6;
  if (3 * out->n_points + out->n_prior < unknowns)
    throw Error("identify: " + std::to_string(out->n_points) + " observed points cannot determine " +
                std::to_string(unknowns) + " unknowns (the tracker's pose and " + std::to_string(in.free.size()) +
                " errors)");
}

std::string termination_name(ceres::TerminationType t) {
  switch (t) {
    case ceres::CONVERGENCE: return "CONVERGENCE";
    case ceres::NO_CONVERGENCE: return "NO_CONVERGENCE";
    case ceres::FAILURE: return "FAILURE";
    default: return "USER";
  }
}

void covariance(const DescribedBundleInput& in, Problem* p, DescribedBundleOutput* out) {
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::SPARSE_QR;  // rank-revealing QR of J, as the reference bundle's
  co.num_threads = in.threads;
  ceres::Covariance cov(co);
  std::vector<std::pair<const double*, const double*>> pairs;
  for (std::size_t a = 0; a < p->blocks.size(); ++a)
    for (std::size_t b = a; b < p->blocks.size(); ++b) pairs.push_back({p->blocks[a], p->blocks[b]});
  const auto n = static_cast<Eigen::Index>(in.free.size()) + 6;
  std::vector<double> buf(static_cast<std::size_t>(n * n));
  std::vector<const double*> cb(p->blocks.begin(), p->blocks.end());
  if (!cov.Compute(pairs, p->problem.get()) || !cov.GetCovarianceMatrixInTangentSpace(cb, buf.data())) {
    out->covariance_failure = "the covariance of the solution does not exist (its Jacobian is rank deficient: some "
                              "combination of the free errors and the tracker pose is not determined by the data)";
    return;
  }
  out->joint_covariance = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(buf.data(), n, n);
  // Ceres' quaternion tangent delta is half the rotation vector (Plus: [cos|d|, sin|d| d/|d|] * q)
  Eigen::VectorXd to_rotation_vector = Eigen::VectorXd::Ones(n);
  to_rotation_vector.segment(n - 6, 3).setConstant(2.0);
  out->joint_covariance = to_rotation_vector.asDiagonal() * out->joint_covariance * to_rotation_vector.asDiagonal();
}

// The normalised residuals and the RMS point residual at the solution.
void residuals_at_solution(const DescribedBundleInput& in, Problem* p, DescribedBundleOutput* out) {
  const Eigen::VectorXd e = out->e;
  const Mat3 R = out->base_to_tracker.linear();
  const Vec3 t = out->base_to_tracker.translation();
  double ss = 0;
  for (std::size_t j = 0; j < in.configs.size(); ++j) {
    if (!p->sh.evaluate(j, e, false)) throw Error("identify: configuration " + std::to_string(in.configs[j].config) +
                                                  ": the identified machine's FK fails there");
    const ConfigCache& c = *p->sh.configs[j];
    std::vector<Eigen::VectorXd> reps;
    for (const Eigen::Matrix3Xd& rep : in.configs[j].repeats) {
      Eigen::VectorXd v = Eigen::VectorXd::Constant(rep.cols(), std::nan(""));
      for (Eigen::Index k = 0; k < rep.cols(); ++k) {
        if (!rep.col(k).allFinite()) continue;
        const Vec3 r = R * c.xb.col(k) + t - rep.col(k);
        ss += r.squaredNorm();
        v[k] = (in.noise.whitening(rep.col(k)) * r).norm();
      }
      reps.push_back(v);
    }
    out->normalised.push_back(reps);
  }
  out->rms_mm = out->n_points > 0 ? std::sqrt(ss / out->n_points) : 0;
}

}  // namespace

DescribedBundleOutput run_described_bundle(const DescribedBundleInput& in) {
  if (in.nominal == nullptr || in.configs.empty()) throw Error("identify: no identification configurations");
  if (!in.e0.allFinite() || !in.base_to_tracker0.matrix().allFinite()) throw Error("identify: the start is not finite");
  DescribedBundleOutput out;
  Problem p;
  build(in, &p, &out);
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.initial_trust_region_radius = 1e12;  // start as Gauss-Newton: the start is close
  so.max_num_iterations = in.max_iterations;
  // relative: 1e-8 of a chi-square cost of ~500 is 5e-6, far below any statistical meaning; a
  // weakly determined direction (a small campaign) crawls below it for hundreds of iterations
  so.function_tolerance = 1e-8;
  so.parameter_tolerance = 1e-10;
  so.gradient_tolerance = 1e-12;
  so.logging_type = ceres::SILENT;
  so.num_threads = std::max(1, in.threads);
  ceres::Solver::Summary summary;
  ceres::Solve(so, p.problem.get(), &summary);
  if (summary.termination_type == ceres::FAILURE || !summary.IsSolutionUsable())
    throw Error("identify: the bundle adjustment failed: " + summary.message);
  out.iterations = static_cast<int>(summary.iterations.size()) - 1;
  out.converged = summary.termination_type == ceres::CONVERGENCE;
  out.termination = termination_name(summary.termination_type);
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  out.e = p.sh.errors(p.free.data());
  Eigen::Quaterniond q(p.pose[3], p.pose[0], p.pose[1], p.pose[2]);
  out.base_to_tracker.linear() = q.normalized().toRotationMatrix();
  out.base_to_tracker.translation() = Vec3(p.pose[4], p.pose[5], p.pose[6]);
  if (!out.e.allFinite() || !out.base_to_tracker.matrix().allFinite()) throw Error("identify: the solution is not finite");
  if (in.compute_covariance) covariance(in, &p, &out);
  residuals_at_solution(in, &p, &out);
  return out;
}

}  // namespace detail
}  // namespace pdcal

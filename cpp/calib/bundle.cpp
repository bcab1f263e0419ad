// The bundle-style calibration on Ceres: residuals on the raw reflector points of every
// repeat, x_tracker = R_bt (P + R M_k) + t_bt with (P, R) the tool pose in the base frame of
// the machine with the current errors (exact FK at the commands), weighted by the tracker
// noise sigma = a + b * distance. Parameter blocks: the errors of limb 1 (g1..phi1), limb 2
// (g2..g4), limb 3 (g3..g5), the tool offset (tx..tz), and the base-to-tracker pose
// [qx qy qz qw tx ty tz] on ProductManifold(EigenQuaternionManifold, EuclideanManifold<3>).
// Errors not solved for are held by a SubsetManifold (or the whole block constant); the base
// errors x0..c0 are not unknowns (the pose block takes their place). Analytic Jacobians from
// exact_sensitivity (dP, dTheta), shared by the three reflectors and all repeats of one
// configuration through a small per-configuration cache.
#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <ceres/product_manifold.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <thread>

#include "pdcal/identification.hpp"

namespace pdcal {
namespace detail {
namespace {

struct BlockDef {
  int start, size;
};
constexpr BlockDef kBlocks[4] = {{err::g1, 9}, {err::g2, 13}, {err::g3, 13}, {err::tx, 3}};

// Evaluation of one configuration at one parameter vector, shared by its residual blocks.
struct ConfigCache {
  std::mutex mu;
  bool valid = false, has_sens = false;
  ErrorVector e = ErrorVector::Constant(std::nan(""));
  Vec6 X = Vec6::Zero();  // last solved pose (also the FK start)
  Vec3 P = Vec3::Zero();
  Mat3 R = Mat3::Identity();
  Eigen::Matrix<double, 3, kNumErrors> dP, dTheta;
};

struct Shared {
  const Nominal* nominal;  // in.mechanism's
  StructuralModel model;
  Mechanism mech;
  KinematicsOptions ko;
  ErrorVector fixed;  // values of the errors that are not in any block (base errors)
};

class PointCost final : public ceres::CostFunction {
 public:
  PointCost(const Shared* sh, ConfigCache* cache, const Vec5& q, const Vec3& layout_point, const Vec3& measured,
            double sigma)
      : sh_(sh), cache_(cache), q_(q), M_(layout_point), m_(measured), inv_sigma_(1.0 / sigma) {
    set_num_residuals(3);
    for (const auto& b : kBlocks) mutable_parameter_block_sizes()->push_back(b.size);
    mutable_parameter_block_sizes()->push_back(7);
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    ErrorVector e = sh_->fixed;
    for (int b = 0; b < 4; ++b)
      for (int k = 0; k < kBlocks[b].size; ++k) e[kBlocks[b].start + k] = parameters[b][k];
    const double* pose = parameters[4];
    if (!e.allFinite()) return false;
    for (int k = 0; k < 7; ++k)
      if (!std::isfinite(pose[k])) return false;
    const bool need_jac = jacobians != nullptr;
    Vec3 P;
    Mat3 R;
    Eigen::Matrix<double, 3, kNumErrors> dP, dTheta;
    {
      std::lock_guard<std::mutex> lk(cache_->mu);
      const bool same = cache_->valid && cache_->e == e;
      if (!same || (need_jac && !cache_->has_sens)) {
        if (!same) {
          const Kinematics kin(sh_->mech, e, sh_->ko);
          Kinematics::FkResult fk;
          const Vec6 start = cache_->X;
          if (!kin.fk_solve(q_, &start, &fk).ok()) return false;
          cache_->X = fk.X;
          cache_->e = e;
          cache_->valid = true;
          cache_->has_sens = false;
          tool_pose_in_base(kin.geometry(), fk.X.data(), &cache_->P, &cache_->R);
        }
        if (need_jac) {
          const ExactSensitivity s = exact_sensitivity(*sh_->nominal, e, cache_->X, q_, sh_->model);
          cache_->dP = s.dtool.topRows<3>();
          cache_->dTheta = s.dTheta;
          cache_->has_sens = true;
        }
      }
      P = cache_->P;
      R = cache_->R;
      if (need_jac) {
        dP = cache_->dP;
        dTheta = cache_->dTheta;
      }
    }
    const Eigen::Quaterniond qt(pose[3], pose[0], pose[1], pose[2]);
    const Mat3 Rbt = qt.normalized().toRotationMatrix();
    const Vec3 tbt(pose[4], pose[5], pose[6]);
    const Vec3 RM = R * M_;
    const Vec3 xb = P + RM;
    const Vec3 r = (Rbt * xb + tbt - m_) * inv_sigma_;
    for (int k = 0; k < 3; ++k) residuals[k] = r[k];
    if (!jacobians) return true;
    const Eigen::Matrix<double, 3, kNumErrors> D = Rbt * (dP - skew<double>(RM) * dTheta) * inv_sigma_;
    for (int b = 0; b < 4; ++b) {
      if (!jacobians[b]) continue;
      Eigen::Map<Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>> J(jacobians[b], 3, kBlocks[b].size);
      J = D.middleCols(kBlocks[b].start, kBlocks[b].size);
    }
    if (jacobians[4]) {
      // d(R(q) v)/dq for the unit quaternion q = (u, w): R v = v + 2w u x v + 2 u x (u x v).
      Eigen::Map<Eigen::Matrix<double, 3, 7, Eigen::RowMajor>> J(jacobians[4]);
      const Vec3 u(pose[0], pose[1], pose[2]);
      const double w = pose[3];
      const Vec3& v = xb;
      const Mat3 du = -2.0 * w * skew<double>(v) +
                      2.0 * (u.dot(v) * Mat3::Identity() + u * v.transpose() - 2.0 * v * u.transpose());
      J.block<3, 3>(0, 0) = du * inv_sigma_;
      J.block<3, 1>(0, 3) = 2.0 * u.cross(v) * inv_sigma_;
      J.block<3, 3>(0, 4) = Mat3::Identity() * inv_sigma_;
    }
    return true;
  }

 private:
  const Shared* sh_;
  ConfigCache* cache_;
  Vec5 q_;
  Vec3 M_, m_;
  double inv_sigma_;
};

std::string termination_name(ceres::TerminationType t) {
  switch (t) {
    case ceres::CONVERGENCE: return "CONVERGENCE";
    case ceres::NO_CONVERGENCE: return "NO_CONVERGENCE";
    case ceres::FAILURE: return "FAILURE";
    case ceres::USER_SUCCESS: return "USER_SUCCESS";
    case ceres::USER_FAILURE: return "USER_FAILURE";
  }
  return "UNKNOWN";
}

}  // namespace

BundleOutput run_bundle(const BundleInput& in) {
  const auto t0 = std::chrono::steady_clock::now();
  if (in.mechanism == nullptr) throw Error("bundle: no mechanism");
  if (in.configs.empty()) throw Error("bundle: no identification configurations");
  if (!in.e0.allFinite() || !in.base_to_tracker0.matrix().allFinite())
    throw Error("bundle: the initial guess is not finite");
  for (int f : in.free)
    if (f < 0 || f >= err::x0) throw Error("bundle: error index " + std::to_string(f) + " cannot be a free error");
  const IdentifyOptions& o = in.options;

  Shared sh{&in.mechanism->nominal(), in.model, *in.mechanism, KinematicsOptions(), in.e0};
  sh.ko.model = in.model;
  sh.ko.check_limits = false;

  // Parameter blocks in stable buffers.
  std::vector<std::vector<double>> blocks(4);
  for (int b = 0; b < 4; ++b)
    for (int k = 0; k < kBlocks[b].size; ++k) blocks[b].push_back(in.e0[kBlocks[b].start + k]);
  const Eigen::Quaterniond q0(in.base_to_tracker0.linear());
  std::vector<double> pose = {q0.x(), q0.y(), q0.z(), q0.w(), in.base_to_tracker0.translation()[0],
                              in.base_to_tracker0.translation()[1], in.base_to_tracker0.translation()[2]};

  std::vector<std::unique_ptr<ConfigCache>> caches;
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::TAKE_OWNERSHIP;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  std::vector<double*> pblocks = {blocks[0].data(), blocks[1].data(), blocks[2].data(), blocks[3].data(), pose.data()};
  for (int b = 0; b < 4; ++b) problem.AddParameterBlock(pblocks[b], kBlocks[b].size);
  problem.AddParameterBlock(pose.data(), 7,
                            new ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>>());
  int n_res = 0;
  for (const BundleConfig& c : in.configs) {
    caches.push_back(std::make_unique<ConfigCache>());
    caches.back()->X = c.X0;
    for (const Mat3& rep : c.repeats)
      for (int k = 0; k < 3; ++k) {
        const double sigma = o.noise.sigma(rep.col(k).norm());
        ceres::LossFunction* loss = nullptr;
        if (o.robust_loss == "huber") loss = new ceres::HuberLoss(o.robust_scale);
        if (o.robust_loss == "cauchy") loss = new ceres::CauchyLoss(o.robust_scale);
        problem.AddResidualBlock(new PointCost(&sh, caches.back().get(), c.q, in.layout.col(k), rep.col(k), sigma),
                                 loss, pblocks);
        n_res += 3;
      }
  }
  // Hold what is not free.
  std::vector<double*> free_blocks;
  for (int b = 0; b < 4; ++b) {
    std::vector<int> constant;
    for (int k = 0; k < kBlocks[b].size; ++k)
      if (std::find(in.free.begin(), in.free.end(), kBlocks[b].start + k) == in.free.end()) constant.push_back(k);
    if (static_cast<int>(constant.size()) == kBlocks[b].size) {
      problem.SetParameterBlockConstant(pblocks[b]);
    } else {
      if (!constant.empty()) problem.SetManifold(pblocks[b], new ceres::SubsetManifold(kBlocks[b].size, constant));
      free_blocks.push_back(pblocks[b]);
    }
  }
  free_blocks.push_back(pose.data());
  const int n_free = static_cast<int>(in.free.size()) + 6;
  if (n_res < n_free)
    throw Error("bundle: " + std::to_string(n_res) + " point residuals cannot determine " + std::to_string(n_free) +
                " unknowns");

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  // The linear start is close: begin as Gauss-Newton (LM's default damping crawls along the
  // weakly determined directions); LM still shrinks the region after a failed step.
  so.initial_trust_region_radius = 1e12;
  so.max_num_iterations = o.max_iterations;
  so.function_tolerance = 1e-10;  // relative: 4e-8 of a chi-square cost of ~400, far below any statistical meaning
  so.parameter_tolerance = 1e-10;
  so.gradient_tolerance = 1e-12;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.num_threads = o.threads > 0 ? o.threads : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);

  BundleOutput out;
  out.summary.method = "bundle";
  out.summary.iterations = static_cast<int>(summary.iterations.size()) - 1;
  out.summary.initial_cost = summary.initial_cost;
  out.summary.final_cost = summary.final_cost;
  out.summary.termination = termination_name(summary.termination_type);
  out.summary.converged = summary.termination_type == ceres::CONVERGENCE;
  if (summary.termination_type == ceres::FAILURE || !summary.IsSolutionUsable())
    throw Error("bundle adjustment failed: " + summary.message);

  out.e = in.e0;
  for (int b = 0; b < 4; ++b)
    for (int k = 0; k < kBlocks[b].size; ++k) out.e[kBlocks[b].start + k] = blocks[b][k];
  Eigen::Quaterniond qf(pose[3], pose[0], pose[1], pose[2]);
  qf.normalize();
  out.base_to_tracker = Eigen::Isometry3d::Identity();
  out.base_to_tracker.linear() = qf.toRotationMatrix();
  out.base_to_tracker.translation() = Vec3(pose[4], pose[5], pose[6]);

  // Covariance of the solution (residuals are in sigmas, so no rescaling).
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::SPARSE_QR;  // rank-revealing QR of J (DENSE_SVD judges J^T J, whose mm/rad scaling over a 3 m lever arm reads as near-singular)
  co.num_threads = so.num_threads;
  co.apply_loss_function = true;
  ceres::Covariance covariance(co);
  std::vector<std::pair<const double*, const double*>> pairs;
  for (std::size_t a = 0; a < free_blocks.size(); ++a)
    for (std::size_t b = a; b < free_blocks.size(); ++b) pairs.push_back({free_blocks[a], free_blocks[b]});
  if (!covariance.Compute(pairs, &problem))
    throw Error("bundle: the covariance of the solution does not exist (the problem is not well posed: some "
                "combination of the free errors and the tracker pose is not determined by the data)");
  // Joint covariance in the tangent space of the free blocks: the error blocks' tangent
  // coordinates are their free entries in order (SubsetManifold), i.e. `in.free` (sorted), then
  // the pose block's (rotation as a left perturbation, translation).
  const Eigen::Index nf = static_cast<Eigen::Index>(in.free.size());
  std::vector<const double*> cb(free_blocks.begin(), free_blocks.end());
  std::vector<double> buf(static_cast<std::size_t>((nf + 6) * (nf + 6)));
  if (!covariance.GetCovarianceMatrixInTangentSpace(cb, buf.data()))
    throw Error("bundle: covariance extraction failed");
  out.joint_covariance =
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(buf.data(), nf + 6, nf + 6);
  out.covariance = out.joint_covariance.topLeftCorner(nf, nf);
  out.pose_covariance = out.joint_covariance.bottomRightCorner<6, 6>();
  out.summary.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace detail
}  // namespace pdcal

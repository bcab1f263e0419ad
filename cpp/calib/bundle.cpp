// The bundle method: the identifiability of the problem as posed (point level, tracker pose
// free), then Ceres on the raw reflector points of every repeat, x_tracker = R_bt (P + R M_k) +
// t_bt with (P, R) the tool pose in the base frame of the machine with the current errors
// (exact FK at the commands), weighted by the tracker noise sigma = a + b * distance, then the
// gauge fix. Parameter blocks: the errors of limb 1 (g1..phi1), limb 2 (g2..g4), limb 3
// (g3..g5), the tool offset (tx..tz), and the base-to-tracker pose [qx qy qz qw tx ty tz] on
// ProductManifold(EigenQuaternionManifold, EuclideanManifold<3>). Errors not solved for are
// held by a SubsetManifold (or the whole block constant); the base errors x0..c0 are not
// unknowns (the pose block takes their place: both move every point rigidly), so they are held
// at the linear values, which keeps the base frame the registered one up to the (small)
// correction the bundle gives T. Analytic Jacobians from exact_sensitivity (dP, dTheta),
// shared by the three reflectors and all repeats of one configuration through a small
// per-configuration cache.
#include "calib/bundle.hpp"

#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <ceres/product_manifold.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <thread>

#include "calib/gauge.hpp"
#include "calib/methods.hpp"
#include "calib/prior.hpp"
#include "calib/variance.hpp"

namespace pdcal {
namespace detail {

Mat3 point_whitening(const TrackerNoise& n, const Vec3& x, const Vec3& own) {
  if (!own.allFinite()) return n.whitening(x);
  Mat3 C = n.covariance(x);
  C.diagonal() += own.cwiseAbs2();
  const Eigen::LLT<Mat3> llt(C);
  return llt.matrixL().solve(Mat3::Identity());
}

Eigen::Matrix<double, 9, 6 + kNumErrors> point_jacobian(const ExactSensitivity& s, const Mat3& layout,
                                                        const Eigen::Isometry3d& base_to_tracker) {
  Eigen::Matrix<double, 9, 6 + kNumErrors> J;
  const Mat3 Rbt = base_to_tracker.linear();
  const Eigen::Matrix<double, 3, kNumErrors> dP = s.dtool.topRows<3>();
  for (int k = 0; k < 3; ++k) {
    const Vec3 RM = s.R * layout.col(k);
    const Vec3 xb = s.P + RM;
    J.block<3, 3>(3 * k, 0) = -skew<double>(Rbt * xb);
    J.block<3, 3>(3 * k, 3) = Mat3::Identity();
    J.block<3, kNumErrors>(3 * k, 6) = Rbt * (dP - skew<double>(RM) * s.dTheta);
  }
  return J;
}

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

// The tool pose (and its sensitivity) of the machine e at one configuration.
struct ToolAt {
  Vec3 P;
  Mat3 R;
  Eigen::Matrix<double, 3, kNumErrors> dP, dTheta;
};

class PointCost final : public ceres::CostFunction {
 public:
  PointCost(const Shared* sh, ConfigCache* cache, const Vec5& q, const Vec3& layout_point, const Vec3& measured,
            const Mat3& whitening)
      : sh_(sh), cache_(cache), q_(q), M_(layout_point), m_(measured), W_(whitening) {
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
    ToolAt t;
    if (!tool_at(e, jacobians != nullptr, &t)) return false;
    const Eigen::Quaterniond qt(pose[3], pose[0], pose[1], pose[2]);
    const Mat3 Rbt = qt.normalized().toRotationMatrix();
    const Vec3 tbt(pose[4], pose[5], pose[6]);
    const Vec3 RM = t.R * M_;
    const Vec3 xb = t.P + RM;
    const Vec3 r = W_ * (Rbt * xb + tbt - m_);
    for (int k = 0; k < 3; ++k) residuals[k] = r[k];
    if (jacobians) fill_jacobians(t, Rbt, RM, xb, pose, jacobians);
    return true;
  }

 private:
  // The machine at this configuration, through the cache; false when FK fails.
  bool tool_at(const ErrorVector& e, bool need_jac, ToolAt* t) const {
    std::lock_guard<std::mutex> lk(cache_->mu);
    const bool same = cache_->valid && cache_->e == e;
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
    if (need_jac && !cache_->has_sens) {
      const ExactSensitivity s = exact_sensitivity(*sh_->nominal, e, cache_->X, q_, sh_->model);
      cache_->dP = s.dtool.topRows<3>();
      cache_->dTheta = s.dTheta;
      cache_->has_sens = true;
    }
    t->P = cache_->P;
    t->R = cache_->R;
    if (need_jac) {
      t->dP = cache_->dP;
      t->dTheta = cache_->dTheta;
    }
    return true;
  }

  void fill_jacobians(const ToolAt& t, const Mat3& Rbt, const Vec3& RM, const Vec3& xb, const double* pose,
                      double** jacobians) const {
    const Eigen::Matrix<double, 3, kNumErrors> D = W_ * Rbt * (t.dP - skew<double>(RM) * t.dTheta);
    for (int b = 0; b < 4; ++b) {
      if (!jacobians[b]) continue;
      Eigen::Map<Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>> J(jacobians[b], 3, kBlocks[b].size);
      J = D.middleCols(kBlocks[b].start, kBlocks[b].size);
    }
    if (jacobians[4]) {
      Eigen::Map<Eigen::Matrix<double, 3, 7, Eigen::RowMajor>> J(jacobians[4]);
      J.leftCols<4>() = W_ * quaternion_rotation_jacobian(pose, xb);
      J.block<3, 3>(0, 4) = W_;
    }
  }

  const Shared* sh_;
  ConfigCache* cache_;
  Vec5 q_;
  Vec3 M_, m_;
  Mat3 W_;  // the point's whitening L^-1 (TrackerNoise::whitening)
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

void validate_input(const BundleInput& in) {
  if (in.mechanism == nullptr) throw Error("bundle: no mechanism");
  if (in.configs.empty()) throw Error("bundle: no identification configurations");
  if (!in.e0.allFinite() || !in.base_to_tracker0.matrix().allFinite())
    throw Error("bundle: the initial guess is not finite");
  for (int f : in.free)
    if (f < 0 || f >= err::x0) throw Error("bundle: error index " + std::to_string(f) + " cannot be a free error");
}

// The Ceres problem with its parameters in one buffer, blocks 0..3 then the pose: Ceres
// orders the blocks of its covariance by address, so this keeps that order (and the
// covariance's rounding) independent of the heap.
constexpr int kNumParameters = 9 + 13 + 13 + 3 + 7;
struct BundleProblem {
  explicit BundleProblem(const BundleInput& in)
      : sh{&in.mechanism->nominal(), in.model, *in.mechanism, KinematicsOptions(), in.e0} {
    sh.ko.model = in.model;
    sh.ko.check_limits = false;
  }
  Shared sh;
  std::array<double, kNumParameters> params{};
  double* block(int b) { return params.data() + kBlocks[b].start; }  // error blocks: offsets in ErrorVector order
  double* pose() { return params.data() + kNumParameters - 7; }
  const double* block(int b) const { return params.data() + kBlocks[b].start; }
  const double* pose() const { return params.data() + kNumParameters - 7; }
  std::vector<std::unique_ptr<ConfigCache>> caches;
  std::unique_ptr<ceres::Problem> problem;
  std::vector<double*> pblocks, free_blocks;
  int n_res = 0;
};

void add_parameter_blocks(const BundleInput& in, BundleProblem* bp) {
  for (int b = 0; b < 4; ++b)
    for (int k = 0; k < kBlocks[b].size; ++k) bp->block(b)[k] = in.e0[kBlocks[b].start + k];
  const Eigen::Quaterniond q0(in.base_to_tracker0.linear());
  const Vec3 t0 = in.base_to_tracker0.translation();
  const double pose[7] = {q0.x(), q0.y(), q0.z(), q0.w(), t0[0], t0[1], t0[2]};
  std::copy(pose, pose + 7, bp->pose());
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::TAKE_OWNERSHIP;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  bp->problem = std::make_unique<ceres::Problem>(po);
  bp->pblocks = {bp->block(0), bp->block(1), bp->block(2), bp->block(3), bp->pose()};
  for (int b = 0; b < 4; ++b) bp->problem->AddParameterBlock(bp->pblocks[b], kBlocks[b].size);
  bp->problem->AddParameterBlock(
      bp->pose(), 7, new ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>>());
}

void add_residuals(const BundleInput& in, BundleProblem* bp) {
  const IdentifyOptions& o = in.options;
  for (const BundleConfig& c : in.configs) {
    bp->caches.push_back(std::make_unique<ConfigCache>());
    bp->caches.back()->X = c.X0;
    for (std::size_t r = 0; r < c.repeats.size(); ++r)
      for (int k = 0; k < 3; ++k) {
        const Mat3& rep = c.repeats[r];
        if (!rep.col(k).allFinite()) continue;  // not observed (or rejected as an outlier)
        const Mat3 W = point_whitening(o.noise, rep.col(k), c.sigma(r, k));
        ceres::LossFunction* loss = nullptr;
        if (o.robust_loss == "huber") loss = new ceres::HuberLoss(o.robust_scale);
        if (o.robust_loss == "cauchy") loss = new ceres::CauchyLoss(o.robust_scale);
        bp->problem->AddResidualBlock(
            new PointCost(&bp->sh, bp->caches.back().get(), c.q, in.layout.col(k), rep.col(k), W), loss,
            bp->pblocks);
        bp->n_res += 3;
      }
  }
}

// Holds what is not free; collects the free blocks (the pose block last).
void hold_fixed(const BundleInput& in, BundleProblem* bp) {
  for (int b = 0; b < 4; ++b) {
    std::vector<int> constant;
    for (int k = 0; k < kBlocks[b].size; ++k)
      if (std::find(in.free.begin(), in.free.end(), kBlocks[b].start + k) == in.free.end()) constant.push_back(k);
    if (static_cast<int>(constant.size()) == kBlocks[b].size) {
      bp->problem->SetParameterBlockConstant(bp->pblocks[b]);
    } else {
      if (!constant.empty())
        bp->problem->SetManifold(bp->pblocks[b], new ceres::SubsetManifold(kBlocks[b].size, constant));
      bp->free_blocks.push_back(bp->pblocks[b]);
    }
  }
  bp->free_blocks.push_back(bp->pose());
  const int n_free = static_cast<int>(in.free.size()) + 6;
  if (bp->n_res < n_free)
    throw Error("bundle: " + std::to_string(bp->n_res) + " point residuals cannot determine " +
                std::to_string(n_free) + " unknowns");
}

ceres::Solver::Options solver_options(const IdentifyOptions& o) {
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
  return so;
}

// The summary, errors and pose of the solution.
void read_solution(const BundleInput& in, const BundleProblem& bp, const ceres::Solver::Summary& summary,
                   BundleOutput* out) {
  out->summary.method = "bundle";
  out->summary.iterations = static_cast<int>(summary.iterations.size()) - 1;
  out->summary.initial_cost = summary.initial_cost;
  out->summary.final_cost = summary.final_cost;
  out->summary.termination = termination_name(summary.termination_type);
  out->summary.converged = summary.termination_type == ceres::CONVERGENCE;
  if (summary.termination_type == ceres::FAILURE || !summary.IsSolutionUsable())
    throw Error("bundle adjustment failed: " + summary.message);
  out->e = in.e0;
  for (int b = 0; b < 4; ++b)
    for (int k = 0; k < kBlocks[b].size; ++k) out->e[kBlocks[b].start + k] = bp.block(b)[k];
  const double* pose = bp.pose();
  Eigen::Quaterniond qf(pose[3], pose[0], pose[1], pose[2]);
  qf.normalize();
  out->base_to_tracker = Eigen::Isometry3d::Identity();
  out->base_to_tracker.linear() = qf.toRotationMatrix();
  out->base_to_tracker.translation() = Vec3(pose[4], pose[5], pose[6]);
}

// Covariance of the solution (residuals are in sigmas, so no rescaling), in the tangent space
// of the free blocks: the error blocks' tangent coordinates are their free entries in order
// (SubsetManifold), i.e. `in.free` (sorted), then the pose block's (left rotation, translation).
void solution_covariance(const BundleInput& in, BundleProblem* bp, int num_threads, BundleOutput* out) {
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::SPARSE_QR;  // rank-revealing QR of J (DENSE_SVD judges J^T J, whose mm/rad scaling over a 3 m lever arm reads as near-singular)
  co.num_threads = num_threads;
  co.apply_loss_function = true;
  ceres::Covariance covariance(co);
  const std::vector<double*>& fb = bp->free_blocks;
  std::vector<std::pair<const double*, const double*>> pairs;
  for (std::size_t a = 0; a < fb.size(); ++a)
    for (std::size_t b = a; b < fb.size(); ++b) pairs.push_back({fb[a], fb[b]});
  if (!covariance.Compute(pairs, bp->problem.get())) {
    out->covariance_failure =
        "the covariance of the bundle's solution does not exist (its Jacobian is rank deficient: some combination "
        "of the free errors and the tracker pose is not determined by the data)";
    return;
  }
  const Eigen::Index nf = static_cast<Eigen::Index>(in.free.size());
  std::vector<const double*> cb(fb.begin(), fb.end());
  std::vector<double> buf(static_cast<std::size_t>((nf + 6) * (nf + 6)));
  if (!covariance.GetCovarianceMatrixInTangentSpace(cb, buf.data())) {
    out->covariance_failure = "the covariance of the bundle's solution could not be extracted";
    return;
  }
  out->joint_covariance =
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(buf.data(), nf + 6, nf + 6);
  out->covariance = out->joint_covariance.topLeftCorner(nf, nf);
  out->pose_covariance = out->joint_covariance.bottomRightCorner<6, 6>();
}

// The bundle's input from the linear solution and the free set.
// The points' own sigmas of a configuration's repeats (none: bc->sigmas stays empty).
void attach_sigmas(const Prepared& p, BundleConfig* bc) {
  if (p.point_sigma.empty()) return;
  bool any = false;
  for (int id : bc->repeat_ids) {
    const auto it = p.point_sigma.find({bc->config, id});
    any = any || it != p.point_sigma.end();
    bc->sigmas.push_back(it != p.point_sigma.end() ? it->second : Mat3(Mat3::Constant(std::nan(""))));
  }
  if (!any) bc->sigmas.clear();
}

BundleInput bundle_input(const Prepared& p, const GaussNewton& gn, const std::vector<int>& free) {
  BundleInput in;
  in.mechanism = p.mechanism;
  in.model = p.options->model;
  in.layout = p.mechanism->nominal().reflectors;
  in.options = *p.options;
  in.e0 = gn.r.e;
  in.free = free;
  in.base_to_tracker0 = p.T.inverse();
  for (int j = 0; j < p.nid(); ++j) {
    BundleConfig bc;
    bc.q = p.cm[p.id[j]].q;
    bc.X0 = gn.X[j];
    bc.repeats = p.repeats[p.id[j]];
    bc.config = p.cm[p.id[j]].config;
    bc.repeat_ids = p.repeat_ids[p.id[j]];
    bc.lines = p.repeat_lines[p.id[j]];
    attach_sigmas(p, &bc);
    in.configs.push_back(bc);
  }
  for (std::size_t j = 0; j < p.point_only.size(); ++j) {  // no complete triangle: points only
    BundleConfig bc;
    bc.q = p.point_only[j].q;
    bc.X0 << p.point_only[j].target, 0.0;
    bc.repeats = p.point_only_repeats[j];
    bc.config = p.point_only[j].config;
    bc.repeat_ids = p.point_only_ids[j];
    bc.lines = p.point_only_lines[j];
    attach_sigmas(p, &bc);
    in.configs.push_back(bc);
  }
  return in;
}

// The cost (1/2 the sum of squares, robust loss applied) summed in one order: the same
// bits for every --threads.
double serial_cost(ceres::Problem* problem) {
  ceres::Problem::EvaluateOptions eo;
  eo.num_threads = 1;
  double cost = 0;
  problem->Evaluate(eo, &cost, nullptr, nullptr, nullptr);
  return cost;
}

// The rows of the point-level rank analysis, as observed: 9 per configuration (identify set
// with a triangle, then the point-only ones at their nominal FK), a point's 3 rows only when
// some repeat observed it.
Eigen::MatrixXd observed_point_rows(const Prepared& p, const GaussNewton& gn, const Eigen::Isometry3d& Tbt) {
  const Mat3& layout = p.mechanism->nominal().reflectors;
  const IdentifyOptions& o = *p.options;
  KinematicsOptions ko;
  ko.model = o.model;
  ko.check_limits = false;
  const Kinematics nom(*p.mechanism, ErrorVector::Zero(), ko);
  std::vector<Eigen::MatrixXd> blocks;
  auto add = [&](const ExactSensitivity& s, const std::vector<Mat3>& reps) {
    const Eigen::Matrix<double, 9, 6 + kNumErrors> J = point_jacobian(s, layout, Tbt);
    for (int k = 0; k < 3; ++k) {
      bool seen = false;
      for (const Mat3& r : reps) seen = seen || r.col(k).allFinite();
      if (seen) blocks.push_back(J.middleRows<3>(3 * k));
    }
  };
  for (int j = 0; j < p.nid(); ++j) add(gn.s_nominal[j], p.repeats[p.id[j]]);
  for (std::size_t j = 0; j < p.point_only.size(); ++j) {
    const ConfigMeasurement& c = p.point_only[j];
    Vec6 start;
    start << c.target, 0.0;
    Kinematics::FkResult fk;
    const KinStatus st = nom.fk_solve(c.q, &start, &fk);
    if (!st.ok()) throw Error(cfg_name(c.set, c.config) + ": nominal forward kinematics failed: " + st.message());
    add(exact_sensitivity(p.mechanism->nominal(), ErrorVector::Zero(), fk.X, c.q, o.model), p.point_only_repeats[j]);
  }
  Eigen::MatrixXd H(3 * static_cast<Eigen::Index>(blocks.size()), 6 + kNumErrors);
  for (std::size_t b = 0; b < blocks.size(); ++b) H.middleRows(3 * static_cast<Eigen::Index>(b), 3) = blocks[b];
  return H;
}

}  // namespace

BundleOutput run_bundle(const BundleInput& in) {
  const auto t0 = std::chrono::steady_clock::now();
  validate_input(in);
  BundleProblem bp(in);
  add_parameter_blocks(in, &bp);
  add_residuals(in, &bp);
  hold_fixed(in, &bp);
  std::array<PriorBlock, 4> pb;
  for (int b = 0; b < 4; ++b) pb[b] = {kBlocks[b].start, kBlocks[b].size, bp.block(b)};
  add_prior_blocks(in.options.prior, in.free, pb.data(), 4, bp.problem.get());
  const ceres::Solver::Options so = solver_options(in.options);
  ceres::Solver::Summary summary;
  const double initial_cost = serial_cost(bp.problem.get());
  ceres::Solve(so, bp.problem.get(), &summary);
  BundleOutput out;
  read_solution(in, bp, summary, &out);
  out.summary.initial_cost = initial_cost;  // Ceres sums its threads' parts in any order
  out.summary.final_cost = serial_cost(bp.problem.get());
  if (in.options.compute_covariance)
    solution_covariance(in, &bp, so.num_threads, &out);
  else
    out.covariance_failure = "the covariance was not computed (--no-covariance)";
  out.summary.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

MethodResult identify_bundle(const Prepared& p) {
  const IdentifyOptions& o = *p.options;
  const int nid = p.nid();
  // As the bundle's start, a looser stop: Ceres refines.
  const GaussNewton gn = gauss_newton(p, std::max(o.step_tolerance, 1e-4));
  MethodResult res = gn.r;
  res.linear_free = gn.r.free;
  // Identifiability of the problem as posed: [tracker pose (6), 44 errors], point level
  // (decided at the nominal machine, where the structural dependencies are exact).
  // Decided on the rows as observed: refused (choose_free) when they no longer identify it.
  const Eigen::MatrixXd H = observed_point_rows(p, gn, p.T.inverse());
  std::vector<int> border = {0, 1, 2, 3, 4, 5};
  for (int c : p.order) border.push_back(c + 6);
  const std::vector<int> sred = structural_redundant(*p.mechanism, o.model, Level::Point, border);
  const std::vector<int> base = {err::x0, err::y0, err::z0, err::a0, err::b0, err::c0};
  res.free = choose_free(H, border, 6, sred, o, nid + static_cast<int>(p.point_only.size()), base, &res.rank);
  if (!o.prior.empty()) {
    res.free = prior_free(o.prior, o, res.free);
    res.scaled_rank = scaled_rank(H, tolerance_sizes(o.prior));
  }
  BundleInput in = bundle_input(p, gn, res.free);
  const BundleOutput out = run_bundle_estimating(&in, &res.outliers, &res.noise, &res.kept_gross);
  res.noise_used = in.options.noise;
  if (o.reject_outliers) res.outlier_threshold = outlier_threshold(o.outlier_p);
  res.e = out.e;
  res.cov = out.covariance;
  res.covariance_failure = out.covariance_failure;
  res.summary = out.summary;
  res.summary.method = "bundle";
  res.joint_cov = out.joint_covariance;
  res.t_old = out.base_to_tracker.translation();
  fix_bundle_gauge(p, out.base_to_tracker, gn.X, &res);
  return res;
}

}  // namespace detail
}  // namespace pdcal

// The exact identification Jacobian: implicit differentiation of the six constraint
// equations at the solved pose with Ceres Jets, and the batch Jacobians of many poses.
#include <ceres/jet.h>

#include <Eigen/LU>
#include <array>

#include "core/parallel.hpp"
#include "pdcal/errormodel.hpp"

namespace pdcal {

namespace {
// The derivatives in passes of small Jets, which live in vector registers (one Jet of all 50
// derivatives spent its time in memory copies): one pass by X (6 of 8 lanes) with the geometry
// constant, then passes by 12 errors each with X constant. The same formulas, the same derivatives.
constexpr int NX = 6, kLanes = 12, kPasses = (kNumErrors + kLanes - 1) / kLanes;
using JetX = ceres::Jet<double, 8>;
using JetE = ceres::Jet<double, kLanes>;

// F (the six constraints), the tool position P, orientation R and its Euler angles, on Jets.
template <class J>
struct Evaluation {
  J F[6];
  Eigen::Matrix<J, 3, 1> P, eul;
  Eigen::Matrix<J, 3, 3> R;
  // flatten: every Jet operation inlined (GCC otherwise calls a loop function for each one).
  __attribute__((flatten)) Evaluation(const GeometryT<J>& g, const J* X, const double* q, StructuralModel model) {
    constraint_residuals(g, X, q, model, F);
    tool_pose_in_base(g, X, &P, &R);
    eul = euler_xyz(R);
  }
  // Lane k of [F; P; eul] (12 rows) and of R (row-major 9).
  void lane(int k, Eigen::Ref<Eigen::Matrix<double, 12, 1>> h, Eigen::Ref<Eigen::Matrix<double, 9, 1>> r) const {
    for (int i = 0; i < 6; ++i) h[i] = F[i].v[k];
    for (int i = 0; i < 3; ++i) {
      h[6 + i] = P[i].v[k];
      h[9 + i] = eul[i].v[k];
      for (int c = 0; c < 3; ++c) r[3 * i + c] = R(i, c).v[k];
    }
  }
};
}  // namespace

struct SensitivityModel::Impl {
  GeometryT<JetX> gx;                      // the geometry, constant
  std::array<GeometryT<JetE>, kPasses> ge;  // pass p: d/d e[12 p .. 12 p + 11]
  StructuralModel model;
};

SensitivityModel::SensitivityModel(const Nominal& n, const ErrorVector& e, StructuralModel model) {
  auto impl = std::make_unique<Impl>();
  JetX ex[kNumErrors];
  for (int i = 0; i < kNumErrors; ++i) ex[i] = JetX(e[i]);
  impl->gx = make_geometry_t<JetX>(n, ex);
  for (int p = 0; p < kPasses; ++p) {
    JetE ej[kNumErrors];
    for (int i = 0; i < kNumErrors; ++i)
      ej[i] = i / kLanes == p ? JetE(e[i], i % kLanes) : JetE(e[i]);
    impl->ge[p] = make_geometry_t<JetE>(n, ej);
  }
  impl->model = model;
  impl_ = std::move(impl);
}
SensitivityModel::~SensitivityModel() = default;
SensitivityModel::SensitivityModel(SensitivityModel&&) noexcept = default;

ExactSensitivity exact_sensitivity(const Nominal& n, const ErrorVector& e, const Vec6& X, const Vec5& q,
                                   StructuralModel model) {
  return SensitivityModel(n, e, model)(X, q);
}

ExactSensitivity SensitivityModel::operator()(const Vec6& X, const Vec5& q) const {
  const StructuralModel model = impl_->model;
  // Rows [F (6); P (3); Euler (3)] and R (row-major 9), by X and by the errors.
  Eigen::Matrix<double, 12, NX> hX;
  Eigen::Matrix<double, 9, NX> rX;
  Eigen::Matrix<double, 12, kNumErrors> hE;
  Eigen::Matrix<double, 9, kNumErrors> rE;
  ExactSensitivity s;
  s.X = X;
  {
    JetX Xj[6];
    for (int i = 0; i < 6; ++i) Xj[i] = JetX(X[i], i);
    const Evaluation<JetX> ev(impl_->gx, Xj, q.data(), model);
    for (int k = 0; k < NX; ++k) ev.lane(k, hX.col(k), rX.col(k));
    for (int i = 0; i < 3; ++i) {
      s.P[i] = ev.P[i].a;
      s.tool[i] = ev.P[i].a;
      s.tool[3 + i] = ev.eul[i].a;
      for (int c = 0; c < 3; ++c) s.R(i, c) = ev.R(i, c).a;
    }
  }
  JetE Xc[6];
  for (int i = 0; i < 6; ++i) Xc[i] = JetE(X[i]);
  for (int p = 0; p < kPasses; ++p) {
    const Evaluation<JetE> ev(impl_->ge[p], Xc, q.data(), model);
    for (int k = 0; k < kLanes && kLanes * p + k < kNumErrors; ++k) ev.lane(k, hE.col(kLanes * p + k), rE.col(kLanes * p + k));
  }
  s.dX = -hX.topRows<6>().partialPivLu().solve(hE.topRows<6>());  // implicit function theorem
  // Small fixed products, coefficient by coefficient (a GEMM would pack them first).
  s.dtool = hX.bottomRows<6>().lazyProduct(s.dX) + hE.bottomRows<6>();
  // Rotation perturbation: dR = [dTheta]x R  ->  [dTheta]x = dR R^T.
  const Eigen::Matrix<double, 9, kNumErrors> dRall = rX.lazyProduct(s.dX) + rE;
  for (int j = 0; j < kNumErrors; ++j) {
    const Mat3 dR = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(dRall.col(j).data());
    const Mat3 W = dR * s.R.transpose();
    s.dTheta.col(j) = Vec3(0.5 * (W(2, 1) - W(1, 2)), 0.5 * (W(0, 2) - W(2, 0)), 0.5 * (W(1, 0) - W(0, 1)));
  }
  return s;
}

MatrixXdR identification_jacobians(const Mechanism& m, const MatrixXdR& poses, StructuralModel model,
                                   JacobianMethod method, const std::vector<int>& columns, int threads) {
  if (poses.cols() != 5) throw Error("poses: expected 5 columns (x y z alpha beta)");
  if (method == JacobianMethod::Paper && model != StructuralModel::Paper)
    throw Error("the paper's analytic Jacobian exists for the paper structural model only; use the exact one");
  std::vector<int> cols = columns;
  if (cols.empty())
    for (int i = 0; i < kNumErrors; ++i) cols.push_back(i);
  for (int c : cols)
    if (c < 0 || c >= kNumErrors) throw Error("column index " + std::to_string(c) + " is not one of the 44 errors");
  const Nominal& n = m.nominal();
  const Geometry g = make_geometry(n, ErrorVector::Zero());
  const std::size_t N = poses.rows();
  MatrixXdR out(6 * N, cols.size());
  std::vector<KinStatus> status(N);
  const std::unique_ptr<const SensitivityModel> sens =
      method == JacobianMethod::Exact ? std::make_unique<const SensitivityModel>(n, ErrorVector::Zero(), model) : nullptr;
  parallel_for(N, threads, [&](std::size_t i) {
    IkSolution s;
    status[i] = ik_solve(g, poses.row(i).transpose(), model, &s);
    if (!status[i].ok()) return;
    Vec6 X;
    X << poses.row(i).transpose(), s.gamma;
    IdJacobian H = method == JacobianMethod::Paper
                       ? paper_identification_jacobian(g, X, s.q)
                       : IdJacobian((*sens)(X, s.q).dtool);
    for (std::size_t c = 0; c < cols.size(); ++c) out.block<6, 1>(6 * i, c) = H.col(cols[c]);
  });
  for (std::size_t i = 0; i < N; ++i)
    if (!status[i].ok()) throw Error("pose " + std::to_string(i) + ": " + status[i].message());
  return out;
}

}  // namespace pdcal

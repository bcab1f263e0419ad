// The exact identification Jacobian: implicit differentiation of the six constraint
// equations at the solved pose with Ceres Jets, and the batch Jacobians of many poses.
#include <ceres/jet.h>

#include <Eigen/LU>

#include "core/parallel.hpp"
#include "pdcal/errormodel.hpp"

namespace pdcal {

namespace {
constexpr int NX = 6, NJ = NX + kNumErrors;
using Jet = ceres::Jet<double, NJ>;
}  // namespace

struct SensitivityModel::Impl {
  GeometryT<Jet> g;
  StructuralModel model;
};

SensitivityModel::SensitivityModel(const Nominal& n, const ErrorVector& e, StructuralModel model) {
  Jet ej[kNumErrors];
  for (int i = 0; i < kNumErrors; ++i) ej[i] = Jet(e[i], NX + i);
  impl_ = std::make_unique<const Impl>(Impl{make_geometry_t<Jet>(n, ej), model});
}
SensitivityModel::~SensitivityModel() = default;
SensitivityModel::SensitivityModel(SensitivityModel&&) noexcept = default;

ExactSensitivity exact_sensitivity(const Nominal& n, const ErrorVector& e, const Vec6& X, const Vec5& q,
                                   StructuralModel model) {
  return SensitivityModel(n, e, model)(X, q);
}

ExactSensitivity SensitivityModel::operator()(const Vec6& X, const Vec5& q) const {
  const GeometryT<Jet>& g = impl_->g;
  const StructuralModel model = impl_->model;
  Jet Xj[6];
  for (int i = 0; i < 6; ++i) Xj[i] = Jet(X[i], i);
  Jet F[6];
  constraint_residuals(g, Xj, q.data(), model, F);
  Mat6 FX;
  Eigen::Matrix<double, 6, kNumErrors> FW;
  for (int r = 0; r < 6; ++r) {
    FX.row(r) = F[r].v.head<NX>().transpose();
    FW.row(r) = F[r].v.tail<kNumErrors>().transpose();
  }
  ExactSensitivity s;
  s.X = X;
  s.dX = -FX.partialPivLu().solve(FW);  // implicit function theorem
  Eigen::Matrix<Jet, 3, 1> P;
  Eigen::Matrix<Jet, 3, 3> R;
  tool_pose_in_base(g, Xj, &P, &R);
  const Eigen::Matrix<Jet, 3, 1> eul = euler_xyz(R);
  Eigen::Matrix<double, 6, NJ> dh;
  for (int k = 0; k < 3; ++k) {
    s.P[k] = P[k].a;
    s.tool[k] = P[k].a;
    s.tool[3 + k] = eul[k].a;
    dh.row(k) = P[k].v.transpose();
    dh.row(3 + k) = eul[k].v.transpose();
    for (int c = 0; c < 3; ++c) s.R(k, c) = R(k, c).a;
  }
  s.dtool = dh.leftCols<NX>() * s.dX + dh.rightCols<kNumErrors>();
  // Rotation perturbation: dR = [dTheta]x R  ->  [dTheta]x = dR R^T.
  for (int j = 0; j < kNumErrors; ++j) {
    Mat3 dR;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        const auto& v = R(a, b).v;
        dR(a, b) = v.head<NX>().dot(s.dX.col(j)) + v[NX + j];
      }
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

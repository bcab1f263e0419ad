// Fitting the second compensation stage (second_stage_fit.hpp).
#include "pdcal/second_stage_fit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "calib/second_stage_cv.hpp"
#include "pdcal/kinematics.hpp"
#include "pdcal/mechanism.hpp"

namespace pdcal {

namespace {

using stage_cv::TableModel;

double wrap(double a) { return std::remainder(a, 2 * kPi); }

// The weighted design rows of configuration j (5 x params) and its weighted residual.
class TableDesign {
 public:
  TableDesign(const StageData& d, const std::vector<Eigen::Matrix<double, 5, 5>>& J, const Vec5& lo, const Vec5& hi,
              double w)
      : d_(d), J_(J), lo_(lo), hi_(hi), w_(w) {}
  int outputs() const { return 5; }
  Eigen::MatrixXd rows(int j, const TableModel& m) const {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(5, m.params());
    const int per = m.K + (m.backlash ? 1 : 0);
    double phi[64];
    for (int i = 0; i < 5; ++i) {
      Vec5 col = J_[static_cast<std::size_t>(j)].col(i);
      col.tail<2>() *= w_;
      if (m.K >= 2) {
        stage_cv::hat(d_.q(j, i), lo_[i], hi_[i], m.K, phi);
        for (int k = 0; k < m.K; ++k) A.col(i * per + k) = col * phi[k];
      }
      if (m.backlash) A.col(i * per + m.K) = col * (-0.5 * d_.approach(j, i));
    }
    return A;
  }
  Vec5 target(int j) const {
    Vec5 r = d_.residual.row(j).transpose();
    r.tail<2>() *= w_;
    return r;
  }

 private:
  const StageData& d_;
  const std::vector<Eigen::Matrix<double, 5, 5>>& J_;
  Vec5 lo_, hi_;
  double w_;
};

// J = d tool / d q of the identified machine at each configuration (central differences of its
// forward kinematics, from the pose reached there); `source` names the measurements in errors.
std::vector<Eigen::Matrix<double, 5, 5>> tool_jacobians(const Kinematics& kin, const StageData& d,
                                                        const std::string& source) {
  const int n = static_cast<int>(d.q.rows());
  std::vector<Eigen::Matrix<double, 5, 5>> J(static_cast<std::size_t>(n));
  for (int j = 0; j < n; ++j) {
    Kinematics::FkResult f0;
    f0.X = d.X.row(j).transpose();
    const Vec5 q = d.q.row(j).transpose();
    for (int i = 0; i < 5; ++i) {
      const double h = 1e-3;
      Vec5 qa = q, qb = q;
      qa[i] += h;
      qb[i] -= h;
      Kinematics::FkResult fa, fb;
      if (!kin.fk_solve(qa, &f0.X, &fa).ok() || !kin.fk_solve(qb, &f0.X, &fb).ok())
        throw Error(source + ": second stage: forward kinematics failed near configuration " + std::to_string(j));
      const Vec6 ta = kin.tool_pose(fa.X), tb = kin.tool_pose(fb.X);
      Vec5 c;
      c << (ta.head<3>() - tb.head<3>()) / (2 * h), wrap(ta[3] - tb[3]) / (2 * h), wrap(ta[4] - tb[4]) / (2 * h);
      J[static_cast<std::size_t>(j)].col(i) = c;
    }
  }
  return J;
}

}  // namespace

StageData second_stage_data(const Mechanism& m, const Calibration& cal, const MeasurementTable& t) {
  KinematicsOptions ko;
  ko.model = cal.model;
  ko.check_limits = false;
  const Kinematics kin(m, cal.errors, ko);
  const Geometry gn = make_geometry(m.nominal(), ErrorVector::Zero());
  const Mat3 layout = m.nominal().reflectors;
  std::vector<int> order;
  std::map<int, std::vector<const MeasurementRow*>> rows;
  // Repeats with a missing reflector point (NaN in the file) give no tool pose: the others of
  // their configuration stand for it, and a configuration without a whole repeat is left out.
  for (const auto& r : t.rows) {
    if (r.set != "identify" || !r.points.allFinite()) continue;
    if (!rows.count(r.config)) order.push_back(r.config);
    rows[r.config].push_back(&r);
  }
  const Eigen::Index n = static_cast<Eigen::Index>(order.size());
  StageData d;
  d.residual.resize(n, 5);
  d.q.resize(n, 5);
  d.predicted.resize(n, 5);
  d.approach.resize(n, 5);
  d.X.resize(n, 6);
  Vec5 last;
  for (int i = 0; i < 5; ++i) last[i] = m.nominal().q_lo[i];
  std::array<int, 5> dir{{1, 1, 1, 1, 1}};
  for (Eigen::Index j = 0; j < n; ++j) {
    const auto& rs = rows[order[static_cast<std::size_t>(j)]];
    const MeasurementRow& r0 = *rs.front();
    const std::string what = t.source + ": identify configuration " + std::to_string(r0.config);
    Vec3 P = Vec3::Zero(), E = Vec3::Zero();
    for (const MeasurementRow* r : rs) {
      Mat3 pts;
      for (int k = 0; k < 3; ++k) pts.col(k) = cal.tracker_to_base * Vec3(r->points.col(k));
      const Eigen::Isometry3d T = tool_pose_from_reflectors(pts, layout);
      P += T.translation();
      E += euler_xyz(Mat3(T.linear()));
    }
    P /= static_cast<double>(rs.size());
    E /= static_cast<double>(rs.size());
    IkSolution s;
    Vec6 X0 = Vec6::Zero();
    if (ik_solve(gn, r0.target, cal.model, &s, nullptr, nullptr).ok()) X0 << r0.target, s.gamma;
    Kinematics::FkResult fr;
    const KinStatus st = kin.fk_solve(r0.q, X0.any() ? &X0 : nullptr, &fr);
    if (!st.ok()) throw Error(what + ": forward kinematics of the identified machine: " + st.message());
    const Vec6 pred = kin.tool_pose(fr.X);
    d.residual.row(j) << (P - pred.head<3>()).transpose(), wrap(E[0] - pred[3]), wrap(E[1] - pred[4]);
    d.q.row(j) = r0.q.transpose();
    d.X.row(j) = fr.X.transpose();
    d.predicted.row(j) = pred.head<5>().transpose();
    for (int i = 0; i < 5; ++i) {
      int a = r0.approach[i];
      if (a == 0) a = approach_direction(r0.q[i], last[i], dir[i]);
      dir[i] = a;
      d.approach(j, i) = a;
    }
    last = r0.q;
  }
  return d;
}

SecondStageFit fit_second_stage(const Mechanism& m, const Calibration& cal, const MeasurementTable& t,
                                const SecondStageOptions& o) {
  stage_cv::check_options(o);
  const StageData d = second_stage_data(m, cal, t);
  const int n = static_cast<int>(d.residual.rows());
  if (n < 2 * o.folds)
    throw Error(t.source + ": the second stage needs at least " + std::to_string(2 * o.folds) +
                " identification configurations, got " + std::to_string(n));
  SecondStageFit out;
  out.n_configurations = n;
  MatrixXdR Rw = d.residual;
  Rw.rightCols<2>() *= o.angle_weight_mm;
  out.rms_before = stage_cv::rms(Rw);

  // ---- (a) tables
  KinematicsOptions ko;
  ko.model = cal.model;
  ko.check_limits = false;
  const Kinematics kin(m, cal.errors, ko);
  const std::vector<Eigen::Matrix<double, 5, 5>> J =
      o.tables ? tool_jacobians(kin, d, t.source) : std::vector<Eigen::Matrix<double, 5, 5>>(static_cast<std::size_t>(n));
  const Vec5 lo = d.q.colwise().minCoeff().transpose(), hi = d.q.colwise().maxCoeff().transpose();
  const TableDesign D(d, J, lo, hi, o.angle_weight_mm);
  bool both = true;
  for (int i = 0; i < 5; ++i) both = both && (d.approach.col(i).array() > 0).any() && (d.approach.col(i).array() < 0).any();
  const TableModel chosen_table = o.tables ? stage_cv::choose_tables(D, n, 5, both, o, out.candidates) : TableModel{};
  // The chosen tables fitted on every configuration, and what they leave.
  MatrixXdR R2 = chosen_table.params() > 0 ? stage_cv::fit_tables(D, n, chosen_table, lo, hi, out.stage.tables.data()) : Rw;
  out.rms_after_tables = stage_cv::rms(R2);

  // ---- (b) field, on what the tables leave
  int chosen_degree = -1;
  if (o.field) {
    const stage_cv::FieldFit ff = stage_cv::fit_field(d.predicted, o, monomials, R2, out.candidates);
    chosen_degree = ff.degree;
    if (ff.degree >= 0) {
      ResidualField& f = out.stage.field;
      stage_cv::set_field(ff, f);
      f.exponents = monomials(ff.degree);
      f.coefficients.rightCols<2>() /= o.angle_weight_mm;  // back to rad
    }
  }
  out.rms_after = stage_cv::rms(R2);
  out.stage.fit_json = stage_cv::fit_record(out, o, chosen_table, chosen_degree);
  return out;
}

}  // namespace pdcal

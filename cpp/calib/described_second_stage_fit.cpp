// Fitting a described mechanism's second stage (pdcal/described_second_stage_fit.hpp), on the
// reference's shared pieces (calib/second_stage_cv.hpp).
#include "pdcal/described_second_stage_fit.hpp"

#include <cmath>
#include <map>

#include "calib/second_stage_cv.hpp"
#include "pdcal/described_errors.hpp"
#include "pdcal/measurement.hpp"
#include "pdcal/rotation.hpp"

namespace pdcal {

namespace {

using stage_cv::TableModel;

// The observed commanded coordinates at the last placements: the tool pose's, its position the
// first reflector's when there are fewer than three.
Eigen::VectorXd observed(const DescribedModel& m, const DescribedData& data) {
  const Description& d = m.description();
  Vec6 x = m.tool_pose(data);
  if (d.reflectors.size() < 3) x.head<3>() = data.oMl[d.tool_link] * d.reflectors[0];
  Eigen::VectorXd v(m.num_commanded());
  for (int i = 0; i < m.num_commanded(); ++i) v[i] = x[d.commanded[static_cast<std::size_t>(i)]];
  return v;
}

// The mean over the repeats of each reflector's finite points (base frame); false when a needed
// reflector has none.
bool mean_base_points(const std::vector<const DescribedMeasurementRow*>& rs, const Eigen::Isometry3d& T, int needed,
                      Eigen::Matrix3Xd* y) {
  const Eigen::Index K = rs.front()->points.cols();
  y->setZero(3, K);
  for (Eigen::Index k = 0; k < K; ++k) {
    int n = 0;
    for (const DescribedMeasurementRow* r : rs)
      if (r->points.col(k).allFinite()) {
        y->col(k) += T * Vec3(r->points.col(k));
        ++n;
      }
    if (n == 0 && k < needed) return false;
    if (n) y->col(k) /= n;
  }
  return true;
}

// The weighted design rows of a configuration (outputs x params) and its weighted residual.
class Design {
 public:
  Design(const DescribedStageData& d, const std::vector<Eigen::MatrixXd>& J, const Eigen::VectorXd& lo,
         const Eigen::VectorXd& hi, const MatrixXdR& Rw)
      : d_(d), J_(J), lo_(lo), hi_(hi), Rw_(Rw) {}
  int outputs() const { return static_cast<int>(Rw_.cols()); }
  Eigen::MatrixXd rows(int j, const TableModel& m) const {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(outputs(), m.params());
    const int per = m.K + (m.backlash ? 1 : 0);
    double phi[64];
    for (int i = 0; i < m.n; ++i) {
      const Eigen::VectorXd col = J_[static_cast<std::size_t>(j)].col(i);
      if (m.K >= 2) {
        stage_cv::hat(d_.actuators(j, i), lo_[i], hi_[i], m.K, phi);
        for (int k = 0; k < m.K; ++k) A.col(i * per + k) = col * phi[k];
      }
      if (m.backlash) A.col(i * per + m.K) = col * (-0.5 * d_.approach(j, i));
    }
    return A;
  }
  Eigen::VectorXd target(int j) const { return Rw_.row(j).transpose(); }

 private:
  const DescribedStageData& d_;
  const std::vector<Eigen::MatrixXd>& J_;
  Eigen::VectorXd lo_, hi_;
  const MatrixXdR& Rw_;
};

// Per output: 1, or the angle weight on a commanded angle (0 where the angles are not measured).
Eigen::VectorXd output_weights(const Description& d, bool tool_pose, double angle_weight) {
  Eigen::VectorXd w(static_cast<Eigen::Index>(d.commanded.size()));
  for (std::size_t i = 0; i < d.commanded.size(); ++i)
    w[static_cast<Eigen::Index>(i)] = d.commanded[i] < 3 ? 1.0 : (tool_pose ? angle_weight : 0.0);
  return w;
}

// W J, J = d observed / d actuators of the identified machine (central differences of its FK from
// the joints reached there); Error naming the configuration where the FK fails.
std::vector<Eigen::MatrixXd> jacobians(const DescribedModel& m, const DescribedStageData& d, const Eigen::VectorXd& w,
                                       const std::string& source) {
  DescribedData data = m.make_data();
  std::vector<Eigen::MatrixXd> J;
  const double h = 1e-3;
  for (std::size_t j = 0; j < d.q.size(); ++j) {
    Eigen::MatrixXd Jj(m.num_commanded(), m.num_actuators());
    for (int i = 0; i < m.num_actuators(); ++i) {
      Eigen::VectorXd a = d.actuators.row(static_cast<Eigen::Index>(j)).transpose(), qa = d.q[j], qb = d.q[j];
      a[i] += h;
      const bool ok_a = m.fk(a, qa, data).converged;
      m.placements(qa, data);
      const Eigen::VectorXd xa = observed(m, data);
      a[i] -= 2 * h;
      const bool ok_b = m.fk(a, qb, data).converged;
      m.placements(qb, data);
      const Eigen::VectorXd xb = observed(m, data);
      if (!ok_a || !ok_b)
        throw Error(source + ": second stage: the identified machine's FK fails near identify configuration " + std::to_string(j));
      for (int c = 0; c < m.num_commanded(); ++c) {
        const bool ang = m.description().commanded[static_cast<std::size_t>(c)] >= 3;
        Jj(c, i) = w[c] * (ang ? wrap_angle(xa[c] - xb[c]) : xa[c] - xb[c]) / (2 * h);
      }
    }
    J.push_back(Jj);
  }
  return J;
}

}  // namespace

DescribedStageData described_second_stage_data(const DescribedModel& m, const DescribedCalibration& cal,
                                               const DescribedMeasurementTable& t) {
  const Description& d = m.description();
  const Eigen::Index K = static_cast<Eigen::Index>(d.reflectors.size()), na = m.num_actuators(), nc = m.num_commanded();
  Eigen::Matrix3Xd layout(3, K);
  for (Eigen::Index k = 0; k < K; ++k) layout.col(k) = d.reflectors[static_cast<std::size_t>(k)];
  std::vector<int> order;
  std::map<int, std::vector<const DescribedMeasurementRow*>> rows;
  for (const auto& r : t.rows) {
    if (r.set != "identify") continue;
    if (!rows.count(r.config)) order.push_back(r.config);
    rows[r.config].push_back(&r);
  }
  DescribedStageData out;
  out.tool_pose = K >= 3;
  std::vector<Eigen::VectorXd> res, act, pred;
  std::vector<Eigen::VectorXi> dirs;
  Eigen::VectorXd last(na);
  Eigen::VectorXi dir(na);
  described_approach_start(d, last.data(), dir.data());
  DescribedData data = m.make_data();
  for (int config : order) {
    const auto& rs = rows[config];
    const Eigen::VectorXd a = rs.front()->actuators;
    described_approach_move(static_cast<int>(na), a.data(), last.data(), dir.data());
    Eigen::Matrix3Xd y;
    if (!mean_base_points(rs, cal.tracker_to_base, K >= 3 ? static_cast<int>(K) : 1, &y)) continue;
    Eigen::VectorXd q = m.home();
    if (!m.fk(a, q, data).converged)
      throw Error(t.source + ": identify configuration " + std::to_string(config) +
                  ": the identified machine's forward kinematics does not converge");
    m.placements(q, data);
    const Eigen::VectorXd p = observed(m, data);
    Eigen::VectorXd r = Eigen::VectorXd::Zero(nc);
    Vec6 x = Vec6::Zero();
    if (K >= 3) {
      const Eigen::Isometry3d T = register_points(layout, y).T;
      x << T.translation(), euler_xyz<double>(T.linear());
    } else {
      x.head<3>() = y.col(0);
    }
    for (Eigen::Index c = 0; c < nc; ++c) {
      const int k = d.commanded[static_cast<std::size_t>(c)];
      r[c] = k < 3 ? x[k] - p[c] : (K >= 3 ? wrap_angle(x[k] - p[c]) : 0.0);
    }
    res.push_back(r);
    act.push_back(a);
    pred.push_back(p);
    dirs.push_back(dir);
    out.q.push_back(q);
  }
  const Eigen::Index n = static_cast<Eigen::Index>(res.size());
  out.residual.resize(n, nc);
  out.predicted.resize(n, nc);
  out.actuators.resize(n, na);
  out.approach.resize(n, na);
  for (Eigen::Index j = 0; j < n; ++j) {
    out.residual.row(j) = res[static_cast<std::size_t>(j)].transpose();
    out.predicted.row(j) = pred[static_cast<std::size_t>(j)].transpose();
    out.actuators.row(j) = act[static_cast<std::size_t>(j)].transpose();
    out.approach.row(j) = dirs[static_cast<std::size_t>(j)].transpose();
  }
  return out;
}

DescribedSecondStageFit fit_described_second_stage(const DescribedModel& nominal, const DescribedCalibration& cal,
                                                   const DescribedMeasurementTable& t, const SecondStageOptions& o,
                                                   const std::string& calibration_source) {
  stage_cv::check_options(o);
  const Description& dn = nominal.description();
  const DescribedModel m(apply_described_errors(dn, calibration_errors_for(cal, dn, calibration_source)));
  const DescribedStageData d = described_second_stage_data(m, cal, t);
  const int n = static_cast<int>(d.residual.rows()), na = m.num_actuators();
  if (n < 2 * o.folds)
    throw Error(t.source + ": the second stage needs at least " + std::to_string(2 * o.folds) +
                " identification configurations, got " + std::to_string(n));
  DescribedSecondStageFit out;
  out.n_configurations = n;
  const Eigen::VectorXd w = output_weights(dn, d.tool_pose, o.angle_weight_mm);
  MatrixXdR Rw = d.residual * w.asDiagonal();
  out.rms_before = stage_cv::rms(Rw);
  for (int i = 0; i < na; ++i) out.stage.actuators.push_back(actuator_column(dn, i));
  for (int c : dn.commanded) out.stage.coordinates.push_back(pose_column(c));

  // ---- (a) tables
  const std::vector<Eigen::MatrixXd> J = o.tables ? jacobians(m, d, w, t.source) : std::vector<Eigen::MatrixXd>();
  const Eigen::VectorXd lo = d.actuators.colwise().minCoeff().transpose(), hi = d.actuators.colwise().maxCoeff().transpose();
  const Design D(d, J, lo, hi, Rw);
  bool both = true;
  for (int i = 0; i < na; ++i) both = both && (d.approach.col(i).array() > 0).any() && (d.approach.col(i).array() < 0).any();
  const TableModel chosen_table = o.tables ? stage_cv::choose_tables(D, n, na, both, o, out.candidates) : TableModel{0, false, na};
  MatrixXdR R2 = Rw;
  if (chosen_table.params() > 0) {
    out.stage.tables.resize(static_cast<std::size_t>(na));
    R2 = stage_cv::fit_tables(D, n, chosen_table, lo, hi, out.stage.tables.data());
  }
  out.rms_after_tables = stage_cv::rms(R2);

  // ---- (b) field, on what the tables leave
  int chosen_degree = -1;
  if (o.field) {
    const int nc = m.num_commanded();
    const auto mono = [nc](int deg) { return monomials_of(nc, deg); };
    const stage_cv::FieldFit ff = stage_cv::fit_field(d.predicted, o, mono, R2, out.candidates);
    chosen_degree = ff.degree;
    if (ff.degree >= 0) {
      DescribedResidualField& f = out.stage.field;
      stage_cv::set_field(ff, f);
      const std::vector<std::vector<int>> ex = mono(ff.degree);
      f.exponents.resize(static_cast<Eigen::Index>(ex.size()), nc);
      for (std::size_t r = 0; r < ex.size(); ++r)
        for (int c = 0; c < nc; ++c) f.exponents(static_cast<Eigen::Index>(r), c) = ex[r][static_cast<std::size_t>(c)];
      for (int c = 0; c < nc; ++c) f.coefficients.col(c) *= w[c] > 0 ? 1.0 / w[c] : 0.0;  // back to mm, rad
    }
  }
  if (!out.stage.has_tables()) out.stage.tables.clear();
  out.rms_after = stage_cv::rms(R2);
  out.stage.fit_json = stage_cv::fit_record(out, o, chosen_table, chosen_degree);
  return out;
}

}  // namespace pdcal

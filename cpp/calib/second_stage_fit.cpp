// Fitting the second compensation stage (second_stage_fit.hpp).
#include "pdcal/second_stage_fit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "pdcal/kinematics.hpp"
#include "pdcal/mechanism.hpp"

namespace pdcal {

namespace {

double wrap(double a) { return std::remainder(a, 2 * kPi); }

// Ridge-stabilised least squares (the columns may be nearly dependent: a table's constant
// part is a slider offset the geometric calibration has already taken).
Eigen::VectorXd solve_ls(const Eigen::MatrixXd& A, const Eigen::VectorXd& b) {
  Eigen::MatrixXd N = A.transpose() * A;
  const double lam = 1e-9 * std::max(N.trace() / std::max<Eigen::Index>(1, N.rows()), 1e-300);
  N.diagonal().array() += lam;
  return N.ldlt().solve(A.transpose() * b);
}

// Hat functions on K uniform nodes over [lo, hi] at q (K >= 2).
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

struct TableModel {
  int K = 0;
  bool backlash = false;
  int params() const { return 5 * (K + (backlash ? 1 : 0)); }
};

// The weighted design rows of configuration j (5 x params) and its weighted residual.
class TableDesign {
 public:
  TableDesign(const StageData& d, const std::vector<Eigen::Matrix<double, 5, 5>>& J, const Vec5& lo, const Vec5& hi,
              double w)
      : d_(d), J_(J), lo_(lo), hi_(hi), w_(w) {}
  Eigen::MatrixXd rows(int j, const TableModel& m) const {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(5, m.params());
    const int per = m.K + (m.backlash ? 1 : 0);
    double phi[64];
    for (int i = 0; i < 5; ++i) {
      Vec5 col = J_[static_cast<std::size_t>(j)].col(i);
      col.tail<2>() *= w_;
      if (m.K >= 2) {
        hat(d_.q(j, i), lo_[i], hi_[i], m.K, phi);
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

// Squared weighted errors per configuration, held out fold by fold.
Eigen::VectorXd cv_errors_tables(const TableDesign& D, int n, const TableModel& m, int folds) {
  Eigen::VectorXd e(n);
  if (m.params() == 0) {
    for (int j = 0; j < n; ++j) e[j] = D.target(j).squaredNorm();
    return e;
  }
  for (int f = 0; f < folds; ++f) {
    std::vector<int> train;
    for (int j = 0; j < n; ++j)
      if (j % folds != f) train.push_back(j);
    Eigen::MatrixXd A(5 * train.size(), m.params());
    Eigen::VectorXd b(5 * train.size());
    for (std::size_t t = 0; t < train.size(); ++t) {
      A.middleRows(5 * t, 5) = D.rows(train[t], m);
      b.segment<5>(5 * t) = D.target(train[t]);
    }
    const Eigen::VectorXd x = solve_ls(A, b);
    for (int j = f; j < n; j += folds) e[j] = (D.target(j) - D.rows(j, m) * x).squaredNorm();
  }
  return e;
}

Eigen::MatrixXd field_design(const MatrixXdR& P, const Vec5& c, const Vec5& s, const std::vector<std::array<int, 5>>& mono) {
  Eigen::MatrixXd A(P.rows(), static_cast<Eigen::Index>(mono.size()));
  for (Eigen::Index j = 0; j < P.rows(); ++j)
    for (std::size_t t = 0; t < mono.size(); ++t) {
      double v = 1;
      for (int k = 0; k < 5; ++k) {
        const double u = (P(j, k) - c[k]) / s[k];
        for (int p = 0; p < mono[t][k]; ++p) v *= u;
      }
      A(j, static_cast<Eigen::Index>(t)) = v;
    }
  return A;
}

// Squared weighted errors per configuration of a field of the given degree, held out.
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
    Eigen::MatrixXd Rt(static_cast<Eigen::Index>(train.size()), 5);
    for (std::size_t t = 0; t < train.size(); ++t) {
      At.row(static_cast<Eigen::Index>(t)) = A.row(train[t]);
      Rt.row(static_cast<Eigen::Index>(t)) = R.row(train[t]);
    }
    Eigen::MatrixXd N = At.transpose() * At;
    N.diagonal().array() += 1e-9 * std::max(N.trace() / std::max<Eigen::Index>(1, N.rows()), 1e-300);
    const Eigen::MatrixXd C = N.ldlt().solve(At.transpose() * Rt);
    for (Eigen::Index j = f; j < n; j += folds) e[j] = (R.row(j) - A.row(j) * C).squaredNorm();
  }
  return e;
}

// The one-standard-error choice among candidates (ordered by parameters): the first whose
// mean error is within one standard error of the best.
std::size_t one_se_choice(std::vector<CvCandidate>& c, const std::vector<Eigen::VectorXd>& err) {
  std::size_t best = 0;
  std::vector<double> mean(c.size()), se(c.size());
  for (std::size_t k = 0; k < c.size(); ++k) {
    const Eigen::VectorXd& e = err[k];
    const double n = static_cast<double>(e.size());
    mean[k] = e.mean();
    se[k] = std::sqrt((e.array() - mean[k]).square().sum() / std::max(1.0, n - 1) / n);
    c[k].cv_rms = std::sqrt(mean[k] / 5);
    c[k].cv_se = se[k] / (2 * std::max(c[k].cv_rms * 5, 1e-300)) * 5;  // delta method on the RMS scale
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

double rms(const MatrixXdR& R) { return R.rows() ? std::sqrt(R.squaredNorm() / (5.0 * R.rows())) : 0.0; }

// Throws Error on options out of their ranges.
void check_options(const SecondStageOptions& o) {
  if (o.folds < 2 || o.folds > 20) throw Error("second stage: folds must be in 2..20, got " + std::to_string(o.folds));
  if (!(o.angle_weight_mm > 0)) throw Error("second stage: angle_weight_mm must be > 0");
  for (int K : o.table_nodes)
    if (K < 2 || K > 64) throw Error("second stage: table node counts must be in 2..64, got " + std::to_string(K));
  if (o.max_degree < 0 || o.max_degree > 4) throw Error("second stage: max_degree must be in 0..4");
}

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

// (a) The table model by cross-validation: node counts with and without a lost motion (with only
// where both directions were measured), those with at most 2.5 parameters per training row; the
// candidates appended to `candidates`.
TableModel choose_tables(const TableDesign& D, const StageData& d, const SecondStageOptions& o,
                         std::vector<CvCandidate>& candidates) {
  const int n = static_cast<int>(d.residual.rows());
  bool both = true;
  for (int i = 0; i < 5; ++i) both = both && (d.approach.col(i).array() > 0).any() && (d.approach.col(i).array() < 0).any();
  std::vector<TableModel> models{{0, false}};
  if (both) models.push_back({0, true});
  for (int K : o.table_nodes) {
    models.push_back({K, false});
    if (both) models.push_back({K, true});
  }
  std::vector<TableModel> ok;
  const int n_train = n - (n + o.folds - 1) / o.folds;
  for (const auto& mm : models)
    if (mm.params() * 2 <= 5 * n_train) ok.push_back(mm);
  std::sort(ok.begin(), ok.end(), [](const TableModel& a, const TableModel& b) {
    return a.params() != b.params() ? a.params() < b.params() : a.K < b.K;
  });
  std::vector<CvCandidate> cands;
  std::vector<Eigen::VectorXd> errs;
  for (const auto& mm : ok) {
    CvCandidate c;
    c.form = "tables";
    c.size = mm.K;
    c.backlash = mm.backlash;
    c.parameters = mm.params();
    cands.push_back(c);
    errs.push_back(cv_errors_tables(D, n, mm, o.folds));
  }
  const TableModel chosen = ok[one_se_choice(cands, errs)];
  candidates.insert(candidates.end(), cands.begin(), cands.end());
  return chosen;
}

// The chosen tables fitted on every configuration into stage.tables (nodes uniform over
// [lo, hi]); returns what they leave of the weighted residuals Rw.
MatrixXdR fit_tables(const TableDesign& D, const TableModel& chosen, const Vec5& lo, const Vec5& hi, const MatrixXdR& Rw,
                     SecondStage& stage) {
  const int n = static_cast<int>(Rw.rows());
  MatrixXdR R2 = Rw;
  Eigen::MatrixXd A(5 * n, chosen.params());
  Eigen::VectorXd b(5 * n);
  for (int j = 0; j < n; ++j) {
    A.middleRows(5 * j, 5) = D.rows(j, chosen);
    b.segment<5>(5 * j) = D.target(j);
  }
  const Eigen::VectorXd x = solve_ls(A, b);
  for (int j = 0; j < n; ++j) R2.row(j) = (D.target(j) - D.rows(j, chosen) * x).transpose();
  const int per = chosen.K + (chosen.backlash ? 1 : 0);
  for (int i = 0; i < 5; ++i) {
    ActuatorTable& tb = stage.tables[i];
    for (int k = 0; k < chosen.K; ++k) {
      tb.position_mm.push_back(lo[i] + (hi[i] - lo[i]) * k / (chosen.K - 1));
      tb.error_mm.push_back(x[i * per + k]);
    }
    if (chosen.backlash) tb.backlash_mm = x[i * per + chosen.K];
  }
  return R2;
}

// (b) The field on what the tables leave (R2, weighted): its degree by cross-validation (the
// candidates appended to out.candidates), fitted on every configuration into out.stage.field;
// R2 becomes what it leaves. Returns the degree (-1: none).
int fit_field(const StageData& d, const SecondStageOptions& o, MatrixXdR& R2, SecondStageFit& out) {
  const int n = static_cast<int>(d.residual.rows());
  const double w = o.angle_weight_mm;
  Vec5 c, s;
  for (int k = 0; k < 5; ++k) {
    const double a = d.predicted.col(k).minCoeff(), b = d.predicted.col(k).maxCoeff();
    c[k] = 0.5 * (a + b);
    s[k] = b > a ? 0.5 * (b - a) : 1.0;
  }
  const int n_train = n - (n + o.folds - 1) / o.folds;
  std::vector<CvCandidate> cands;
  std::vector<Eigen::VectorXd> errs;
  std::vector<int> degrees{-1};
  for (int deg = 0; deg <= o.max_degree; ++deg)
    if (2 * static_cast<int>(monomials(deg).size()) <= n_train) degrees.push_back(deg);
  for (int deg : degrees) {
    CvCandidate cc;
    cc.form = "field";
    cc.size = deg;
    cc.parameters = deg < 0 ? 0 : 5 * static_cast<int>(monomials(deg).size());
    cands.push_back(cc);
    const auto mono = deg < 0 ? std::vector<std::array<int, 5>>{} : monomials(deg);
    errs.push_back(cv_errors_field(field_design(d.predicted, c, s, mono), R2, deg, o.folds));
  }
  const int chosen_degree = degrees[one_se_choice(cands, errs)];
  out.candidates.insert(out.candidates.end(), cands.begin(), cands.end());
  if (chosen_degree < 0) return chosen_degree;
  ResidualField& f = out.stage.field;
  f.degree = chosen_degree;
  f.center = c;
  f.scale = s;
  f.exponents = monomials(chosen_degree);
  const Eigen::MatrixXd A = field_design(d.predicted, c, s, f.exponents);
  Eigen::MatrixXd N = A.transpose() * A;
  N.diagonal().array() += 1e-9 * std::max(N.trace() / std::max<Eigen::Index>(1, N.rows()), 1e-300);
  const Eigen::MatrixXd Rm = R2;
  Eigen::MatrixXd C = N.ldlt().solve(A.transpose() * Rm);
  R2 = Rm - A * C;
  C.rightCols<2>() /= w;  // back to rad
  f.coefficients = C;
  return chosen_degree;
}

// The fit's record in the calibration file: the rule, the residuals, the choice and every candidate.
std::string fit_record(const SecondStageFit& out, const SecondStageOptions& o, const TableModel& chosen_table,
                       int chosen_degree) {
  nlohmann::ordered_json j;
  j["n_configurations"] = out.n_configurations;
  j["folds"] = o.folds;
  j["angle_weight_mm"] = o.angle_weight_mm;
  j["rule"] = "k-fold cross-validation, one standard error";
  j["weighted_rms_mm"] = {{"geometric", out.rms_before}, {"after_tables", out.rms_after_tables}, {"after_both", out.rms_after}};
  j["chosen"] = {{"table_nodes", chosen_table.K}, {"table_backlash", chosen_table.backlash}, {"field_degree", chosen_degree}};
  nlohmann::ordered_json cj = nlohmann::ordered_json::array();
  for (const auto& c : out.candidates)
    cj.push_back({{"form", c.form}, {"size", c.size}, {"backlash", c.backlash}, {"parameters", c.parameters},
                  {"cv_rms_mm", c.cv_rms}, {"cv_se_mm", c.cv_se}, {"chosen", c.chosen}});
  j["candidates"] = cj;
  return j.dump();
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
  check_options(o);
  const StageData d = second_stage_data(m, cal, t);
  const int n = static_cast<int>(d.residual.rows());
  if (n < 2 * o.folds)
    throw Error(t.source + ": the second stage needs at least " + std::to_string(2 * o.folds) +
                " identification configurations, got " + std::to_string(n));
  SecondStageFit out;
  out.n_configurations = n;
  MatrixXdR Rw = d.residual;
  Rw.rightCols<2>() *= o.angle_weight_mm;
  out.rms_before = rms(Rw);

  // ---- (a) tables
  KinematicsOptions ko;
  ko.model = cal.model;
  ko.check_limits = false;
  const Kinematics kin(m, cal.errors, ko);
  const std::vector<Eigen::Matrix<double, 5, 5>> J =
      o.tables ? tool_jacobians(kin, d, t.source) : std::vector<Eigen::Matrix<double, 5, 5>>(static_cast<std::size_t>(n));
  const Vec5 lo = d.q.colwise().minCoeff().transpose(), hi = d.q.colwise().maxCoeff().transpose();
  const TableDesign D(d, J, lo, hi, o.angle_weight_mm);
  const TableModel chosen_table = o.tables ? choose_tables(D, d, o, out.candidates) : TableModel{};
  // The chosen tables fitted on every configuration, and what they leave.
  MatrixXdR R2 = chosen_table.params() > 0 ? fit_tables(D, chosen_table, lo, hi, Rw, out.stage) : Rw;
  out.rms_after_tables = rms(R2);

  // ---- (b) field, on what the tables leave
  const int chosen_degree = o.field ? fit_field(d, o, R2, out) : -1;
  out.rms_after = rms(R2);
  out.stage.fit_json = fit_record(out, o, chosen_table, chosen_degree);
  return out;
}

}  // namespace pdcal

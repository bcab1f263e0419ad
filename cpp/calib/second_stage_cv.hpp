// The second stage's fitting pieces shared by the reference's fit (second_stage_fit.cpp) and a
// described mechanism's (described_second_stage_fit.cpp): the ridge-stabilised least squares, the
// hat functions, the k-fold cross-validation of a table model and of a field degree, the
// one-standard-error rule, the fitted tables and field, and the fit's record. Sizes are dynamic:
// the reference is the case of 5 actuators and 5 outputs.
#pragma once
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdcal/second_stage_fit.hpp"

namespace pdcal {
namespace stage_cv {

// Ridge-stabilised least squares (the columns may be nearly dependent: a table's constant part is
// a slider offset the geometric calibration has already taken); one right-hand side per column of B.
Eigen::MatrixXd solve_ridge(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B);
Eigen::VectorXd solve_ls(const Eigen::MatrixXd& A, const Eigen::VectorXd& b);
// Hat functions on K uniform nodes over [lo, hi] at q (K >= 2).
void hat(double q, double lo, double hi, int K, double* phi);
// RMS over every entry of R.
double rms(const MatrixXdR& R);

// A table model: K nodes (0: none) with or without a lost motion, for n actuators.
struct TableModel {
  int K = 0;
  bool backlash = false;
  int n = 5;
  int params() const { return n * (K + (backlash ? 1 : 0)); }
};

// The one-standard-error choice among candidates (ordered by parameters) of per-configuration
// squared errors over `outputs` outputs: the first whose mean error is within one standard error of
// the best; sets cv_rms, cv_se and chosen.
std::size_t one_se_choice(std::vector<CvCandidate>& c, const std::vector<Eigen::VectorXd>& err, int outputs);

// A design: rows(j, model) (outputs x params) and target(j) (outputs) of configuration j, outputs().
template <class Design>
Eigen::VectorXd cv_errors_tables(const Design& D, int n, const TableModel& m, int folds) {
  const int o = D.outputs();
  Eigen::VectorXd e(n);
  if (m.params() == 0) {
    for (int j = 0; j < n; ++j) e[j] = D.target(j).squaredNorm();
    return e;
  }
  for (int f = 0; f < folds; ++f) {
    std::vector<int> train;
    for (int j = 0; j < n; ++j)
      if (j % folds != f) train.push_back(j);
    Eigen::MatrixXd A(o * static_cast<Eigen::Index>(train.size()), m.params());
    Eigen::VectorXd b(o * static_cast<Eigen::Index>(train.size()));
    for (std::size_t t = 0; t < train.size(); ++t) {
      A.middleRows(o * static_cast<Eigen::Index>(t), o) = D.rows(train[t], m);
      b.segment(o * static_cast<Eigen::Index>(t), o) = D.target(train[t]);
    }
    const Eigen::VectorXd x = solve_ls(A, b);
    for (int j = f; j < n; j += folds) e[j] = (D.target(j) - D.rows(j, m) * x).squaredNorm();
  }
  return e;
}

// The table model by cross-validation: node counts with and without a lost motion (with only when
// `both` directions were measured on every actuator), those with at most 2.5 parameters per
// training row; the candidates appended to `candidates`.
template <class Design>
TableModel choose_tables(const Design& D, int n, int actuators, bool both, const SecondStageOptions& o,
                         std::vector<CvCandidate>& candidates) {
  std::vector<TableModel> models{{0, false, actuators}};
  if (both) models.push_back({0, true, actuators});
  for (int K : o.table_nodes) {
    models.push_back({K, false, actuators});
    if (both) models.push_back({K, true, actuators});
  }
  std::vector<TableModel> ok;
  const int n_train = n - (n + o.folds - 1) / o.folds;
  for (const auto& mm : models)
    if (mm.params() * 2 <= D.outputs() * n_train) ok.push_back(mm);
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
  const TableModel chosen = ok[one_se_choice(cands, errs, D.outputs())];
  candidates.insert(candidates.end(), cands.begin(), cands.end());
  return chosen;
}

// The chosen tables fitted on every configuration: tables[i] (nodes uniform over [lo_i, hi_i]) of
// the n actuators; returns what they leave of the weighted targets (n_config x outputs).
template <class Design>
MatrixXdR fit_tables(const Design& D, int n_config, const TableModel& chosen, const Eigen::VectorXd& lo,
                     const Eigen::VectorXd& hi, ActuatorTable* tables) {
  const int o = D.outputs();
  MatrixXdR R2(n_config, o);
  Eigen::MatrixXd A(o * n_config, chosen.params());
  Eigen::VectorXd b(o * n_config);
  for (int j = 0; j < n_config; ++j) {
    A.middleRows(o * j, o) = D.rows(j, chosen);
    b.segment(o * j, o) = D.target(j);
  }
  const Eigen::VectorXd x = solve_ls(A, b);
  for (int j = 0; j < n_config; ++j) R2.row(j) = (D.target(j) - D.rows(j, chosen) * x).transpose();
  const int per = chosen.K + (chosen.backlash ? 1 : 0);
  for (int i = 0; i < chosen.n; ++i) {
    ActuatorTable& tb = tables[i];
    for (int k = 0; k < chosen.K; ++k) {
      tb.position_mm.push_back(lo[i] + (hi[i] - lo[i]) * k / (chosen.K - 1));
      tb.error_mm.push_back(x[i * per + k]);
    }
    if (chosen.backlash) tb.backlash_mm = x[i * per + chosen.K];
  }
  return R2;
}

// The field's design: the monomials (each indexable by k < P.cols()) of the normalised P.
template <class Mono>
Eigen::MatrixXd field_design(const MatrixXdR& P, const Eigen::VectorXd& c, const Eigen::VectorXd& s,
                             const std::vector<Mono>& mono) {
  Eigen::MatrixXd A(P.rows(), static_cast<Eigen::Index>(mono.size()));
  for (Eigen::Index j = 0; j < P.rows(); ++j)
    for (std::size_t t = 0; t < mono.size(); ++t) {
      double v = 1;
      for (Eigen::Index k = 0; k < P.cols(); ++k) {
        const double u = (P(j, k) - c[k]) / s[k];
        for (int p = 0; p < mono[t][static_cast<std::size_t>(k)]; ++p) v *= u;
      }
      A(j, static_cast<Eigen::Index>(t)) = v;
    }
  return A;
}

// Squared weighted errors per configuration of a field of the given degree, held out.
Eigen::VectorXd cv_errors_field(const Eigen::MatrixXd& A, const MatrixXdR& R, int degree, int folds);

// A fitted field: the degree (-1: none), the normalisation and the coefficients (terms x outputs,
// on the weighted residuals).
struct FieldFit {
  int degree = -1;
  Eigen::VectorXd center, scale;
  Eigen::MatrixXd coefficients;
};
// The field on what the tables leave (R2, weighted; predicted: the field's inputs): its degree by
// cross-validation among those with at most half a training row per term (monomials: degree ->
// terms), the candidates appended to `candidates`, fitted on every configuration; R2 becomes what
// it leaves.
template <class MonoOf>
FieldFit fit_field(const MatrixXdR& predicted, const SecondStageOptions& o, const MonoOf& monomials, MatrixXdR& R2,
                   std::vector<CvCandidate>& candidates) {
  const int n = static_cast<int>(R2.rows());
  const Eigen::Index nv = predicted.cols();
  FieldFit out;
  out.center.resize(nv);
  out.scale.resize(nv);
  for (Eigen::Index k = 0; k < nv; ++k) {
    const double a = predicted.col(k).minCoeff(), b = predicted.col(k).maxCoeff();
    out.center[k] = 0.5 * (a + b);
    out.scale[k] = b > a ? 0.5 * (b - a) : 1.0;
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
    cc.parameters = deg < 0 ? 0 : static_cast<int>(R2.cols()) * static_cast<int>(monomials(deg).size());
    cands.push_back(cc);
    const auto mono = deg < 0 ? decltype(monomials(0)){} : monomials(deg);
    errs.push_back(cv_errors_field(field_design(predicted, out.center, out.scale, mono), R2, deg, o.folds));
  }
  out.degree = degrees[one_se_choice(cands, errs, static_cast<int>(R2.cols()))];
  candidates.insert(candidates.end(), cands.begin(), cands.end());
  if (out.degree < 0) return out;
  const Eigen::MatrixXd A = field_design(predicted, out.center, out.scale, monomials(out.degree));
  const Eigen::MatrixXd Rm = R2;
  out.coefficients = solve_ridge(A, Rm);
  R2 = Rm - A * out.coefficients;
  return out;
}

// A fitted field's degree, normalisation and coefficients into a stage's field (f.exponents: the caller's).
template <class Field>
void set_field(const FieldFit& ff, Field& f) {
  f.degree = ff.degree;
  f.center = ff.center;
  f.scale = ff.scale;
  f.coefficients = ff.coefficients;
}

// The fit's record in the calibration file: the rule, the residuals, the choice and every candidate.
template <class Fit>
std::string fit_record(const Fit& out, const SecondStageOptions& o, const TableModel& chosen_table,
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

// Throws Error on options out of their ranges.
void check_options(const SecondStageOptions& o);

}  // namespace stage_cv
}  // namespace pdcal

// Identification of a described mechanism's errors: pdcal/described_identification.hpp.
#include "pdcal/described_identification.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "calib/covariance.hpp"
#include "calib/described_bundle.hpp"
#include "core/sha256.hpp"
#include "pdcal/described_errors.hpp"
#include "pdcal/described_identifiability.hpp"
#include "pdcal/measurement.hpp"
#include "pdcal/rotation.hpp"

namespace pdcal {

namespace {

// One configuration of the table with its repeats.
struct Config {
  std::string set;
  int config = 0;
  Eigen::VectorXd target, actuators, q0;
  std::vector<Eigen::Matrix3Xd> repeats;
  std::vector<int> repeat_ids, lines;
  std::string name() const { return set + " config " + std::to_string(config); }
};

// The table without its drift rows, each point moved back by the drift they show (pdcal/drift.hpp).
DescribedMeasurementTable without_drift(const DescribedMeasurementTable& t, const DriftOptions& o, const TrackerNoise& noise,
                                        DescribedCalibration* c) {
  const bool any = std::any_of(t.rows.begin(), t.rows.end(), [](const DescribedMeasurementRow& r) { return r.set == "drift"; });
  if (!any) return t;
  const bool timed = std::all_of(t.rows.begin(), t.rows.end(), [](const DescribedMeasurementRow& r) { return r.time_s >= 0; });
  const auto time_of = [&](std::size_t i) { return timed ? t.rows[i].time_s : static_cast<double>(i); };
  std::vector<double> ref_t;
  std::vector<Eigen::Matrix3Xd> ref_p;
  double t_end = 0;
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    t_end = std::max(t_end, time_of(i));
    if (t.rows[i].set != "drift") continue;
    ref_t.push_back(time_of(i));
    ref_p.push_back(t.rows[i].points);
  }
  const DriftEstimate d = estimate_drift_from(ref_t, ref_p, t_end, timed, t.source, o, noise);
  c->drift_estimated = true;
  c->drift_translation_mm_per_h = d.translation_mm_per_h;
  c->drift_rotation_rad_per_h = d.rotation_rad_per_h;
  c->drift_max_displacement_mm = d.max_displacement_mm;
  c->drift_warning = d.warning;
  DescribedMeasurementTable out;
  out.source = t.source;
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    if (t.rows[i].set == "drift") continue;
    DescribedMeasurementRow r = t.rows[i];
    for (Eigen::Index k = 0; k < r.points.cols(); ++k)
      if (r.points.col(k).allFinite()) r.points.col(k) -= drift_displacement(d, r.points.col(k), time_of(i));
    out.rows.push_back(std::move(r));
  }
  return out;
}

std::vector<Config> group(const DescribedModel& m, const DescribedMeasurementTable& t) {
  std::map<std::pair<int, int>, std::size_t> at;  // (set 0/1, config) -> index
  std::vector<Config> out;
  for (const DescribedMeasurementRow& r : t.rows) {
    const auto key = std::make_pair(r.set == "identify" ? 0 : 1, r.config);
    auto it = at.find(key);
    if (it == at.end()) {
      it = at.emplace(key, out.size()).first;
      Config c;
      c.set = r.set;
      c.config = r.config;
      c.target = r.target;
      c.actuators = r.actuators;
      out.push_back(c);
    }
    Config& c = out[it->second];
    if ((c.actuators - r.actuators).cwiseAbs().maxCoeff() > 1e-9 * (1 + c.actuators.cwiseAbs().maxCoeff()))
      throw Error(t.source + ":" + std::to_string(r.line) + ": " + c.name() + " repeat " + std::to_string(r.repeat) +
                  ": its actuator readings differ from repeat " + std::to_string(c.repeat_ids.front()) + "'s (line " +
                  std::to_string(c.lines.front()) + "): the repeats of a configuration share its commands");
    c.repeats.push_back(r.points);
    c.repeat_ids.push_back(r.repeat);
    c.lines.push_back(r.line);
  }
  std::stable_sort(out.begin(), out.end(), [](const Config& a, const Config& b) {
    return a.set != b.set ? a.set == "identify" : a.config < b.config;
  });
  DescribedData data = m.make_data();
  for (Config& c : out) {  // a solution of the nominal machine at the readings: FK's seed
    c.q0 = m.home();
    Eigen::VectorXd q = m.home();
    if (m.ik(c.target, q, data).converged) c.q0 = q;
    if (!m.fk(c.actuators, c.q0, data).converged) {
      c.q0 = m.home();
      if (!m.fk(c.actuators, c.q0, data).converged)
        throw Error(t.source + ":" + std::to_string(c.lines.front()) + ": " + c.name() +
                    ": the nominal machine's FK does not reach its actuator readings");
    }
  }
  if (out.empty() || out.front().set != "identify") throw Error(t.source + ": no identify rows");
  return out;
}

// The mean of the observed points of a configuration's repeats (NaN where none).
Eigen::Matrix3Xd mean_points(const Config& c) {
  Eigen::Matrix3Xd s = Eigen::Matrix3Xd::Zero(3, c.repeats.front().cols());
  Eigen::VectorXi n = Eigen::VectorXi::Zero(s.cols());
  for (const Eigen::Matrix3Xd& r : c.repeats)
    for (Eigen::Index k = 0; k < r.cols(); ++k)
      if (r.col(k).allFinite()) {
        s.col(k) += r.col(k);
        ++n[k];
      }
  for (Eigen::Index k = 0; k < s.cols(); ++k) s.col(k) = n[k] ? Eigen::Vector3d(s.col(k) / n[k]) : Vec3::Constant(std::nan(""));
  return s;
}

// Reflector positions of `m` at a configuration (FK from its seed); false when FK fails.
bool reflectors_at(const DescribedModel& m, const Config& c, DescribedData& data, Eigen::VectorXd* q, Eigen::Matrix3Xd* xb) {
  *q = c.q0;
  if (!m.fk(c.actuators, *q, data).converged) return false;
  m.placements(*q, data);
  const Description& d = m.description();
  xb->resize(3, static_cast<Eigen::Index>(d.reflectors.size()));
  for (std::size_t k = 0; k < d.reflectors.size(); ++k) xb->col(static_cast<Eigen::Index>(k)) = data.oMl[d.tool_link] * d.reflectors[k];
  return true;
}

// The tracker pose registered on the nominal reflector positions: x_base = T x_tracker.
Eigen::Isometry3d register_start(const DescribedModel& m, const std::vector<Config>& cs) {
  std::vector<Vec3> tp, bp;
  DescribedData data = m.make_data();
  Eigen::VectorXd q;
  Eigen::Matrix3Xd xb;
  for (const Config& c : cs) {
    if (c.set != "identify" || !reflectors_at(m, c, data, &q, &xb)) continue;
    const Eigen::Matrix3Xd mp = mean_points(c);
    for (Eigen::Index k = 0; k < mp.cols(); ++k)
      if (mp.col(k).allFinite()) {
        tp.push_back(mp.col(k));
        bp.push_back(xb.col(k));
      }
  }
  Eigen::Matrix3Xd T3(3, static_cast<Eigen::Index>(tp.size())), B3(3, static_cast<Eigen::Index>(bp.size()));
  for (std::size_t i = 0; i < tp.size(); ++i) {
    T3.col(static_cast<Eigen::Index>(i)) = tp[i];
    B3.col(static_cast<Eigen::Index>(i)) = bp[i];
  }
  return register_points(T3, B3).T;
}

TrackerNoise scaled(TrackerNoise n, double s) {
  for (double* v : {&n.a_mm, &n.b_mm_per_m, &n.transverse_a_mm, &n.transverse_b_mm_per_m, &n.radial_a_mm,
                    &n.radial_b_mm_per_m})
    *v *= s;
  return n;
}

// The whitened point Jacobian [left rotation, translation of base-to-tracker, free errors] and the
// residuals of every observed point at the start (the nominal machine with in->e0 = 0).
void start_jacobian(const DescribedModel& m, const detail::DescribedBundleInput& in, Eigen::MatrixXd* J, Eigen::VectorXd* r) {
  const Eigen::Index nf = static_cast<Eigen::Index>(in.free.size());
  std::vector<Eigen::MatrixXd> Js;
  std::vector<Vec3> rs;
  DescribedData data = m.make_data();
  const Mat3 R = in.base_to_tracker0.linear();
  const Vec3 t = in.base_to_tracker0.translation();
  const Description& d = m.description();
  for (const detail::DescribedBundleConfig& c : in.configs) {
    Eigen::VectorXd q = c.q0;
    if (!m.fk(c.actuators, q, data).converged) continue;
    const DescribedErrorJacobian Je = described_error_jacobian(m, q, data);
    for (const Eigen::Matrix3Xd& rep : c.repeats)
      for (Eigen::Index k = 0; k < rep.cols(); ++k) {
        if (!rep.col(k).allFinite()) continue;
        const Vec3 xb = data.oMl[d.tool_link] * d.reflectors[static_cast<std::size_t>(k)];
        const Mat3 W = in.noise.whitening(rep.col(k));
        Eigen::MatrixXd Jk(3, 6 + nf);
        Jk.leftCols(3) = -W * skew<double>(R * xb);
        Jk.middleCols(3, 3) = W;
        for (Eigen::Index i = 0; i < nf; ++i) Jk.col(6 + i) = W * R * Je.points.block(3 * k, in.free[static_cast<std::size_t>(i)], 3, 1);
        Js.push_back(Jk);
        rs.push_back(W * (R * xb + t - rep.col(k)));
      }
  }
  J->resize(3 * static_cast<Eigen::Index>(Js.size()), 6 + nf);
  r->resize(J->rows());
  for (std::size_t i = 0; i < Js.size(); ++i) {
    J->middleRows(3 * static_cast<Eigen::Index>(i), 3) = Js[i];
    r->segment(3 * static_cast<Eigen::Index>(i), 3) = rs[i];
  }
}

// The gauge rows (pdcal/described_identification.hpp): the null space of J, each null vector's
// error part n_e giving the row (S^2 n_e)^T, S the errors' scale (1 per mm, kDescribedRotScale per rad).
Eigen::MatrixXd gauge_rows(const Eigen::MatrixXd& J, const std::vector<DescribedError>& errors, const std::vector<int>& free) {
  Eigen::VectorXd s = J.colwise().norm().transpose();
  for (Eigen::Index i = 0; i < s.size(); ++i)
    if (!(s[i] > 0)) s[i] = 1;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(J * s.cwiseInverse().asDiagonal(), Eigen::ComputeFullV);
  const Eigen::VectorXd& sv = svd.singularValues();
  int rank = 0;
  while (rank < sv.size() && sv[rank] > 1e-9 * sv[0]) ++rank;
  const Eigen::Index nf = static_cast<Eigen::Index>(free.size()), g = J.cols() - rank;
  Eigen::MatrixXd G(g, nf);
  for (Eigen::Index k = 0; k < g; ++k) {
    const Eigen::VectorXd n = s.cwiseInverse().asDiagonal() * svd.matrixV().col(rank + k);  // unscaled null vector
    for (Eigen::Index i = 0; i < nf; ++i) {
      const double S = errors[static_cast<std::size_t>(free[static_cast<std::size_t>(i)])].angular ? kDescribedRotScale : 1.0;
      G(k, i) = S * S * n[6 + i];
    }
  }
  if (g > 0) {  // orthonormal rows
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(G.transpose());
    G = (qr.householderQ() * Eigen::MatrixXd::Identity(nf, g)).transpose();
  }
  return G;
}

// The gauge, then one Gauss-Newton step from zero errors and the registration: the linear start.
void linear_start(const DescribedModel& m, detail::DescribedBundleInput* in) {
  const Eigen::Index nf = static_cast<Eigen::Index>(in->free.size());
  Eigen::MatrixXd J;
  Eigen::VectorXd r;
  start_jacobian(m, *in, &J, &r);
  in->gauge = gauge_rows(J, described_errors(m.description()), in->free);
  const Eigen::Index g = in->gauge.rows();
  Eigen::MatrixXd A(J.rows() + g, J.cols());
  Eigen::VectorXd b(J.rows() + g);
  A << J, Eigen::MatrixXd::Zero(g, 6), detail::kGaugeWeight * in->gauge;
  b << r, Eigen::VectorXd::Zero(g);
  const Eigen::VectorXd step = -detail::least_squares(A, b, nullptr);
  if (!step.allFinite()) return;  // the bundle starts from the registration
  const Mat3 R = in->base_to_tracker0.linear();
  in->base_to_tracker0.linear() = so3_exp(step.head<3>()) * R;
  in->base_to_tracker0.translation() += step.segment<3>(3);
  for (Eigen::Index i = 0; i < nf; ++i) in->e0[in->free[static_cast<std::size_t>(i)]] += step[6 + i];
}

// Solve; with rejection, the robust solve's points beyond the threshold are removed and it is solved again.
detail::DescribedBundleOutput solve_rejecting(detail::DescribedBundleInput* in, const DescribedIdentifyOptions& o,
                                              const std::vector<Config>& cs, DescribedIdentifyReport* rep) {
  detail::DescribedBundleOutput out = detail::run_described_bundle(*in);
  const double thr = outlier_threshold(o.outlier_p);
  for (int round = 0; o.reject_outliers && round < 2; ++round) {
    double worst = 0;
    for (const auto& c : out.normalised)
      for (const auto& r : c) worst = std::max(worst, r.array().isNaN().select(0, r).maxCoeff());
    if (worst <= thr) break;
    detail::DescribedBundleInput robust = *in;
    robust.robust_loss = "cauchy";
    robust.robust_scale = 3.0;
    robust.e0 = out.e;
    robust.base_to_tracker0 = out.base_to_tracker;
    robust.compute_covariance = false;
    const detail::DescribedBundleOutput ro = detail::run_described_bundle(robust);
    for (std::size_t j = 0; j < in->configs.size(); ++j)
      for (std::size_t r = 0; r < in->configs[j].repeats.size(); ++r)
        for (Eigen::Index k = 0; k < in->configs[j].repeats[r].cols(); ++k)
          if (ro.normalised[j][r][k] > thr) {
            in->configs[j].repeats[r].col(k).setConstant(std::nan(""));
            char buf[160];
            std::snprintf(buf, sizeof buf, "identify config %d repeat %d reflector %d (%.1f sigmas, line %d)", cs[j].config,
                          cs[j].repeat_ids[r], static_cast<int>(k) + 1, ro.normalised[j][r][k], cs[j].lines[r]);
            rep->outliers.push_back(buf);
          }
    in->e0 = ro.e;
    in->base_to_tracker0 = ro.base_to_tracker;
    out = detail::run_described_bundle(*in);
  }
  return out;
}

// Reached (measured, in the calibration's base frame) against what `m` predicts at the readings.
DescribedErrorStats verification(const DescribedModel& m, const std::vector<Config>& cs, const std::string& set,
                                 const Eigen::Isometry3d& tracker_to_base) {
  const Description& d = m.description();
  const Eigen::Index K = static_cast<Eigen::Index>(d.reflectors.size());
  Eigen::Matrix3Xd layout(3, K);
  for (Eigen::Index k = 0; k < K; ++k) layout.col(k) = d.reflectors[static_cast<std::size_t>(k)];
  DescribedData data = m.make_data();
  std::vector<double> dp, dom;
  for (const Config& c : cs) {
    if (c.set != set) continue;
    Eigen::VectorXd q;
    Eigen::Matrix3Xd xb;
    if (!reflectors_at(m, c, data, &q, &xb)) throw Error("identify: " + c.name() + ": the identified machine's FK fails there");
    const Eigen::Matrix3Xd y = tracker_to_base * mean_points(c);
    if (!y.allFinite()) continue;
    if (K >= 3) {
      const Eigen::Isometry3d T = register_points(layout, y).T;
      Vec6 x;
      x << T.translation(), euler_xyz<double>(T.linear());
      Eigen::VectorXd reached(d.commanded.size()), predicted(d.commanded.size());
      const Vec6 xp = m.tool_pose(data);
      for (std::size_t i = 0; i < d.commanded.size(); ++i) {
        reached[static_cast<Eigen::Index>(i)] = x[d.commanded[i]];
        predicted[static_cast<Eigen::Index>(i)] = xp[d.commanded[i]];
      }
      double p = 0, o = 0;
      described_pose_error(d, reached, predicted, &p, &o);
      dp.push_back(p);
      dom.push_back(o);
    } else {
      dp.push_back((y.col(0) - xb.col(0)).norm());
      dom.push_back(0);
    }
  }
  return described_error_stats(dp, dom);
}

// The mean over the verify configurations of E|dp| of the covariance's prediction (mm).
double predicted_verify(const DescribedModel& m, const std::vector<Config>& cs, const std::vector<int>& free,
                        const detail::DescribedBundleOutput& out) {
  if (out.joint_covariance.size() == 0) return 0;
  const Description& d = m.description();
  DescribedData data = m.make_data();
  const Mat3 R = out.base_to_tracker.linear();
  const Eigen::Index nf = static_cast<Eigen::Index>(free.size());
  std::vector<int> rows;
  for (int c : d.commanded)
    if (c < 3) rows.push_back(c);
  double sum = 0;
  int n = 0;
  for (const Config& c : cs) {
    if (c.set != "verify") continue;
    Eigen::VectorXd q = c.q0;
    if (!m.fk(c.actuators, q, data).converged) continue;
    const DescribedErrorJacobian J = described_error_jacobian(m, q, data);
    const bool origin = d.reflectors.size() >= 3;  // else the calibrated point is the reflector
    const Vec3 y0 = origin ? data.oMl[d.tool_link].translation() : Vec3(data.oMl[d.tool_link] * d.reflectors[0]);
    Eigen::MatrixXd G(3, nf + 6);
    for (Eigen::Index i = 0; i < nf; ++i)
      G.col(i) = origin ? J.tool.block(0, free[static_cast<std::size_t>(i)], 3, 1) : J.points.block(0, free[static_cast<std::size_t>(i)], 3, 1);
    G.middleCols(nf, 3) = -R.transpose() * skew<double>(R * y0);
    G.rightCols(3) = R.transpose();
    const Eigen::MatrixXd C = G * out.joint_covariance * G.transpose();
    Mat3 Cs = Mat3::Zero();
    for (std::size_t a = 0; a < rows.size(); ++a)
      for (std::size_t b = 0; b < rows.size(); ++b)
        Cs(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) = C(rows[a], rows[b]);
    sum += detail::expected_norm(Cs);
    ++n;
  }
  return n ? sum / n : 0;
}

// The errors solved for: the set's identifiable ones at the identify configurations, those a prior
// holds, and the gauge's (pdcal/described_identification.hpp); the rest are held (rep->redundant).
std::vector<int> free_errors(const DescribedModel& model, const std::vector<Config>& cs, const DescribedIdentifyOptions& o,
                             DescribedIdentifyReport* rep) {
  const std::vector<std::string> names = described_error_names(model.description());
  // the identifiable errors of the set at the identify configurations
  DescribedIdentifiabilityOptions io;
  io.error_set = o.error_set;
  io.prior_sigma = o.prior_sigma;
  std::vector<Eigen::VectorXd> targets;
  for (const Config& c : cs)
    if (c.set == "identify") targets.push_back(c.target);
  io.poses.resize(static_cast<Eigen::Index>(targets.size()), model.num_commanded());
  for (std::size_t i = 0; i < targets.size(); ++i) io.poses.row(static_cast<Eigen::Index>(i)) = targets[i].transpose();
  const DescribedIdentifiability ident = described_identifiability(model, io);
  std::vector<std::string> free_names = ident.identifiable;
  for (const auto& [name, sigma] : ident.held_by_prior) free_names.push_back(name);
  for (const DescribedRedundancy& r : ident.redundant) {
    // a redundancy with the tracker's pose is the gauge (a rigid motion of the base): solved for,
    // with the minimum-norm gauge rows; the others are held
    bool gauge = false;
    for (const DescribedDependency& dep : r.depends_on) gauge = gauge || dep.name.rfind("tracker.", 0) == 0;
    if (gauge && !r.zero_column)
      free_names.push_back(r.name);
    else
      rep->redundant.push_back(r.name);
  }
  for (const std::string& b : ident.breaks_closure) rep->redundant.push_back(b);
  std::vector<int> free;
  for (std::size_t i = 0; i < names.size(); ++i)
    if (std::find(free_names.begin(), free_names.end(), names[i]) != free_names.end()) free.push_back(static_cast<int>(i));
  return free;
}

// The calibration of a solution: errors, flags, covariances, residuals, the noise used.
DescribedCalibration solution(const Description& d, const detail::DescribedBundleInput& in,
                              const detail::DescribedBundleOutput& out, const DescribedIdentifyOptions& o,
                              const DescribedIdentifyReport& rep) {
  const std::vector<std::string> names = described_error_names(d);
  DescribedCalibration c;
  c.mechanism = description_fingerprint(d);
  c.error_set = o.error_set.empty() ? "full" : o.error_set;
  c.error_names = names;
  c.errors = out.e;
  c.identified.assign(names.size(), 0);
  for (int f : in.free) c.identified[static_cast<std::size_t>(f)] = 1;
  c.stddev = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(names.size()));
  c.tracker_to_base = out.base_to_tracker.inverse();
  const Eigen::Index nf = static_cast<Eigen::Index>(in.free.size());
  if (out.joint_covariance.size() > 0) {
    c.covariance = out.joint_covariance.topLeftCorner(nf, nf);
    for (Eigen::Index i = 0; i < nf; ++i) c.stddev[in.free[static_cast<std::size_t>(i)]] = std::sqrt(std::max(0.0, c.covariance(i, i)));
    const Eigen::Matrix<double, 6, 6> P = out.joint_covariance.bottomRightCorner(6, 6);
    c.tracker_covariance << P.bottomRightCorner<3, 3>(), P.bottomLeftCorner<3, 3>(), P.topRightCorner<3, 3>(),
        P.topLeftCorner<3, 3>();
  } else if (o.compute_covariance) {
    c.warnings.push_back(out.covariance_failure);
  }
  c.noise_model_json = tracker_noise_json(in.noise);
  c.rms_point_residual_mm = out.rms_mm;
  c.n_points = out.n_points;
  c.n_rejected_points = static_cast<int>(rep.outliers.size());
  c.iterations = out.iterations;
  c.converged = out.converged;
  if (!out.converged) c.warnings.push_back("the bundle stopped before convergence (" + out.termination + ")");
  return c;
}

}  // namespace

DescribedCalibration identify_described(const DescribedModel& model, const DescribedMeasurementTable& table,
                                        const DescribedIdentifyOptions& o, DescribedIdentifyReport* report) {
  const auto t0 = std::chrono::steady_clock::now();
  const Description& d = model.description();
  validate_tracker_noise(o.noise, "identify: tracker noise");
  DescribedIdentifyReport rep;
  DescribedCalibration drift;  // the drift's fields
  const std::vector<Config> cs = group(model, without_drift(table, o.drift, o.noise, &drift));
  const std::vector<std::string> names = described_error_names(d);
  detail::DescribedBundleInput in;
  in.nominal = &model;
  in.free = free_errors(model, cs, o, &rep);
  in.e0 = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(names.size()));
  in.prior_sigma = o.prior_sigma;
  in.noise = o.noise;
  in.max_iterations = o.max_iterations;
  in.threads = o.threads;
  in.compute_covariance = o.compute_covariance;
  for (const Config& c : cs)
    if (c.set == "identify") in.configs.push_back({c.config, c.actuators, c.q0, c.repeats, c.repeat_ids, c.lines});
  const Eigen::Isometry3d registration = register_start(model, cs);  // the nominal machine's frame: "before"
  in.base_to_tracker0 = registration.inverse();
  linear_start(model, &in);
  detail::DescribedBundleOutput out = solve_rejecting(&in, o, cs, &rep);
  const double unknowns = static_cast<double>(in.free.size()) + 6;
  rep.redundancy = 3.0 * out.n_points + out.n_prior - unknowns;
  rep.variance_factor = rep.redundancy > 0 ? 2 * out.final_cost / rep.redundancy : 1;
  for (int it = 0; o.estimate_noise && rep.redundancy > 0 && it < 3; ++it) {
    const double vf = 2 * out.final_cost / rep.redundancy;
    if (std::abs(vf - 1) < 0.005) break;
    rep.noise_scale *= std::sqrt(vf);
    in.noise = scaled(o.noise, rep.noise_scale);
    in.e0 = out.e;
    in.base_to_tracker0 = out.base_to_tracker;
    out = detail::run_described_bundle(in);
  }
  DescribedCalibration c = solution(d, in, out, o, rep);
  c.drift_estimated = drift.drift_estimated;
  c.drift_translation_mm_per_h = drift.drift_translation_mm_per_h;
  c.drift_rotation_rad_per_h = drift.drift_rotation_rad_per_h;
  c.drift_max_displacement_mm = drift.drift_max_displacement_mm;
  c.drift_warning = drift.drift_warning;
  if (c.drift_warning) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "the tracker drifted %.4f mm over the campaign (removed before identifying)",
                  c.drift_max_displacement_mm);
    c.warnings.push_back(buf);
  }
  const DescribedModel identified(apply_described_errors(d, out.e));
  c.identify_before = verification(model, cs, "identify", registration);
  c.identify_after = verification(identified, cs, "identify", c.tracker_to_base);
  c.verify_before = verification(model, cs, "verify", registration);
  c.verify_after = verification(identified, cs, "verify", c.tracker_to_base);
  c.predicted_verify_position_mm = predicted_verify(identified, cs, in.free, out);
  c.input_sha256 = sha256_hex(format_described_measurements(d, table));
  nlohmann::ordered_json opt;
  opt["error_set"] = c.error_set;
  opt["estimate_noise"] = o.estimate_noise;
  opt["reject_outliers"] = o.reject_outliers;
  opt["outlier_p"] = o.outlier_p;
  opt["prior"] = o.prior_source;
  opt["noise_datasheet"] = nlohmann::ordered_json::parse(tracker_noise_json(o.noise));
  c.options_json = opt.dump();
  rep.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (report) *report = rep;
  return c;
}

std::string described_identify_summary(const DescribedCalibration& c, const DescribedIdentifyReport& r) {
  std::ostringstream s;
  char buf[400];
  const std::vector<std::string> ids = c.identified_names();
  std::snprintf(buf, sizeof buf, "identified %zu errors of %s's set %s (%zu held: not identifiable from these data)\n",
                ids.size(), c.mechanism.name.c_str(), c.error_set.c_str(), r.redundant.size());
  s << buf;
  std::snprintf(buf, sizeof buf, "bundle: %d iterations, %s; %d points, RMS residual %.4f mm, %zu rejected as outliers\n",
                c.iterations, c.converged ? "converged" : "NOT converged", c.n_points, c.rms_point_residual_mm,
                r.outliers.size());
  s << buf;
  std::snprintf(buf, sizeof buf, "tracker noise: the datasheet's variance factor %.2f on %.0f dof; the model used is the datasheet x %.3f\n",
                r.variance_factor, r.redundancy, r.noise_scale);
  s << buf;
  for (const auto& [label, st] : {std::make_pair("identify", std::make_pair(c.identify_before, c.identify_after)),
                                  std::make_pair("verify", std::make_pair(c.verify_before, c.verify_after))}) {
    if (st.first.n == 0) continue;
    std::snprintf(buf, sizeof buf, "%s set (%d): mean position error %.4f mm before, %.4f mm after (max %.4f); orientation %.4f -> %.4f deg\n",
                  label, st.first.n, st.first.mean_position_mm, st.second.mean_position_mm, st.second.max_position_mm,
                  st.first.mean_orientation_deg, st.second.mean_orientation_deg);
    s << buf;
  }
  if (c.predicted_verify_position_mm > 0) {
    std::snprintf(buf, sizeof buf, "predicted mean position error of the identified model on the verify set: %.4f mm\n",
                  c.predicted_verify_position_mm);
    s << buf;
  }
  for (const std::string& w : c.warnings) s << "warning: " << w << "\n";
  return s.str();
}

}  // namespace pdcal

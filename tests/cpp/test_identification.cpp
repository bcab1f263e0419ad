// Tests of the identification: the three methods on noise-free simulated data (recovering the
// machine to 1e-5), on the shared tracker-sim-A campaign (predicting the true tool poses of its
// verification set to the accuracy the noise allows), the point Jacobian against finite
// differences, the covariance, the calibration file, bad input and the CLI.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <tuple>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "app/commands_identify.hpp"
#include "calib/bundle.hpp"
#include "calib/covariance.hpp"
#include "core/sha256.hpp"
#include "pdcal/identifiability.hpp"
#include "pdcal/identification.hpp"
#include "test_util.hpp"

using namespace pdcal;

namespace {

const std::string kDataDir = PDCAL_SOURCE_DIR "/data/tracker-sim-A";

struct TruePose {
  std::string set;
  int config = 0;
  Vec3 P = Vec3::Zero();
  Mat3 R = Mat3::Identity();
};

struct Sim {
  MeasurementTable table;
  ErrorVector e = ErrorVector::Zero();
  Eigen::Isometry3d tracker_to_base = Eigen::Isometry3d::Identity();
  std::vector<TruePose> truth;
};

Eigen::Isometry3d test_tracker_pose() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rot_xyz(0.3, -0.2, 2.4);
  T.translation() = Vec3(2500, -1800, 900);
  return T;
}

// A virtual campaign: commands = nominal IK of grid poses, FK of the machine with errors e,
// reflector points seen from the tracker, point noise sigma (0: none).
Sim simulate(unsigned seed, int nid, int nver, double sigma, int repeats, const ErrorVector& e) {
  const Mechanism m;
  Sim s;
  s.e = e;
  s.tracker_to_base = test_tracker_pose();
  s.table.source = "sim";
  const MatrixXdR poses = random_grid_poses(m, nid + nver, seed);
  const Kinematics nom(m, ErrorVector::Zero());
  const Kinematics truth(m, e);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  const Mat3 L = m.nominal().reflectors;
  for (int i = 0; i < nid + nver; ++i) {
    const Vec5 target = poses.row(i).transpose();
    const IkSolution ik = nom.ik(target);
    Vec6 start;
    start << target, ik.gamma;
    const Vec6 X = truth.fk(ik.q, &start).X;
    const Vec6 tp = truth.tool_pose(X);
    TruePose t;
    t.set = i < nid ? "identify" : "verify";
    t.config = i < nid ? i : i - nid;
    t.P = tp.head<3>();
    t.R = rot_xyz(tp[3], tp[4], tp[5]);
    s.truth.push_back(t);
    for (int r = 0; r < repeats; ++r) {
      MeasurementRow row;
      row.set = t.set;
      row.config = t.config;
      row.repeat = r;
      row.target = target;
      row.q = ik.q;
      for (int k = 0; k < 3; ++k) {
        Vec3 pt = s.tracker_to_base.inverse() * (t.P + t.R * L.col(k));
        if (sigma > 0) pt += sigma * Vec3(nd(rng), nd(rng), nd(rng));
        row.points.col(k) = pt;
      }
      s.table.rows.push_back(row);
    }
  }
  return s;
}

// Predicted tool poses of a calibration mapped into the truth's base frame {O1'} through the
// tracker frame (the physical frame both share): D = T_true * T_cal^-1.
struct Compare {
  double mean_position = 0, max_position = 0, mean_alpha_beta_deg = 0, max_alpha_beta_deg = 0;
};
Compare compare_with_truth(const Calibration& cal, const MeasurementTable& table, const std::vector<TruePose>& truth,
                           const Eigen::Isometry3d& true_tracker_to_base, const std::string& set) {
  const Mechanism m;
  KinematicsOptions ko;
  ko.model = cal.model;
  ko.check_limits = false;
  const Kinematics k(m, cal.errors, ko);
  const Eigen::Isometry3d D = true_tracker_to_base * cal.tracker_to_base.inverse();
  Compare c;
  int n = 0;
  for (const TruePose& t : truth) {
    if (t.set != set) continue;
    const MeasurementRow* row = nullptr;
    for (const auto& r : table.rows)
      if (r.set == t.set && r.config == t.config) row = &r;
    EXPECT_NE(row, nullptr);
    if (!row) continue;
    Vec6 start;
    start << row->target, 0.0;
    const Vec6 tp = k.tool_pose(k.fk(row->q, &start).X);
    const Vec3 P = D * tp.head<3>();
    const Mat3 R = D.linear() * rot_xyz(tp[3], tp[4], tp[5]);
    const double dp = (P - t.P).norm();
    const Vec3 de = euler_xyz<double>(R) - euler_xyz<double>(t.R);
    const double dab = de.head<2>().norm() / kDeg;
    c.mean_position += dp;
    c.mean_alpha_beta_deg += dab;
    c.max_position = std::max(c.max_position, dp);
    c.max_alpha_beta_deg = std::max(c.max_alpha_beta_deg, dab);
    ++n;
  }
  EXPECT_GT(n, 0);
  c.mean_position /= std::max(1, n);
  c.mean_alpha_beta_deg /= std::max(1, n);
  return c;
}

// The same, with D estimated instead: the rigid transform that best maps the predicted tool
// positions of the identification set onto their true positions (SVD). Only the shape of the
// tool poses is observable without the tracker pose; this compares that shape.
Compare compare_with_truth_fitted(const Calibration& cal, const MeasurementTable& table,
                                  const std::vector<TruePose>& truth, const std::string& set) {
  const Mechanism m;
  KinematicsOptions ko;
  ko.model = cal.model;
  ko.check_limits = false;
  const Kinematics k(m, cal.errors, ko);
  auto predict = [&](const TruePose& t, Vec3* P, Mat3* R) {
    for (const auto& r : table.rows)
      if (r.set == t.set && r.config == t.config) {
        Vec6 start;
        start << r.target, 0.0;
        const Vec6 tp = k.tool_pose(k.fk(r.q, &start).X);
        *P = tp.head<3>();
        *R = rot_xyz(tp[3], tp[4], tp[5]);
        return;
      }
  };
  std::vector<Vec3> a, b;
  for (const TruePose& t : truth)
    if (t.set == "identify") {
      Vec3 P = Vec3::Zero();
      Mat3 R = Mat3::Identity();
      predict(t, &P, &R);
      a.push_back(P);
      b.push_back(t.P);
    }
  Eigen::Matrix3Xd A(3, a.size()), B(3, b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    A.col(static_cast<Eigen::Index>(i)) = a[i];
    B.col(static_cast<Eigen::Index>(i)) = b[i];
  }
  const Eigen::Isometry3d D = register_points(A, B).T;
  Compare c;
  int n = 0;
  for (const TruePose& t : truth) {
    if (t.set != set) continue;
    Vec3 P = Vec3::Zero();
    Mat3 R = Mat3::Identity();
    predict(t, &P, &R);
    const double dp = (D * P - t.P).norm();
    const Vec3 de = euler_xyz<double>(Mat3(D.linear() * R)) - euler_xyz<double>(t.R);
    const double dab = de.head<2>().norm() / kDeg;
    c.mean_position += dp;
    c.mean_alpha_beta_deg += dab;
    c.max_position = std::max(c.max_position, dp);
    c.max_alpha_beta_deg = std::max(c.max_alpha_beta_deg, dab);
    ++n;
  }
  c.mean_position /= std::max(1, n);
  c.mean_alpha_beta_deg /= std::max(1, n);
  return c;
}

std::vector<TruePose> read_truth(const std::string& path, Eigen::Isometry3d* T) {
  const auto j = nlohmann::json::parse(read_file(path));
  std::vector<TruePose> out;
  for (const auto& p : j["poses"]) {
    TruePose t;
    t.set = p["set"].get<std::string>();
    t.config = p["config"].get<int>();
    for (int k = 0; k < 3; ++k) t.P[k] = p["tool_position_mm"][k].get<double>();
    const auto& eu = p["tool_euler_xyz_deg"];
    t.R = rot_xyz(eu[0].get<double>() * kDeg, eu[1].get<double>() * kDeg, eu[2].get<double>() * kDeg);
    out.push_back(t);
  }
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = j["tracker_pose_in_base"][r][c].get<double>();
  T->matrix() = M;
  return out;
}

const MeasurementTable& shared_table() {
  static const MeasurementTable t = read_measurements(kDataDir + "/measurements.csv");
  return t;
}

// The campaigns of this file (tracker-sim-A and simulate() above) have isotropic point noise.
IdentifyOptions opts(IdentifyMethod method) {
  IdentifyOptions o;
  o.method = method;
  o.noise.kind = NoiseModelKind::Isotropic;
  return o;
}

// The paper's parameter set: for campaigns simulated from the paper-model machine, whose
// x0, z0, tx, tz, c0 act through Eq. (16) and only that set recovers exactly.
IdentifyOptions paper_fit(IdentifyMethod method) {
  IdentifyOptions o = opts(method);
  o.fit = ParameterSet::Paper;
  return o;
}

}  // namespace

TEST(Identification, Sha256KnownVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(Identification, MethodNames) {
  for (auto m : {IdentifyMethod::PaperLinear, IdentifyMethod::Linear, IdentifyMethod::Bundle})
    EXPECT_EQ(identify_method_from_string(to_string(m)), m);
  EXPECT_THROW(identify_method_from_string("ceres"), Error);
}

TEST(Identification, PaperLinearIdentifiesThePaperSet) {
  const Calibration cal = identify(Mechanism(), shared_table(), opts(IdentifyMethod::PaperLinear));
  EXPECT_EQ(cal.identified_indices.size(), 35u);
  EXPECT_EQ(cal.rank, 35);
  const std::vector<std::string> expected = {"b1y", "b2y", "l2", "l3", "b3y", "l6", "l7", "ty", "y0"};
  EXPECT_EQ(cal.fixed_names(), expected);
  // Registration residual: the machine's errors, well above the noise but below 1 mm.
  EXPECT_GT(cal.registration_rms_mm, 0.05);
  EXPECT_LT(cal.registration_rms_mm, 1.0);
}

TEST(Identification, PointJacobianMatchesFiniteDifferences) {
  const Mechanism m;
  const ErrorVector e = random_errors(3);
  const Vec5 target = (Vec5() << 40, 520, 470, 2 * kDeg, -3 * kDeg).finished();
  const Kinematics nom(m, ErrorVector::Zero());
  const Vec5 q = nom.ik(target).q;
  const Kinematics kin(m, e);
  const Vec6 X = kin.fk(q).X;
  const ExactSensitivity s = exact_sensitivity(m.nominal(), e, X, q, StructuralModel::Paper);
  const Eigen::Isometry3d Tbt = test_tracker_pose().inverse();
  const auto J = detail::point_jacobian(s, m.nominal().reflectors, Tbt);
  auto points = [&](const ErrorVector& ee, const Eigen::Isometry3d& T) {
    const Kinematics k(m, ee);
    const Vec6 Xe = k.fk(q, &X).X;
    Vec3 P;
    Mat3 R;
    tool_pose_in_base(k.geometry(), Xe.data(), &P, &R);
    Eigen::Matrix<double, 9, 1> v;
    for (int r = 0; r < 3; ++r) v.segment<3>(3 * r) = T * (P + R * m.nominal().reflectors.col(r));
    return v;
  };
  const double h = 1e-6;
  // Errors: the 44 columns after the pose block.
  const Eigen::MatrixXd Je = pdcal_test::numeric_jacobian(
      [&](const Eigen::VectorXd& x) { return points(ErrorVector(x), Tbt); }, Eigen::VectorXd(e), h);
  // Pose: a left perturbation so3_exp(w) of the rotation (the translation is not rotated),
  // then the translation.
  const Eigen::MatrixXd Jt = pdcal_test::numeric_jacobian(
      [&](const Eigen::VectorXd& x) {
        Eigen::Isometry3d T = Tbt;
        T.linear() = so3_exp(Vec3(x.head<3>())) * Tbt.linear();
        T.translation() += x.tail<3>();
        return points(e, T);
      },
      Eigen::VectorXd::Zero(6), h);
  double worst = 0;
  for (int c = 0; c < kNumErrors; ++c)
    worst = std::max(worst, (Je.col(c) - J.col(6 + c)).norm() / std::max(1.0, Je.col(c).norm()));
  for (int c = 0; c < 6; ++c) worst = std::max(worst, (Jt.col(c) - J.col(c)).norm() / std::max(1.0, Jt.col(c).norm()));
  EXPECT_LT(worst, 1e-6);
}

TEST(Identification, NoiseFreeRecoversTheMachine) {
  const ErrorVector e = random_errors(21);
  const Sim s = simulate(5, 30, 20, 0.0, 1, e);
  for (auto method : {IdentifyMethod::Linear, IdentifyMethod::Bundle}) {
    const Calibration cal = identify(Mechanism(), s.table, paper_fit(method));
    const Compare v = compare_with_truth(cal, s.table, s.truth, s.tracker_to_base, "verify");
    SCOPED_TRACE(to_string(method));
    std::printf("[ %s noise-free ] verify vs truth: mean %.3g mm (max %.3g), alpha/beta mean %.3g deg (max %.3g), "
                "%d iterations, %.1f ms\n",
                to_string(method).c_str(), v.mean_position, v.max_position, v.mean_alpha_beta_deg,
                v.max_alpha_beta_deg, cal.summary.iterations, cal.summary.time_s * 1e3);
    EXPECT_LE(v.mean_position, 1e-5);
    EXPECT_LE(v.mean_alpha_beta_deg, 1e-5);
    EXPECT_LE(error_stats(cal.after, "verify").mean_position_mm, 1e-5);
    EXPECT_LE(error_stats(cal.after, "verify").mean_alpha_beta_deg, 1e-5);
    EXPECT_GT(error_stats(cal.before, "verify").mean_position_mm, 0.1);
    EXPECT_TRUE(cal.summary.converged) << cal.summary.termination;
  }
  // The paper's one-step method on the paper's linear model: good, not exact.
  const Calibration pl = identify(Mechanism(), s.table, opts(IdentifyMethod::PaperLinear));
  const Compare v = compare_with_truth(pl, s.table, s.truth, s.tracker_to_base, "verify");
  std::printf("[ paper-linear noise-free ] verify vs truth: mean %.3g mm, alpha/beta %.3g deg\n", v.mean_position,
              v.mean_alpha_beta_deg);
  EXPECT_LT(v.mean_position, 0.05);
  EXPECT_GT(v.mean_position, 1e-5);
}

TEST(Identification, NoiseFreeJointAxesModel) {
  const ErrorVector e = random_errors(8);
  Sim s;
  {
    // joint-axes truth: simulate with that model
    const Mechanism m;
    s = simulate(9, 30, 10, 0.0, 1, ErrorVector::Zero());
    KinematicsOptions ko;
    ko.model = StructuralModel::JointAxes;
    const Kinematics truth(m, e, ko);
    const Mat3 L = m.nominal().reflectors;
    for (auto& row : s.table.rows) {
      Vec6 start;
      start << row.target, 0.0;
      const Vec6 tp = truth.tool_pose(truth.fk(row.q, &start).X);
      const Mat3 R = rot_xyz(tp[3], tp[4], tp[5]);
      for (int k = 0; k < 3; ++k) row.points.col(k) = s.tracker_to_base.inverse() * (tp.head<3>() + R * L.col(k));
      for (auto& t : s.truth)
        if (t.set == row.set && t.config == row.config) {
          t.P = tp.head<3>();
          t.R = R;
        }
    }
  }
  IdentifyOptions o = opts(IdentifyMethod::Bundle);
  o.model = StructuralModel::JointAxes;
  const Calibration cal = identify(Mechanism(), s.table, o);
  const Compare v = compare_with_truth(cal, s.table, s.truth, s.tracker_to_base, "verify");
  EXPECT_LE(v.mean_position, 1e-5);
  EXPECT_LE(v.mean_alpha_beta_deg, 1e-5);
}

TEST(Identification, TrackerSimAPredictsTheTruth) {
  Eigen::Isometry3d T_true;
  const std::vector<TruePose> truth = read_truth(kDataDir + "/truth.json", &T_true);
  const MeasurementTable& t = shared_table();
  for (auto method : {IdentifyMethod::PaperLinear, IdentifyMethod::Linear, IdentifyMethod::Bundle}) {
    // data/tracker-sim-A is a paper-model machine: the paper's parameter set (the default
    // physical one reaches 0.0064 deg here, see docs/models.md).
    const Calibration cal = identify(Mechanism(), t, paper_fit(method));
    SCOPED_TRACE(to_string(method));
    const Compare v = compare_with_truth(cal, t, truth, T_true, "verify");
    const ErrorStats before = error_stats(cal.before, "verify");
    std::printf("[ %s ] verify vs truth: mean %.5f mm (max %.5f), alpha/beta mean %.5f deg (max %.5f); before %.4f mm "
                "%.4f deg; after vs measured %.5f mm %.5f deg; rms point residual %.4f mm; %d it, %s\n",
                to_string(method).c_str(), v.mean_position, v.max_position, v.mean_alpha_beta_deg, v.max_alpha_beta_deg,
                before.mean_position_mm, before.mean_alpha_beta_deg, error_stats(cal.after, "verify").mean_position_mm,
                error_stats(cal.after, "verify").mean_alpha_beta_deg, cal.rms_point_residual_mm, cal.summary.iterations,
                cal.summary.termination.c_str());
    // Bounds: see the report. The verification poses are predicted from 35 errors fitted to 90
    // point triplets with 16.5 um noise; the prediction's own error (from the covariance) is
    // ~4-6 um; the paper reaches 0.015 mm / 0.019 deg with its pose-level noise.
    const Compare f = compare_with_truth_fitted(cal, t, truth, "verify");
    const ErrorStats pred = error_stats(cal.predicted_sd, "verify");
    std::printf("[ %s ] covariance-predicted sd of the verification poses: mean %.5f mm, alpha/beta %.5f deg\n",
                to_string(method).c_str(), pred.mean_position_mm, pred.mean_alpha_beta_deg);
    std::printf("[ %s ] verify vs truth, frame fitted on the identification set: mean %.5f mm, alpha/beta %.5f deg\n",
                to_string(method).c_str(), f.mean_position, f.mean_alpha_beta_deg);
    if (method == IdentifyMethod::PaperLinear) {
      EXPECT_LT(v.mean_position, 0.02);
    } else {
      // The covariance predicts the verification accuracy: the true errors are within a factor
      // of 2 of the propagated standard deviations (for a 3-D Gaussian E|dp| = 0.92 sqrt(trace)),
      // and at most 10 um / 0.006 deg, below the paper's 0.015 mm / 0.019 deg.
      for (const Compare& x : {v, f}) {
        EXPECT_LT(x.mean_position, 0.010);
        EXPECT_LT(x.mean_alpha_beta_deg, 0.006);
        EXPECT_LT(x.mean_position, 2.0 * pred.mean_position_mm);
        EXPECT_GT(x.mean_position, 0.4 * pred.mean_position_mm);
        EXPECT_LT(x.mean_alpha_beta_deg, 2.0 * pred.mean_alpha_beta_deg);
        EXPECT_GT(x.mean_alpha_beta_deg, 0.4 * pred.mean_alpha_beta_deg);
      }
    }
    EXPECT_GT(before.mean_position_mm, 0.1);  // measured vs target after registration
    // After calibration, the measured verification poses are within their own noise of the
    // model (position noise of a centroid of 3 repeats ~ 16.5 um / 3 ~ 6 um per coordinate).
    EXPECT_LT(error_stats(cal.after, "verify").mean_position_mm, 0.03);
  }
}

TEST(Identification, BundleCovarianceAndSummary) {
  const Calibration cal = identify(Mechanism(), shared_table(), opts(IdentifyMethod::Bundle));
  const Eigen::Index k = static_cast<Eigen::Index>(cal.identified_indices.size());
  ASSERT_GT(k, 20);
  ASSERT_EQ(cal.covariance.rows(), k);
  ASSERT_EQ(cal.covariance.cols(), k);
  for (int i = 0; i < kNumErrors; ++i) {
    if (cal.identified[i]) {
      EXPECT_GT(cal.stddev[i], 0) << error_key(i);
      // Weakly determined combinations (e.g. all c_iz, b_iz, tz with the tracker height: the
      // paper's structural constraint alone breaks that symmetry) have large sigmas.
      EXPECT_LT(cal.stddev[i], 100.0) << error_key(i);
    } else {
      EXPECT_EQ(cal.stddev[i], 0) << error_key(i);
    }
  }
  // The base errors are not unknowns of the bundle.
  for (int i = err::x0; i <= err::c0; ++i) EXPECT_FALSE(cal.identified[i]) << error_key(i);
  for (Eigen::Index a = 0; a < k; ++a) EXPECT_NEAR(cal.correlation(a, a), 1.0, 1e-12);
  // Ceres: converged, cost reduced; the final cost is about half the number of residuals
  // minus unknowns for correctly weighted noise (chi-square): 0.5 * (810 - 35) ~ 390.
  EXPECT_TRUE(cal.summary.converged) << cal.summary.termination;
  EXPECT_LE(cal.summary.final_cost, cal.summary.initial_cost);
  EXPECT_GT(cal.summary.final_cost, 200);
  EXPECT_LT(cal.summary.final_cost, 700);
  EXPECT_EQ(cal.point_residuals_mm.rows(), 90);
  // The gauge: the bundle's base frame is the registration's convention, so it agrees with the
  // linear method's registered frame to within the noise at the workspace.
  const Calibration lin = identify(Mechanism(), shared_table(), opts(IdentifyMethod::Linear));
  const Eigen::Isometry3d G = cal.tracker_to_base * lin.tracker_to_base.inverse();
  for (const Vec3& x : {Vec3(0, 550, 580), Vec3(100, 450, 500), Vec3(-100, 650, 660)})
    EXPECT_LT((G * x - x).norm(), 0.02) << x.transpose();
  EXPECT_GT(cal.rms_point_residual_mm, 0.005);
  EXPECT_LT(cal.rms_point_residual_mm, 0.03);
}

TEST(Identification, RobustLossKeepsTheSolutionOnCleanData) {
  IdentifyOptions o = opts(IdentifyMethod::Bundle);
  o.robust_loss = "huber";
  const Calibration a = identify(Mechanism(), shared_table(), o);
  const Calibration b = identify(Mechanism(), shared_table(), opts(IdentifyMethod::Bundle));
  EXPECT_LT(std::abs(error_stats(a.after, "verify").mean_position_mm - error_stats(b.after, "verify").mean_position_mm),
            0.002);
  o.robust_loss = "square";
  EXPECT_THROW(identify(Mechanism(), shared_table(), o), Error);
}

TEST(Identification, RobustLossResistsAnOutlier) {
  const ErrorVector e = random_errors(4);
  Sim s = simulate(13, 30, 10, 0.015, 3, e);
  // one reflector point of one repeat off by 0.3 mm (within the triangle tolerance)
  s.table.rows[10].points(2, 1) += 0.3;
  IdentifyOptions o = paper_fit(IdentifyMethod::Bundle);  // a paper-model machine: no model bias
  const Calibration plain = identify(Mechanism(), s.table, o);
  o.robust_loss = "cauchy";
  o.robust_scale = 3;
  const Calibration robust = identify(Mechanism(), s.table, o);
  const Compare vp = compare_with_truth(plain, s.table, s.truth, s.tracker_to_base, "verify");
  const Compare vr = compare_with_truth(robust, s.table, s.truth, s.tracker_to_base, "verify");
  EXPECT_LT(vr.mean_position, vp.mean_position);
}

TEST(Identification, RankDeficientDataIsAnError) {
  const Sim s = simulate(3, 3, 2, 0.0, 1, random_errors(1));
  for (auto method : {IdentifyMethod::PaperLinear, IdentifyMethod::Linear, IdentifyMethod::Bundle}) {
    try {
      identify(Mechanism(), s.table, opts(method));
      ADD_FAILURE() << "no error for 3 configurations";
    } catch (const Error& ex) {
      EXPECT_NE(std::string(ex.what()).find("rank-deficient"), std::string::npos) << ex.what();
    }
  }
}

TEST(Identification, BadInputIsAnError) {
  Sim s = simulate(3, 30, 2, 0.0, 1, random_errors(1));
  MeasurementTable t = s.table;
  t.rows[4].points(1, 2) = std::nan("");
  try {
    identify(Mechanism(), t, opts(IdentifyMethod::Bundle));
    ADD_FAILURE() << "no error for NaN";
  } catch (const Error& ex) {
    EXPECT_NE(std::string(ex.what()).find("not finite"), std::string::npos) << ex.what();
  }
  MeasurementTable onlyver = s.table;
  for (auto& r : onlyver.rows) r.set = "verify";
  EXPECT_THROW(identify(Mechanism(), onlyver, opts(IdentifyMethod::Linear)), Error);
  IdentifyOptions o = opts(IdentifyMethod::Linear);
  o.identify_only = {"g1", "nope"};
  EXPECT_THROW(identify(Mechanism(), s.table, o), Error);
  o.identify_only = {"g1", "c1x", "tz"};  // fine: a determined subset
  EXPECT_NO_THROW(identify(Mechanism(), s.table, o));
  o.identify_only = {"g1", "b1y"};  // b1y moves B1 along rail 1 (phi1 = 90 deg), as g1 does
  EXPECT_THROW(identify(Mechanism(), s.table, o), Error);
  o.method = IdentifyMethod::Bundle;
  o.identify_only = {"g1", "x0"};
  EXPECT_THROW(identify(Mechanism(), s.table, o), Error);
  o = opts(IdentifyMethod::Bundle);
  o.noise.a_mm = -1;
  EXPECT_THROW(identify(Mechanism(), s.table, o), Error);
}

TEST(Identification, CalibrationJsonRoundTrips) {
  const Calibration c = identify(Mechanism(), shared_table(), opts(IdentifyMethod::Bundle));
  const std::string text = calibration_to_json(c);
  const Calibration d = calibration_from_json(text, "cal.json");
  EXPECT_EQ(d.model, c.model);
  EXPECT_EQ(d.method, c.method);
  for (int i = 0; i < kNumErrors; ++i) {
    EXPECT_NEAR(d.errors[i], c.errors[i], 1e-15 * std::max(1.0, std::abs(c.errors[i]))) << error_key(i);
    EXPECT_EQ(d.identified[i], c.identified[i]);
    EXPECT_NEAR(d.stddev[i], c.stddev[i], 1e-18 + 1e-14 * c.stddev[i]);
  }
  EXPECT_EQ(d.identified_indices, c.identified_indices);
  EXPECT_TRUE(d.tracker_to_base.matrix().isApprox(c.tracker_to_base.matrix(), 1e-15));
  EXPECT_TRUE(d.covariance.isApprox(c.covariance, 1e-13));
  EXPECT_EQ(d.point_residuals_mm, c.point_residuals_mm);
  EXPECT_EQ(d.after.set, c.after.set);
  EXPECT_EQ(d.after.position_mm, c.after.position_mm);
  EXPECT_EQ(d.summary.termination, c.summary.termination);
  EXPECT_EQ(d.summary.iterations, c.summary.iterations);
  EXPECT_EQ(d.input_sha256, c.input_sha256);
  EXPECT_EQ(d.input_sha256.size(), 64u);
  EXPECT_EQ(calibration_to_json(d), text);
  // Bad files name the key.
  auto expect_key = [&](const std::string& bad, const std::string& key) {
    try {
      calibration_from_json(bad, "cal.json");
      ADD_FAILURE() << "no error for " << key;
    } catch (const Error& ex) {
      EXPECT_NE(std::string(ex.what()).find(key), std::string::npos) << ex.what();
      EXPECT_NE(std::string(ex.what()).find("cal.json"), std::string::npos) << ex.what();
    }
  };
  auto j = nlohmann::ordered_json::parse(text);
  auto j1 = j;
  j1["errors"].erase("c2x_mm");
  expect_key(j1.dump(), "errors.c2x_mm");
  auto j2 = j;
  j2["errors"]["phi1_deg"] = "zero";
  expect_key(j2.dump(), "errors.phi1_deg");
  auto j3 = j;
  j3["tracker_to_base"][0][0] = 3.0;
  expect_key(j3.dump(), "tracker_to_base");
  auto j4 = j;
  j4["version"] = 3;  // 1 and 2 are read
  expect_key(j4.dump(), "version");
  auto j5 = j;
  j5["identified"]["g1_mm"] = 1;
  expect_key(j5.dump(), "identified.g1_mm");
  expect_key("{not json", "JSON");
}

TEST(Identification, CommandIdentifyWritesTheFile) {
  const std::string out = std::string(PDCAL_BINARY_DIR) + "/test_identification_cal.json";
  std::remove(out.c_str());
  IdentifyCommandOptions io;
  io.method = "linear";
  const std::string text = command_identify(CommonOptions(), kDataDir + "/measurements.csv", io, out);
  EXPECT_NE(text.find("verify"), std::string::npos);
  const Calibration c = read_calibration(out);
  EXPECT_EQ(c.method, "linear");
  EXPECT_EQ(c.input_sha256, sha256_hex(read_file(kDataDir + "/measurements.csv")));
  std::remove(out.c_str());
}

TEST(Identification, CliIdentify) {
  const std::string out = std::string(PDCAL_BINARY_DIR) + "/test_identification_cli.json";
  std::remove(out.c_str());
  const std::string cmd = std::string(PDCAL_CLI) + " identify " + kDataDir + "/measurements.csv --method bundle -o " +
                          out + " > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const Calibration c = read_calibration(out);
  EXPECT_EQ(c.method, "bundle");
  std::remove(out.c_str());
  const std::string bad = std::string(PDCAL_CLI) + " identify /nonexistent.csv -o " + out + " 2> /dev/null";
  const int rc = std::system(bad.c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 2);
}

TEST(Identification, BadTrianglesAreRejectedOrDropped) {
  MeasurementTable t = shared_table();
  t.rows[7].points(0, 2) += 2.0;  // M3 of one repeat 2 mm off: the triangle check fails
  IdentifyOptions strict = opts(IdentifyMethod::Bundle);
  strict.reject_outliers = false;  // without the bundle's outlier rejection the failed check is an error
  try {
    identify(Mechanism(), t, strict);
    ADD_FAILURE() << "no error for a bad triangle";
  } catch (const Error& ex) {
    EXPECT_NE(std::string(ex.what()).find("triangle"), std::string::npos) << ex.what();
  }
  const Calibration found = identify(Mechanism(), t, opts(IdentifyMethod::Bundle));  // default: the point is rejected
  ASSERT_EQ(found.outliers.size(), 1u);
  EXPECT_EQ(found.outliers[0].reflector, 3);
  IdentifyOptions o = opts(IdentifyMethod::Bundle);
  o.drop_bad_triangles = true;
  const Calibration c = identify(Mechanism(), t, o);
  EXPECT_EQ(c.n_rejected, 1);
  const Calibration ref = identify(Mechanism(), shared_table(), opts(IdentifyMethod::Bundle));
  EXPECT_NEAR(error_stats(c.after, "verify").mean_position_mm, error_stats(ref.after, "verify").mean_position_mm, 0.002);
  EXPECT_EQ(c.point_residuals_mm.rows(), 90);
}

// data/tracker-sim-B (issue 11): a campaign of the project's simulator with anisotropic tracker
// noise, 3 points not observed, 3 gross outliers of 1 mm and a 20 um/h tracker drift over 2.2 h,
// the home pose every 5 configurations; identified with the defaults (bundle, anisotropic
// weighting, outlier rejection, drift correction). Bounds in its README.
TEST(Identification, TrackerSimBRealCampaignPredictsTheTruth) {
  const std::string dir = PDCAL_SOURCE_DIR "/data/tracker-sim-B";
  Eigen::Isometry3d T_true;
  const std::vector<TruePose> truth = read_truth(dir + "/truth.json", &T_true);
  const MeasurementTable t = read_measurements(dir + "/measurements.csv");
  const Calibration cal = identify(Mechanism(), t, IdentifyOptions{});
  ASSERT_TRUE(cal.drift.estimated);
  EXPECT_TRUE(cal.drift.warning);
  EXPECT_LT((cal.drift.translation_mm_per_h - Vec3(0.012, -0.016, 0)).norm(), 0.015);  // within 15 um/h
  // The three outliers of truth.json, and nothing else.
  std::set<std::tuple<int, int, int>> found;
  for (const OutlierPoint& p : cal.outliers) found.insert({p.config, p.repeat, p.reflector});
  EXPECT_EQ(found, (std::set<std::tuple<int, int, int>>{{0, 1, 2}, {9, 2, 2}, {23, 1, 1}}));
  EXPECT_EQ(cal.observations.points_observed, cal.observations.points_expected - 3);
  const Compare v = compare_with_truth(cal, t, truth, T_true, "verify");
  std::printf("[ tracker-sim-B ] drift %.2f um/h; verify vs truth: mean %.5f mm (max %.5f), alpha/beta %.5f deg\n",
              cal.drift.translation_mm_per_h.norm() * 1000, v.mean_position, v.max_position, v.mean_alpha_beta_deg);
  EXPECT_LT(v.mean_position, 0.013);
  EXPECT_LT(v.max_position, 0.030);
  EXPECT_LT(v.mean_alpha_beta_deg, 0.007);
}

// ---- parameter set, prior from tolerances, combinations, predicted accuracy (issue 13) ----

namespace {

// A prior matching random_errors: uniform in +-0.2 mm / +-0.02 deg, i.e. sigma = range / sqrt(3).
ErrorPrior matching_prior() {
  ErrorPrior p;
  for (int i = 0; i < kNumErrors; ++i) p.sigma[i] = (error_table()[i].angle ? 0.02 * kDeg : 0.2) / std::sqrt(3.0);
  p.source = "matching";
  return p;
}

// RMS over the non-base errors of (identified - true), in units of the prior's sigma.
double rms_error_error(const Calibration& cal, const ErrorVector& truth, const ErrorPrior& p) {
  double s = 0;
  for (int i = 0; i < err::x0; ++i) s += std::pow((cal.errors[i] - truth[i]) / p.sigma[i], 2);
  return std::sqrt(s / err::x0);
}

}  // namespace

TEST(Identification, DefaultFitHoldsWhatOnlyEq16Separates) {
  for (auto method : {IdentifyMethod::Linear, IdentifyMethod::Bundle}) {
    SCOPED_TRACE(to_string(method));
    IdentifyOptions o = opts(method);
    // The default (auto): physical for the bundle, the paper's set for linear (docs/models.md).
    EXPECT_EQ(effective_fit(o.fit, method), method == IdentifyMethod::Bundle ? ParameterSet::Physical : ParameterSet::Paper);
    o.fit = ParameterSet::Physical;
    const Calibration phys = identify(Mechanism(), shared_table(), o);
    o.fit = ParameterSet::Paper;
    const Calibration paper = identify(Mechanism(), shared_table(), o);
    for (int i : paper_model_only_errors()) EXPECT_FALSE(phys.identified[i]) << error_key(i);
    EXPECT_TRUE(paper.identified[err::tx]);
    EXPECT_TRUE(paper.identified[err::tz]);
    EXPECT_EQ(paper.identified_indices.size(), phys.identified_indices.size() + (method == IdentifyMethod::Bundle ? 2 : 5));
  }
  // paper-linear is the paper's method: its 35 whatever the fit.
  IdentifyOptions o = opts(IdentifyMethod::PaperLinear);
  EXPECT_EQ(identify(Mechanism(), shared_table(), o).identified_indices.size(), 35u);
  EXPECT_EQ(parameter_set_from_string("paper"), ParameterSet::Paper);
  EXPECT_EQ(parameter_set_from_string("auto"), ParameterSet::Auto);
  EXPECT_THROW(parameter_set_from_string("all"), Error);
}

TEST(Identification, MatchingPriorShrinksTheErrorsNotThePoses) {
  const ErrorVector e = random_errors(31);
  const Sim s = simulate(17, 30, 20, 0.015, 3, e);
  IdentifyOptions o = opts(IdentifyMethod::Bundle);
  const Calibration plain = identify(Mechanism(), s.table, o);
  o.prior = matching_prior();
  const Calibration map = identify(Mechanism(), s.table, o);
  const double r_plain = rms_error_error(plain, e, o.prior), r_map = rms_error_error(map, e, o.prior);
  const Compare vp = compare_with_truth(plain, s.table, s.truth, s.tracker_to_base, "verify");
  const Compare vm = compare_with_truth(map, s.table, s.truth, s.tracker_to_base, "verify");
  std::printf("[ prior ] rms(identified - true) / tolerance: plain %.3f, MAP %.3f; verify vs truth %.5f / %.5f mm; "
              "identified %zu / %zu; scaled rank %d (plain %d)\n",
              r_plain, r_map, vp.mean_position, vm.mean_position, plain.identified_indices.size(),
              map.identified_indices.size(), map.scaled_rank, map.rank);
  EXPECT_LT(r_map * 3, r_plain);
  EXPECT_LT(vm.mean_position, 1.05 * vp.mean_position);
  EXPECT_EQ(map.prior_source, "matching");
  EXPECT_GT(map.identified_indices.size(), plain.identified_indices.size());
  // Every posterior sigma is at most the prior's.
  for (int i : map.identified_indices) {
    if (i < err::x0) {
      EXPECT_LE(map.stddev[i], o.prior.sigma[i] * (1 + 1e-9)) << error_key(i);
    }
  }
  o.method = IdentifyMethod::Linear;
  EXPECT_THROW(identify(Mechanism(), s.table, o), Error);
}

TEST(Identification, CombinationsToleranceCheckAndPredictedAccuracy) {
  const Calibration cal = identify(Mechanism(), shared_table(), opts(IdentifyMethod::Bundle));
  ASSERT_EQ(cal.combinations.size(), cal.identified_indices.size());
  for (std::size_t a = 1; a < cal.combinations.size(); ++a)
    EXPECT_LE(cal.combinations[a - 1].sigma, cal.combinations[a].sigma);
  EXPECT_FALSE(cal.combinations.front().text.empty());
  for (const auto& f : cal.tolerance_check) EXPECT_GT(std::fabs(f.value) - 1.96 * f.stddev, f.tolerance);
  // E|dp| of a Gaussian prediction lies below sqrt(trace): 0.92 of it when isotropic.
  const ErrorStats sd = error_stats(cal.predicted_sd, "verify"), mean = error_stats(cal.predicted_mean, "verify");
  EXPECT_LT(mean.mean_position_mm, sd.mean_position_mm);
  EXPECT_GT(mean.mean_position_mm, 0.55 * sd.mean_position_mm);
  const Calibration back = calibration_from_json(calibration_to_json(cal), "rt");
  EXPECT_EQ(back.combinations.size(), cal.combinations.size());
  EXPECT_EQ(back.combinations.front().text, cal.combinations.front().text);
  EXPECT_EQ(back.tolerance_check.size(), cal.tolerance_check.size());
  EXPECT_NEAR(error_stats(back.predicted_mean, "verify").mean_position_mm, mean.mean_position_mm, 1e-12);
}

TEST(Identification, ExpectedNormOfAGaussian) {
  EXPECT_NEAR(detail::expected_norm(Eigen::Matrix3d::Identity()), 2 * std::sqrt(2 / M_PI), 1e-6);
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  C(0, 0) = 4;  // one dimension: E|x| = sigma sqrt(2/pi)
  EXPECT_NEAR(detail::expected_norm(C), 2 * std::sqrt(2 / M_PI), 1e-6);
  C(1, 1) = 4;  // two: sigma sqrt(pi/2)
  EXPECT_NEAR(detail::expected_norm(C), 2 * std::sqrt(M_PI / 2), 1e-6);
}

TEST(Identification, TolerancesFile) {
  const ErrorPrior p = tolerances_from_json(
      R"({"format": "pdcal-tolerances", "version": 1, "tolerances": {"g1_mm": 0.1, "phi1_deg": 0.01},
          "mean": {"g1_mm": 0.05}})", "tol.json");
  EXPECT_DOUBLE_EQ(p.sigma[err::g1], 0.1);
  EXPECT_NEAR(p.sigma[err::phi1], 0.01 * kDeg, 1e-15);
  EXPECT_DOUBLE_EQ(p.mean[err::g1], 0.05);
  EXPECT_EQ(p.sigma[err::c1x], 0);
  const auto throws_naming = [](const std::string& text, const std::string& what) {
    try {
      tolerances_from_json(text, "tol.json");
      ADD_FAILURE() << "no error for " << text;
    } catch (const Error& ex) {
      EXPECT_NE(std::string(ex.what()).find("tol.json"), std::string::npos) << ex.what();
      EXPECT_NE(std::string(ex.what()).find(what), std::string::npos) << ex.what();
    }
  };
  throws_naming(R"({"format": "pdcal-tolerances", "version": 1, "tolerances": {"g1_deg": 0.1}})", "tolerances.g1_deg");
  throws_naming(R"({"format": "pdcal-tolerances", "version": 1, "tolerances": {"g1_mm": -1}})", "tolerances.g1_mm");
  throws_naming(R"({"format": "pdcal-tolerances", "version": 1, "tolerances": {"g1_mm": 0.1}, "mean": {"zz_mm": 1}})",
                "mean.zz_mm");
  throws_naming(R"({"format": "x", "version": 1})", "format");
  throws_naming(R"({"format": "pdcal-tolerances", "version": 1})", "tolerances");
}

// Issue 14, degenerate data: a calibration without a covariance (not computable, or
// --no-covariance) is still written: covariance null, null sigmas of the identified errors,
// no predicted accuracy, a warning; it reads back and compensates.
TEST(Identification, CalibrationWithoutCovarianceIsWrittenWithNull) {
  for (auto method : {IdentifyMethod::PaperLinear, IdentifyMethod::Linear, IdentifyMethod::Bundle}) {
    SCOPED_TRACE(to_string(method));
    IdentifyOptions o = opts(method);
    const Calibration with = identify(Mechanism(), shared_table(), o);
    o.compute_covariance = false;
    const Calibration c = identify(Mechanism(), shared_table(), o);
    EXPECT_TRUE(with.covariance_available);
    EXPECT_TRUE(with.warnings.empty());
    EXPECT_FALSE(c.covariance_available);
    ASSERT_EQ(c.warnings.size(), 1u);
    EXPECT_NE(c.warnings[0].find("not computed (--no-covariance): covariance null"), std::string::npos) << c.warnings[0];
    EXPECT_EQ(c.errors, with.errors);  // the solution does not depend on its covariance
    EXPECT_EQ(c.predicted_sd.position_mm.size(), 0);
    EXPECT_TRUE(c.combinations.empty());
    const std::string text = calibration_to_json(c);
    EXPECT_NE(text.find("\"covariance\": null"), std::string::npos);
    EXPECT_EQ(text.find("NaN"), std::string::npos) << text.substr(text.find("NaN") > 200 ? text.find("NaN") - 200 : 0, 300);
    const Calibration back = calibration_from_json(text, "cal.json");
    EXPECT_FALSE(back.covariance_available);
    EXPECT_EQ(back.warnings, c.warnings);
    for (int i : c.identified_indices) EXPECT_TRUE(std::isnan(back.stddev[i])) << error_key(i);
    EXPECT_TRUE(back.errors.isApprox(c.errors, 1e-12));
    EXPECT_EQ(calibration_to_json(back).find("NaN"), std::string::npos);
  }
  // A null sigma of an identified error is an error when the covariance is given.
  std::string text = calibration_to_json(identify(Mechanism(), shared_table(), opts(IdentifyMethod::Linear)));
  const std::size_t at = text.find("\"stddev\"");
  const std::size_t g1 = text.find("\"g1_mm\"", at);
  text.replace(g1, text.find_first_of(",\n}", g1) - g1, "\"g1_mm\": null");
  try {
    calibration_from_json(text, "cal.json");
    ADD_FAILURE() << "no error for a null sigma";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cal.json: key 'stddev.g1_mm'"), std::string::npos) << e.what();
  }
}

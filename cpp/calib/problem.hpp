// The identification problem as the three methods see it (internal to cpp/calib): the
// measurements averaged and checked, the nominal machine at them, the tracker registration
// (Eq. 39), the pose-level data and weights, the machine with errors evaluated at the
// configurations, and what a method hands back.
//
// Weights of the pose-level rows. A tool pose comes from the three reflector points
// (triangle_frame); each point coordinate carries sigma = a + b*distance. The position (the
// centroid) then has sigma/sqrt(3) per coordinate; the orientation is fixed by two directions:
// r_x = (M2 - M3)/|M2 - M3| (its transverse noise sigma*sqrt(2)/|M2 - M3|) and the median
// M1 - (M2 + M3)/2 (transverse noise sigma*sqrt(3/2)/(1.5 r) = sigma*sqrt(2)/|M2 - M3| for the
// equilateral layout): every rotation axis gets sigma_theta = sigma*sqrt(2)/|M2 - M3|
// (1.7e-4 rad = 0.0097 deg for 16.5 um and the 138.6 mm side). Averaging n repeats divides
// both by sqrt(n).
#pragma once
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "pdcal/identification.hpp"

namespace pdcal {
namespace detail {

// A tool pose in the base frame.
struct Pose {
  Vec3 P = Vec3::Zero();
  Mat3 R = Mat3::Identity();
};

// The measurements prepared for identification, in the registered base frame.
struct Prepared {
  const Mechanism* mechanism = nullptr;
  const IdentifyOptions* options = nullptr;
  std::vector<ConfigMeasurement> cm;        // identify first, then verify
  std::vector<std::vector<Mat3>> repeats;   // raw points of the used repeats
  std::vector<std::vector<int>> repeat_ids, repeat_lines;  // their repeat numbers and file lines
  std::vector<Vec6> X_nom;                  // nominal FK
  std::vector<Pose> nominal_tool;           // nominal tool pose (base frame) = target
  std::vector<int> id, ver;                 // indices into cm of the two sets
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  // the registration, tracker -> base
  double registration_rms_mm = 0;
  // Pose-level data of the identify set (index j: configuration cm[id[j]]).
  std::vector<Vec6> Xid;                          // nominal FK
  std::vector<Pose> meas;                         // measured tool pose, registered
  std::vector<std::pair<double, double>> sig;     // sigma of the position and angle rows
  std::vector<int> order;                         // column order of the rank analysis (paper_qr_order)
  // Partial observations: identify configurations with no complete triangle (only the bundle
  // uses them: its raw points), and what was observed.
  std::vector<ConfigMeasurement> point_only;
  std::vector<std::vector<Mat3>> point_only_repeats;
  std::vector<std::vector<int>> point_only_ids, point_only_lines;
  Observations observations;
  // The points' own uncertainties (MeasurementRow::sigma) of the identify rows that give some,
  // by (configuration, repeat): the bundle adds them to the noise model's covariance.
  std::map<std::pair<int, int>, Mat3> point_sigma;
  int nid() const { return static_cast<int>(id.size()); }
};

// What a method hands back.
struct MethodResult {
  ErrorVector e = ErrorVector::Zero();
  std::vector<int> free;  // identified error indices, sorted
  std::vector<int> linear_free;  // bundle: the free set of its linear start (their values are taken over)
  Eigen::MatrixXd cov;    // over `free`
  SolverSummary summary;
  int rank = 0;
  int scaled_rank = 0;  // bundle with a prior: SVD rank with the columns scaled by the tolerances
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  // tracker -> base of the result
  Eigen::MatrixXd joint_cov;  // bundle: [free errors, pose tangent] (Ceres' quaternion tangent); else empty
  Vec3 t_old = Vec3::Zero();  // bundle: the solved base-to-tracker translation (before the gauge fix)
  std::vector<OutlierPoint> outliers;  // bundle: points rejected as gross outliers
  double outlier_threshold = 0;        // their threshold (sigmas); 0: no rejection
  int kept_gross = 0;                  // bundle, --keep-outliers: points beyond the threshold kept (not in the noise estimate)
  std::string covariance_failure;      // why the covariance could not be computed ("": it was; cov empty)
  NoiseEstimate noise;                 // bundle: the noise estimated and the global test
  TrackerNoise noise_used;             // the noise model of the solution (the options' for the pose-level methods)
};

// Checks the table, averages the repeats, solves the nominal machine at them, registers the
// tracker and fills the pose-level data. Throws Error naming the source and configuration.
Prepared prepare(const Mechanism& m, const MeasurementTable& table, const IdentifyOptions& o);

// "SET config N".
std::string cfg_name(const std::string& set, int config);

// The measured tool pose of c in the base frame given by T (tracker -> base).
Pose measured_in_base(const ConfigMeasurement& c, const Eigen::Isometry3d& T);

// The tool pose of the machine with errors e at pose X of {O2}.
Pose model_pose(const Mechanism& m, const ErrorVector& e, const Vec6& X);

// Pose errors sized for every configuration of p: sets and configs filled, values to be set.
PoseErrors make_pose_errors(const Prepared& p);

// The paper's pose error (|dp| mm, |dOmega| deg, alpha-beta deg) of measured against model.
void pose_error(const Pose& measured, const Pose& model, double* dp, double* dom, double* dab);

// Angular sigma (rad, each axis) of the tool orientation from a reflector triangle with point
// sigma `sigma_mm` on each coordinate: sigma * sqrt(2) / |M2 - M3|.
double triangle_angle_sigma(const Mat3& layout, double sigma_mm);

// The machine with errors e at some configurations: FK from `starts`, and the sensitivity
// when asked. Multithreaded; the first failure (lowest index) is thrown.
struct MachineEval {
  std::vector<Vec6> X;
  std::vector<ExactSensitivity> s;
};
MachineEval evaluate_machine(const ErrorVector& e, const Prepared& p, const std::vector<int>& which,
                             const std::vector<Vec6>& starts, bool sens, const std::string& what);
// The same without throwing: *failed is the index into `which` of the first failure (-1:
// none) and *why its message.
MachineEval try_evaluate_machine(const ErrorVector& e, const Prepared& p, const std::vector<int>& which,
                                 const std::vector<Vec6>& starts, bool sens, int* failed, std::string* why);

}  // namespace detail
}  // namespace pdcal

// The virtual prototype (paper Section 5.1, and past it): a machine with given or random
// geometric errors is commanded to target configurations with the nominal inverse
// kinematics; the exact perturbed forward kinematics gives the poses it reaches; the
// reflector centres of the tool are seen from a laser tracker placed where the user says,
// with point-level tracker noise (15 um + 0.5 um/m on each coordinate), the paper's
// pose-level noise (N(0, 20 um) on each position coordinate, N(0, 0.02 deg) on each Euler
// angle of the tool pose), or none. The output is a measurement table (measurement.hpp)
// and the truth (errors, tracker pose, true and target tool poses).
//
// Deterministic for a seed on every platform (the engine's one seeded generator).
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "pdcal/compensation.hpp"
#include "pdcal/identification.hpp"
#include "pdcal/kinematics.hpp"
#include "pdcal/measurement.hpp"
#include "pdcal/nongeometric.hpp"

namespace pdcal {

// ---- configurations -------------------------------------------------------------------
// n distinct configurations drawn uniformly from the mechanism's workspace grid, seeded
// (stream 1 of the seed, exact draws); n x 5 (mm, rad). Throws Error unless 0 <= n <= grid size.
MatrixXdR random_grid_configurations(const Mechanism& m, int n, std::uint64_t seed);

// ---- the simulation -----------------------------------------------------------------
// The measurement noise: none, the paper's pose-level noise, or the tracker's point noise.
enum class NoiseKind { None, Pose, Point };
std::string to_string(NoiseKind k);                      // "none" | "pose" | "point"
NoiseKind noise_kind_from_string(const std::string& s);  // "none" | "pose" | "point"; throws Error otherwise

// The tracker's pose: default_tracker_pose() and pose_from_xyzabc() in measurement.hpp.
// Parses "x,y,z,a,b,c" (mm, degrees); throws Error naming `what` on a bad string.
Eigen::Isometry3d parse_tracker_pose(const std::string& text, const std::string& what = "--tracker-pose");

// The structural model, the noise and its seed, the repeats and where the tracker stands.
struct SimulationOptions {
  StructuralModel model = StructuralModel::Paper;
  NoiseKind noise = NoiseKind::Point;
  TrackerNoise tracker;              // point-level noise model (isotropic or radial/transverse)
  double pose_sigma_mm = 0.020;      // pose-level noise (the paper's)
  double pose_sigma_rad = 0.02 * kDeg;
  int repeats = kDefaultRepeats;
  std::uint64_t seed = 1;            // noise stream; reported in the truth file
  Eigen::Isometry3d tracker_pose_in_base = default_tracker_pose();  // x_base = T x_tracker
  bool check_limits = true;          // commands must be within the strokes
  // An imperfect campaign (identify set only; drawn from their own stream, so the noise stays):
  double missing_fraction = 0;       // each reflector point left empty (not observed) with this probability
  int outliers = 0;                  // points displaced by outlier_mm in a random direction
  double outlier_mm = 1.0;
  // Issue 11b: the campaign clock (time stamps when either is > 0), the tracker's drift (a rigid
  // motion linear in time: a point x seen at x + t (w x x + u), t in hours, x in the tracker
  // frame) and the reference configuration (home pose, set "drift") every K configurations.
  // The one clock of the campaign: tracker drift and the machine's thermal growth follow it.
  // seconds_per_config unset: the non-geometric file's minutes_per_configuration, else 0
  // (campaign_seconds_per_config).
  std::optional<double> seconds_per_config;  // from one configuration's last repeat to the next's first
  double seconds_per_repeat = 0;  // between repeats
  Vec3 drift_translation_mm_per_h = Vec3::Zero();  // u
  Vec3 drift_rotation_rad_per_h = Vec3::Zero();    // w, about the tracker's origin
  int drift_check_every = 0;      // K; 0: no reference repeats
  NonGeometric nongeometric;         // non-geometric errors of the machine (nongeometric.hpp); none by default
  // Per identification configuration: +1 / -1 (every actuator approaches from below / above,
  // pre-positioned past the target) or 0 (the run order decides); empty: the run order.
  std::vector<int> identify_approach;
};

// The campaign clock's step: seconds_per_config, or where unset the non-geometric file's
// minutes_per_configuration, or 0.
double campaign_seconds_per_config(const SimulationOptions& o);

// Where the reference configuration is measured in a run of n configurations, every K: before
// configurations 0, K, 2K, ... and after the last (n), each once. Empty when every is 0.
std::vector<int> drift_check_positions(int n, int every);

// One simulated configuration (engine units; poses in the base frame {O1'}).
struct TruthPose {
  std::string set;
  int config = 0;
  Vec5 target = Vec5::Zero();       // X' of {O2} in {O1} (the row's x..beta)
  Vec5 q = Vec5::Zero();            // commands: nominal IK of the target
  Vec6 X = Vec6::Zero();            // reached pose of {O2} in {O1} (exact perturbed FK)
  Vec6 tool = Vec6::Zero();         // reached tool pose in {O1'}: P, Euler X-Y-Z
  Vec6 target_tool = Vec6::Zero();  // nominal tool pose of the target (gamma of the nominal IK)
  std::array<int, 5> approach{};    // approach direction per actuator (+1 from below, -1 from above)
  double time_s = 0;                // the campaign's clock at this configuration
};

// A simulated campaign: the measurements, the truth and the errors before calibration.
struct SimulationResult {
  MeasurementTable table;          // rows: identify configs then verify, repeat-minor (run order, drift checks between)
  ErrorVector errors = ErrorVector::Zero();
  std::vector<TruthPose> poses;    // identify then verify, by config
  PoseErrors before;               // reached vs target tool poses (noise-free), both sets
  SimulationOptions options;
  std::vector<OutlierPoint> outliers;  // the displaced points (truth)
  int n_missing = 0;                   // points left empty
};

// Simulates the campaign. identify / verify: N x 5 targets X' (mm, rad). Throws Error naming
// the set and configuration when a target is unreachable, outside the strokes, or the FK of
// the perturbed machine fails.
SimulationResult simulate_campaign(const Mechanism& m, const ErrorVector& errors, const MatrixXdR& identify,
                                   const MatrixXdR& verify, const SimulationOptions& o);

// The truth file (data/tracker-sim-A/truth.json format, plus "noise" and "repeats"):
// structural_model, seed, noisy, errors, tracker_pose_in_base (4x4), poses [{set, config,
// tool_position_mm, tool_euler_xyz_deg, target_tool_position_mm, target_tool_euler_xyz_deg}].
std::string truth_to_json(const SimulationResult& r);

// Position |dp| (mm), the paper's |dOmega| (Euler-angle differences incl. gamma) and
// |(dalpha, dbeta)| of tool poses (N x 6: P, Euler X-Y-Z) against targets (N x 6).
PoseErrors tool_pose_errors(const MatrixXdR& reached, const MatrixXdR& target, const std::vector<std::string>& set,
                            const std::vector<int>& config);

// ---- checking a compensation on a simulated true machine -------------------------------


// The true machine of a simulation.
struct TrueMachine {
  ErrorVector errors = ErrorVector::Zero();
  StructuralModel model = StructuralModel::Paper;
  Eigen::Isometry3d tracker_pose_in_base = Eigen::Isometry3d::Identity();  // x_base = T x_tracker
};

// What check_compensation finds: the commands, the poses reached and their errors.
struct CompensationCheck {
  MatrixXdR q;        // N x 5 commands
  MatrixXdR reached;  // N x 6 tool poses in the calibration's base frame
  PoseErrors errors;  // reached against the targets
};
// Compensates tool targets (N x 6, base frame of the calibration; the first 5 are used, the
// 6th is the gamma the errors are taken against) with `comp`, commands the result on the
// true machine (exact FK), sees the tool through the tracker and expresses it in the
// calibration's base frame (cal_tracker_to_base); returns the errors against the targets.
CompensationCheck check_compensation(const Mechanism& m, const TrueMachine& truth, const Compensator& comp,
                                     const Eigen::Isometry3d& cal_tracker_to_base, const MatrixXdR& tool_targets,
                                     const std::vector<std::string>& set, const std::vector<int>& config);

}  // namespace pdcal

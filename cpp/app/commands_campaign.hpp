// File-level commands of the campaign shared by both CLIs (pdcal_cpp and the Python pdcal):
// `simulate` (the virtual prototype) and `compensate`; and one case of the paper's study
// (simulate -> identify -> compensate -> command on the true machine), the engine step the
// Python `pdcal study` orchestrates.
#pragma once
#include <cstdint>
#include <limits>
#include <string>

#include "app/commands.hpp"
#include "pdcal/compensation.hpp"
#include "pdcal/identification.hpp"
#include "pdcal/simulation.hpp"

namespace pdcal {

struct SimulateCommand {
  std::string identify, verify;  // CSVs with x_mm..beta_deg (e.g. a plan); empty: random from the grid
  int n_identify = 30, n_verify = 20;
  std::uint64_t seed = 1;        // errors (when CommonOptions::errors is empty), picks and noise
  std::string tracker_pose;      // "x_mm,y_mm,z_mm,a_deg,b_deg,c_deg"; empty: default_tracker_pose()
  std::string noise = "point";   // none | pose | point
  int repeats = 3;
  TrackerNoise tracker;          // point noise model (kind from noise_model)
  std::string noise_model = to_string(TrackerNoise{}.kind);
  double missing_fraction = 0;   // identify set: points left empty
  int outliers = 0;              // identify set: gross outliers of outlier_mm
  double outlier_mm = 1.0;
  double pose_sigma_mm = 0.020, pose_sigma_deg = 0.02;
  std::string output;            // measurement CSV
  std::string truth;             // truth JSON (optional)
  int drift_check_every = 0;     // 0: the plan's (its drift_check rows), else none
  std::string drift_mm_per_h, drift_urad_per_h;  // "x,y,z"; empty: none
  // the campaign clock; 0, 0: no time stamps; seconds_per_config NaN (not given): the
  // non-geometric file's minutes_per_configuration, else 0
  double seconds_per_config = std::numeric_limits<double>::quiet_NaN(), seconds_per_repeat = 0;
  std::string nongeometric;      // non-geometric errors: a pdcal-nongeometric JSON file or a preset name
  // A described mechanism: its errors drawn within a tolerances file (generic names; with --errors,
  // added to them), or by default within the study's tolerances over the error set
  // (default_described_tolerances).
  std::string tolerances;
  std::string error_set;         // "" = full
};
// "x,y,z" (a flag's value) -> the vector times scale; empty -> zero; Error naming the flag otherwise.
Vec3 parse_vec3(const std::string& text, const std::string& flag, double scale);
// Builds the simulation the command describes (reads the files; no output).
SimulationResult simulate_from_command(const CommonOptions& o, const SimulateCommand& c);
// Runs it and writes the outputs; returns a short summary text.
std::string command_simulate(const CommonOptions& o, const SimulateCommand& c);

struct CompensateCommand {
  std::string calibration;  // calibration JSON
  std::string targets;      // CSV with tool_x_mm,tool_y_mm,tool_z_mm,alpha_deg,beta_deg
  std::string output;       // the targets plus g1_mm..g5_mm, gamma_deg
  std::string method = "model";  // model | paper
};
// The mechanism: CommonOptions::mechanism when given, else the calibration's own, else the
// reference. The structural model is the calibration's.
void command_compensate(const CommonOptions& o, const CompensateCommand& c);

// One case of the study: identify from the simulated measurements, compensate the nominal
// tool targets of every configuration (both methods), command them on the true machine and
// measure the errors in the calibration's base frame.
struct StudyCaseResult {
  Calibration calibration;
  PoseErrors before;       // the simulation's (nominal commands)
  PoseErrors after_model;  // model-based compensation
  PoseErrors after_paper;  // the paper's Q_a = Q_n - dQ'_n
  double identify_time_s = 0;
};
StudyCaseResult run_study_case(const Mechanism& m, const SimulationResult& sim, const IdentifyOptions& io);

}  // namespace pdcal

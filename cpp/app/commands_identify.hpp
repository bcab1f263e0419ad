// The file-level `identify` command shared by both CLIs (pdcal_cpp identify and the Python
// `pdcal identify`): reads the measurement CSV (and the mechanism), identifies, writes the
// calibration JSON whole, and returns the summary printed to the terminal.
#pragma once
#include <string>

#include "app/commands.hpp"
#include "pdcal/identification.hpp"

namespace pdcal {

// The command's flags; the defaults are IdentifyOptions' and TrackerNoise's.
struct IdentifyCommandOptions {
  std::string method = "bundle";      // paper-linear | linear | bundle
  std::string robust = IdentifyOptions{}.robust_loss;  // none | huber | cauchy
  double robust_scale = IdentifyOptions{}.robust_scale;  // sigmas
  bool drop_bad_triangles = IdentifyOptions{}.drop_bad_triangles;
  double triangle_tolerance_mm = IdentifyOptions{}.triangle_tolerance_mm;
  TrackerNoise noise;                 // the tracker noise model (kind from noise_model)
  std::string noise_model = "estimated";  // estimated | fixed (= anisotropic) | anisotropic | isotropic
  bool keep_outliers = false;         // bundle: no gross-outlier rejection
  int max_iterations = IdentifyOptions{}.max_iterations;
  bool no_covariance = false;  // skip the covariance: covariance null in the file
  bool drift_rotation = DriftOptions{}.rotation;         // estimate the drift's rotation too
  double drift_warning_mm = DriftOptions{}.warning_mm;  // warn above this drift over the campaign
  std::string fit = to_string(IdentifyOptions{}.fit);  // physical | paper
  std::string prior;                                   // tolerances file ("": none)
  std::string error_set;  // a described mechanism's errors to identify ("" = full)
};

// The tracker noise model of the command's --noise-model and datasheet flags, and whether it is estimated.
TrackerNoise command_noise_model(const IdentifyCommandOptions& io, bool* estimate);
// The IdentifyOptions the command uses (model and threads from the common options).
IdentifyOptions identify_options(const CommonOptions& o, const IdentifyCommandOptions& io);

// Human-readable summary: before/after errors on both sets, the solver summary, the
// identified and fixed errors.
std::string format_calibration_summary(const Calibration& c);

// identify: MEAS.csv -> CAL.json (out "-" writes to stdout, then the summary is not
// returned). The calibration's input_sha256 is that of the file's bytes.
std::string command_identify(const CommonOptions& o, const std::string& measurements, const IdentifyCommandOptions& io,
                             const std::string& out);

}  // namespace pdcal

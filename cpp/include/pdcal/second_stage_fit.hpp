// Fitting the second compensation stage (second_stage.hpp) on what a geometric calibration
// leaves (issue 12; docs/nongeometric.md). Only the identification rows of the measurements
// are used. Per configuration: the measured tool pose (the reflectors through the
// calibration's tracker registration, averaged over the repeats) minus the tool pose the
// identified machine predicts at the commands, r = [dx dy dz dalpha dbeta].
//  (a) tables: r = J(q) e(q, dir), J = d tool / d q of the identified machine; e_i piecewise
//      linear on K uniform nodes over the measured stroke (K = 0: none) with or without a
//      lost motion b_i (only when both directions were measured); linear least squares;
//  (b) field: on what the tables leave, polynomials of total degree d (none, 0..3) of the
//      normalised predicted tool pose, each output by least squares.
// Model sizes by k-fold cross-validation over configurations (folds by index modulo k,
// deterministic) with the one-standard-error rule: the smallest model whose CV error is
// within one standard error of the best, the null model (no correction) included, so on a
// machine with only geometric errors and noise it picks no terms.
#pragma once
#include <string>
#include <vector>

#include "pdcal/calibration.hpp"
#include "pdcal/measurement.hpp"

namespace pdcal {

struct SecondStageOptions {
  bool tables = true;
  bool field = true;
  int folds = 5;
  std::vector<int> table_nodes{2, 3, 4, 6, 8, 12};  // candidate node counts (0 is always a candidate)
  int max_degree = 3;
  double angle_weight_mm = 100;  // 1 rad of residual counts as this many mm in the fits
};

// One candidate model and its cross-validation error (weighted RMS per configuration).
struct CvCandidate {
  std::string form;   // "tables" or "field"
  int size = 0;       // tables: nodes; field: degree (-1 none)
  bool backlash = false;
  int parameters = 0;
  double cv_rms = 0, cv_se = 0;
  bool chosen = false;
};

struct SecondStageFit {
  SecondStage stage;
  std::vector<CvCandidate> candidates;
  int n_configurations = 0;
  double rms_before = 0;        // weighted RMS residual of the identification set (geometric alone)
  double rms_after_tables = 0;  // in sample, after the chosen tables
  double rms_after = 0;         // in sample, after both
};

// The residuals of the identification configurations: N x 5 (mm, rad), their commands (N x 5)
// and approach directions (N x 5; from the file's approach columns, else from the row order,
// the first move from the strokes' lower ends), and the predicted tool poses (N x 5).
struct StageData {
  MatrixXdR residual, q, predicted;
  MatrixXdR X;  // N x 6: the identified machine's pose of {O2} at the commands
  Eigen::MatrixXi approach;
};
StageData second_stage_data(const Mechanism& m, const Calibration& cal, const MeasurementTable& t);

// Fits the stage; throws Error when there are too few configurations (fewer than 2 folds'
// worth) or the calibration's machine cannot reach a measured configuration.
SecondStageFit fit_second_stage(const Mechanism& m, const Calibration& cal, const MeasurementTable& t,
                                const SecondStageOptions& o = {});

}  // namespace pdcal

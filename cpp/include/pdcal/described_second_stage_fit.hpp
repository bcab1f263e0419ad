// Fitting the second compensation stage of a described mechanism (pdcal/described_second_stage.hpp)
// on what its geometric calibration (pdcal/described_calibration.hpp) leaves: the reference's method
// (pdcal/second_stage_fit.hpp, docs/nongeometric.md) for any number of actuated joints and
// commanded coordinates, with the same options (SecondStageOptions) and record.
// Per identify configuration: the measured tool pose in the commanded coordinates (the reflectors
// through the calibration's tracker registration, averaged over the repeats; with three reflectors
// or more their fitted pose, with fewer the first reflector's position, its angles then unmeasured)
// minus what the identified machine predicts at the readings, r (angles wrapped).
//  (a) tables: r = J(a) e(a, dir), J = d(commanded coordinates)/d(actuators) of the identified
//      machine, e_i piecewise linear on K uniform nodes over the measured stroke with or without a
//      lost motion (only when both directions were measured); the approach directions from the row
//      order, the first move from the actuators' lower limits;
//  (b) field: on what the tables leave, polynomials of total degree d of the normalised predicted
//      commanded coordinates, one output per coordinate.
// Model sizes by k-fold cross-validation with the one-standard-error rule (the null model a
// candidate): a purely geometric machine gets no correction.
#pragma once
#include <string>
#include <vector>

#include "pdcal/described_calibration.hpp"
#include "pdcal/described_kinematics.hpp"
#include "pdcal/described_measurement.hpp"
#include "pdcal/described_second_stage.hpp"
#include "pdcal/second_stage_fit.hpp"

namespace pdcal {

// The residuals of the identify configurations (table order, configurations without a finite mean
// of the reflectors they need left out): N x commanded (mm, rad; rows of unmeasured angles 0),
// the readings (N x actuators) and approach directions, the predictions (N x commanded) and the
// identified machine's joints there.
struct DescribedStageData {
  MatrixXdR residual, actuators, predicted;
  Eigen::MatrixXi approach;
  std::vector<Eigen::VectorXd> q;
  bool tool_pose = true;  // three reflectors or more: the angles are measured
};
DescribedStageData described_second_stage_data(const DescribedModel& identified, const DescribedCalibration& cal,
                                               const DescribedMeasurementTable& t);

struct DescribedSecondStageFit {
  DescribedSecondStage stage;
  std::vector<CvCandidate> candidates;
  int n_configurations = 0;
  double rms_before = 0, rms_after_tables = 0, rms_after = 0;  // weighted RMS per coordinate (1 rad = angle_weight_mm)
};

// Fits the stage for `nominal`'s description; Error when the calibration was made for another
// description, with too few configurations (fewer than 2 folds' worth) or when the identified
// machine's FK fails at a configuration (naming it).
DescribedSecondStageFit fit_described_second_stage(const DescribedModel& nominal, const DescribedCalibration& cal,
                                                   const DescribedMeasurementTable& t, const SecondStageOptions& o = {},
                                                   const std::string& calibration_source = "calibration");

}  // namespace pdcal

// Identifiability of a described mechanism's generic errors (pdcal/described_errors.hpp) from a
// laser tracker's reflector points: the reflectors' Jacobians stacked over configurations of the
// description's workspace grid, with the tracker's SE(3) pose in front (the points are measured in
// the tracker's frame, so a rigid motion of the base frame is never identifiable: the tracker's 6
// columns come first, and the errors that only move the base rigidly fall redundant behind them),
// analysed by analyze_identifiability (plain QR in the given order, pivoted QR, SVD).
//
// Each redundant error gets a reason: "moves no reflector at first order" (its column is zero over
// every configuration: second order, or no effect at all), a classic geometric one where it applies
// (a rotation of a joint's origin about the joint's own axis is the joint's motion: its joint
// variable, or the actuator's offset, absorbs it), and "dependent on ..." naming the kept columns
// with weight in its null vector (the column written in the kept ones, all scaled to unit norm).
// Errors that the closures cannot take up (DescribedErrorJacobian::breaks_closure) are left out of
// the analysis and listed.
#pragma once
#include <string>
#include <vector>

#include "pdcal/described_errors.hpp"
#include "pdcal/identifiability.hpp"

namespace pdcal {

// A tolerance prior over a description's generic errors: the tolerances file of `identify --prior`
// (format pdcal-tolerances, version 1), its "tolerances" keyed by the generic names or a joint's
// groups as error sets write them (u1_x.translation: each of its three), in file units (mm, deg).
// sigma: one per described_errors(), engine units, 0 where none is given. Error naming the file
// and the key (an unknown name, a negative or non-finite value, no positive tolerance).
struct DescribedPrior {
  Eigen::VectorXd sigma;
  std::string source;
};
DescribedPrior described_tolerances_from_json(const Description& d, const std::string& text, const std::string& source);
DescribedPrior read_described_tolerances(const Description& d, const std::string& path);

struct DescribedIdentifiabilityOptions {
  std::string error_set = "full";  // "full" or one of the description's pdcal.error_sets
  int n = 60;                      // reachable grid configurations drawn (all of them when fewer)
  unsigned seed = 1;
  // N x commanded configurations (engine units) instead of the grid; empty: the grid.
  Eigen::MatrixXd poses;
  // The errors' column order: names or a joint's group as in an error set (the rest follow in the
  // set's order); empty: the set's order.
  std::vector<std::string> order;
  IdentifiabilityOptions analysis;
  // A prior (DescribedPrior::sigma); empty: none. The data's analysis is the same; the redundant
  // errors are then told apart into those a tolerance holds and those nothing determines.
  Eigen::VectorXd prior_sigma;
  std::string prior_source;
};

struct DescribedDependency {
  std::string name;
  double weight = 0;  // its coefficient in the unit-scaled column combination
};

struct DescribedRedundancy {
  std::string name;
  bool zero_column = false;                   // moves no reflector at first order
  std::string classic;                        // a classic geometric reason, or empty
  std::vector<DescribedDependency> depends_on;  // significant weights, largest first
  std::string reason() const;                 // the three above in one sentence
};

struct DescribedIdentifiability {
  std::string mechanism, error_set;
  int n_configurations = 0, n_reflectors = 0;
  std::vector<std::string> errors;          // the set's errors, in the column order used
  std::vector<std::string> identifiable;    // among the errors (the tracker's columns apart)
  std::vector<DescribedRedundancy> redundant;
  std::vector<std::string> breaks_closure;  // left out of the analysis
  Eigen::MatrixXd configurations;           // N x commanded, engine units
  // With a prior: the redundant errors a tolerance holds (determined by the prior alone: their
  // estimate stays at the prior's mean, their uncertainty its sigma) and those nothing determines.
  std::string prior_source;
  std::vector<std::pair<std::string, double>> held_by_prior;  // name, sigma (file units)
  std::vector<std::string> undetermined;
  IdentifiabilityResult result;             // the tracker's 6 columns, then the errors analysed
};

// The tracker's pose columns' names: tracker.x_mm ... tracker.rz_deg.
const std::vector<std::string>& tracker_pose_names();
DescribedIdentifiability described_identifiability(const DescribedModel& model, const DescribedIdentifiabilityOptions& o);
// The terminal text (counts, names, reasons, rank decisions) and the JSON report.
std::string described_identifiability_summary(const DescribedIdentifiability& r);
std::string described_identifiability_to_json(const DescribedIdentifiability& r);

}  // namespace pdcal

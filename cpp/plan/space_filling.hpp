// Space-filling measurement plans for the second compensation stage (issue 12;
// docs/nongeometric.md): maximin-distance configurations over the workspace, visited in a
// short actuator-space tour, each optionally measured twice, approached from below and from
// above (the plan's `approach` column), so that direction-dependent errors (backlash) are seen.
#pragma once
#include <string>
#include <vector>

#include "core/table.hpp"
#include "pdcal/kinematics.hpp"
#include "pdcal/mechanism.hpp"

namespace pdcal {

// n configurations of `candidates` (N x 5, mm and rad) by greedy maximin distance in the
// coordinates scaled to [0, 1] by the mechanism's workspace ranges, starting from the
// candidate nearest the workspace's centre (deterministic; ties: lowest index). Candidate
// indices in order of selection. Throws Error unless 1 <= n <= N.
std::vector<int> maximin_configurations(const Mechanism& m, const MatrixXdR& candidates, int n);

// The smallest scaled distance between two of the chosen configurations.
double min_scaled_distance(const Mechanism& m, const MatrixXdR& poses);

// A space-filling plan: rows in run order, each configuration once (approach 0: the run order
// decides) or twice in a row (approach +1 then -1).
struct SpaceFillingPlan {
  MatrixXdR poses;            // rows x 5 (mm, rad)
  MatrixXdR ik;               // rows x 6 [gamma, g1..g5]
  std::vector<int> candidate; // candidate index per row
  std::vector<int> approach;  // per row: 0, +1 or -1
  double min_distance = 0;    // min_scaled_distance of the configurations
  double travel_mm = 0;       // actuator-space path from home, run order
};
SpaceFillingPlan plan_space_filling(const Mechanism& m, const MatrixXdR* candidates, int n, bool both_directions,
                                    StructuralModel model);
// The plan CSV: step, candidate, x_mm..beta_deg, gamma_deg, g1_mm..g5_mm, approach.
std::string space_filling_to_csv(const SpaceFillingPlan& p);
// The optional `approach` column of a targets table (a plan): -1, 0 or +1 per row; empty
// when there is no such column. Throws Error naming the file and row of a bad value.
std::vector<int> read_plan_approach(const Table& t);

}  // namespace pdcal

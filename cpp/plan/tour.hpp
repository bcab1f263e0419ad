// The run order of a plan: a short path through the configurations' actuator commands, from the
// home pose's (the nearest-neighbour tour in actuator space, improved by 2-opt with the start
// fixed: an open path, the machine is not sent back home). Any number of actuators: the reference
// mechanism's 5, a described mechanism's own.
#pragma once
#include <vector>

#include "pdcal/common.hpp"

namespace pdcal {

// The run order for commands q (n x a): open nearest-neighbour tour from `start` (a values),
// then 2-opt (start fixed). Returns row indices of q; deterministic (ties: lowest index).
std::vector<int> actuator_tour(const MatrixXdR& q, const Eigen::VectorXd& start);
// Length of the path start -> q[order[0]] -> q[order[1]] ... (Euclidean, mm).
double path_length(const MatrixXdR& q, const Eigen::VectorXd& start, const std::vector<int>& order);

}  // namespace pdcal

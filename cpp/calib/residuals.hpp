// The residual statistics of a calibration (internal to cpp/calib): the pose errors before
// (measured against the targets) and after (measured against the identified model), and the
// point residuals of the identify set.
#pragma once
#include "calib/problem.hpp"

namespace pdcal {
namespace detail {

// cal->before and cal->repeat_spread_mm: the registered measurement against the nominal tool pose.
void residuals_before(const Prepared& p, Calibration* cal);

// cal->after, cal->point_residuals_mm and cal->rms_point_residual_mm of the identified machine
// (r.e, r.T); fin: that machine at every configuration.
void residuals_after(const Prepared& p, const MethodResult& r, const MachineEval& fin, Calibration* cal);

}  // namespace detail
}  // namespace pdcal

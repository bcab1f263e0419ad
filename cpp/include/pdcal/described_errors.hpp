// The generic error model of a described mechanism (pdcal/described_kinematics.hpp): what can be
// wrong with any machine written as a URDF tree cut by closures.
//
// Every joint origin (every URDF joint, fixed ones included) carries 6 errors, a small placement
// error applied after the origin: child = parent * origin * E * motion(q) with
//   E = Trans(dx, dy, dz) * Rx(drx) * Ry(dry) * Rz(drz),
// the translation in the origin frame's axes, the rotation about the origin point (so at first
// order they are 3 prismatic and 3 revolute virtual joints along and about the origin frame's axes,
// through its origin). Every actuated joint carries an offset: the true joint value is the actuator
// reading plus the offset (q = a + offset: the reading is the joint value minus the offset).
//
// Names: <joint>.dx_mm .dy_mm .dz_mm .drx_deg .dry_deg .drz_deg, then <joint>.offset_mm
// (prismatic) or <joint>.offset_deg (revolute). Order: the joints in the description's order (its
// joints, parents before children), 6 each, then the offsets in name_mot's order. Values are in
// engine units (mm, rad), as everywhere in the engine; the names carry the file units.
//
// The identification Jacobian of a configuration is the implicit-function derivative through the
// closures c(q, p) = 0: with the passive joints qp moving so that the loops stay closed,
//   dx/dp = df/dp - df/dqp * pinv(dc/dqp) * dc/dp,
// the least-norm pseudo-inverse (redundant closures, a planar loop closed by a 6d pair, need no
// special case), all derivatives analytic (geometric). An error whose closure columns leave a part
// that no passive motion absorbs cannot be taken up by the loops (the loop is overconstrained for
// it: an out-of-plane error of a planar loop closed by a 6d pair); such errors are reported.
#pragma once
#include <string>
#include <vector>

#include "pdcal/described_kinematics.hpp"

namespace pdcal {

// The kinds of error, in the order of a joint's 6 (then the actuator offset).
enum class DescribedErrorKind { Dx, Dy, Dz, Drx, Dry, Drz, Offset };

struct DescribedError {
  std::string name;
  DescribedErrorKind kind = DescribedErrorKind::Dx;
  int joint = -1;     // index in Description::joints
  int actuator = -1;  // Offset only: index in name_mot
  bool angular = false;  // in rad (a rotation, or a revolute joint's offset), else in mm
  bool rotation() const {
    return kind == DescribedErrorKind::Drx || kind == DescribedErrorKind::Dry || kind == DescribedErrorKind::Drz;
  }
};

// Every generic error of the description, in the order above (6 x joints + actuators).
std::vector<DescribedError> described_errors(const Description& d);
std::vector<std::string> described_error_names(const Description& d);
// A named subset: "full" (every error) or one of the description's pdcal.error_sets; indices into
// described_errors(), ascending. Error naming the set and those that exist otherwise.
std::vector<int> described_error_set(const Description& d, const std::string& set);
// The error indices of a set's entries: each an error name (u1_x.dx_mm) or a joint's group
// <joint>.translation (dx dy dz), <joint>.rotation (drx dry drz), <joint>.origin (all 6) or
// <joint>.offset (an actuated joint's offset). Error naming `where` and the entry otherwise.
std::vector<int> expand_error_entries(const Description& d, const std::vector<std::string>& entries,
                                      const std::string& where);

// An errors file of a description (JSON: {"errors": {"u1_x.dx_mm": 0.1, "leg1.offset": 0.05}}): the
// keys generic names or a joint's groups as error sets write them (each of the group's errors gets
// the value), values in file units (mm, deg); the rest 0. Error naming the file and the key.
Eigen::VectorXd described_errors_from_json(const Description& d, const std::string& text, const std::string& source);
Eigen::VectorXd read_described_errors(const Description& d, const std::string& path);
// The file's text: every error by name, file units.
std::string described_errors_to_json(const Description& d, const Eigen::VectorXd& values);

// The "true machine": the description with error values (one per described_errors(), engine units)
// folded into its joint origins, origin * E, and each offset too (origin * motion(offset), so that
// the same actuator reading gives the joint value plus the offset). Error on a size mismatch or a
// non-finite value.
Description apply_described_errors(const Description& d, const Eigen::VectorXd& values);

// The identification Jacobian at one configuration, over every error of described_errors().
struct DescribedErrorJacobian {
  Eigen::MatrixXd tool;    // 6 x n: d(tool x y z (mm), alpha beta gamma (rad)) / d(errors (mm, rad))
  Eigen::MatrixXd points;  // 3K x n: d(reflector k's base-frame position (mm)) / d(errors), k = 1..K
  // Per error: the part of its closure columns that no passive motion takes up (mm per mm or rad,
  // rotation rows as 100 mm lever arms); above closure_tolerance, the loops cannot absorb the error.
  Eigen::VectorXd closure_gap;
  std::vector<int> breaks_closure;  // the errors whose gap is above the tolerance
};
// q: a configuration on which the loops close (a solution of FK or IK of `model`). It allocates
// its matrices (an identification-time computation, not a controller's loop).
DescribedErrorJacobian described_error_jacobian(const DescribedModel& model, const Eigen::VectorXd& q,
                                                DescribedData& data);
// The same at actuator readings (mm, rad): FK from home first; Error if it does not converge.
DescribedErrorJacobian described_error_jacobian_at(const DescribedModel& model, const Eigen::VectorXd& actuators);

}  // namespace pdcal

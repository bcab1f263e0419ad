// The three identification methods (internal to cpp/calib), each on the prepared problem.
#pragma once
#include "calib/problem.hpp"

namespace pdcal {
namespace detail {

// paper-linear: one step of Eq. (36) at the nominal machine (paper_linear.cpp).
MethodResult identify_paper_linear(const Prepared& p);

// linear: weighted rows, Gauss-Newton on the exact model (linear.cpp).
MethodResult identify_linear(const Prepared& p);

// bundle: Ceres on the reflector points, from the linear solution (bundle.cpp).
MethodResult identify_bundle(const Prepared& p);

// The Gauss-Newton iteration of `linear` with stop tolerance `tol` (linear.cpp); also what the
// bundle starts from: X, the FK starts at the solution, and the sensitivities at nominal.
struct GaussNewton {
  MethodResult r;
  std::vector<Vec6> X;
  std::vector<ExactSensitivity> s_nominal;
  int halvings = 0;  // steps halved because the stepped machine did not assemble (linear.cpp)
};
GaussNewton gauss_newton(const Prepared& p, double tol);

}  // namespace detail
}  // namespace pdcal

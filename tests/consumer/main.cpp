// Links the installed engine and runs the closed-form IK of the home pose.
#include <pdcal/kinematics.hpp>

#include <cmath>
#include <cstdio>

int main() {
  pdcal::Mechanism m;
  pdcal::Geometry g = pdcal::make_geometry(m.nominal(), pdcal::ErrorVector::Zero());
  pdcal::IkSolution s;
  pdcal::KinStatus st = pdcal::ik_solve(g, m.home(), pdcal::StructuralModel::Paper, &s);
  if (!st.ok()) return 1;
  std::printf("q = %.6f %.6f %.6f %.6f %.6f\n", s.q[0], s.q[1], s.q[2], s.q[3], s.q[4]);
  return std::fabs(s.q[0] - 202.786405) < 1e-6 ? 0 : 1;
}

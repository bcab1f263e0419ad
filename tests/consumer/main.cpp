// Links the installed engine as a controller would: the closed-form IK of the home pose,
// then the per-move compensation call of a machine with known errors.
#include <pdcal/compensation.hpp>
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
  if (std::fabs(s.q[0] - 202.786405) > 1e-6) return 1;

  const pdcal::ErrorVector e = pdcal::random_errors(3);
  pdcal::Compensator comp(m, e, pdcal::StructuralModel::Paper);
  double target[5] = {10, 540, 590, 0.02, -0.01};  // tool x y z (mm), alpha beta (rad)
  double q[5], gamma;
  if (comp.compensate(target, q, &gamma) != 0) return 2;
  // the machine with those errors, driven by q, puts the tool on the target
  pdcal::Kinematics k(m, e);
  pdcal::Vec5 qv;
  for (int i = 0; i < 5; ++i) qv[i] = q[i];
  pdcal::Vec6 tool = k.tool_pose(k.fk(qv).X);
  double err = std::fabs(tool[0] - 10) + std::fabs(tool[1] - 540) + std::fabs(tool[2] - 590);
  std::printf("compensated tool error %.3g mm\n", err);
  return err < 1e-8 ? 0 : 3;
}

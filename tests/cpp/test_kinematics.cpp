#include <gtest/gtest.h>

#include "pdcal/kinematics.hpp"

using namespace pdcal;

TEST(Kinematics, HomePoseMatchesReference) {
  Kinematics k(Mechanism::reference(), ErrorVector::Zero());
  Vec5 home;
  home << 0, 550, 500, 0, 0;
  IkSolution s = k.ik(home);
  const double q[5] = {202.786405, 459.619408, 459.619408, 237.286971, 237.286971};
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(s.q[i], q[i], 1e-6) << i;
  EXPECT_NEAR(s.gamma, 0.0, 1e-15);
}

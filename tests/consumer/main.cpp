// Links the installed runtime library (pdcal::runtime) as a controller would: the closed-form
// IK of the home pose, the per-move compensation call of a machine with known errors, and the
// compensation of a calibration file read with pdcal::read_calibration (argv[1]), through the
// README's example.

// README:begin (the README's C++ example, word for word: tests/python/test_readme.py)
#include <pdcal/calibration.hpp>
#include <pdcal/compensation.hpp>

#include <string>

// At start-up: the machine and its calibration (allocates; a bad file throws pdcal::Error).
pdcal::Compensator make_compensator(const std::string& calibration_json) {
  pdcal::Mechanism mech;  // the reference mechanism, or pdcal::Mechanism::from_file(...)
  return pdcal::Compensator(mech, pdcal::read_calibration(calibration_json));
}

// Per move: no allocation, no exception, bounded iterations; 0 = ok, else a pdcal::KinCode.
int move_to(const pdcal::Compensator& comp, const double tool_target[5], double q[5]) {
  double gamma;  // the parasitic rotation that follows (not commanded)
  return comp.compensate(tool_target, q, &gamma);  // tool x y z (mm), alpha beta (rad), base frame
}
// README:end

#include <pdcal/described_compensation.hpp>
#include <pdcal/kinematics.hpp>

#include <cmath>
#include <cstdio>

namespace {

// The tool error of commands q on the machine with errors e against target (mm).
double tool_error(const pdcal::Mechanism& m, const pdcal::ErrorVector& e, pdcal::StructuralModel model,
                  const double q[5], const double target[5]) {
  pdcal::KinematicsOptions ko;
  ko.model = model;
  pdcal::Kinematics k(m, e, ko);
  pdcal::Vec5 qv;
  for (int i = 0; i < 5; ++i) qv[i] = q[i];
  const pdcal::Vec6 tool = k.tool_pose(k.fk(qv).X);
  double err = 0;
  for (int i = 0; i < 3; ++i) err += std::fabs(tool[i] - target[i]);
  return err;
}

// Reads the calibration file, compensates a target with it, and checks that the identified
// machine reaches it. A file that does not exist must throw pdcal::Error.
int check_calibration_file(const pdcal::Mechanism& m, const std::string& path) {
  const pdcal::Calibration cal = pdcal::read_calibration(path);
  std::printf("calibration: %s, %zu identified errors\n", cal.method.c_str(), cal.identified_names().size());
  if (cal.identified_names().size() != 35) return 4;
  const pdcal::Compensator comp = make_compensator(path);
  double target[5] = {-20, 560, 570, -0.03, 0.04};
  double q[5];
  if (move_to(comp, target, q) != 0) return 5;
  const double err = tool_error(m, cal.errors, cal.model, q, target);
  std::printf("calibrated tool error %.3g mm\n", err);
  if (!(err < 1e-8)) return 6;
  try {
    pdcal::read_calibration(path + ".missing");
    return 7;
  } catch (const pdcal::Error& e) {
    std::printf("missing file: %s\n", e.what());
  }
  return 0;
}

// A described mechanism (argv[2], a URDF with its YAML beside it) through the runtime alone: the
// readings of a pose 10 mm above home on the nominal machine, and FK of them back.
int check_description(const std::string& urdf) {
  const pdcal::DescribedModel d(pdcal::read_description(urdf));
  pdcal::DescribedCompensator comp(d, Eigen::VectorXd());
  Eigen::VectorXd x = comp.home_commanded(), a(comp.num_actuators()), back(comp.num_commanded());
  x[2] += 10;
  if (comp.compensate(x.data(), a.data()) != 0 || !comp.forward(a.data(), back.data()).ok()) return 10;
  const double err = (back - x).cwiseAbs().maxCoeff();
  std::printf("described %s: %d actuators, first reading %.6f, forward(inverse) error %.3g\n",
              d.description().name.c_str(), comp.num_actuators(), a[0], err);
  return err < 1e-9 ? 0 : 11;
}

}  // namespace

int main(int argc, char** argv) {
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
  const double err = tool_error(m, e, pdcal::StructuralModel::Paper, q, target);
  std::printf("compensated tool error %.3g mm\n", err);
  if (!(err < 1e-8)) return 3;

  if (argc < 2) {
    std::printf("usage: consumer CALIBRATION.json\n");
    return 8;
  }
  try {
    const int rc = check_calibration_file(m, argv[1]);
    if (rc != 0 || argc < 3) return rc;
    return check_description(argv[2]);
  } catch (const pdcal::Error& ex) {
    std::printf("calibration file: %s\n", ex.what());
    return 9;
  }
}

// Test helper of the C API's described handle (the c_api_described test): writes a described
// calibration (pdcal-described-calibration) of a description whose identified errors are a
// seeded random draw over an error set, uniform in +-0.2 mm (angles +-0.2 mrad).
//
//   pdcal_c_described_cal URDF ERROR_SET SEED OUT.json
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <random>

#include "pdcal/described_calibration.hpp"
#include "pdcal/described_errors.hpp"

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s URDF ERROR_SET SEED OUT.json\n", argv[0]);
    return 2;
  }
  try {
    const pdcal::Description d = pdcal::read_description(argv[1]);
    const auto all = pdcal::described_errors(d);
    pdcal::DescribedCalibration c;
    c.mechanism = pdcal::description_fingerprint(d);
    c.method = "given";
    c.error_set = argv[2];
    c.error_names = pdcal::described_error_names(d);
    c.errors = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(all.size()));
    c.identified.assign(all.size(), 0);
    c.stddev.setZero(c.errors.size());
    std::mt19937 rng(static_cast<unsigned>(std::strtoul(argv[3], nullptr, 10)));
    std::uniform_real_distribution<double> u(-0.2, 0.2);
    for (int i : pdcal::described_error_set(d, argv[2])) {
      c.errors[i] = all[i].angular ? 1e-3 * u(rng) : u(rng);
      c.identified[i] = 1;
    }
    c.converged = true;
    pdcal::write_file_atomic(argv[4], pdcal::described_calibration_to_json(c));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pdcal_c_described_cal: %s\n", e.what());
    return 2;
  }
  return 0;
}

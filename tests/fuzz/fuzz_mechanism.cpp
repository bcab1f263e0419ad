// Mechanism JSON of `--mechanism` (and the "mechanism" key of a calibration).
#include "fuzz_util.hpp"
#include "pdcal/mechanism.hpp"

namespace {
void require_finite_nominal(const pdcal::Nominal& n) {
  using pdcal_fuzz::require_finite;
  require_finite(n.d, "d");
  require_finite(n.h, "h");
  for (double v : n.phi) require_finite(v, "phi");
  for (double v : n.l) require_finite(v, "l");
  require_finite(n.t, "t");
  require_finite(n.reflectors, "reflectors");
  for (int i = 0; i < 5; ++i) {
    require_finite(n.q_lo[i], "actuator limit");
    require_finite(n.q_hi[i], "actuator limit");
    require_finite(n.grid[i].lo, "workspace");
    require_finite(n.grid[i].hi, "workspace");
    if (n.grid[i].count < 1) pdcal_fuzz::broken("a workspace count below 1");
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  pdcal_fuzz::run([&] {
    const pdcal::Mechanism m = pdcal::Mechanism::from_json(pdcal_fuzz::text(data, size), pdcal_fuzz::kSource);
    require_finite_nominal(m.nominal());
    pdcal_fuzz::require_finite(m.home(), "home pose");
    // What to_json writes must read back.
    require_finite_nominal(pdcal::Mechanism::from_json(m.to_json(), pdcal_fuzz::kSource).nominal());
  });
  return 0;
}

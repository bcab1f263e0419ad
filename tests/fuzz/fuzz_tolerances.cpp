// Tolerances JSON of `identify --prior` (format pdcal-tolerances): the prior's sigmas and means.
#include "fuzz_util.hpp"
#include "pdcal/identification.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  pdcal_fuzz::run([&] {
    const pdcal::ErrorPrior p = pdcal::tolerances_from_json(pdcal_fuzz::text(data, size), pdcal_fuzz::kSource);
    pdcal_fuzz::require_finite(p.sigma, "tolerances");
    pdcal_fuzz::require_finite(p.mean, "mean");
    if ((p.sigma.array() < 0).any()) pdcal_fuzz::broken("a negative tolerance was accepted");
  });
  return 0;
}

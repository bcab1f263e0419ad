// Errors JSON of `--errors`: {"errors": {"g1_mm": 0.1, "phi1_deg": 0.01}}.
#include "fuzz_util.hpp"
#include "pdcal/mechanism.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  pdcal_fuzz::run([&] {
    const pdcal::ErrorVector e = pdcal::errors_from_json(pdcal_fuzz::text(data, size), pdcal_fuzz::kSource);
    pdcal_fuzz::require_finite(e, "errors");
    // What errors_to_json writes must read back.
    const pdcal::ErrorVector again = pdcal::errors_from_json(pdcal::errors_to_json(e), pdcal_fuzz::kSource);
    pdcal_fuzz::require_finite(again, "errors read back");
  });
  return 0;
}

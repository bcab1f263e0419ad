// Non-geometric errors JSON of `simulate --nongeometric` (format pdcal-nongeometric): each
// effect's parameters; what nongeometric_to_json writes must read back.
#include "fuzz_util.hpp"
#include "pdcal/nongeometric.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  pdcal_fuzz::run([&] {
    const pdcal::NonGeometric n = pdcal::nongeometric_from_json(pdcal_fuzz::text(data, size), pdcal_fuzz::kSource);
    pdcal::nongeometric_from_json(pdcal::nongeometric_to_json(n), pdcal_fuzz::kSource);
  });
  return 0;
}

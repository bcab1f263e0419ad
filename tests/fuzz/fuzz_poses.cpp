// Poses CSV of `ik`, `identifiability --configurations`, `plan --candidates`: x_mm..beta_deg.
#include "fuzz_table.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  pdcal_fuzz::fuzz_table(data, size, pdcal::pose5_columns());
  return 0;
}

// Actuators CSV of `fk`: g1_mm..g5_mm.
#include "fuzz_table.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  pdcal_fuzz::fuzz_table(data, size, pdcal::q_columns());
  return 0;
}

// Targets CSV of `compensate`: tool_x_mm,tool_y_mm,tool_z_mm,alpha_deg,beta_deg.
#include "fuzz_table.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  pdcal_fuzz::fuzz_table(data, size, pdcal::tool_target_columns());
  return 0;
}

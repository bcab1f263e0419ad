// PLAN.csv of `pdcal plan`, read back by `simulate --identify` and `pdcal.planning.load_plan`
// for its targets x_mm..beta_deg; its commands g1_mm..g5_mm are read too.
#include "fuzz_table.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> columns = pdcal::pose5_columns();
  for (const auto& c : pdcal::q_columns()) columns.push_back(c);
  pdcal_fuzz::fuzz_table(data, size, columns);
  return 0;
}

// The contract every fuzz target holds for a reader of outside data: the reader returns a
// result whose every number is finite, or throws pdcal::Error with a one-line message naming
// the input; anything else (another exception, a crash, undefined behaviour, a hang, a NaN)
// aborts, so that libFuzzer keeps the input as a finding.
#pragma once
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "pdcal/common.hpp"

namespace pdcal_fuzz {

// The name the targets give their input; every error message must contain it.
inline const std::string kSource = "fuzz-input";
// A plan of pdcal plan's columns: two configurations and a drift check before them (the plan
// the point-list readers map the fuzzed points onto).
inline const char* const kPlan =
    "x_mm,y_mm,z_mm,alpha_deg,beta_deg,g1_mm,g2_mm,g3_mm,g4_mm,g5_mm,drift_check\n"
    "0,0,700,0,0,200,460,460,237,237,1\n"
    "10,-20,690,5,-5,201,455,462,236,238,0\n"
    "-30,25,710,-8,6,199,465,457,238,236,0\n";

inline std::string text(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

[[noreturn]] inline void broken(const std::string& what) {
  std::fprintf(stderr, "pdcal fuzz: contract broken: %s\n", what.c_str());
  std::abort();
}

template <class Derived>
void require_finite(const Eigen::DenseBase<Derived>& m, const char* what) {
  if (!m.derived().allFinite()) broken(std::string("a number of the result is not finite: ") + what);
}
inline void require_finite(double v, const char* what) {
  if (!std::isfinite(v)) broken(std::string("a number of the result is not finite: ") + what);
}

// Runs a reader: success, or a pdcal::Error whose message names the input on one line.
template <class F>
void run(F&& reader, const std::string& source = kSource) {
  try {
    reader();
  } catch (const pdcal::Error& e) {
    const std::string m = e.what();
    if (m.find(source) == std::string::npos) broken("the message does not name the input: " + m);
    if (m.find('\n') != std::string::npos) broken("the message is not one line: " + m);
  } catch (const std::exception& e) {
    broken(std::string("an exception other than pdcal::Error: ") + e.what());
  } catch (...) {
    broken("an exception other than pdcal::Error (not a std::exception)");
  }
}

}  // namespace pdcal_fuzz

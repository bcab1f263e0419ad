// SHA-256 (FIPS 180-4), for the provenance of calibration files; no dependency.
#pragma once
#include <string>

namespace pdcal {

// SHA-256 of bytes, as 64 lower-case hex digits.
std::string sha256_hex(const std::string& bytes);

}  // namespace pdcal

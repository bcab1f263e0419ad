// The checks of a tolerances file (format pdcal-tolerances, version 1, a "tolerances" key), shared
// by the reference mechanism's reader (tolerances.cpp) and a description's (described_identifiability.cpp).
#pragma once
#include <nlohmann/json.hpp>
#include <string>

namespace pdcal::detail {

// The parsed document, its format, version and "tolerances" key checked; Error naming `source` and the key.
nlohmann::ordered_json tolerances_document(const std::string& text, const std::string& source);

}  // namespace pdcal::detail

// Reading JSON files (mechanism, errors, calibration): whatever nlohmann::json throws on bad
// text becomes a pdcal::Error naming the file and, where known, the line and column.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

namespace pdcal {

// Deeper nesting is an error: no pdcal file goes past 6 levels, and nlohmann's dump recurses.
constexpr int kMaxJsonDepth = 64;

// Parses text from source (for the messages): malformed JSON, a number out of the range of a
// double and nesting deeper than kMaxJsonDepth throw pdcal::Error.
nlohmann::ordered_json parse_json(const std::string& text, const std::string& source);

}  // namespace pdcal

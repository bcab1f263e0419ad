#include "core/json.hpp"

#include <algorithm>

#include "pdcal/common.hpp"

namespace pdcal {

namespace {
// " at line L, column C" of the first occurrence of token in text ("" when absent).
std::string place_of(const std::string& text, const std::string& token) {
  const std::size_t at = token.empty() ? std::string::npos : text.find(token);
  if (at == std::string::npos) return "";
  const std::size_t nl = text.rfind('\n', at);
  const auto line = 1 + std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(at), '\n');
  return " at line " + std::to_string(line) + ", column " + std::to_string(nl == std::string::npos ? at + 1 : at - nl);
}
}  // namespace

nlohmann::ordered_json parse_json(const std::string& text, const std::string& source) {
  using json = nlohmann::ordered_json;
  const json::parser_callback_t depth_check = [&](int depth, json::parse_event_t, json&) {
    if (depth > kMaxJsonDepth)
      throw Error(source + ": malformed JSON: nesting deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    return true;
  };
  try {
    return json::parse(text, depth_check);
  } catch (const json::parse_error& e) {
    std::string m = e.what();  // "[json.exception.parse_error.101] parse error at line 1, column 10: ..."
    const std::size_t tag = m.find("] ");
    if (m.rfind("[json.exception.", 0) == 0 && tag != std::string::npos) m = m.substr(tag + 2);
    throw Error(source + ": malformed JSON: " + m);
  } catch (const json::exception& e) {
    // out_of_range.406 "number overflow parsing '1e999'": the place is where the number first appears.
    const std::string m = e.what();
    const std::size_t a = m.find('\''), b = m.rfind('\'');
    throw Error(source + ": malformed JSON" + place_of(text, a < b ? m.substr(a + 1, b - a - 1) : "") +
                ": a number out of the range of a double: " + m);
  }
}

}  // namespace pdcal

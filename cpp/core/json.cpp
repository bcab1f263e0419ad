#include "core/json.hpp"

#include <algorithm>
#include <cmath>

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

void JsonReader::fail(const std::string& key, const std::string& why) const {
  throw Error(source + ": key '" + key + "': " + why);
}

void JsonReader::only(const Json& j, const std::string& key, const std::set<std::string>& allowed) const {
  if (!j.is_object()) fail(key, "expected an object");
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!allowed.count(it.key())) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      fail(child(key, it.key()), "unknown key (expected one of " + list + ")");
    }
}

const JsonReader::Json& JsonReader::at(const Json& j, const std::string& name, const std::string& key) const {
  if (!j.is_object()) fail(key, "expected an object");
  auto it = j.find(name);
  if (it == j.end()) fail(child(key, name), "missing");
  return *it;
}

double JsonReader::num(const Json& j, const std::string& key) const {
  if (!j.is_number()) fail(key, "expected a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(key, "not a finite number");
  return v;
}

double JsonReader::num(const Json& j, const std::string& key, double lo, double hi) const {
  const double v = num(j, key);
  if (v < lo || v > hi) fail(key, format_double(v) + " is outside [" + format_double(lo) + ", " + format_double(hi) + "]");
  return v;
}

std::vector<double> JsonReader::numbers(const Json& j, const std::string& key) const {
  if (!j.is_array()) fail(key, "expected an array of numbers");
  std::vector<double> v;
  v.reserve(j.size());
  for (std::size_t i = 0; i < j.size(); ++i) v.push_back(num(j[i], item(key, i)));
  return v;
}

}  // namespace pdcal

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

Eigen::VectorXd JsonReader::vec(const Json& j, const std::string& key) const {
  const std::vector<double> v = numbers(j, key);
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

Eigen::MatrixXd JsonReader::matrix(const Json& j, const std::string& key, Eigen::Index rows, Eigen::Index cols) const {
  if (!j.is_array()) fail(key, "expected an array of rows");
  const Eigen::Index r = static_cast<Eigen::Index>(j.size());
  if (rows >= 0 && r != rows) fail(key, "expected " + std::to_string(rows) + " rows");
  Eigen::Index c = cols;
  if (r > 0) {
    if (!j[0].is_array()) fail(key, "expected an array of rows");
    if (c < 0) c = static_cast<Eigen::Index>(j[0].size());
  }
  if (c < 0) c = 0;
  Eigen::MatrixXd M(r, c);
  for (Eigen::Index a = 0; a < r; ++a) {
    const Json& row = j[static_cast<std::size_t>(a)];
    if (!row.is_array() || static_cast<Eigen::Index>(row.size()) != c)
      fail(key, "row " + std::to_string(a) + ": expected " + std::to_string(c) + " numbers");
    for (Eigen::Index b = 0; b < c; ++b)
      M(a, b) = num(row[static_cast<std::size_t>(b)], item(item(key, static_cast<std::size_t>(a)), static_cast<std::size_t>(b)));
  }
  return M;
}

Eigen::Isometry3d JsonReader::rigid_transform(const Json& j, const std::string& key) const {
  const Eigen::MatrixXd T = matrix(j, key, 4, 4);
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0)
    fail(key, "the upper-left 3x3 block is not a rotation");
  if (std::abs(T(3, 0)) + std::abs(T(3, 1)) + std::abs(T(3, 2)) + std::abs(T(3, 3) - 1) > 1e-12)
    fail(key, "the last row must be 0 0 0 1");
  Eigen::Isometry3d iso;
  iso.matrix() = T;
  return iso;
}

nlohmann::ordered_json matrix_json(const Eigen::MatrixXd& m) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    nlohmann::ordered_json row = nlohmann::ordered_json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    a.push_back(row);
  }
  return a;
}

}  // namespace pdcal

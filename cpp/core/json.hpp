// Reading JSON files (mechanism, errors, calibration): whatever nlohmann::json throws on bad
// text becomes a pdcal::Error naming the file and, where known, the line and column.
#pragma once
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace pdcal {

// Deeper nesting is an error: no pdcal file goes past 6 levels, and nlohmann's dump recurses.
constexpr int kMaxJsonDepth = 64;

// Parses text from source (for the messages): malformed JSON, a number out of the range of a
// double and nesting deeper than kMaxJsonDepth throw pdcal::Error.
nlohmann::ordered_json parse_json(const std::string& text, const std::string& source);

// Checks on a parsed pdcal file whose errors name the file and the path of the key:
// "<source>: key 'gravity.com_mm[2]': not a finite number". The readers of the calibration,
// second-stage and non-geometric files derive their own helpers from it.
struct JsonReader {
  using Json = nlohmann::ordered_json;
  std::string source;

  [[noreturn]] void fail(const std::string& key, const std::string& why) const;
  // The path of member name below key ("" is the document).
  static std::string child(const std::string& key, const std::string& name) {
    return key.empty() ? name : key + "." + name;
  }
  static std::string item(const std::string& key, std::size_t i) { return key + "[" + std::to_string(i) + "]"; }
  // j (at key) is an object whose keys are all in allowed.
  void only(const Json& j, const std::string& key, const std::set<std::string>& allowed) const;
  // Member name of the object j (at key); missing is an error.
  const Json& at(const Json& j, const std::string& name, const std::string& key) const;
  // A finite number; with lo, hi: in [lo, hi].
  double num(const Json& j, const std::string& key) const;
  double num(const Json& j, const std::string& key, double lo, double hi) const;
  // An array of finite numbers.
  std::vector<double> numbers(const Json& j, const std::string& key) const;
  Eigen::VectorXd vec(const Json& j, const std::string& key) const;
  // An array of rows of finite numbers; rows, cols >= 0: that shape.
  Eigen::MatrixXd matrix(const Json& j, const std::string& key, Eigen::Index rows = -1, Eigen::Index cols = -1) const;
  // A 4 x 4 rigid transform: the upper-left 3 x 3 block a rotation, the last row 0 0 0 1.
  Eigen::Isometry3d rigid_transform(const Json& j, const std::string& key) const;
};

// A matrix as an array of rows (what JsonReader::matrix reads).
nlohmann::ordered_json matrix_json(const Eigen::MatrixXd& m);

}  // namespace pdcal

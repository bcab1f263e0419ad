// Common types, the error class and small helpers shared by every area of the engine.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <stdexcept>
#include <string>

namespace pdcal {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;  // degrees -> radians

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Vec5 = Eigen::Matrix<double, 5, 1>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
// N x k arrays as numpy hands them over (C order).
using MatrixXdR = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Every error the engine reports on bad input or a failed solve. The message names
// the file, row, key, pose index or limb it concerns. Python sees it as ValueError.
class Error : public std::runtime_error {
 public:
  // One line: control characters (a file's keys and fields may hold them) become escapes (\n, \x01).
  explicit Error(const std::string& message);
};

// Writes `text` to `path` whole or not at all (temporary file, then rename).
// path "-" writes to stdout.
void write_file_atomic(const std::string& path, const std::string& text);
// Reads a whole file; throws Error naming the path when it cannot.
std::string read_file(const std::string& path);
// Formats a double so that it round-trips (17 significant digits, shortest form).
std::string format_double(double v);

}  // namespace pdcal

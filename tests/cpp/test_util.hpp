// Helpers shared by the C++ tests: a scratch folder per suite, writing files, running pdcal_cpp,
// central-difference Jacobians.
#pragma once
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <functional>
#include <fstream>
#include <stdexcept>
#include <string>

#include "pdcal/common.hpp"

namespace pdcal_test {

// The message of the pdcal::Error f throws (a failure, and "", when it throws none).
inline std::string expect_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const pdcal::Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no Error";
  return "";
}

// PDCAL_BINARY_DIR/test_tmp_<name>, created once.
inline std::string scratch_dir(const std::string& name) {
  const std::string p = std::string(PDCAL_BINARY_DIR) + "/test_tmp_" + name;
  const std::string cmd = "mkdir -p '" + p + "'";
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("mkdir failed: " + p);
  return p;
}

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

// Runs pdcal_cpp with args (stdout discarded); returns the exit code, stderr in *err.
inline int run_cli(const std::string& dir, const std::string& args, std::string* err) {
  const std::string ef = dir + "/stderr.txt";
  const std::string cmd = std::string("'") + PDCAL_CLI + "' " + args + " > /dev/null 2> '" + ef + "'";
  const int rc = std::system(cmd.c_str());
  if (err) *err = pdcal::read_file(ef);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// Central-difference Jacobian of f at x: column k is (f(x + h_k e_k) - f(x - h_k e_k)) / (2 h_k).
// f maps an Eigen::VectorXd to something convertible to an Eigen::VectorXd.
template <class F>
Eigen::MatrixXd numeric_jacobian(F f, const Eigen::VectorXd& x, const Eigen::VectorXd& h) {
  Eigen::MatrixXd J;
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    Eigen::VectorXd xp = x, xm = x;
    xp[k] += h[k];
    xm[k] -= h[k];
    const Eigen::VectorXd d = (Eigen::VectorXd(f(xp)) - Eigen::VectorXd(f(xm))) / (2 * h[k]);
    if (k == 0) J.resize(d.size(), x.size());
    J.col(k) = d;
  }
  return J;
}
// The same with one step for every coordinate.
template <class F>
Eigen::MatrixXd numeric_jacobian(F f, const Eigen::VectorXd& x, double h) {
  return numeric_jacobian(f, x, Eigen::VectorXd::Constant(x.size(), h));
}

}  // namespace pdcal_test

#include "core/table.hpp"

#include <cmath>
#include <cstdlib>
#include <sstream>

namespace pdcal {

int Table::column(const std::string& name) const {
  for (size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == name) return static_cast<int>(i);
  return -1;
}

namespace {
std::string trim(const std::string& s) {
  size_t b = s.find_first_not_of(" \t\r"), e = s.find_last_not_of(" \t\r");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream ss(line);
  while (std::getline(ss, cur, ',')) out.push_back(trim(cur));
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}
std::string stem(const std::string& name) {
  auto us = name.rfind('_');
  return us == std::string::npos ? name : name.substr(0, us);
}
}  // namespace

Table parse_table(const std::string& text, const std::string& source) {
  Table t;
  t.source = source;
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  std::vector<std::vector<double>> rows;
  bool header = false;
  while (std::getline(in, line)) {
    ++lineno;
    if (trim(line).empty()) continue;
    auto f = split(trim(line));
    if (!header) {
      for (auto& c : f) {
        if (c.empty()) throw Error(source + ":" + std::to_string(lineno) + ": empty column name in the header");
        for (auto& o : t.columns)
          if (o == c) throw Error(source + ":" + std::to_string(lineno) + ": column " + c + " appears twice");
        t.columns.push_back(c);
      }
      header = true;
      continue;
    }
    if (f.size() != t.columns.size())
      throw Error(source + ":" + std::to_string(lineno) + ": expected " + std::to_string(t.columns.size()) +
                  " fields, got " + std::to_string(f.size()));
    std::vector<double> r(f.size());
    for (size_t k = 0; k < f.size(); ++k) {
      char* end = nullptr;
      const char* s = f[k].c_str();
      double v = std::strtod(s, &end);
      if (f[k].empty() || *end != '\0')
        throw Error(source + ":" + std::to_string(lineno) + ": column " + t.columns[k] + ": '" + f[k] + "' is not a number");
      if (!std::isfinite(v))
        throw Error(source + ":" + std::to_string(lineno) + ": column " + t.columns[k] + ": '" + f[k] + "' is not a finite number");
      r[k] = v;
    }
    rows.push_back(std::move(r));
  }
  if (!header) throw Error(source + ": empty file (no header)");
  t.data.resize(rows.size(), t.columns.size());
  for (size_t i = 0; i < rows.size(); ++i)
    for (size_t k = 0; k < rows[i].size(); ++k) t.data(i, k) = rows[i][k];
  return t;
}

Table read_table(const std::string& path) { return parse_table(read_file(path), path); }

MatrixXdR table_columns(const Table& t, const std::vector<std::string>& names) {
  MatrixXdR out(t.data.rows(), names.size());
  std::vector<std::string> missing;
  for (size_t k = 0; k < names.size(); ++k) {
    int c = t.column(names[k]);
    if (c < 0) {
      std::string hint;
      for (auto& have : t.columns)
        if (stem(have) == stem(names[k])) hint = " (found " + have + ": the unit must be " + names[k].substr(stem(names[k]).size() + 1) + ")";
      missing.push_back(names[k] + hint);
      continue;
    }
    const bool deg = names[k].size() > 4 && names[k].compare(names[k].size() - 4, 4, "_deg") == 0;
    if (t.data.rows() > 0) out.col(k) = t.data.col(c) * (deg ? kDeg : 1.0);  // a block of no rows is UB in Eigen
  }
  if (!missing.empty()) {
    std::string m;
    for (auto& s : missing) m += (m.empty() ? "" : ", ") + s;
    throw Error(t.source + ": missing column" + (missing.size() > 1 ? "s " : " ") + m);
  }
  return out;
}

void set_table_columns(Table* t, const std::vector<std::string>& names, const MatrixXdR& values) {
  if (t->data.rows() == 0 && t->columns.empty()) t->data.resize(values.rows(), 0);
  for (size_t k = 0; k < names.size(); ++k) {
    int c = t->column(names[k]);
    if (c < 0) {
      t->columns.push_back(names[k]);
      t->data.conservativeResize(Eigen::NoChange, t->data.cols() + 1);
      c = static_cast<int>(t->data.cols()) - 1;
    }
    const bool deg = names[k].size() > 4 && names[k].compare(names[k].size() - 4, 4, "_deg") == 0;
    if (values.rows() > 0) t->data.col(c) = values.col(k) / (deg ? kDeg : 1.0);  // a block of no rows is UB in Eigen
  }
}

std::string format_table(const Table& t) {
  std::string s;
  for (size_t k = 0; k < t.columns.size(); ++k) s += (k ? "," : "") + t.columns[k];
  s += "\n";
  for (Eigen::Index i = 0; i < t.data.rows(); ++i) {
    for (Eigen::Index k = 0; k < t.data.cols(); ++k) {
      if (!std::isfinite(t.data(i, k))) throw Error("refusing to write a non-finite number (row " + std::to_string(i) + ", column " + t.columns[k] + ")");
      s += (k ? "," : "") + format_double(t.data(i, k));
    }
    s += "\n";
  }
  return s;
}

void write_table(const std::string& path, const Table& t) { write_file_atomic(path, format_table(t)); }

const std::vector<std::string>& pose5_columns() {
  static const std::vector<std::string> c{"x_mm", "y_mm", "z_mm", "alpha_deg", "beta_deg"};
  return c;
}
const std::vector<std::string>& q_columns() {
  static const std::vector<std::string> c{"g1_mm", "g2_mm", "g3_mm", "g4_mm", "g5_mm"};
  return c;
}
const std::vector<std::string>& pose6_columns() {
  static const std::vector<std::string> c{"x_mm", "y_mm", "z_mm", "alpha_deg", "beta_deg", "gamma_deg"};
  return c;
}
const std::vector<std::string>& tool6_columns() {
  static const std::vector<std::string> c{"tool_x_mm", "tool_y_mm", "tool_z_mm", "tool_alpha_deg", "tool_beta_deg", "tool_gamma_deg"};
  return c;
}
const std::vector<std::string>& tool_target_columns() {
  static const std::vector<std::string> c{"tool_x_mm", "tool_y_mm", "tool_z_mm", "alpha_deg", "beta_deg"};
  return c;
}

}  // namespace pdcal

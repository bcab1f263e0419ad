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
  const char* ws = " \t\r\f\v";
  size_t b = s.find_first_not_of(ws), e = s.find_last_not_of(ws);
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    out.push_back(trim(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}
std::string stem(const std::string& name) {
  auto us = name.rfind('_');
  return us == std::string::npos ? name : name.substr(0, us);
}
}  // namespace

std::vector<CsvLine> csv_lines(const std::string& text) {
  std::vector<CsvLine> out;
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const std::string t = trim(line);
    if (!t.empty()) out.push_back({lineno, split(t)});
  }
  return out;
}

namespace {
void parse_header(const CsvLine& l, const std::string& source, Table* t) {
  for (auto& c : l.fields) {
    if (c.empty()) throw Error(source + ":" + std::to_string(l.line) + ": empty column name in the header");
    for (auto& o : t->columns)
      if (o == c) throw Error(source + ":" + std::to_string(l.line) + ": column " + c + " appears twice");
    t->columns.push_back(c);
  }
}
std::vector<double> parse_row(const CsvLine& l, const std::string& source, const Table& t) {
  const auto& f = l.fields;
  const std::string where = source + ":" + std::to_string(l.line) + ": ";
  if (f.size() != t.columns.size())
    throw Error(where + "expected " + std::to_string(t.columns.size()) + " fields, got " + std::to_string(f.size()));
  std::vector<double> r(f.size());
  for (size_t k = 0; k < f.size(); ++k) {
    char* end = nullptr;
    const char* s = f[k].c_str();
    double v = std::strtod(s, &end);
    if (f[k].empty() || *end != '\0') throw Error(where + "column " + t.columns[k] + ": '" + f[k] + "' is not a number");
    if (!std::isfinite(v))
      throw Error(where + "column " + t.columns[k] + ": '" + f[k] + "' is not a finite number");
    r[k] = v;
  }
  return r;
}
}  // namespace

Table parse_table(const std::string& text, const std::string& source) {
  Table t;
  t.source = source;
  const std::vector<CsvLine> lines = csv_lines(text);
  if (lines.empty()) throw Error(source + ": empty file (no header)");
  parse_header(lines[0], source, &t);
  t.data.resize(static_cast<Eigen::Index>(lines.size() - 1), static_cast<Eigen::Index>(t.columns.size()));
  for (size_t i = 1; i < lines.size(); ++i) {
    const std::vector<double> r = parse_row(lines[i], source, t);
    for (size_t k = 0; k < r.size(); ++k) t.data(static_cast<Eigen::Index>(i - 1), static_cast<Eigen::Index>(k)) = r[k];
  }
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

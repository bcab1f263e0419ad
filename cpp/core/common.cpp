#include "pdcal/common.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

namespace pdcal {

namespace {

// Writes all of text to fd; false on a write error.
bool write_all(int fd, const std::string& text) {
  const char* p = text.data();
  size_t left = text.size();
  while (left > 0) {
    ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n;
    left -= static_cast<size_t>(n);
  }
  return true;
}

// The message on one line: control characters as escapes.
std::string one_line(const std::string& m) {
  std::string out;
  for (char ch : m) {
    const auto u = static_cast<unsigned char>(ch);
    if (u >= 0x20 && u != 0x7f) {
      out += ch;
    } else if (ch == '\n' || ch == '\r' || ch == '\t') {
      out += ch == '\n' ? "\\n" : ch == '\r' ? "\\r" : "\\t";
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", u);
      out += buf;
    }
  }
  return out;
}
}  // namespace

Error::Error(const std::string& message) : std::runtime_error(one_line(message)) {}

// A temporary file of its own (mkstemp: two writers never share one) next to path, synced,
// made rw-r--r-- (as the Python helper), then renamed over path: a reader sees the old file or the whole new one, never a part.
void write_file_atomic(const std::string& path, const std::string& text) {
  if (path == "-") {
    std::cout << text;
    std::cout.flush();
    return;
  }
  std::vector<char> tmp(path.begin(), path.end());
  for (char c : std::string(".tmp.XXXXXX")) tmp.push_back(c);
  tmp.push_back('\0');
  int fd = ::mkstemp(tmp.data());
  if (fd < 0) throw Error("cannot write " + path + ": " + std::strerror(errno));
  bool ok = ::fchmod(fd, 0644) == 0 && write_all(fd, text) && ::fsync(fd) == 0;
  std::string why = std::strerror(errno);
  ok = (::close(fd) == 0) && ok;
  if (ok && std::rename(tmp.data(), path.c_str()) == 0) return;
  if (ok) why = std::strerror(errno);
  std::remove(tmp.data());
  throw Error("cannot write " + path + ": " + why);
}

std::string read_file(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) throw Error("cannot read " + path + ": is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read " + path + ": " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string format_double(double v) {
  if (v == 0.0) return "0";
  // printf's %.{p}g for the least p >= 10 that reads back as v. std::to_chars gives the shortest
  // round-trip digits (k of them) at once: no p < k reads back, so the search starts at
  // max(10, k), and the check is kept for the rare value where p = k does not.
  char buf[40];
  auto shortest = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::scientific);
  int digits = 0;
  for (const char* c = buf; c < shortest.ptr && *c != 'e'; ++c) digits += (*c >= '0' && *c <= '9');
  for (int prec = std::max(10, digits); prec <= 17; ++prec) {
    const auto r = std::to_chars(buf, buf + sizeof buf - 1, v, std::chars_format::general, prec);
    *r.ptr = '\0';
    double back = 0.0;
    std::from_chars(buf, r.ptr, back);
    if (back == v) break;
  }
  return buf;
}

}  // namespace pdcal

// What --version prints: the package version and the git commit the build was configured from.
// The commit lives in one generated source (build_info.cpp.in, filled in by CMake's configure
// step), so that a new commit recompiles that file only.
#pragma once
#include <string>

namespace pdcal {

// The short git commit of the source tree at configure time; "unknown" outside a git checkout.
const char* git_commit();

// "0.1.0 (git abc1234)": the version line of both CLIs, after the program's name.
std::string version_string();

}  // namespace pdcal

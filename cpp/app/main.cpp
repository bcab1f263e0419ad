// pdcal_cpp: the compiled CLI. Its definition (cli.hpp) is the one the Python `pdcal` runs for
// the engine commands. Exit 0 on success, 2 on bad input, 3 on an internal error.
#include <string>
#include <vector>

#include "app/cli.hpp"

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  return pdcal::run_cli(args, "pdcal_cpp");
}

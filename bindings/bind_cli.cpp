// The engine commands' command line (app/cli.hpp), run in-process for the Python `pdcal`.
#include <pybind11/stl.h>

#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "app/cli.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;

namespace {

void flush_python_streams() {
  for (const char* name : {"stdout", "stderr"}) {
    py::object stream = py::module_::import("sys").attr(name);
    if (!stream.is_none()) stream.attr("flush")();
  }
}

py::dict run_dict(int code, const CliRun& r) {
  using namespace pybind11::literals;
  return py::dict("code"_a = code, "command"_a = r.command, "mechanism"_a = r.common.mechanism,
                  "model"_a = r.common.model, "threads"_a = r.common.threads, "plots"_a = r.plots,
                  "plan_csv"_a = r.plan_csv, "plan_json"_a = r.plan_json, "out_dir"_a = r.out_dir, "seed"_a = r.seed,
                  "described"_a = r.described);
}

void BindCli(py::module_& m) {
  m.def("run_cli",
        [](const std::vector<std::string>& args, const std::string& prog,
           const std::vector<std::pair<std::string, std::string>>& extra_commands, bool draws_plots) {
          flush_python_streams();
          CliHost host;
          host.extra_commands = extra_commands;
          host.draws_plots = draws_plots;
          CliRun run;
          int code = 0;
          {
            py::gil_scoped_release nogil;
            code = run_cli(args, prog, host, &run);
          }
          return run_dict(code, run);
        },
        py::arg("args"), py::arg("prog") = "pdcal", py::arg("extra_commands") = std::vector<std::pair<std::string, std::string>>{},
        py::arg("draws_plots") = false,
        "Runs an engine command as pdcal_cpp does (output on the process' stdout and stderr). Returns a dict: "
        "code (0 ok, 2 bad input, 3 internal error), command (empty for --help), mechanism, model, threads, "
        "plots, plan_csv, plan_json (plan), out_dir, seed (validate-model), described (--mechanism named a description).");
  m.def("cli_common_options", [] {
        std::vector<std::tuple<std::string, std::string, std::string>> out;
        for (const CliOptionDoc& d : common_option_docs()) out.emplace_back(d.flag, d.help, d.default_value);
        return out;
      },
      "The options the engine commands share, as (flag, help, default) of their command-line definition.");
}

pdcal_py::Register reg(90, &BindCli);
}  // namespace

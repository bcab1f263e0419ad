// The file-level commands shared by both CLIs (pdcal_cpp and the Python pdcal): each reads
// its input files, runs the engine and writes its outputs whole, so that both CLIs have the
// same flags, formats and numbers. Each throws pdcal::Error on bad input.
#pragma once
#include <functional>
#include <string>

#include "pdcal/described_kinematics.hpp"
#include "pdcal/kinematics.hpp"

namespace pdcal {

struct CommonOptions {
  std::string mechanism;  // mechanism JSON; empty: the embedded reference
  std::string closures;   // a description's closures YAML (--closures); empty: the URDF's stem beside it
  std::string errors;     // errors JSON; empty: none
  std::string model = "paper";
  bool model_given = false;  // --model on the command line (the reference mechanism's option only)
  int threads = 0;
};
Mechanism load_mechanism(const CommonOptions& o);
ErrorVector load_errors(const CommonOptions& o);
Kinematics load_kinematics(const CommonOptions& o, bool check_limits = true);

// --mechanism's description with --closures' YAML; Error on the reference mechanism's options
// (--model; --errors unless the command reads a description's errors file itself) given with it.
DescribedModel load_described_mechanism(const CommonOptions& o, bool takes_errors = false);
// A description's file columns: its commanded coordinates (x_mm ... gamma_deg, pose_column) and
// its actuators (<joint>_mm | <joint>_deg, actuator_column).
std::vector<std::string> described_pose_columns(const DescribedModel& m);
std::vector<std::string> described_actuator_columns(const DescribedModel& m);
// True when --mechanism names a description (a .urdf path or a shipped short name), not a JSON file.
bool is_description(const std::string& mechanism);
// ik: the commanded coordinates' columns (x_mm ... gamma_deg, those commanded) -> adds the
// actuator columns <joint>_mm / <joint>_deg.
// The description is --mechanism's URDF with --closures' YAML (o.closures; empty: the one beside it).
void command_described_ik(const CommonOptions& o, const std::string& in, const std::string& out);
// fk: the actuator columns -> adds the commanded coordinates' columns.
void command_described_fk(const CommonOptions& o, const std::string& in, const std::string& out);

// workspace on a described mechanism: its pdcal.workspace grid checked (check_described_workspace),
// the summary returned, the grid written to `out` when set (the commanded coordinates, the
// actuators, condition, status).
std::string command_described_workspace(const CommonOptions& o, const std::string& out);

// ik: poses (x_mm..beta_deg) -> adds gamma_deg, g1_mm..g5_mm.
void command_ik(const CommonOptions& o, const std::string& in, const std::string& out);
// fk: actuators (g1_mm..g5_mm) -> adds x_mm..gamma_deg and tool_x_mm..tool_gamma_deg.
void command_fk(const CommonOptions& o, const std::string& in, const std::string& out);
// workspace: checks the grid, returns the summary text; writes the grid table when out is set.
std::string command_workspace(const CommonOptions& o, const std::string& out,
                              const std::function<void(double)>& progress = nullptr);
std::string format_workspace_summary(const WorkspaceSummary& s);

}  // namespace pdcal

// The description's YAML maps (closures, the pdcal: map) and its structural checks.
#pragma once
#include <yaml-cpp/yaml.h>

#include "pdcal/description.hpp"

namespace pdcal {

// The link whose frame a closure or tool name designates: a link, or a joint (its child link);
// -1 when there is none.
int frame_link(const Description& d, const std::string& name);
// closed_loop, type and name_mot.
void read_closures(Description& d, const YAML::Node& y, const std::string& file);
// The pdcal: map.
void read_pdcal_map(Description& d, const YAML::Node& y, const std::string& file);
// Reflectors and workspace.
void check_description(const Description& d);

}  // namespace pdcal

// A described mechanism (docs/mechanisms.md): its URDF and its closures' YAML in one input,
// split at the first line "---yaml---" (without it, the whole input is the URDF and the YAML is
// the hexapod's). Read (urdfdom, yaml-cpp, the checks), then assembled from home with its
// mobility checked (DescribedModel); every number of the result finite.
#include <string>

#include "fuzz_util.hpp"
#include "pdcal/described_kinematics.hpp"

namespace {

const char* const kSeparator = "\n---yaml---\n";

// The shipped hexapod's YAML, for inputs without a separator: the URDF alone is fuzzed then.
const char* const kHexapodYaml = R"(closed_loop: [['leg2_tip', 'platform_anchor2'], ['leg3_tip', 'platform_anchor3']]
type: ['3d', '3d']
name_mot: ['leg1', 'leg2', 'leg3', 'leg4', 'leg5', 'leg6']
pdcal:
  tool_frame: tool
  commanded: [x, y, z, alpha, beta, gamma]
  reflectors: [[0.2, 0.0, 0.0], [-0.1, 0.17, 0.0], [-0.1, -0.17, 0.0]]
  workspace: {x: [-0.05, 0.05, 5], z: [0.75, 0.85, 5]}
)";

void require_finite_description(const pdcal::Description& d) {
  using pdcal_fuzz::require_finite;
  for (const auto& j : d.joints) {
    require_finite(j.origin.matrix(), "joint origin");
    require_finite(j.axis, "joint axis");
    require_finite(j.lo, "joint limit");
    require_finite(j.hi, "joint limit");
  }
  for (const auto& r : d.reflectors) require_finite(r, "reflector");
  for (const auto& a : d.workspace) {
    require_finite(a.lo, "workspace");
    require_finite(a.hi, "workspace");
    if (a.count < 1) pdcal_fuzz::broken("a workspace count below 1");
  }
  for (const auto& l : d.actuator_limits) {
    require_finite(l[0], "actuator limit");
    require_finite(l[1], "actuator limit");
  }
  require_finite(d.home, "home");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string in = pdcal_fuzz::text(data, size);
  const auto cut = in.find(kSeparator);
  const std::string urdf = cut == std::string::npos ? in : in.substr(0, cut);
  const std::string yaml = cut == std::string::npos ? kHexapodYaml : in.substr(cut + std::string(kSeparator).size());
  pdcal_fuzz::run([&] {
    pdcal::Description d = pdcal::parse_description(urdf, yaml, pdcal_fuzz::kSource + ".urdf",
                                                    pdcal_fuzz::kSource + ".yaml");
    require_finite_description(d);
    const pdcal::DescribedModel m(std::move(d));
    pdcal_fuzz::require_finite(m.home(), "the assembled home");
  });
  return 0;
}

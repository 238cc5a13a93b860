// "Simulate only the effects a scene calls for": which effects a scene and its settings
// ask for, and why. The bake plans its passes from this and runs nothing more; the plan
// goes into the report.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "probeforge/bake/scene.h"
#include "probeforge/bake/settings.h"

namespace probeforge::bake {

struct EffectDecision {
  std::uint32_t channel = 0;  // formats::ChannelBit
  bool enabled = false;
  std::string reason;  // "2 point lights in the scene", "no directional light and no sun setting"
};

struct BakePlan {
  std::vector<EffectDecision> effects;  // one per channel, in bit order
  bool enabled(std::uint32_t channel) const;
  std::uint32_t channel_mask() const;
};

// Also marks materials named in settings.water_materials as water (and warns about names
// the scene does not have).
BakePlan plan_bake(Scene& scene, const BakeSettings& settings);

nlohmann::json plan_to_json(const BakePlan& plan);

}  // namespace probeforge::bake

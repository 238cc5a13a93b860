#include "probeforge/bake/bake_plan.h"

#include <algorithm>
#include <set>

#include "probeforge/formats/chunk.h"

namespace probeforge::bake {
namespace {

using namespace probeforge::formats;

std::string count_of(std::size_t n, const char* what) {
  return std::to_string(n) + " " + what + (n == 1 ? "" : "s");
}

}  // namespace

bool BakePlan::enabled(std::uint32_t channel) const {
  for (const EffectDecision& e : effects)
    if (e.channel == channel) return e.enabled;
  return false;
}

std::uint32_t BakePlan::channel_mask() const {
  std::uint32_t mask = 0;
  for (const EffectDecision& e : effects)
    if (e.enabled) mask |= e.channel;
  return mask;
}

BakePlan plan_bake(Scene& scene, const BakeSettings& settings) {
  std::set<std::string> water_names(settings.water_materials.begin(), settings.water_materials.end());
  for (Material& m : scene.materials)
    if (water_names.erase(m.name)) m.water = true;
  for (const std::string& missing : water_names)
    scene.stats.warnings.push_back("settings: water_materials names \"" + missing +
                                   "\", which is not a material of the scene");

  std::size_t directional = 0, local = 0, water = 0, displaced = 0;
  for (const Light& l : scene.lights) (l.type == LightType::directional ? directional : local) += 1;
  std::size_t boxes = 0;
  for (const NodeInfo& n : scene.nodes) boxes += n.extras.is_object() && n.extras.contains("box_light");
  const std::size_t areas = settings.area_lights.size();
  for (const Material& m : scene.materials) {
    water += m.water ? 1 : 0;
    displaced += (m.extras.is_object() && m.extras.contains("displacement")) ? 1 : 0;
  }

  BakePlan plan;
  auto add = [&](std::uint32_t channel, bool on, std::string reason) {
    plan.effects.push_back({channel, on, std::move(reason)});
  };
  add(kChannelSky, settings.sky.kind != SkySettings::Kind::none,
      settings.sky.kind != SkySettings::Kind::none ? "sky set in the settings" : "no sky in the settings");
  if (directional > 0) add(kChannelSun, true, count_of(directional, "directional light") + " in the scene");
  else if (settings.sun) add(kChannelSun, true, "sun set in the settings");
  else add(kChannelSun, false, "no directional light in the scene and no sun in the settings");
  add(kChannelWater, water > 0, water > 0 ? count_of(water, "water material") : "no water material");
  std::string locals_why;
  if (local > 0) locals_why = count_of(local, "point or spot light") + " in the scene";
  if (boxes > 0) locals_why += (locals_why.empty() ? "" : ", ") + count_of(boxes, "box light") + " in the scene";
  if (areas > 0) locals_why += (locals_why.empty() ? "" : ", ") + count_of(areas, "GI-only area light") + " in the settings";
  add(kChannelLocalLights, local + boxes + areas > 0,
      locals_why.empty() ? "no point, spot, box or area light in the scene or settings" : locals_why);
  const bool any_light = plan.enabled(kChannelSky) || plan.enabled(kChannelSun) || plan.enabled(kChannelLocalLights);
  add(kChannelBounces, settings.bounces > 0 && any_light,
      settings.bounces == 0 ? "bounces is 0"
      : any_light           ? std::to_string(settings.bounces) + " bounces requested"
                            : "nothing emits light, so there is nothing to bounce");
  add(kChannelSound, settings.sound, settings.sound ? "sound set in the settings" : "sound not requested");
  add(kChannelDisplacement, displaced > 0,
      displaced > 0 ? count_of(displaced, "displaced material") : "no material has displacement extras");
  add(kChannelIrradianceMap, settings.irradiance_map && any_light,
      !settings.irradiance_map ? "not requested" : any_light ? "irradiance_map set in the settings" : "nothing emits light");
  add(kChannelDominantLight, settings.dominant_light && any_light,
      !settings.dominant_light ? "not requested" : any_light ? "dominant_light set in the settings" : "nothing emits light");
  return plan;
}

nlohmann::json plan_to_json(const BakePlan& plan) {
  nlohmann::json j = nlohmann::json::object();
  for (const EffectDecision& e : plan.effects)
    j[channel_name(e.channel)] = {{"enabled", e.enabled}, {"reason", e.reason}};
  return j;
}

}  // namespace probeforge::bake

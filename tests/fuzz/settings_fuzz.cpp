// Settings JSON: any text is either settings or a bake::Error naming the key.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "probeforge/bake/error.h"
#include "probeforge/bake/settings.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const nlohmann::json j = nlohmann::json::parse(reinterpret_cast<const char*>(data),
                                                 reinterpret_cast<const char*>(data) + size, nullptr, false);
  if (j.is_discarded()) return 0;
  std::vector<std::string> warnings;
  try {
    const probeforge::bake::BakeSettings s = probeforge::bake::parse_settings(j, "fuzz.json", "/", warnings);
    (void)probeforge::bake::lattice_depth(s.probes);
    (void)probeforge::bake::settings_to_json(s).dump();
  } catch (const probeforge::bake::Error&) {
  }
  return 0;
}

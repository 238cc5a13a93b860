// SplitMix64 (Steele, Lea and Flood 2014): the small seeded stream of doubles in [0, 1)
// that the reference and the lamp photons draw from, so that their samples depend on the
// seed only.
#pragma once

#include <cstdint>

namespace probeforge::bake::detail {

struct SplitMix64 {
  std::uint64_t state;
  double uniform() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return double((z ^ (z >> 31)) >> 11) * (1.0 / 9007199254740992.0);
  }
};

}  // namespace probeforge::bake::detail

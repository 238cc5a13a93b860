// Reading a bake report in tests.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "probeforge/bake/bake.h"

namespace probeforge::testing {

// The report's entry for the pass called `name` (a test failure and null if there is none).
inline const nlohmann::json& report_pass(const bake::BakeResult& r, const std::string& name) {
  for (const auto& p : r.report["passes"])
    if (p["name"] == name) return p;
  static const nlohmann::json none;
  ADD_FAILURE() << "the report has no pass " << name;
  return none;
}

inline const nlohmann::json& pass(const bake::BakeResult& r, const std::string& name) { return report_pass(r, name); }

}  // namespace probeforge::testing

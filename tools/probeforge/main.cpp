// probeforge: bake, validate and inspect probe lighting data. See the README for the
// commands, their options and the exit codes.
#include <tbb/global_control.h>

#include <exception>
#include <iostream>
#include <map>
#include <memory>

#include "commands.h"
#include "probeforge/bake/error.h"
#include "probeforge/version.h"

int main(int argc, char** argv) {
  using namespace probeforge::cli;
  GlobalOptions global;
  CLI::App app{"probeforge: bake sparse light-probe octrees from glTF scenes into streamable chunk files,\n"
               "and check and inspect what was baked."};
  app.set_version_flag("--version", std::string("probeforge ") + probeforge::kVersionString);
  app.require_subcommand(1);
  app.fallthrough();  // global options may come after the subcommand too
  app.add_flag("-q,--quiet", global.quiet, "Print nothing but errors and the requested output");
  app.add_flag("--json", global.json, "Print machine-readable JSON on stdout instead of text");
  app.add_option("--threads", global.threads, "Worker threads (default: every core)")->check(CLI::Range(0, 4096));
  app.footer("Exit codes: 0 success, 1 failed input or invalid data, 2 usage error.\n"
             "Run 'probeforge <command> --help' for a command's options.");

  std::map<CLI::App*, Runner> runners;
  auto add = [&](Runner (*adder)(CLI::App&, const GlobalOptions&), const char* name) {
    Runner r = adder(app, global);
    runners[app.get_subcommand(name)] = std::move(r);
  };
  add(add_bake_command, "bake");
  add(add_plan_command, "plan");
  add(add_merge_command, "merge");
  add(add_farm_command, "farm");
  add(add_validate_command, "validate");
  add(add_inspect_command, "inspect");
  add(add_sample_command, "sample");
  add(add_bench_command, "bench");
  add(add_slivers_command, "slivers");
  add(add_tessellate_command, "tessellate");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitUsage;
  }
  std::unique_ptr<tbb::global_control> threads;
  if (global.threads > 0)
    threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                    std::size_t(global.threads));
  try {
    for (CLI::App* sub : app.get_subcommands())
      if (auto it = runners.find(sub); it != runners.end()) return it->second();
    return kExitUsage;
  } catch (const probeforge::bake::Error& e) {
    print_error(e.what());
    return kExitFailed;
  } catch (const std::exception& e) {
    print_error(std::string("internal error: ") + e.what());
    return kExitFailed;
  }
}

// What every subcommand shares: the global options, progress on a terminal, messages.
#pragma once

#include <cstddef>
#include <string>

#include <nlohmann/json.hpp>

namespace probeforge::cli {

// Exit codes (README, "Exit codes").
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;  // bad input, invalid data, a failed bake
inline constexpr int kExitUsage = 2;   // the command line itself is wrong

struct GlobalOptions {
  bool quiet = false;
  bool json = false;
  int threads = 0;  // 0: every core
};

// A one-line progress display on stderr, only when stderr is a terminal and not --quiet.
class Progress {
 public:
  explicit Progress(const GlobalOptions& options);
  ~Progress();
  void update(const char* pass, std::size_t done, std::size_t total);
  void finish();  // clears the line, so results print on a clean one

 private:
  bool enabled_ = false;
  bool dirty_ = false;
};

void print_error(const std::string& message);                            // "error: ..." on stderr
void print_warning(const GlobalOptions& options, const std::string& message);  // unless --quiet
void print_json(const nlohmann::json& value);                            // stdout, indented

}  // namespace probeforge::cli

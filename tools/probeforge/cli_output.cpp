#include "cli_output.h"

#include <unistd.h>

#include <cstdio>
#include <iostream>

namespace probeforge::cli {

Progress::Progress(const GlobalOptions& options) : enabled_(!options.quiet && ::isatty(STDERR_FILENO)) {}

Progress::~Progress() { finish(); }

void Progress::finish() {
  if (dirty_) std::fputs("\r\033[K", stderr);
  dirty_ = false;
}

void Progress::update(const char* pass, std::size_t done, std::size_t total) {
  if (!enabled_) return;
  if (total > 1)
    std::fprintf(stderr, "\r\033[K%s %zu/%zu (%d%%)", pass, done, total, int(100.0 * double(done) / double(total)));
  else
    std::fprintf(stderr, "\r\033[K%s...", pass);
  std::fflush(stderr);
  dirty_ = true;
}

void print_error(const std::string& message) { std::cerr << "error: " << message << "\n"; }

void print_warning(const GlobalOptions& options, const std::string& message) {
  if (!options.quiet) std::cerr << "warning: " << message << "\n";
}

void print_json(const nlohmann::json& value) { std::cout << value.dump(2) << "\n"; }

}  // namespace probeforge::cli

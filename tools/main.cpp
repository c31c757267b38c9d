// r2s2: one command-line program, thin over the libraries.
#include <algorithm>
#include <iostream>

#include "command.h"
#include "r2s2/core/error.h"
#include "r2s2/core/parallel.h"

namespace r2s2::tools {

std::vector<CommandEntry>& command_registry() {
  static std::vector<CommandEntry> registry;
  return registry;
}

int resolve_threads(int requested) { return requested > 0 ? requested : default_thread_count(); }

}  // namespace r2s2::tools

int main(int argc, char** argv) {
  CLI::App app{"r2s2: learned radar super-resolution (R2-S2) - simulate, import, process, train, evaluate"};
  app.set_version_flag("--version", std::string("r2s2 ") + R2S2_VERSION);
  app.require_subcommand(1);
  auto& registry = r2s2::tools::command_registry();
  std::sort(registry.begin(), registry.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  for (auto& entry : registry) entry.add(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const r2s2::Error& e) {
    std::cerr << "r2s2: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "r2s2: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

#pragma once
// Each r2s2 subcommand lives in its own tools/cmd_*.cpp and registers itself here, so adding a command
// never touches main.cpp. Commands are thin: they parse options and call the libraries.
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace r2s2::tools {

struct CommandEntry {
  std::string name;
  std::function<void(CLI::App& app)> add;  // adds the subcommand and its callback to the root app
};

std::vector<CommandEntry>& command_registry();

struct RegisterCommand {
  RegisterCommand(std::string name, std::function<void(CLI::App&)> add) {
    command_registry().push_back({std::move(name), std::move(add)});
  }
};

// Parses a thread-count option: 0 means all cores.
int resolve_threads(int requested);

// Parses a --shard value "i/n" (integers, 0 <= i < n); throws r2s2::Error quoting the text otherwise.
void parse_shard(const std::string& text, int& index, int& count);

// A duration for progress lines: "42s", "3m07s" or "2h05m".
std::string format_seconds(double seconds);

// A 30-character bar "[####.....]" for `finished` of `total` (full when total is 0).
std::string progress_bar(int finished, int total);

}  // namespace r2s2::tools

// Option parsing and formatting shared by several commands.
#include <cstdio>
#include <stdexcept>

#include "command.h"
#include "r2s2/core/error.h"

namespace r2s2::tools {

void parse_shard(const std::string& text, int& index, int& count) {
  const auto slash = text.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    std::size_t a = 0, b = 0;
    index = std::stoi(text.substr(0, slash), &a);
    count = std::stoi(text.substr(slash + 1), &b);
    if (a != slash || b != text.size() - slash - 1) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    throw Error("--shard '" + text + "': must be i/n with integers 0 <= i < n");
  }
  if (count < 1 || index < 0 || index >= count) throw Error("--shard '" + text + "': must be i/n with 0 <= i < n");
}

std::string format_seconds(double s) {
  char buf[32];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%dh%02dm", static_cast<int>(s / 3600), static_cast<int>(s / 60) % 60);
  else if (s >= 60)
    std::snprintf(buf, sizeof buf, "%dm%02ds", static_cast<int>(s / 60), static_cast<int>(s) % 60);
  else
    std::snprintf(buf, sizeof buf, "%.0fs", s);
  return buf;
}

std::string progress_bar(int finished, int total) {
  constexpr int kWidth = 30;
  const int filled = total > 0 ? kWidth * finished / total : kWidth;
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.resize(kWidth, '.');
  return "[" + bar + "]";
}

}  // namespace r2s2::tools

#pragma once
// The one exception type r2s2 throws for bad input: its message names the file or key and the problem.
#include <stdexcept>
#include <string>

namespace r2s2 {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace r2s2

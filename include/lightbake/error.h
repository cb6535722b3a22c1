// Errors that lightbake reports to its callers.
#pragma once

#include <stdexcept>
#include <string>

namespace lightbake {

// Thrown for bad input (a broken file, an impossible option). The message names the file and,
// where one applies, the element (`accessors[3]`, `line 120`) and says what is wrong, so a CLI
// can print it as is.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace lightbake

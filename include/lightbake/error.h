// What lightbake throws, by whose fault it is.
//
// - Error: bad input. A broken or hostile file, or data that cannot be lit. The message names
//   the file, the element (`accessors[3]`, `line 120`) and the problem, so a CLI can print it as
//   it is (the lightbake CLI exits 1).
// - OptionsError (an Error): options that cannot work (a non-positive density, a padding that
//   leaves no room on a page). `option` names the options struct's field ("PackOptions::padding")
//   so a front end can say it in its own words (the CLI names its flag and exits 2).
// - CheckFailure: a broken invariant, which is a bug of the caller or of lightbake, never of the
//   input: what LB_CHECK throws, with the source file and line (the CLI exits 3).
#pragma once

#include <stdexcept>
#include <string>
#include <utility>

namespace lightbake {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

class OptionsError : public Error {
 public:
  OptionsError(std::string option, const std::string& message)
      : Error(message), option(std::move(option)) {}
  std::string option;  // e.g. "PackOptions::maxSize"
};

class CheckFailure : public std::logic_error {
 public:
  explicit CheckFailure(const std::string& message) : std::logic_error(message) {}
};

}  // namespace lightbake

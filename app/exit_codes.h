// The command line's exit codes, by whose fault a failure is (error.h): 0 success, 1 bad input,
// 2 bad usage (flags or options that cannot work), 3 a bug (a broken internal check, or any other
// exception the library should not have let out); 128 + the signal's number (130 SIGINT, 143
// SIGTERM) when a run was interrupted.
#pragma once

#include <csignal>
#include <cstdio>
#include <functional>
#include <stdexcept>
#include <string>

namespace lightbake::cli {

constexpr int kSuccess = 0;
constexpr int kBadInput = 1;
constexpr int kBadUsage = 2;
constexpr int kInternalError = 3;

// Runs `command` and returns its exit code; an exception it throws is printed to `err`
// ("lightbake: error: ..." with the library's option names as flags, or "lightbake: internal
// error: FILE:LINE: ..." for a failed check) and becomes the exit code of its kind.
int runReportingErrors(const std::function<int()>& command, std::FILE* err);

// Thrown at a safe point of a run after SIGINT or SIGTERM (throwIfInterrupted), so that every
// temporary of the run is removed on the way out; runReportingErrors prints "lightbake:
// interrupted (SIGINT): nothing written" (or what `written` says instead: a checkpoint kept) and
// returns 128 + the signal.
class Interrupted : public std::runtime_error {
 public:
  explicit Interrupted(int signal, std::string written = "nothing written");
  int signal() const { return signal_; }
  const std::string& written() const { return written_; }

 private:
  int signal_;
  std::string written_;
};

// SIGINT and SIGTERM only note that they came (the handler sets a flag, which is all a handler
// may safely do); the run stops at its next throwIfInterrupted. The handler is reset after its
// first call, so a second signal ends the process at once, as it would without one.
void installInterruptHandlers();

// Throws Interrupted when SIGINT or SIGTERM came since installInterruptHandlers.
void throwIfInterrupted();

// The name of SIGINT or SIGTERM ("SIGINT"), else "signal N".
std::string signalName(int signal);

}  // namespace lightbake::cli

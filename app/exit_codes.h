// The command line's exit codes, by whose fault a failure is (error.h): 0 success, 1 bad input,
// 2 bad usage (flags or options that cannot work), 3 a bug (a broken internal check, or any other
// exception the library should not have let out).
#pragma once

#include <cstdio>
#include <functional>

namespace lightbake::cli {

constexpr int kSuccess = 0;
constexpr int kBadInput = 1;
constexpr int kBadUsage = 2;
constexpr int kInternalError = 3;

// Runs `command` and returns its exit code; an exception it throws is printed to `err`
// ("lightbake: error: ..." with the library's option names as flags, or "lightbake: internal
// error: FILE:LINE: ..." for a failed check) and becomes the exit code of its kind.
int runReportingErrors(const std::function<int()>& command, std::FILE* err);

}  // namespace lightbake::cli

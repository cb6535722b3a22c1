// A run stopped by SIGINT or SIGTERM at a safe point exits 128 + the signal with a message. The
// signals themselves are sent to the real binary by interrupt_test.sh: raising one here would
// mark every later run of this test binary as interrupted.
#include <gtest/gtest.h>

#include <csignal>
#include <cstdio>
#include <string>
#include <tuple>

#include "exit_codes.h"

namespace lightbake::cli {
namespace {

TEST(CliInterrupt, AStopAtASafePointIs128PlusTheSignal) {
  for (const auto& [signal, code, name] :
       {std::tuple{SIGINT, 130, "SIGINT"}, std::tuple{SIGTERM, 143, "SIGTERM"}}) {
    std::FILE* err = std::tmpfile();
    EXPECT_EQ(runReportingErrors([s = signal]() -> int { throw Interrupted(s); }, err), code);
    std::rewind(err);
    std::string message;
    for (int c; (c = std::fgetc(err)) != EOF;) message.push_back(static_cast<char>(c));
    std::fclose(err);
    EXPECT_EQ(message, std::string("lightbake: interrupted (") + name + "): nothing written\n");
  }
}

TEST(CliInterrupt, NoSignalNoStop) {
  EXPECT_NO_THROW(throwIfInterrupted());
}

}  // namespace
}  // namespace lightbake::cli

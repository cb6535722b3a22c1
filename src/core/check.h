// Internal checks: LB_CHECK(condition) << "what went wrong" throws lightbake::CheckFailure
// (error.h) with the file, line, condition and message when the condition is false.
//
// For invariants that only a bug breaks (a caller passing a result that does not belong to the
// atlas, a stage handing on inconsistent arrays), never for bad input: input errors are
// lightbake::Error with the file and element named. Checks stay on in every build; the message is
// only formatted when the check fails.
#pragma once

#include <sstream>
#include <string>

#include <lightbake/error.h>

namespace lightbake::detail {

class CheckMessage {
 public:
  CheckMessage(const char* file, int line, const char* condition) {
    stream_ << file << ":" << line << ": check failed: " << condition;
  }
  template <typename T>
  CheckMessage& operator<<(const T& value) {
    if (!hasMessage_) stream_ << ": ";
    hasMessage_ = true;
    stream_ << value;
    return *this;
  }
  // Throws once the message is complete, at the end of the LB_CHECK statement.
  ~CheckMessage() noexcept(false) { throw CheckFailure(stream_.str()); }

 private:
  std::ostringstream stream_;
  bool hasMessage_ = false;
};

}  // namespace lightbake::detail

// The if/else keeps a following `else` of the caller's attached to the caller's `if`.
#define LB_CHECK(condition) \
  if (condition) {          \
  } else                    \
    ::lightbake::detail::CheckMessage(__FILE__, __LINE__, #condition)

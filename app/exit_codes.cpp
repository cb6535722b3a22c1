#include "exit_codes.h"

#include <exception>
#include <new>
#include <stdexcept>
#include <utility>

#include <signal.h>

#include <lightbake/error.h>

#include "cli_util.h"

namespace lightbake::cli {
namespace {

volatile std::sig_atomic_t pendingSignal = 0;

extern "C" void noteSignal(int signal) {
  pendingSignal = signal;
}

}  // namespace

Interrupted::Interrupted(int signal, std::string written)
    : std::runtime_error("interrupted (" + signalName(signal) + ")"),
      signal_(signal),
      written_(std::move(written)) {}

std::string signalName(int signal) {
  if (signal == SIGINT) return "SIGINT";
  if (signal == SIGTERM) return "SIGTERM";
  return "signal " + std::to_string(signal);
}

void installInterruptHandlers() {
  struct sigaction action {};
  action.sa_handler = noteSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESETHAND;  // a second signal: the default action, at once
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

void throwIfInterrupted() {
  if (pendingSignal != 0) throw Interrupted(pendingSignal);
}

int runReportingErrors(const std::function<int()>& command, std::FILE* err) {
  try {
    const int code = command();
    // A signal that came once the last safe point was passed: the run went on to its end.
    if (pendingSignal != 0) {
      std::fprintf(err, "lightbake: interrupted (%s) after the last safe point: the run finished\n",
                   signalName(pendingSignal).c_str());
      return 128 + pendingSignal;
    }
    return code;
  } catch (const Interrupted& e) {
    std::fprintf(err, "lightbake: %s: %s\n", e.what(), e.written().c_str());
    return 128 + e.signal();
  } catch (const OptionsError& e) {
    std::fprintf(err, "lightbake: error: %s\n", flagNames(e.what()).c_str());
    return kBadUsage;
  } catch (const Error& e) {
    std::fprintf(err, "lightbake: error: %s\n", flagNames(e.what()).c_str());
    return kBadInput;
  } catch (const std::bad_alloc&) {
    // What the memory estimates let through and the system then refused: the input's (or the
    // machine's) limit, not a bug.
    std::fprintf(err,
                 "lightbake: error: out of memory: the system refused an allocation that the "
                 "memory limit allowed; lower --memory-limit to be refused before the work "
                 "starts, or ask for less (a lower --texels-per-unit or --supersample)\n");
    return kBadInput;
  } catch (const std::length_error& e) {
    // A container asked for more elements than it can index: a size taken from the input.
    std::fprintf(err,
                 "lightbake: error: a size too large to hold (%s); lower --memory-limit to be "
                 "refused before the work starts\n",
                 e.what());
    return kBadInput;
  } catch (const CheckFailure& e) {  // what() starts with the file and line of the check
    std::fprintf(err, "lightbake: internal error: %s\n", e.what());
    return kInternalError;
  } catch (const std::exception& e) {
    std::fprintf(err, "lightbake: internal error: %s\n", e.what());
    return kInternalError;
  }
}

}  // namespace lightbake::cli

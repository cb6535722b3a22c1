#include "exit_codes.h"

#include <exception>

#include <lightbake/error.h>

#include "cli_util.h"

namespace lightbake::cli {

int runReportingErrors(const std::function<int()>& command, std::FILE* err) {
  try {
    return command();
  } catch (const OptionsError& e) {
    std::fprintf(err, "lightbake: error: %s\n", flagNames(e.what()).c_str());
    return kBadUsage;
  } catch (const Error& e) {
    std::fprintf(err, "lightbake: error: %s\n", flagNames(e.what()).c_str());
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

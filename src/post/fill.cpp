#include "post_internal.h"

namespace lightbake::post {

// Not written yet.
std::uint64_t refillInvalid(std::vector<PageView>&) {
  return 0;
}
std::uint64_t dilate(std::vector<PageView>&) {
  return 0;
}

}  // namespace lightbake::post

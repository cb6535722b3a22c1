#include "post_internal.h"

namespace lightbake::post {

// Not written yet: leaves the indirect light as baked.
void denoiseIndirect(std::vector<PageView>&, const Atlas&) {}

}  // namespace lightbake::post

#include "post_internal.h"

namespace lightbake::post {

// Not written yet: neither measures nor stitches.
void stitchSeams(const Scene&, const Atlas&, std::vector<PageView>&, bool, PostStats&) {}

}  // namespace lightbake::post

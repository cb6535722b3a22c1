#include "pack/bitmap.h"

namespace lightbake::packing {

Bitmap rotated(const Bitmap& b) {
  Bitmap r(b.height, b.width);
  for (int y = 0; y < b.height; ++y)
    for (int x = 0; x < b.width; ++x)
      if (b.get(x, y)) r.set(y, b.width - 1 - x);
  return r;
}

}  // namespace lightbake::packing

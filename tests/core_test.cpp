// Core helpers: large buffers with huge-page advice hold what they are assigned, whatever the
// advice does.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "core/huge_pages.h"

namespace lightbake::test {
namespace {

TEST(HugePagesTest, AssignLargeHoldsNCopiesAndDropsTheOldContents) {
  std::vector<float> v(1000, 7.0f);
  // 12 MB: several 2 MiB-aligned blocks inside, and ragged ends around them.
  const std::size_t n = 3'000'001;
  assignLarge(v, n, 0.5f);
  ASSERT_EQ(v.size(), n);
  EXPECT_TRUE(std::all_of(v.begin(), v.end(), [](float x) { return x == 0.5f; }));
  // Written after the advice and read back: the memory is ordinary memory.
  for (std::size_t i = 0; i < n; i += 4093) v[i] = static_cast<float>(i);
  for (std::size_t i = 0; i < n; i += 4093) ASSERT_EQ(v[i], static_cast<float>(i));

  std::vector<std::int32_t> small{1, 2, 3};
  assignLarge(small, 2, -1);
  EXPECT_EQ(small, (std::vector<std::int32_t>{-1, -1}));
  assignLarge(small, 0, 5);
  EXPECT_TRUE(small.empty());
}

TEST(HugePagesTest, AdviceOnRangesWithoutAWholeHugePageIsHarmless) {
  std::vector<std::uint8_t> bytes(100, 3);
  adviseHugePages(bytes.data(), bytes.size());  // no aligned 2 MiB block inside
  adviseHugePages(bytes.data() + 1, 0);
  adviseHugePages(nullptr, 0);
  EXPECT_TRUE(std::all_of(bytes.begin(), bytes.end(), [](std::uint8_t b) { return b == 3; }));
}

}  // namespace
}  // namespace lightbake::test

// CAN filters: kernel encoding and matching, standard and extended identifiers kept apart.

#include "anglegw/protocol/can_filter.hpp"

#include <gtest/gtest.h>

#include <linux/can.h>

namespace anglegw::protocol {
namespace {

Frame make(std::uint32_t id, bool extended, std::uint8_t flags = 0) {
  Frame f;
  f.id = id;
  f.extended = extended;
  f.flags = flags;
  return f;
}

TEST(CanFilter, KernelEncodingAlwaysComparesTheFrameKind) {
  const KernelCanFilter std_filter = to_kernel_filter(CanFilter::standard(0x100));
  EXPECT_EQ(std_filter.can_id, 0x100u);
  EXPECT_EQ(std_filter.can_mask, CAN_SFF_MASK | CAN_EFF_FLAG);
  const KernelCanFilter ext_filter = to_kernel_filter(CanFilter::extended_id(0x100));
  EXPECT_EQ(ext_filter.can_id, 0x100u | CAN_EFF_FLAG);
  EXPECT_EQ(ext_filter.can_mask, CAN_EFF_MASK | CAN_EFF_FLAG);
  const KernelCanFilter any_ext = to_kernel_filter(CanFilter::extended_masked(0, 0));
  EXPECT_EQ(any_ext.can_id, CAN_EFF_FLAG);
  EXPECT_EQ(any_ext.can_mask, CAN_EFF_FLAG);
  CanFilter inverted = CanFilter::standard(0x7FF);
  inverted.inverted = true;
  EXPECT_EQ(to_kernel_filter(inverted).can_id, 0x7FFu | CAN_INV_FILTER);
}

TEST(CanFilter, StandardAndExtendedAreDistinct) {
  EXPECT_TRUE(filter_matches(CanFilter::standard(0x100), make(0x100, false)));
  EXPECT_FALSE(filter_matches(CanFilter::standard(0x100), make(0x100, true)));
  EXPECT_TRUE(filter_matches(CanFilter::extended_id(0x100), make(0x100, true)));
  EXPECT_FALSE(filter_matches(CanFilter::extended_id(0x100), make(0x100, false)));
  EXPECT_FALSE(filter_matches(CanFilter::standard(0x100), make(0x101, false)));
  EXPECT_FALSE(filter_matches(CanFilter::extended_id(0x100), make(0x10000100, true)));
}

TEST(CanFilter, MasksSelectRanges) {
  const CanFilter range = CanFilter::standard_masked(0x120, 0x7F0);
  for (std::uint32_t id = 0x120; id <= 0x12F; ++id) EXPECT_TRUE(filter_matches(range, make(id, false))) << id;
  EXPECT_FALSE(filter_matches(range, make(0x130, false)));
  EXPECT_FALSE(filter_matches(range, make(0x125, true)));
  const CanFilter all_ext = CanFilter::extended_masked(0, 0);
  EXPECT_TRUE(filter_matches(all_ext, make(0x1FFFFFFF, true)));
  EXPECT_FALSE(filter_matches(all_ext, make(0x7FF, false)));
}

TEST(CanFilter, RemoteRequestsPassErrorFramesDoNot) {
  EXPECT_TRUE(filter_matches(CanFilter::standard(0x100), make(0x100, false, kFlagRtr)));
  EXPECT_FALSE(filter_matches(CanFilter::standard_masked(0, 0), make(0x4, false, kFlagError)));
}

TEST(CanFilter, Inverted) {
  CanFilter not_100 = CanFilter::standard(0x100);
  not_100.inverted = true;
  EXPECT_FALSE(filter_matches(not_100, make(0x100, false)));
  EXPECT_TRUE(filter_matches(not_100, make(0x101, false)));
  EXPECT_TRUE(filter_matches(not_100, make(0x100, true)));  // other kind does not match, so it passes
}

TEST(CanFilter, FactoriesMaskOutOfRangeBits) {
  EXPECT_EQ(CanFilter::standard(0xF123).id, 0x123u);
  EXPECT_EQ(CanFilter::extended_id(0xE0000001).id, 0x1u);
}

}  // namespace
}  // namespace anglegw::protocol

// detail::CheckedType: the type support every Publisher and Subscriber
// registers. Bytes the generated deserialize() throws on (Fast CDR's
// BadParamException) are refused instead, so that Fast DDS drops the sample;
// good bytes read as before. Found by fuzz_frame_message; the end-to-end
// check is DdsTest.MalformedSampleIsDroppedAndTheReaderGoesOn.

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <vector>

#include "common/dds/checked_type.hpp"
#include "rgbd_msg/rgbd_framePubSubTypes.h"
#include "rgbd_msg/rgbd_mapPubSubTypes.h"

namespace rgbd::dds {
namespace {

template <typename Type, typename Message>
std::vector<uint8_t> bytes_of(const Message& message) {
  Type type;
  Message copy = message;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&copy)());
  EXPECT_TRUE(type.serialize(&copy, &payload));
  return std::vector<uint8_t>(payload.data, payload.data + payload.length);
}

template <typename Type, typename Message>
bool checked_deserialize(const std::vector<uint8_t>& bytes, Message* out) {
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(bytes.size() + 1));
  if (!bytes.empty()) std::memcpy(payload.data, bytes.data(), bytes.size());
  payload.length = static_cast<uint32_t>(bytes.size());
  detail::CheckedType<Type> type;
  return type.deserialize(&payload, out);
}

// The offset of the one byte in which two serializations differ.
size_t differing_byte(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  EXPECT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size() && i < b.size(); ++i)
    if (a[i] != b[i]) return i;
  ADD_FAILURE() << "no differing byte";
  return 0;
}

TEST(CheckedType, RefusesBadEncapsulationAndTruncation) {
  rgbd_msg::RgbdFrame frame;
  frame.seq(42);
  frame.camera_id("cam");
  frame.color({1, 2, 3});
  const std::vector<uint8_t> good = bytes_of<rgbd_msg::RgbdFramePubSubType>(frame);
  rgbd_msg::RgbdFrame out;
  ASSERT_TRUE(checked_deserialize<rgbd_msg::RgbdFramePubSubType>(good, &out));
  EXPECT_EQ(out, frame);
  for (uint8_t first : {0x01, 0x0a, 0xff}) {
    std::vector<uint8_t> bad = good;
    bad[0] = first;
    EXPECT_FALSE(checked_deserialize<rgbd_msg::RgbdFramePubSubType>(bad, &out)) << int{first};
  }
  EXPECT_FALSE(checked_deserialize<rgbd_msg::RgbdFramePubSubType>({0x0a}, &out));
  EXPECT_FALSE(checked_deserialize<rgbd_msg::RgbdFramePubSubType>({}, &out));
  const std::vector<uint8_t> truncated(good.begin(), good.begin() + 12);
  EXPECT_FALSE(checked_deserialize<rgbd_msg::RgbdFramePubSubType>(truncated, &out));
}

TEST(CheckedType, RefusesBooleansOtherThanZeroOrOne) {
  rgbd_msg::FrameAck ack;
  ack.seq(3);
  ack.accepted(false);
  const std::vector<uint8_t> no = bytes_of<rgbd_msg::FrameAckPubSubType>(ack);
  ack.accepted(true);
  std::vector<uint8_t> yes = bytes_of<rgbd_msg::FrameAckPubSubType>(ack);
  const size_t at = differing_byte(no, yes);
  rgbd_msg::FrameAck out;
  ASSERT_TRUE(checked_deserialize<rgbd_msg::FrameAckPubSubType>(yes, &out));
  EXPECT_TRUE(out.accepted());
  yes[at] = 2;
  EXPECT_FALSE(checked_deserialize<rgbd_msg::FrameAckPubSubType>(yes, &out));

  rgbd_msg::MapRequest request;
  request.type(rgbd_msg::MAP_QUERY_BOX);
  const std::vector<uint8_t> plain = bytes_of<rgbd_msg::MapRequestPubSubType>(request);
  request.include_voxels(true);
  std::vector<uint8_t> with_voxels = bytes_of<rgbd_msg::MapRequestPubSubType>(request);
  with_voxels[differing_byte(plain, with_voxels)] = 0x80;
  rgbd_msg::MapRequest request_out;
  EXPECT_FALSE(checked_deserialize<rgbd_msg::MapRequestPubSubType>(with_voxels, &request_out));
}

}  // namespace
}  // namespace rgbd::dds

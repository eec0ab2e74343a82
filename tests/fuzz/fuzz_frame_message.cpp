// libFuzzer target for a frame as it comes off the wire: the CDR bytes of an
// rgbd_msg::RgbdFrame sample (encapsulation header first), deserialized by
// the type the SLAM server's subscriber registers, converted by
// rgbd::dds::from_msg and decoded by codec::decode_frame (what the server's
// FrameIntake does with every frame).
//
// Properties: nothing crashes or throws; a refused frame names the part
// that failed; an accepted frame has a CV_8UC3 colour and a CV_16UC1 depth
// image of exactly the size its intrinsics give.

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>

#include "common/codecs/encoded_frame.hpp"
#include "common/dds/frame_messages.hpp"
#include "rgbd_msg/rgbd_framePubSubTypes.h"
#include "tests/fuzz/fuzz_cdr.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  rgbd_msg::RgbdFrame msg;
  if (!rgbd::fuzz::deserialize<rgbd_msg::RgbdFramePubSubType>(data, size, &msg)) return 0;
  auto encoded = rgbd::dds::from_msg(std::move(msg));
  if (!encoded) return 0;

  rgbd::codec::DecodeFailure part = rgbd::codec::DecodeFailure::kNone;
  auto frame = rgbd::codec::decode_frame(*encoded, &part);
  if (!frame) {
    RGBD_FUZZ_CHECK(part != rgbd::codec::DecodeFailure::kNone, frame.error());
    return 0;
  }
  RGBD_FUZZ_CHECK(part == rgbd::codec::DecodeFailure::kNone, "failure part set on success");
  const int w = encoded->camera.width;
  const int h = encoded->camera.height;
  RGBD_FUZZ_CHECK(
      frame->color.type() == CV_8UC3 && frame->color.cols == w && frame->color.rows == h,
      "colour size");
  RGBD_FUZZ_CHECK(
      frame->depth.type() == CV_16UC1 && frame->depth.cols == w && frame->depth.rows == h,
      "depth size");
  RGBD_FUZZ_CHECK(frame->sequence == encoded->sequence, "sequence");
  return 0;
}

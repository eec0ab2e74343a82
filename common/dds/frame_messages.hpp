#pragma once

#include "common/codecs/encoded_frame.hpp"
#include "common/process_status.hpp"
#include "common/result.hpp"
#include "rgbd_msg/rgbd_frame.h"
#include "rgbd_msg/rgbd_status.h"

namespace rgbd::dds {

// ToMsg/FromMsg of the frame and status topics, shared by every process.
// from_msg checks only what the conversion needs (known codec values);
// codec::decode_frame validates the content. Any thread.

rgbd_msg::CameraIntrinsics to_msg(const CameraIntrinsics& camera);
CameraIntrinsics from_msg(const rgbd_msg::CameraIntrinsics& msg);

rgbd_msg::RgbdFrame to_msg(const codec::EncodedFrame& frame);
rgbd_msg::RgbdFrame to_msg(codec::EncodedFrame&& frame);  // moves the byte buffers
// Fails on codec values this build does not know ("unknown colour codec 7").
Result<codec::EncodedFrame> from_msg(const rgbd_msg::RgbdFrame& msg);
Result<codec::EncodedFrame> from_msg(rgbd_msg::RgbdFrame&& msg);

rgbd_msg::ColorCodec to_msg(codec::ColorCodec codec);
rgbd_msg::DepthCodec to_msg(codec::DepthCodec codec);
Result<codec::ColorCodec> from_msg(rgbd_msg::ColorCodec codec);
Result<codec::DepthCodec> from_msg(rgbd_msg::DepthCodec codec);

rgbd_msg::ProcessStatus to_msg(const ProcessStatusRecord& status);
ProcessStatusRecord from_msg(const rgbd_msg::ProcessStatus& msg);

}  // namespace rgbd::dds

#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/camera.hpp"
#include "common/codecs/codec_types.hpp"
#include "common/codecs/jpeg_codec.hpp"
#include "common/result.hpp"
#include "common/types.hpp"

namespace rgbd::codec {

// A frame as it travels: what the agent sends, the recording stores and the
// server decodes. Plain data, no DDS; the DDS layer converts it to and from
// its message.
struct EncodedFrame {
  uint64_t sequence = 0;
  int64_t stamp_ns = 0;        // colour capture time
  int64_t depth_stamp_ns = 0;  // depth capture time
  std::string camera_id;
  CameraIntrinsics camera;  // includes depth_units_per_metre
  ColorCodec color_codec = ColorCodec::kJpeg;
  std::vector<uint8_t> color;
  DepthCodec depth_codec = DepthCodec::kZstd;
  std::vector<uint8_t> depth;
  float sharpness = 0.0f;  // the agent's score; higher is sharper, 0 = not computed
  uint64_t stream_id = 0;  // the agent run that sent it (0 = not from the wire)
  // The accelerometer's specific force at the colour image's time, in the
  // colour camera's axes (m/s^2), when the source has one.
  std::optional<Eigen::Vector3d> specific_force_cam;
  // What the agent knows of its robot (its robot description): where the
  // camera sits on the base, and whether the base stands level.
  struct Mounting {
    Pose T_base_camera = Pose::Identity();
    bool gravity_from_mounting = false;
  };
  std::optional<Mounting> mounting;
  // Set by the wire's conversion when the message's mounting was unusable
  // (the reason); the frame intake refuses such a frame.
  std::string mounting_error;
};

struct FrameEncoding {
  ColorCodec color_codec = ColorCodec::kJpeg;
  int color_quality = kDefaultJpegQuality;
  DepthCodec depth_codec = DepthCodec::kZstd;  // smallest and fastest on fr1 (codec_benchmark)
};

// Compresses a decoded frame; fails on images that do not match the camera.
// Any thread.
Result<EncodedFrame> encode_frame(const RgbdFrame& frame, const CameraIntrinsics& camera,
                                  const FrameEncoding& encoding, const std::string& camera_id);

// Which part of a frame decode_frame refused, for callers that count
// refusals by kind (the SLAM server's frame intake).
enum class DecodeFailure { kNone, kCamera, kColor, kDepth };

// Checks an encoded frame from outside (intrinsics finite and sane, sizes in
// range) and decodes it; the reason on failure, and in *failure (when given)
// the part that failed. Any thread.
Result<RgbdFrame> decode_frame(const EncodedFrame& encoded, DecodeFailure* failure = nullptr);

}  // namespace rgbd::codec

#include "common/codecs/encoded_frame.hpp"

#include "common/codecs/codec.hpp"

namespace rgbd::codec {

Result<EncodedFrame> encode_frame(const RgbdFrame& frame, const CameraIntrinsics& camera,
                                  const FrameEncoding& encoding, const std::string& camera_id) {
  using R = Result<EncodedFrame>;
  if (frame.color.cols != camera.width || frame.color.rows != camera.height ||
      frame.depth.size() != frame.color.size())
    return R::failure("frame " + std::to_string(frame.sequence) + ": image size does not match " +
                      std::to_string(camera.width) + "x" + std::to_string(camera.height));
  auto color = encode_color(frame.color, encoding.color_codec, encoding.color_quality);
  if (!color) return R::failure("colour: " + color.error());
  auto depth = encode_depth(frame.depth, encoding.depth_codec);
  if (!depth) return R::failure("depth: " + depth.error());
  EncodedFrame out;
  out.sequence = frame.sequence;
  out.stamp_ns = frame.stamp_ns;
  out.depth_stamp_ns = frame.depth_stamp_ns;
  out.sharpness = frame.sharpness;
  out.specific_force_cam = frame.specific_force_cam;
  out.camera_id = camera_id;
  out.camera = camera;
  out.camera.depth_units_per_metre = frame.depth_units_per_metre;
  out.color_codec = encoding.color_codec;
  out.color = std::move(*color);
  out.depth_codec = encoding.depth_codec;
  out.depth = std::move(*depth);
  return out;
}

Result<RgbdFrame> decode_frame(const EncodedFrame& encoded, DecodeFailure* failure) {
  using R = Result<RgbdFrame>;
  const std::string which = "frame " + std::to_string(encoded.sequence) + ": ";
  const auto refuse = [&](DecodeFailure part, const std::string& reason) {
    if (failure) *failure = part;
    return R::failure(which + reason);
  };
  if (failure) *failure = DecodeFailure::kNone;
  if (Status valid = encoded.camera.validate(); !valid)
    return refuse(DecodeFailure::kCamera, valid.error());
  if (encoded.camera.width > 8192 || encoded.camera.height > 8192)
    return refuse(DecodeFailure::kCamera, "image size out of range");
  RgbdFrame frame;
  frame.sequence = encoded.sequence;
  frame.stamp_ns = encoded.stamp_ns;
  frame.depth_stamp_ns = encoded.depth_stamp_ns;
  frame.sharpness = encoded.sharpness;
  frame.specific_force_cam = encoded.specific_force_cam;
  frame.depth_units_per_metre = encoded.camera.depth_units_per_metre;
  auto color = decode_color(encoded.color.data(), encoded.color.size(), encoded.color_codec,
                            encoded.camera.width, encoded.camera.height);
  if (!color) return refuse(DecodeFailure::kColor, "colour: " + color.error());
  auto depth = decode_depth(encoded.depth.data(), encoded.depth.size(), encoded.depth_codec,
                            encoded.camera.width, encoded.camera.height);
  if (!depth) return refuse(DecodeFailure::kDepth, "depth: " + depth.error());
  frame.color = std::move(*color);
  frame.depth = std::move(*depth);
  return frame;
}

}  // namespace rgbd::codec

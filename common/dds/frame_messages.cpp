#include "common/dds/frame_messages.hpp"

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "common/dds/slam_messages.hpp"

namespace rgbd::dds {

rgbd_msg::CameraIntrinsics to_msg(const CameraIntrinsics& camera) {
  rgbd_msg::CameraIntrinsics msg;
  msg.width(static_cast<uint32_t>(camera.width < 0 ? 0 : camera.width));
  msg.height(static_cast<uint32_t>(camera.height < 0 ? 0 : camera.height));
  msg.fx(camera.fx);
  msg.fy(camera.fy);
  msg.cx(camera.cx);
  msg.cy(camera.cy);
  for (size_t i = 0; i < camera.distortion.size(); ++i) msg.distortion()[i] = camera.distortion[i];
  msg.depth_units_per_metre(camera.depth_units_per_metre);
  return msg;
}

CameraIntrinsics from_msg(const rgbd_msg::CameraIntrinsics& msg) {
  CameraIntrinsics camera;
  // Sizes beyond int are nonsense; clamping to -1 makes validate() refuse them.
  camera.width = msg.width() > 1u << 20 ? -1 : static_cast<int>(msg.width());
  camera.height = msg.height() > 1u << 20 ? -1 : static_cast<int>(msg.height());
  camera.fx = msg.fx();
  camera.fy = msg.fy();
  camera.cx = msg.cx();
  camera.cy = msg.cy();
  for (size_t i = 0; i < camera.distortion.size(); ++i) camera.distortion[i] = msg.distortion()[i];
  camera.depth_units_per_metre = msg.depth_units_per_metre();
  return camera;
}

rgbd_msg::ColorCodec to_msg(codec::ColorCodec codec) {
  switch (codec) {
    case codec::ColorCodec::kJpeg:
      return rgbd_msg::COLOR_CODEC_JPEG;
  }
  return rgbd_msg::COLOR_CODEC_JPEG;
}

rgbd_msg::DepthCodec to_msg(codec::DepthCodec codec) {
  switch (codec) {
    case codec::DepthCodec::kPng16:
      return rgbd_msg::DEPTH_CODEC_PNG16;
    case codec::DepthCodec::kZstd:
      return rgbd_msg::DEPTH_CODEC_ZSTD;
    case codec::DepthCodec::kRvl:
      return rgbd_msg::DEPTH_CODEC_RVL;
  }
  return rgbd_msg::DEPTH_CODEC_ZSTD;
}

Result<codec::ColorCodec> from_msg(rgbd_msg::ColorCodec codec) {
  if (codec == rgbd_msg::COLOR_CODEC_JPEG) return codec::ColorCodec::kJpeg;
  return Result<codec::ColorCodec>::failure("unsupported colour codec " +
                                            std::to_string(static_cast<int>(codec)));
}

Result<codec::DepthCodec> from_msg(rgbd_msg::DepthCodec codec) {
  switch (codec) {
    case rgbd_msg::DEPTH_CODEC_PNG16:
      return codec::DepthCodec::kPng16;
    case rgbd_msg::DEPTH_CODEC_ZSTD:
      return codec::DepthCodec::kZstd;
    case rgbd_msg::DEPTH_CODEC_RVL:
      return codec::DepthCodec::kRvl;
    default:
      break;
  }
  return Result<codec::DepthCodec>::failure("unsupported depth codec " +
                                            std::to_string(static_cast<int>(codec)));
}

namespace {

template <typename Frame>
rgbd_msg::RgbdFrame frame_to_msg(Frame&& frame) {
  rgbd_msg::RgbdFrame msg;
  msg.seq(frame.sequence);
  msg.stamp_ns(frame.stamp_ns);
  msg.depth_stamp_ns(frame.depth_stamp_ns);
  msg.camera_id(frame.camera_id);
  msg.intrinsics(to_msg(frame.camera));
  msg.color_codec(to_msg(frame.color_codec));
  msg.color(std::forward<Frame>(frame).color);
  msg.depth_codec(to_msg(frame.depth_codec));
  msg.depth(std::forward<Frame>(frame).depth);
  msg.sharpness(frame.sharpness);
  msg.stream_id(frame.stream_id);
  msg.has_accel(frame.specific_force_cam.has_value());
  if (frame.specific_force_cam) {
    msg.accel().x(frame.specific_force_cam->x());
    msg.accel().y(frame.specific_force_cam->y());
    msg.accel().z(frame.specific_force_cam->z());
  }
  msg.has_mounting(frame.mounting.has_value());
  if (frame.mounting) {
    msg.T_base_camera(to_msg(frame.mounting->T_base_camera));
    msg.gravity_from_mounting(frame.mounting->gravity_from_mounting);
  }
  return msg;
}

template <typename Msg>
Result<codec::EncodedFrame> frame_from_msg(Msg&& msg) {
  auto color_codec = from_msg(msg.color_codec());
  if (!color_codec) return Result<codec::EncodedFrame>::failure(color_codec.error());
  auto depth_codec = from_msg(msg.depth_codec());
  if (!depth_codec) return Result<codec::EncodedFrame>::failure(depth_codec.error());
  codec::EncodedFrame frame;
  frame.sequence = msg.seq();
  frame.stamp_ns = msg.stamp_ns();
  frame.depth_stamp_ns = msg.depth_stamp_ns();
  frame.camera_id = msg.camera_id();
  frame.camera = from_msg(msg.intrinsics());
  frame.color_codec = *color_codec;
  frame.color = std::forward<Msg>(msg).color();
  frame.depth_codec = *depth_codec;
  frame.depth = std::forward<Msg>(msg).depth();
  frame.sharpness = msg.sharpness();
  frame.stream_id = msg.stream_id();
  if (msg.has_accel())
    frame.specific_force_cam = Eigen::Vector3d(msg.accel().x(), msg.accel().y(), msg.accel().z());
  if (msg.has_mounting()) {
    auto pose = from_msg(msg.T_base_camera());
    if (pose)
      frame.mounting = codec::EncodedFrame::Mounting{*pose, msg.gravity_from_mounting()};
    else
      frame.mounting_error = "mounting: " + pose.error();
  }
  return frame;
}

}  // namespace

rgbd_msg::RgbdFrame to_msg(const codec::EncodedFrame& frame) {
  return frame_to_msg(frame);
}
rgbd_msg::RgbdFrame to_msg(codec::EncodedFrame&& frame) {
  return frame_to_msg(std::move(frame));
}
Result<codec::EncodedFrame> from_msg(const rgbd_msg::RgbdFrame& msg) {
  return frame_from_msg(msg);
}
Result<codec::EncodedFrame> from_msg(rgbd_msg::RgbdFrame&& msg) {
  return frame_from_msg(std::move(msg));
}

rgbd_msg::ProcessStatus to_msg(const ProcessStatusRecord& status) {
  rgbd_msg::ProcessStatus msg;
  msg.process(status.process);
  msg.stamp_ns(status.stamp_ns);
  msg.frames_in(status.frames_in);
  msg.frames_out(status.frames_out);
  msg.dropped(status.dropped);
  auto counts = [](const std::map<std::string, uint64_t>& from,
                   std::vector<rgbd_msg::RejectCount>& to) {
    for (const auto& [name, count] : from) {
      rgbd_msg::RejectCount r;
      r.reason(name);
      r.count(count);
      to.push_back(std::move(r));
    }
  };
  counts(status.rejected, msg.rejected());
  counts(status.events, msg.events());
  return msg;
}

ProcessStatusRecord from_msg(const rgbd_msg::ProcessStatus& msg) {
  ProcessStatusRecord status;
  status.process = msg.process();
  status.stamp_ns = msg.stamp_ns();
  status.frames_in = msg.frames_in();
  status.frames_out = msg.frames_out();
  status.dropped = msg.dropped();
  for (const auto& r : msg.rejected()) status.rejected[r.reason()] += r.count();
  for (const auto& e : msg.events()) status.events[e.reason()] += e.count();
  return status;
}

}  // namespace rgbd::dds

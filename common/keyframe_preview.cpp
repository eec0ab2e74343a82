#include "common/keyframe_preview.hpp"

#include <string>

namespace rgbd {

namespace {
int preview_side(int full, int step) {
  return (full + step - 1) / step;
}
}  // namespace

Result<KeyframePreviewRecord> make_keyframe_preview(const RgbdFrame& frame,
                                                    const CameraIntrinsics& camera, int step) {
  using R = Result<KeyframePreviewRecord>;
  if (step < 1) return R::failure("preview step must be >= 1");
  if (Status s = camera.validate(); !s) return R::failure(s.error());
  if (frame.depth.type() != CV_16UC1 || frame.depth.cols != camera.width ||
      frame.depth.rows != camera.height)
    return R::failure("depth image does not match the camera");
  if (frame.color.type() != CV_8UC3 || frame.color.cols != camera.width ||
      frame.color.rows != camera.height)
    return R::failure("colour image does not match the camera");
  KeyframePreviewRecord p;
  p.frame_seq = frame.sequence;
  p.stamp_ns = frame.stamp_ns;
  p.camera = camera;
  p.step = step;
  p.width = preview_side(camera.width, step);
  p.height = preview_side(camera.height, step);
  p.depth.resize(static_cast<size_t>(p.width) * static_cast<size_t>(p.height));
  p.rgb.resize(3 * p.depth.size());
  size_t i = 0;
  for (int v = 0; v < camera.height; v += step) {
    const uint16_t* depth_row = frame.depth.ptr<uint16_t>(v);
    const cv::Vec3b* color_row = frame.color.ptr<cv::Vec3b>(v);
    for (int u = 0; u < camera.width; u += step, ++i) {
      p.depth[i] = depth_row[u];
      const cv::Vec3b bgr = color_row[u];
      p.rgb[3 * i] = bgr[2];
      p.rgb[3 * i + 1] = bgr[1];
      p.rgb[3 * i + 2] = bgr[0];
    }
  }
  return p;
}

Status check_keyframe_preview(const KeyframePreviewRecord& p) {
  if (Status s = p.camera.validate(); !s) return s;
  if (p.camera.width > kMaxPreviewSide || p.camera.height > kMaxPreviewSide)
    return Status::failure("preview: camera larger than " + std::to_string(kMaxPreviewSide) +
                           " pixels");
  if (p.step < 1 || p.step > kMaxPreviewSide) return Status::failure("preview: bad step");
  if (p.width != preview_side(p.camera.width, p.step) ||
      p.height != preview_side(p.camera.height, p.step))
    return Status::failure("preview: " + std::to_string(p.width) + "x" + std::to_string(p.height) +
                           " is not the camera's size at step " + std::to_string(p.step));
  const size_t pixels = static_cast<size_t>(p.width) * static_cast<size_t>(p.height);
  if (p.depth.size() != pixels || p.rgb.size() != 3 * pixels)
    return Status::failure("preview: " + std::to_string(p.depth.size()) + " depth and " +
                           std::to_string(p.rgb.size()) + " colour values for " +
                           std::to_string(pixels) + " pixels");
  return Status::success();
}

}  // namespace rgbd

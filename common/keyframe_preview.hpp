#pragma once

#include "common/camera.hpp"
#include "common/result.hpp"
#include "common/slam_records.hpp"
#include "common/types.hpp"

namespace rgbd {

// Largest preview side accepted from outside (a VGA frame at step 1 is 640).
inline constexpr int kMaxPreviewSide = 8192;

// The preview of a decoded frame: every `step`-th pixel of every `step`-th
// row (step >= 1), depth raw and colour as RGB. Fails when the images do not
// match the camera. Any thread.
Result<KeyframePreviewRecord> make_keyframe_preview(const RgbdFrame& frame,
                                                    const CameraIntrinsics& camera, int step);

// Checks a preview from outside: camera valid, step >= 1, width and height
// those of the camera at that step, depth and colour of that size. Any thread.
Status check_keyframe_preview(const KeyframePreviewRecord& preview);

}  // namespace rgbd

#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/codecs/encoded_frame.hpp"
#include "common/types.hpp"

namespace rgbd {

// What the SLAM server publishes, as plain data for the processes that
// consume it (map server, viewers, tools); the DDS layer converts.

// How a frame's pose was obtained (values match rgbd_msg::TrackingStatus).
enum class TrackingState { kInitialized, kTracking, kVoOnly, kMapOnly, kLost };
const char* to_string(TrackingState state);

struct PoseRecord {
  uint64_t seq = 0;
  int64_t stamp_ns = 0;
  Pose T_world_cam = Pose::Identity();
  TrackingState state = TrackingState::kLost;
  int64_t keyframe_id = -1;  // -1 before the first keyframe
  uint32_t map_matches = 0;
  // T_world_cam is the camera in frame_id (T_map_camera); T_map_base the
  // robot's base there. gravity_aligned: z of frame_id is up.
  Pose T_map_base = Pose::Identity();
  std::string frame_id = "map";
  bool gravity_aligned = false;
};

// A keyframe with the agent's compressed frame, bytes unchanged.
struct KeyframeRecord {
  int64_t id = 0;
  Pose T_world_cam = Pose::Identity();  // as estimated when it was made
  codec::EncodedFrame frame;            // frame.sequence / stamp_ns identify the source frame
};

// A keyframe's depth and colour at a reduced scale (slam/keyframe_previews;
// common/keyframe_preview.hpp makes and checks one): pixel (i, j) is pixel
// (i * step, j * step) of the keyframe's frame. What a viewer needs to draw
// the keyframe's cloud, made once by the SLAM server from the frame it has
// already decoded.
struct KeyframePreviewRecord {
  int64_t id = 0;
  uint64_t frame_seq = 0;
  int64_t stamp_ns = 0;
  Pose T_world_cam = Pose::Identity();  // as estimated when the keyframe was made
  CameraIntrinsics camera;              // of the full frame
  int step = 1;
  int width = 0;                // columns: ceil(camera.width / step)
  int height = 0;               // rows: ceil(camera.height / step)
  std::vector<uint16_t> depth;  // width * height raw units (camera.depth_units_per_metre), 0 = none
  std::vector<uint8_t> rgb;     // width * height * 3
};

struct KeyframePoseRecord {
  int64_t keyframe_id = 0;
  int64_t stamp_ns = 0;
  Pose T_world_cam = Pose::Identity();
};

// Every keyframe's pose after one back-end solve; version increases.
struct GraphRecord {
  uint64_t version = 0;
  int64_t stamp_ns = 0;
  std::vector<KeyframePoseRecord> keyframes;
};

}  // namespace rgbd

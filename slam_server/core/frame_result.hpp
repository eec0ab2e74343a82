#pragma once

#include <cstdint>
#include <string>

#include "common/types.hpp"
#include "slam_server/core/graph_types.hpp"

namespace rgbd::slam {

enum class TrackingStatus {
  kInitialized,  // the first frame: the map's origin
  kTracking,     // pose from VO refined against the map
  kVoOnly,       // VO succeeded, too few map features: pose is the VO guess
  kMapOnly,      // VO failed, the map alone gave the pose
  kLost,         // neither: the pose is the last one, reported as lost
};
const char* to_string(TrackingStatus status);

// What the tracking thread tells about one frame. Loop closures are not in
// it: they are found later, on the loop closer's thread (LoopRecord).
struct FrameResult {
  uint64_t sequence = 0;
  int64_t stamp_ns = 0;
  TrackingStatus status = TrackingStatus::kLost;
  Pose T_world_cam = Pose::Identity();  // the front-end's estimate at the time
  KeyframeId reference_keyframe = 0;
  Pose T_kf_cam = Pose::Identity();  // relative to the reference keyframe
  bool is_keyframe = false;
  bool revisit = false;      // needed a keyframe, attached to an existing one it revisits
  bool relocalized = false;  // lost, found again by descriptor matching against the whole map
  float sharpness = 0.0f;    // focus score: the agent's, else computed for the gate (0: neither)
  bool blurred = false;      // below the blur gate: never a keyframe
  bool keyframe_deferred = false;  // needed a keyframe, was blurred: waits for a sharp frame
  int tracks = 0;
  int vo_inliers = 0;
  int map_matches = 0;     // map features re-observed and kept by the refinement
  int guided_matches = 0;  // map features found again by guided matching (keyframes)
  int new_features = 0;
  std::string failure;  // why VO or the map refinement failed, if one did
};

// Poses are derived from each other frame after frame (keyframe-relative,
// re-anchored after every solve), and Isometry3d::inverse() assumes an exact
// rotation, so rounding is never corrected and accumulates. On a replay
// looping back to its first frame (a jump of the camera) it was seen to grow
// until keyframe quaternions were off unit length by 0.4 % and poses turned
// non-finite. Projecting each new pose back onto a rotation stops that.
Pose orthonormalized(const Pose& T);

// The rotation angle of T in degrees.
double rotation_deg(const Pose& T);

}  // namespace rgbd::slam

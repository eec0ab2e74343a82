#pragma once

namespace rgbd::dds {

// Topic names of the wire contract (types in idl/). One place, so that a
// publisher and its subscribers cannot disagree on spelling.
inline constexpr const char* kTopicFrames = "rgbd/frames";              // RgbdFrame
inline constexpr const char* kTopicEndOfStream = "rgbd/end_of_stream";  // EndOfStream
inline constexpr const char* kTopicFrameAck = "rgbd/frame_ack";         // FrameAck
inline constexpr const char* kTopicPose = "slam/pose";                  // TrackedPose
inline constexpr const char* kTopicKeyframes = "slam/keyframes";        // Keyframe
inline constexpr const char* kTopicGraph = "slam/graph";                // OptimizedGraph
inline constexpr const char* kTopicAgentStatus = "agent/status";        // ProcessStatus
inline constexpr const char* kTopicSlamStatus = "slam/status";          // ProcessStatus
inline constexpr const char* kTopicMapStatus = "map/status";            // ProcessStatus
inline constexpr const char* kTopicMapRequest = "map/request";          // MapRequest
inline constexpr const char* kTopicMapReply = "map/reply";              // MapReply
inline constexpr const char* kTopicMapUpdates = "map/updates";          // MapUpdate

// KeyframePreview: each keyframe's depth and colour at a reduced scale, for viewers.
inline constexpr const char* kTopicKeyframePreviews = "slam/keyframe_previews";

// Participant profile names in deploy/dds/*.xml.
inline constexpr const char* kProfileOneHost = "rgbd_one_host";  // one_host.xml
inline constexpr const char* kProfileLan = "rgbd_lan";           // lan.xml
inline constexpr const char* kProfileWifi = "rgbd_wifi";         // wifi.xml (unicast peers)
inline constexpr const char* kProfileWifiDiscoveryServer = "rgbd_wifi_ds_client";  // wifi.xml

}  // namespace rgbd::dds

#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <unordered_set>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "clients/viewer/viewer_model.hpp"

namespace rgbd::viewer::foxglove {

// The channels slam_viewer serves over the Foxglove WebSocket protocol
// (PROTOCOL.md, "Foxglove"). Ids are fixed: 1..kChannelCount.
enum Channel : uint32_t {
  kImage = 1,       // /slam/keyframe_image      foxglove.CompressedImage (the keyframes' JPEG)
  kTransform = 2,   // /tf                       foxglove.FrameTransform (world -> camera)
  kTrajectory = 3,  // /slam/trajectory          foxglove.PosesInFrame
  kCloud = 4,       // /slam/keyframe_cloud      foxglove.PointCloud (one keyframe a message)
  kVoxels = 5,      // /map/voxels               foxglove.PointCloud (occupied voxel centres)
  kStatus = 6,      // /status                   JSON (each process's status)
};
constexpr uint32_t kChannelCount = 6;

struct ChannelInfo {
  uint32_t id = 0;
  std::string topic;
  std::string encoding;  // "protobuf" or "json"
  std::string schema_name;
  std::string schema;  // base64 FileDescriptorSet (protobuf), JSON Schema (json)
  std::string schema_encoding;
};

// Every channel, schemas included (protobuf: the serialized
// FileDescriptorSet of the message and its imports, base64).
const std::vector<ChannelInfo>& channels();

// One message on one channel, encoded once and shared by every session.
struct Outgoing {
  uint32_t channel = 0;
  uint64_t log_time_ns = 0;
  std::shared_ptr<const std::string> payload;
};

struct ChannelOptions {
  size_t max_poses = 200000;          // trajectory kept (oldest dropped first), as the model
  size_t max_trajectory_out = 20000;  // poses per trajectory message (evenly thinned beyond)
  // A cloud is sent again when the graph moves its keyframe more than this.
  double resend_move_m = 1e-3;
  double resend_turn_rad = 1e-3;
};

// Per-channel figures, in the viewer's log and /api/state.
struct ChannelCounters {
  std::array<uint64_t, kChannelCount + 1> encoded{};  // messages encoded, by channel id
  uint64_t refused = 0;  // browser-protocol messages that did not parse (a bug upstream)
};

// The Foxglove view of the viewer's state, built from the model's stream of
// browser-protocol messages (PROTOCOL.md), so it shows exactly what the page
// shows, plus the keyframes' images. Keeps what a late subscriber needs and
// encodes only for the channels someone subscribes to (`wanted`, a bit per
// channel id). No sockets; one thread (the I/O thread) uses it.
class ChannelState {
 public:
  explicit ChannelState(const ChannelOptions& options);

  // One live (or snapshot) message of the browser protocol.
  void on_wire(const WireMessagePtr& message, uint32_t wanted, std::vector<Outgoing>& out);
  // A keyframe's colour image as the agent compressed it.
  void on_image(int64_t stamp_ns, std::shared_ptr<const std::string> jpeg, uint32_t wanted,
                std::vector<Outgoing>& out);
  // The coalesced channels (trajectory, voxels) that changed, at most once
  // per call; the caller calls it periodically.
  void flush(uint32_t wanted, std::vector<Outgoing>& out);
  // Everything a new subscriber of `channel` gets: the latest image,
  // transform, trajectory and voxels, every keyframe cloud, every status.
  void state(uint32_t channel, std::vector<Outgoing>& out);

  const ChannelCounters& counters() const { return counters_; }
  size_t keyframes() const { return clouds_.size(); }
  size_t voxels() const { return voxel_keys_.size(); }

 private:
  struct PosePoint {
    uint64_t stamp_ns;
    std::array<float, 7> pose;  // x y z qx qy qz qw
  };
  struct Cloud {
    WireMessagePtr message;     // the browser protocol's cloud (kind 1), shared
    std::array<float, 7> pose;  // where the graph puts the keyframe now
    std::array<float, 7> sent;  // where it was last sent
    uint64_t stamp_ns = 0;      // log time of its first message
    // The PointCloud at `encoded_pose`, kept once made: a late or dropped
    // client's state shares it instead of encoding every cloud again.
    std::shared_ptr<const std::string> encoded;
    std::array<float, 7> encoded_pose{};
  };
  void on_pose_json(const nlohmann::json& j, uint32_t wanted, std::vector<Outgoing>& out);
  void on_trajectory_json(const nlohmann::json& j);
  void on_graph_json(const nlohmann::json& j, uint32_t wanted, std::vector<Outgoing>& out);
  void on_cloud(const WireMessagePtr& message, uint32_t wanted, std::vector<Outgoing>& out);
  void on_voxels(const std::string& bytes);
  void push(uint32_t channel, uint64_t log_time_ns, std::string payload,
            std::vector<Outgoing>& out);
  std::string encode_transform(const PosePoint& p) const;
  std::string encode_trajectory() const;
  std::string encode_cloud(const Cloud& cloud) const;
  const std::shared_ptr<const std::string>& cloud_payload(Cloud& cloud);
  std::string encode_voxels() const;

  const ChannelOptions options_;
  ChannelCounters counters_;
  std::string frame_ = "map";   // the world frame, as the newest pose names it
  uint64_t last_stamp_ns_ = 0;  // log time of messages that carry no stamp
  std::deque<PosePoint> trajectory_;
  bool trajectory_dirty_ = false;
  std::map<int64_t, Cloud> clouds_;
  std::unordered_set<uint64_t> voxel_keys_;
  double voxel_resolution_ = 0.0;
  bool voxels_known_ = false;
  bool voxels_dirty_ = false;
  std::map<std::string, std::shared_ptr<const std::string>> statuses_;  // by process
  std::shared_ptr<const std::string> image_;                            // latest, encoded
  uint64_t image_stamp_ns_ = 0;
};

// Standard base64 (RFC 4648, with padding), for the advertised schemas.
std::string base64(const std::string& bytes);

}  // namespace rgbd::viewer::foxglove

#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "common/map_update.hpp"
#include "common/process_status.hpp"
#include "common/result.hpp"
#include "common/slam_records.hpp"

namespace rgbd::viewer {

// One message for browsers (clients/viewer/PROTOCOL.md), encoded once and
// shared by every session that sends it.
struct WireMessage {
  uint64_t seq = 0;  // position in the model's stream of live messages; 0 inside a snapshot
  bool binary = false;
  std::string bytes;
};
using WireMessagePtr = std::shared_ptr<const WireMessage>;

// What a new browser gets: the whole state, and the last live message it
// already contains (the session skips live messages up to that one).
struct Snapshot {
  std::vector<WireMessagePtr> messages;
  uint64_t last_seq = 0;
  size_t bytes = 0;
};

struct CloudOptions {
  int pixel_step = 8;         // every n-th pixel of every n-th row
  double max_range_m = 4.0;   // farther points are left out
  size_t max_poses = 200000;  // trajectory kept for late browsers (oldest dropped first)
};

// Counters of the web side, reported in the `counters` message.
struct BrowserCounters {
  uint64_t browsers = 0;  // open WebSocket sessions
  uint64_t resyncs = 0;   // snapshots sent to sessions that fell behind
};

struct ViewerCounters {
  uint64_t poses = 0;              // received
  uint64_t poses_dropped_old = 0;  // left out of the kept trajectory (max_poses)
  uint64_t keyframes = 0;          // clouds made
  uint64_t keyframes_refused = 0;  // could not be decoded
  uint64_t graphs = 0;
  uint64_t graph_version = 0;
  uint64_t map_updates = 0;          // applied (snapshots and deltas)
  uint64_t map_updates_ignored = 0;  // before the first snapshot, or stale
  uint64_t map_gaps = 0;             // a delta that did not follow; waits for the next snapshot
  uint64_t map_updates_refused = 0;  // inconsistent with the mirror
  uint64_t map_version = 0;
  uint64_t voxels = 0;
  uint64_t statuses = 0;
  uint64_t cloud_points = 0;
  uint64_t messages = 0;  // live messages emitted
};

// The viewer's state, fed with plain records (the DDS node converts), turned
// into protocol messages. Every change is emitted through `sink` in order,
// while the model's lock is held, so a snapshot taken at any moment and the
// live messages after it never overlap or leave a hole. No DDS, no sockets.
// Thread-safe.
class ViewerModel {
 public:
  using Sink = std::function<void(const WireMessagePtr&)>;

  ViewerModel(std::string name, const CloudOptions& options, Sink sink);

  // Shown every keyframe given to on_keyframe or on_keyframe_image (the
  // Foxglove server takes its JPEG). Set before the model is fed; called on
  // the feeding thread.
  using KeyframeObserver = std::function<void(const KeyframeRecord&)>;
  void set_keyframe_observer(KeyframeObserver observer) {
    keyframe_observer_ = std::move(observer);
  }

  void on_pose(const PoseRecord& pose);
  // The keyframe's cloud from the SLAM server's preview (no decoding): every
  // k-th preview pixel, k = pixel_step / preview.step rounded up, so the
  // cloud is the one on_keyframe makes when pixel_step is a multiple of the
  // preview's step. The reason when the preview is unusable (counted as
  // refused, the model is unchanged).
  Status on_keyframe_preview(const KeyframePreviewRecord& preview);
  // The same from the agent's frame, decoded here (a few ms per keyframe);
  // the reason when it cannot be decoded (counted, the model is unchanged).
  Status on_keyframe(const KeyframeRecord& keyframe);
  // Only shows the keyframe to the observer (its image); no cloud is made.
  void on_keyframe_image(const KeyframeRecord& keyframe) {
    if (keyframe_observer_) keyframe_observer_(keyframe);
  }
  void on_graph(const GraphRecord& graph);
  // Applies an update to the voxel mirror; refused or out-of-order updates
  // are counted and give the reason (the next snapshot heals the mirror).
  Status on_map_update(const MapUpdateRecord& update);
  void on_status(const ProcessStatusRecord& status);
  // Emits the `counters` message (the node calls it periodically).
  void emit_counters(const BrowserCounters& browsers, double uptime_s);

  // Everything a browser needs to show the current state, as the messages of
  // a snapshot (hello ... snapshot_end). Any thread.
  Snapshot snapshot(uint64_t session) const;

  ViewerCounters counters() const;
  std::string counters_json(const BrowserCounters& browsers, double uptime_s) const;

 private:
  struct TrajectoryPoint {
    uint64_t seq;
    double t_s;
    float p[3];
    float q[4];
    TrackingState state;
  };
  void emit(bool binary, std::string bytes);
  // Makes the cloud message of every `take`-th pixel of `preview` and emits it.
  void add_cloud(const KeyframePreviewRecord& preview, int take);
  std::string counters_json_locked(const BrowserCounters& browsers, double uptime_s) const;
  std::string graph_json_locked() const;

  const std::string name_;
  const CloudOptions options_;
  const Sink sink_;
  KeyframeObserver keyframe_observer_;
  mutable std::mutex mutex_;
  uint64_t seq_ = 0;
  // The map frame of the newest pose: its name, and whether z is up.
  std::string frame_id_ = "map";
  bool gravity_aligned_ = false;
  std::deque<TrajectoryPoint> trajectory_;
  std::map<int64_t, std::shared_ptr<const WireMessage>> clouds_;  // by keyframe id
  GraphRecord graph_;
  VoxelMirror voxels_;
  std::map<std::string, std::shared_ptr<const WireMessage>> statuses_;  // by process
  ViewerCounters counters_;
};

// Binary protocol encoders (PROTOCOL.md), exposed for tests.
std::string encode_voxels(bool reset, uint64_t map_version, double resolution,
                          const std::vector<uint64_t>& added, const std::vector<uint64_t>& removed);
const char* tracking_state_name(TrackingState state);

}  // namespace rgbd::viewer

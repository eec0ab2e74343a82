#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "clients/viewer/viewer_model.hpp"
#include "common/result.hpp"

namespace rgbd::viewer {

struct ViewerNodeOptions {
  std::string dds_xml;
  std::string dds_profile = "rgbd_one_host";
  uint32_t domain = 0;
  int32_t keyframe_history = 4096;
  // At most one batch per period: the node sleeps until a sample arrives,
  // takes everything every subscription holds, and while samples come faster
  // than this it wakes once per period instead of once per sample.
  std::chrono::milliseconds batch_period{40};
  // How often run() calls its `tick` (after the batch of that moment); an
  // idle node wakes only for it.
  std::chrono::milliseconds tick_period{100};
  // Also read slam/keyframes, only to hand each keyframe's JPEG bytes to
  // ViewerModel::on_keyframe_image (the Foxglove image channel); nothing is
  // decoded. Clouds always come from slam/keyframe_previews.
  bool keyframe_images = false;
};

struct ViewerNodeCounters {
  uint64_t poses = 0;
  uint64_t poses_lost = 0;  // best-effort samples DDS never delivered, plus queue drops
  uint64_t keyframes = 0;   // keyframe previews turned into clouds
  uint64_t graphs = 0;
  uint64_t map_updates = 0;
  uint64_t statuses = 0;
  uint64_t refused = 0;  // samples the conversion or the model refused (logged with the reason)
  uint64_t batches = 0;  // wake-ups that took samples
};

// The viewer on DDS: a read-only subscriber of slam/pose (best-effort, so a
// slow viewer never holds the SLAM server back), slam/keyframe_previews and
// slam/graph (transient local: a late viewer gets the history),
// map/updates (transient local: a snapshot and the deltas after it) and the
// three status topics; it feeds the ViewerModel in batches (one wake-up per
// batch_period at most while samples flow, none while idle but the tick).
// It never reads slam/keyframes or rgbd/frames: the clouds come from the
// SLAM server's previews, nothing is decoded here. DDS stays in the .cpp.
class ViewerNode {
 public:
  static Result<std::unique_ptr<ViewerNode>> create(const ViewerNodeOptions& options,
                                                    ViewerModel& model);
  ~ViewerNode();
  ViewerNode(const ViewerNode&) = delete;
  ViewerNode& operator=(const ViewerNode&) = delete;

  // Feeds the model until `stop`; `tick` runs about every tick_period on the
  // same thread (the caller's periodic work), after the batch of that moment.
  void run(const std::atomic<bool>& stop, const std::function<void()>& tick);

  ViewerNodeCounters counters() const;

 private:
  ViewerNode();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgbd::viewer

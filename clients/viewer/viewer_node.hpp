#pragma once

#include <atomic>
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
};

struct ViewerNodeCounters {
  uint64_t poses = 0;
  uint64_t poses_lost = 0;  // best-effort samples DDS never delivered, plus queue drops
  uint64_t keyframes = 0;
  uint64_t graphs = 0;
  uint64_t map_updates = 0;
  uint64_t statuses = 0;
  uint64_t refused = 0;  // samples the conversion or the model refused (logged with the reason)
};

// The viewer on DDS: a read-only subscriber of slam/pose (best-effort, so a
// slow viewer never holds the SLAM server back), slam/keyframes and
// slam/graph (transient local: a late viewer gets the history),
// map/updates (transient local: a snapshot and the deltas after it) and the
// three status topics; it feeds the ViewerModel. DDS stays in the .cpp.
class ViewerNode {
 public:
  static Result<std::unique_ptr<ViewerNode>> create(const ViewerNodeOptions& options,
                                                    ViewerModel& model);
  ~ViewerNode();
  ViewerNode(const ViewerNode&) = delete;
  ViewerNode& operator=(const ViewerNode&) = delete;

  // Feeds the model until `stop`; `tick` runs about every 100 ms on the same
  // thread (the caller's periodic work).
  void run(const std::atomic<bool>& stop, const std::function<void()>& tick);

  ViewerNodeCounters counters() const;

 private:
  ViewerNode();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgbd::viewer

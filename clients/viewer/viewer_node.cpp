#include "clients/viewer/viewer_node.hpp"

#include <chrono>
#include <mutex>

#include "common/dds/frame_messages.hpp"
#include "common/dds/map_messages.hpp"
#include "common/dds/participant.hpp"
#include "common/dds/slam_messages.hpp"
#include "common/dds/subscriber.hpp"
#include "common/dds/topics.hpp"
#include "common/logging.hpp"
#include "rgbd_msg/rgbd_mapPubSubTypes.h"
#include "rgbd_msg/rgbd_slamPubSubTypes.h"
#include "rgbd_msg/rgbd_statusPubSubTypes.h"

namespace rgbd::viewer {

namespace {
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

// The map server keeps 32 updates (two snapshot periods); a deeper reader
// history costs nothing while the viewer keeps up.
constexpr int32_t kMapUpdateHistory = 64;
// Poses are best-effort at 30 Hz; the queue only absorbs a keyframe decode.
constexpr size_t kPoseQueue = 64;
}  // namespace

struct ViewerNode::Impl {
  using PoseSub = dds::Subscriber<rgbd_msg::TrackedPosePubSubType>;
  using KeyframeSub = dds::Subscriber<rgbd_msg::KeyframePubSubType>;
  using GraphSub = dds::Subscriber<rgbd_msg::OptimizedGraphPubSubType>;
  using UpdateSub = dds::Subscriber<rgbd_msg::MapUpdatePubSubType>;
  using StatusSub = dds::Subscriber<rgbd_msg::ProcessStatusPubSubType>;

  ViewerModel* model = nullptr;
  std::shared_ptr<spdlog::logger> log = get_logger("viewer.dds");
  std::unique_ptr<dds::Participant> participant;
  std::unique_ptr<PoseSub> poses;
  std::unique_ptr<KeyframeSub> keyframes;
  std::unique_ptr<GraphSub> graphs;
  std::unique_ptr<UpdateSub> updates;
  std::vector<std::unique_ptr<StatusSub>> statuses;

  mutable std::mutex mutex;
  ViewerNodeCounters counters;

  void refuse(const std::string& what, const std::string& reason) {
    log->warn("{} refused: {}", what, reason);
    std::lock_guard<std::mutex> lock(mutex);
    ++counters.refused;
  }

  template <typename Sub, typename Handle>
  bool drain(Sub& sub, std::chrono::milliseconds wait, Handle handle) {
    bool got = false;
    while (auto sample = sub.take(got ? 0ms : wait)) {
      handle(*sample);
      got = true;
    }
    return got;
  }

  // One pass over every topic; the pose topic waits up to `wait`. True if
  // anything came.
  bool pump(std::chrono::milliseconds wait) {
    bool got = drain(*poses, wait, [&](const rgbd_msg::TrackedPose& msg) {
      auto record = dds::from_msg(msg);
      if (!record) return refuse("pose", record.error());
      model->on_pose(*record);
      std::lock_guard<std::mutex> lock(mutex);
      ++counters.poses;
    });
    // One keyframe per pass: decoding one costs a few ms, poses go first.
    if (auto msg = keyframes->take(0ms)) {
      got = true;
      auto record = dds::from_msg(*msg);
      if (!record) {
        refuse("keyframe", record.error());
      } else if (Status s = model->on_keyframe(*record); !s) {
        refuse("keyframe", s.error());
      } else {
        std::lock_guard<std::mutex> lock(mutex);
        ++counters.keyframes;
      }
    }
    got |= drain(*graphs, 0ms, [&](const rgbd_msg::OptimizedGraph& msg) {
      auto record = dds::from_msg(msg);
      if (!record) return refuse("graph", record.error());
      model->on_graph(*record);
      std::lock_guard<std::mutex> lock(mutex);
      ++counters.graphs;
    });
    got |= drain(*updates, 0ms, [&](const rgbd_msg::MapUpdate& msg) {
      auto record = dds::from_msg(msg);
      if (!record) return refuse("map update", record.error());
      if (Status s = model->on_map_update(*record); !s) log->warn("{}", s.error());
      std::lock_guard<std::mutex> lock(mutex);
      ++counters.map_updates;
    });
    for (auto& sub : statuses) {
      got |= drain(*sub, 0ms, [&](const rgbd_msg::ProcessStatus& msg) {
        model->on_status(dds::from_msg(msg));
        std::lock_guard<std::mutex> lock(mutex);
        ++counters.statuses;
      });
    }
    return got;
  }
};

ViewerNode::ViewerNode() : impl_(std::make_unique<Impl>()) {}
ViewerNode::~ViewerNode() = default;

Result<std::unique_ptr<ViewerNode>> ViewerNode::create(const ViewerNodeOptions& options,
                                                       ViewerModel& model) {
  using R = Result<std::unique_ptr<ViewerNode>>;
  if (options.keyframe_history < 1) return R::failure("keyframe_history must be >= 1");
  std::unique_ptr<ViewerNode> node(new ViewerNode());
  Impl& n = *node->impl_;
  n.model = &model;
  auto participant = dds::Participant::create(options.dds_xml, options.dds_profile, options.domain);
  if (!participant) return R::failure(participant.error());
  n.participant = std::move(participant.value());
  dds::Participant& p = *n.participant;

  auto poses = Impl::PoseSub::create(p, dds::kTopicPose, dds::TopicQos::live(8), kPoseQueue);
  if (!poses) return R::failure("poses: " + poses.error());
  n.poses = std::move(poses.value());
  auto keyframes = Impl::KeyframeSub::create(p, dds::kTopicKeyframes,
                                             dds::TopicQos::latched(options.keyframe_history));
  if (!keyframes) return R::failure("keyframes: " + keyframes.error());
  n.keyframes = std::move(keyframes.value());
  auto graphs = Impl::GraphSub::create(p, dds::kTopicGraph, dds::TopicQos::latched(1));
  if (!graphs) return R::failure("graph: " + graphs.error());
  n.graphs = std::move(graphs.value());
  auto updates =
      Impl::UpdateSub::create(p, dds::kTopicMapUpdates, dds::TopicQos::latched(kMapUpdateHistory));
  if (!updates) return R::failure("map updates: " + updates.error());
  n.updates = std::move(updates.value());
  for (const char* topic : {dds::kTopicAgentStatus, dds::kTopicSlamStatus, dds::kTopicMapStatus}) {
    auto sub = Impl::StatusSub::create(p, topic, dds::TopicQos::status());
    if (!sub) return R::failure(std::string(topic) + ": " + sub.error());
    n.statuses.push_back(std::move(sub.value()));
  }
  n.log->info("on DDS domain {} (profile {})", options.domain, options.dds_profile);
  return R(std::move(node));
}

void ViewerNode::run(const std::atomic<bool>& stop, const std::function<void()>& tick) {
  auto last_tick = Clock::now();
  bool busy = false;
  while (!stop) {
    // Wait for poses only when idle, so a late viewer takes a long keyframe
    // history at decoding speed.
    busy = impl_->pump(busy ? 0ms : 10ms);
    if (Clock::now() - last_tick >= 100ms) {
      last_tick = Clock::now();
      if (tick) tick();
    }
  }
}

ViewerNodeCounters ViewerNode::counters() const {
  const Impl& n = *impl_;
  std::lock_guard<std::mutex> lock(n.mutex);
  ViewerNodeCounters c = n.counters;
  const dds::SubscriberCounters p = n.poses->counters();
  c.poses_lost = p.lost + p.dropped;
  return c;
}

}  // namespace rgbd::viewer

#include "clients/viewer/viewer_node.hpp"

#include <algorithm>
#include <chrono>
#include <mutex>
#include <thread>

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

// Poses are best-effort at up to ~100 Hz; the queue holds a few batch
// periods (a pose pushed out is counted as lost).
constexpr size_t kPoseQueue = 64;
}  // namespace

struct ViewerNode::Impl {
  using PoseSub = dds::Subscriber<rgbd_msg::TrackedPosePubSubType>;
  using PreviewSub = dds::Subscriber<rgbd_msg::KeyframePreviewPubSubType>;
  using KeyframeSub = dds::Subscriber<rgbd_msg::KeyframePubSubType>;
  using GraphSub = dds::Subscriber<rgbd_msg::OptimizedGraphPubSubType>;
  using UpdateSub = dds::Subscriber<rgbd_msg::MapUpdatePubSubType>;
  using StatusSub = dds::Subscriber<rgbd_msg::ProcessStatusPubSubType>;

  ViewerModel* model = nullptr;
  std::chrono::milliseconds batch_period{40};
  std::chrono::milliseconds tick_period{100};
  std::shared_ptr<spdlog::logger> log = get_logger("viewer.dds");
  // Before the subscriptions: it outlives every listener that raises it.
  dds::SampleSignal arrived;
  std::unique_ptr<dds::Participant> participant;
  std::unique_ptr<PoseSub> poses;
  std::unique_ptr<PreviewSub> previews;
  std::unique_ptr<KeyframeSub> keyframes;  // null unless options.keyframe_images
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

  // Takes every queued sample of `sub`; how many.
  template <typename Sub, typename Handle>
  size_t drain(Sub& sub, Handle handle) {
    size_t n = 0;
    while (auto sample = sub.take(std::chrono::milliseconds(0))) {
      handle(*sample);
      ++n;
    }
    return n;
  }

  // One batch: everything every subscription holds; how many samples.
  size_t pump() {
    size_t got = drain(*poses, [&](const rgbd_msg::TrackedPose& msg) {
      auto record = dds::from_msg(msg);
      if (!record) return refuse("pose", record.error());
      model->on_pose(*record);
      std::lock_guard<std::mutex> lock(mutex);
      ++counters.poses;
    });
    got += drain(*previews, [&](const rgbd_msg::KeyframePreview& msg) {
      auto record = dds::from_msg(msg);
      if (!record) return refuse("keyframe preview", record.error());
      if (Status s = model->on_keyframe_preview(*record); !s) return refuse("keyframe", s.error());
      std::lock_guard<std::mutex> lock(mutex);
      ++counters.keyframes;
    });
    if (keyframes) {
      got += drain(*keyframes, [&](const rgbd_msg::Keyframe& msg) {
        auto record = dds::from_msg(msg);
        if (!record) return refuse("keyframe", record.error());
        model->on_keyframe_image(*record);
      });
    }
    got += drain(*graphs, [&](const rgbd_msg::OptimizedGraph& msg) {
      auto record = dds::from_msg(msg);
      if (!record) return refuse("graph", record.error());
      model->on_graph(*record);
      std::lock_guard<std::mutex> lock(mutex);
      ++counters.graphs;
    });
    got += drain(*updates, [&](const rgbd_msg::MapUpdate& msg) {
      auto record = dds::from_msg(msg);
      if (!record) return refuse("map update", record.error());
      if (Status s = model->on_map_update(*record); !s) log->warn("{}", s.error());
      std::lock_guard<std::mutex> lock(mutex);
      ++counters.map_updates;
    });
    for (auto& sub : statuses) {
      got += drain(*sub, [&](const rgbd_msg::ProcessStatus& msg) {
        model->on_status(dds::from_msg(msg));
        std::lock_guard<std::mutex> lock(mutex);
        ++counters.statuses;
      });
    }
    if (got > 0) {
      std::lock_guard<std::mutex> lock(mutex);
      ++counters.batches;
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
  if (options.batch_period.count() < 1) return R::failure("batch_period must be >= 1 ms");
  if (options.tick_period.count() < 1) return R::failure("tick_period must be >= 1 ms");
  std::unique_ptr<ViewerNode> node(new ViewerNode());
  Impl& n = *node->impl_;
  n.model = &model;
  n.batch_period = options.batch_period;
  n.tick_period = options.tick_period;
  auto participant = dds::Participant::create(options.dds_xml, options.dds_profile, options.domain);
  if (!participant) return R::failure(participant.error());
  n.participant = std::move(participant.value());
  dds::Participant& p = *n.participant;

  auto poses = Impl::PoseSub::create(p, dds::kTopicPose, dds::TopicQos::live(8), kPoseQueue);
  if (!poses) return R::failure("poses: " + poses.error());
  n.poses = std::move(poses.value());
  auto previews = Impl::PreviewSub::create(p, dds::kTopicKeyframePreviews,
                                           dds::TopicQos::latched(options.keyframe_history));
  if (!previews) return R::failure("keyframe previews: " + previews.error());
  n.previews = std::move(previews.value());
  if (options.keyframe_images) {
    auto keyframes = Impl::KeyframeSub::create(p, dds::kTopicKeyframes,
                                               dds::TopicQos::latched(options.keyframe_history));
    if (!keyframes) return R::failure("keyframes: " + keyframes.error());
    n.keyframes = std::move(keyframes.value());
  }
  auto graphs = Impl::GraphSub::create(p, dds::kTopicGraph, dds::TopicQos::latched(1));
  if (!graphs) return R::failure("graph: " + graphs.error());
  n.graphs = std::move(graphs.value());
  auto updates = Impl::UpdateSub::create(p, dds::kTopicMapUpdates,
                                         dds::TopicQos::latched(dds::kMapUpdatesReaderHistory));
  if (!updates) return R::failure("map updates: " + updates.error());
  n.updates = std::move(updates.value());
  for (const char* topic : {dds::kTopicAgentStatus, dds::kTopicSlamStatus, dds::kTopicMapStatus}) {
    auto sub = Impl::StatusSub::create(p, topic, dds::TopicQos::status());
    if (!sub) return R::failure(std::string(topic) + ": " + sub.error());
    n.statuses.push_back(std::move(sub.value()));
  }
  // Samples may already be queued (a transient-local history): attach()
  // raises the signal for those.
  n.poses->attach(&n.arrived);
  n.previews->attach(&n.arrived);
  if (n.keyframes) n.keyframes->attach(&n.arrived);
  n.graphs->attach(&n.arrived);
  n.updates->attach(&n.arrived);
  for (auto& sub : n.statuses) sub->attach(&n.arrived);
  n.log->info("on DDS domain {} (profile {}), batches of {} ms", options.domain,
              options.dds_profile, options.batch_period.count());
  return R(std::move(node));
}

void ViewerNode::run(const std::atomic<bool>& stop, const std::function<void()>& tick) {
  Impl& n = *impl_;
  auto last_tick = Clock::now();
  auto last_batch = Clock::now() - n.batch_period;
  // While samples come faster than one per period: sleep out the period,
  // then take the batch (one wake-up per period). Else sleep until one
  // arrives (or the tick) and take it at once, or at the end of the period
  // if the last batch was less than a period ago.
  bool streaming = false;
  while (!stop) {
    const auto next_tick = last_tick + n.tick_period;
    const auto next_batch = last_batch + n.batch_period;
    bool early = false;
    if (streaming) {
      std::this_thread::sleep_until(std::min(next_batch, next_tick));
      n.arrived.lower();
    } else if (n.arrived.wait_until(next_tick) && Clock::now() < next_batch) {
      early = true;
      std::this_thread::sleep_until(next_batch);
      n.arrived.lower();
    }
    // Lowered before taking: what arrives meanwhile raises it for the next batch.
    last_batch = Clock::now();
    const size_t got = n.pump();
    streaming = got > 1 || (got == 1 && (early || streaming));
    if (last_batch >= next_tick) {
      last_tick = last_batch;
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

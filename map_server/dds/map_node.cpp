#include "map_server/dds/map_node.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

#include "common/dds/direct_subscriber.hpp"
#include "common/dds/frame_messages.hpp"
#include "common/dds/map_messages.hpp"
#include "common/dds/participant.hpp"
#include "common/dds/publisher.hpp"
#include "common/dds/slam_messages.hpp"
#include "common/dds/subscriber.hpp"
#include "common/dds/topics.hpp"
#include "common/logging.hpp"
#include "common/map_update.hpp"
#include "common/timing.hpp"
#include "map_server/core/update_policy.hpp"
#include "map_server/dds/map_service.hpp"
#include "rgbd_msg/rgbd_mapPubSubTypes.h"
#include "rgbd_msg/rgbd_slamPubSubTypes.h"
#include "rgbd_msg/rgbd_statusPubSubTypes.h"

namespace rgbd::map {

namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

}  // namespace

struct MapNode::Impl {
  using KeyframeSub = dds::Subscriber<rgbd_msg::KeyframePubSubType>;
  using GraphSub = dds::Subscriber<rgbd_msg::OptimizedGraphPubSubType>;
  using RequestSub = dds::DirectSubscriber<rgbd_msg::MapRequestPubSubType>;
  using ReplyPub = dds::Publisher<rgbd_msg::MapReplyPubSubType>;
  using StatusPub = dds::Publisher<rgbd_msg::ProcessStatusPubSubType>;
  using UpdatePub = dds::Publisher<rgbd_msg::MapUpdatePubSubType>;

  MapNodeOptions options;
  OccupancyMap* map = nullptr;
  std::shared_ptr<spdlog::logger> log = get_logger("map_server.node");
  std::unique_ptr<dds::Participant> participant;
  std::unique_ptr<KeyframeSub> keyframes;
  std::unique_ptr<GraphSub> graphs;
  std::unique_ptr<RequestSub> requests;
  std::unique_ptr<ReplyPub> replies;
  std::unique_ptr<StatusPub> status;
  std::unique_ptr<UpdatePub> updates;  // null when config().updates.period_s == 0

  // When and what map/updates publishes (map core); the run() thread alone
  // touches it.
  std::optional<UpdatePolicy> update_policy;

  // Requests too costly for the DDS thread (is_quick_request), for the
  // request thread (at most options.max_queued_requests).
  std::mutex slow_mutex;
  std::condition_variable slow_ready;
  std::deque<rgbd_msg::MapRequest> slow_requests;  // guarded by slow_mutex
  bool slow_closed = false;                        // guarded by slow_mutex

  mutable std::mutex mutex;  // guards counters, refused, service
  MapNodeCounters counters;
  std::map<std::string, uint64_t> refused;  // keyframes and graphs, by reason
  ServiceCounters service;

  void refuse(const std::string& reason, const std::string& detail) {
    log->warn("{}: {}", reason, detail);
    std::lock_guard<std::mutex> lock(mutex);
    ++refused[reason];
  }

  void on_keyframe(const rgbd_msg::Keyframe& msg) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++counters.keyframes_received;
    }
    auto record = dds::from_msg(msg);
    if (!record) return refuse("bad_keyframe_message", record.error());
    if (Status s = map->insert_keyframe(*record); !s) return refuse("keyframe_refused", s.error());
    std::lock_guard<std::mutex> lock(mutex);
    ++counters.keyframes_queued;
  }

  void on_graph(const rgbd_msg::OptimizedGraph& msg) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++counters.graphs_received;
    }
    auto record = dds::from_msg(msg);
    if (!record) return refuse("bad_graph_message", record.error());
    if (Status s = map->apply_graph(*record); !s) return refuse("graph_refused", s.error());
    std::lock_guard<std::mutex> lock(mutex);
    ++counters.graphs_queued;
  }

  // Feeds the map with one keyframe (waiting up to `wait`) and the newest
  // graph taken meanwhile: the map coalesces graphs anyway, only the newest
  // matters. True if anything came.
  bool ingest(std::chrono::milliseconds wait) {
    bool got = false;
    if (auto kf = keyframes->take(wait)) {
      on_keyframe(*kf);
      got = true;
    }
    std::optional<rgbd_msg::OptimizedGraph> newest;
    while (auto g = graphs->take(0ms)) newest = std::move(g);
    if (newest) {
      on_graph(*newest);
      got = true;
    }
    return got;
  }

  // One request answered and the reply sent; the DDS thread (quick
  // requests) or the request thread.
  void answer_and_reply(const rgbd_msg::MapRequest& request, bool quick) {
    ServiceCounters local;
    rgbd_msg::MapReply reply = answer_request(*map, request, SaveRules{options.map_dir}, &local);
    reply_and_count(request, reply, local, quick);
  }

  void reply_and_count(const rgbd_msg::MapRequest& request, const rgbd_msg::MapReply& reply,
                       const ServiceCounters& local, bool quick) {
    if (!reply.ok()) {
      log->info("request {} from {} refused ({}): {}", request.request_id(), request.client_id(),
                query_name(request.type()), reply.error());
    }
    const Status sent = replies->publish(reply);
    std::lock_guard<std::mutex> lock(mutex);
    ++counters.requests;
    ++(quick ? counters.requests_quick : counters.requests_queued);
    if (sent) ++counters.replies;
    if (!reply.ok()) ++counters.requests_refused;
    service.requests += local.requests;
    service.answered += local.answered;
    for (const auto& [k, v] : local.refused) service.refused[k] += v;
  }

  // DDS listener thread: must not block (see DirectSubscriber).
  void on_request(rgbd_msg::MapRequest&& request) {
    if (is_quick_request(request)) return answer_and_reply(request, true);
    {
      std::lock_guard<std::mutex> lock(slow_mutex);
      if (!slow_closed && slow_requests.size() < options.max_queued_requests) {
        slow_requests.push_back(std::move(request));
        slow_ready.notify_one();
        return;
      }
    }
    // Full (or stopping): refused at once, so the client hears why.
    ServiceCounters local;
    const rgbd_msg::MapReply busy =
        refuse_request(*map, request,
                       "map server busy: " + std::to_string(options.max_queued_requests) +
                           " costly requests already wait; ask again later",
                       "busy", &local);
    reply_and_count(request, busy, local, true);
  }

  void serve_slow_requests(const std::atomic<bool>& stop) {
    while (!stop) {
      std::unique_lock<std::mutex> lock(slow_mutex);
      if (!slow_ready.wait_for(lock, 50ms, [&] { return !slow_requests.empty(); })) continue;
      rgbd_msg::MapRequest request = std::move(slow_requests.front());
      slow_requests.pop_front();
      lock.unlock();
      answer_and_reply(request, false);
    }
    std::lock_guard<std::mutex> lock(slow_mutex);
    slow_closed = true;
  }

  ProcessStatusRecord status_record() const {
    const MapStats stats = map->stats();
    std::lock_guard<std::mutex> lock(mutex);
    ProcessStatusRecord s;
    s.process = "map_server";
    s.stamp_ns = unix_time_ns();
    s.frames_in = counters.keyframes_received;
    s.frames_out = stats.keyframes_integrated;
    s.dropped = keyframes->counters().lost;
    s.rejected = refused;
    for (const auto& [type, n] : service.refused) s.rejected["request_" + type] += n;
    return s;
  }

  // Sends what the update policy hands over (nothing when the map did not
  // change since the last publication) and tells it how the send went.
  void publish_update() {
    const auto start = Clock::now();
    std::optional<MapUpdateRecord> update = update_policy->next(*map);
    if (!update) return;
    const MapUpdateRecord& r = *update;
    const bool snapshot = r.kind == MapUpdateKind::kSnapshot;
    const double compute_ms =
        std::chrono::duration<double, std::milli>(Clock::now() - start).count();

    const rgbd_msg::MapUpdate msg = dds::to_msg(r);
    const size_t bytes = rgbd_msg::MapUpdate::getCdrSerializedSize(msg);
    const Status sent = updates->publish(msg);
    if (!sent) log->warn("map/updates {}: {}", r.sequence, sent.error());
    update_policy->sent(sent.ok());

    if (r.sequence == 1) {
      log->info("map/updates: first publication, {} of version {}: {} voxels, {} bytes",
                to_string(r.kind), r.map_version, r.occupied_total, bytes);
    } else {
      log->debug("map/updates {} ({}): version {}, +{} -{}, {} voxels, {} bytes, {:.2f} ms",
                 r.sequence, to_string(r.kind), r.map_version, r.added.size(), r.removed.size(),
                 r.occupied_total, bytes, compute_ms);
    }
    std::lock_guard<std::mutex> lock(mutex);
    ++counters.updates_published;
    if (snapshot) {
      ++counters.update_snapshots;
      counters.update_snapshot_bytes += bytes;
    } else {
      counters.update_delta_bytes += bytes;
    }
    if (!sent) ++counters.update_publish_failures;
    counters.update_voxels = r.occupied_total;
    counters.update_compute_ms += compute_ms;
    counters.update_compute_max_ms = std::max(counters.update_compute_max_ms, compute_ms);
  }

  void report_updates() const {
    MapNodeCounters c;
    {
      std::lock_guard<std::mutex> lock(mutex);
      c = counters;
    }
    const uint64_t deltas = c.updates_published - c.update_snapshots;
    log->info(
        "map/updates: {} published ({} snapshots, mean {:.0f} B; {} deltas, mean {:.0f} B), "
        "{} voxels, compute mean {:.2f} ms, max {:.2f} ms",
        c.updates_published, c.update_snapshots,
        c.update_snapshots ? double(c.update_snapshot_bytes) / c.update_snapshots : 0.0, deltas,
        deltas ? double(c.update_delta_bytes) / deltas : 0.0, c.update_voxels,
        c.updates_published ? c.update_compute_ms / c.updates_published : 0.0,
        c.update_compute_max_ms);
  }

  void publish_status() {
    if (Status s = status->publish(dds::to_msg(status_record())); !s)
      log->warn("status: {}", s.error());
  }
};

MapNode::MapNode() : impl_(std::make_unique<Impl>()) {}
MapNode::~MapNode() {
  impl_->requests.reset();  // no request is answered while the rest goes
}

Result<std::unique_ptr<MapNode>> MapNode::create(const MapNodeOptions& options, OccupancyMap& map) {
  using R = Result<std::unique_ptr<MapNode>>;
  if (options.keyframe_history < 1) return R::failure("keyframe_history must be >= 1");
  if (options.max_queued_requests < 1) return R::failure("max_queued_requests must be >= 1");
  if (!(options.status_period_s > 0.0)) return R::failure("status_period_s must be > 0");
  if (!(options.final_update_wait_s >= 0.0)) return R::failure("final_update_wait_s must be >= 0");
  std::unique_ptr<MapNode> node(new MapNode());
  Impl& n = *node->impl_;
  n.options = options;
  n.map = &map;
  auto participant = dds::Participant::create(options.dds_xml, options.dds_profile, options.domain);
  if (!participant) return R::failure(participant.error());
  n.participant = std::move(participant.value());
  dds::Participant& p = *n.participant;
  auto keyframes = Impl::KeyframeSub::create(p, dds::kTopicKeyframes,
                                             dds::TopicQos::latched(options.keyframe_history));
  if (!keyframes) return R::failure("keyframes: " + keyframes.error());
  n.keyframes = std::move(keyframes.value());
  auto graphs = Impl::GraphSub::create(p, dds::kTopicGraph, dds::TopicQos::latched(1));
  if (!graphs) return R::failure("graph: " + graphs.error());
  n.graphs = std::move(graphs.value());
  // Replies first: a request may be answered as soon as its reader exists.
  auto replies = Impl::ReplyPub::create(p, dds::kTopicMapReply, dds::TopicQos::service());
  if (!replies) return R::failure("replies: " + replies.error());
  n.replies = std::move(replies.value());
  auto requests =
      Impl::RequestSub::create(p, dds::kTopicMapRequest, dds::TopicQos::service(),
                               [&n](rgbd_msg::MapRequest&& r) { n.on_request(std::move(r)); });
  if (!requests) return R::failure("requests: " + requests.error());
  n.requests = std::move(requests.value());
  auto status = Impl::StatusPub::create(p, dds::kTopicMapStatus, dds::TopicQos::status());
  if (!status) return R::failure("status: " + status.error());
  n.status = std::move(status.value());
  if (UpdatePolicy policy(map.config().updates, map.config().tree.resolution_m); policy.enabled()) {
    // The policy's history depth (twice the snapshot period): whatever a
    // late joiner is handed starts with at most n - 1 deltas older than some
    // snapshot, which it skips, and holds that snapshot with every delta
    // after it.
    auto updates = Impl::UpdatePub::create(p, dds::kTopicMapUpdates,
                                           dds::TopicQos::latched(policy.history_depth()));
    if (!updates) return R::failure("updates: " + updates.error());
    n.updates = std::move(updates.value());
    n.update_policy = std::move(policy);
  }
  n.log->info("on DDS domain {} (profile {})", options.domain, options.dds_profile);
  return R(std::move(node));
}

void MapNode::run(const std::atomic<bool>& stop) {
  Impl& n = *impl_;
  std::thread request_thread([&] { n.serve_slow_requests(stop); });
  auto last_status = Clock::now();
  auto last_report = Clock::now();
  auto last_update_report = Clock::now();
  uint64_t reported_updates = 0;
  n.publish_status();
  // The first due() is at once: the first publication goes out now.
  if (n.updates && n.update_policy->due(Clock::now())) n.publish_update();
  while (!stop) {
    const bool busy = n.ingest(10ms);
    const auto now = Clock::now();
    if (now - last_status > std::chrono::duration<double>(n.options.status_period_s)) {
      n.publish_status();
      last_status = now;
    }
    if (n.updates && n.update_policy->due(now)) n.publish_update();
    if (busy && now - last_report > 5s) {
      const MapStats s = n.map->stats();
      n.log->info(
          "map version {} (graph {}): {} keyframes, {} nodes, {:.1f} MB, {} queued, "
          "{} re-integrations",
          s.version.map_version, s.version.graph_version, s.keyframes, s.tree_nodes,
          s.tree_memory_bytes / 1e6, s.queued, s.reintegrations_completed);
      last_report = now;
    }
    if (n.updates && now - last_update_report > 10s) {
      const uint64_t published = n.update_policy->sequence();
      if (published != reported_updates) n.report_updates();
      reported_updates = published;
      last_update_report = now;
    }
  }
  request_thread.join();
  // What DDS delivered before the stop belongs in the map that is saved next.
  while (n.ingest(0ms)) {
  }
  if (n.updates) {
    // The last publication must be the map that is saved: let the worker
    // integrate what was just queued first.
    if (!n.map->wait_idle(n.options.final_update_wait_s))
      n.log->warn("integration still busy; the last map/updates lags the map");
    n.publish_update();
  }
  n.publish_status();
  (void)n.status->wait_for_acknowledgments(1s);
  if (n.updates) {
    if (Status acked = n.updates->wait_for_acknowledgments(2s); !acked)
      n.log->warn("map/updates: not every reader acknowledged the last updates: {}", acked.error());
  }
}

MapNodeCounters MapNode::counters() const {
  MapNodeCounters c;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    c = impl_->counters;
  }
  std::lock_guard<std::mutex> lock(impl_->slow_mutex);
  c.requests_waiting = impl_->slow_requests.size();
  return c;
}

ProcessStatusRecord MapNode::status() const {
  return impl_->status_record();
}

}  // namespace rgbd::map

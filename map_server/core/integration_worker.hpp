#pragma once

// Internal to rgbd_map_core: OccupancyMap's worker thread and its job queue.
// It owns the keyframes (their packed clouds and integrated poses), the
// graph poses, the loaded base, the resume bookkeeping and re-integrations,
// and is the only writer of the TreePair; between jobs it runs the
// autosave. Callers only submit (after OccupancyMap validated the input) and
// read the published statistics.
//
// The queue is bounded: at most config.worker.queue_capacity keyframes wait
// for integration. A keyframe submitted to a full queue blocks its caller
// until the worker took one (back-pressure: the map server's keyframe
// reader then holds the rest in its DDS history; no keyframe is ever
// dropped, since a dropped one would be missing from the map for good).
// Each such wait is counted (queue_full_waits, queue_full_wait_ms). Graphs
// never wait: only the newest matters, so a graph replaces a queued one in
// place (at most one graph job is queued). load() / resume() jobs never
// wait either: their caller waits for the result anyway (at most one per
// calling thread).
//
// One mutex (mutex_) guards everything callers and the worker share: the
// queue, the submitted ids, the state flags and the published statistics.
// The worker's own state is touched by the worker thread alone (and by the
// destructor after it joined).

#include <chrono>
#include <cstdint>
#include <deque>
#include <future>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <unordered_map>
#include <utility>
#include <variant>
#include <vector>

#include <octomap/OcTree.h>

#include "common/result.hpp"
#include "common/slam_records.hpp"
#include "common/thread_annotations.hpp"
#include "common/types.hpp"
#include "map_server/core/key_update.hpp"
#include "map_server/core/keyframe_cloud.hpp"
#include "map_server/core/map_config.hpp"
#include "map_server/core/map_files.hpp"
#include "map_server/core/map_types.hpp"
#include "map_server/core/persistence.hpp"
#include "map_server/core/tree_pair.hpp"

namespace rgbd::map::detail {

// A keyframe cloud as the map keeps it for re-integration: millimetres in
// int16, half the memory of floats; 0.5 mm of rounding is far below the
// sensor's noise and the finest voxel. Live integration and re-integration
// both read this form, so they see the very same points.
struct PackedCloud {
  std::vector<int16_t> xyz;
  size_t bytes() const { return xyz.capacity() * sizeof(int16_t); }
};
PackedCloud pack(const KeyframeCloud& cloud);

class IntegrationWorker {
 public:
  using Clock = std::chrono::steady_clock;

  // Starts the thread.
  IntegrationWorker(const MapConfig& config, TreePair& trees);
  // Stops the thread (queued work is dropped, waiting loads fail) and
  // autosaves if configured and the map changed since the last save.
  ~IntegrationWorker();
  IntegrationWorker(const IntegrationWorker&) = delete;
  IntegrationWorker& operator=(const IntegrationWorker&) = delete;

  // Queues a validated keyframe; waits while the queue is full. Fails on an
  // id already submitted (counted as rejected) and when the map stops.
  Status submit_keyframe(int64_t id, PackedCloud cloud, const Pose& pose);
  // Queues a validated graph (coalesced with a queued one). Fails on a
  // version not newer than the last graph submitted.
  Status submit_graph(const GraphRecord& graph);
  // The map is replaced by `state` on the worker; waits for it.
  Status replace(ResumeState state);

  void count_rejected_keyframe();
  void count_received_graph();

  bool wait_idle(double timeout_s) const;

  // What the worker published after its last job (the tree-size fields are
  // left for the caller), with the queue's figures and the submitters'
  // counters.
  MapStats stats() const;

 private:
  struct KeyframeJob {
    int64_t id = 0;
    PackedCloud cloud;
    Pose pose = Pose::Identity();
  };
  struct GraphJob {
    GraphRecord graph;
  };
  struct ReplaceJob {
    ResumeState state;
    std::shared_ptr<std::promise<Status>> done;
  };
  using Job = std::variant<KeyframeJob, GraphJob, ReplaceJob>;

  void run();
  void process(KeyframeJob& job);
  void process(GraphJob& job);
  void process(ReplaceJob& job);
  bool holding_graph() const;
  void release_pending_graph();
  void evaluate_graph(uint64_t graph_version);
  void reintegration_step();
  void finish_reintegration();
  void integrate(const PackedCloud& cloud, const Pose& pose, KeyUpdate& out);
  void autosave(bool force);
  void publish_stats() EXCLUDES(mutex_);  // work_ -> shared_.work

  const MapConfig config_;
  TreePair& trees_;

  // --- shared with the callers, guarded by mutex_ ---
  mutable Mutex mutex_;
  ConditionVariable work_cv_;          // the worker waits for jobs
  mutable ConditionVariable idle_cv_;  // wait_idle()
  ConditionVariable room_cv_;          // submit_keyframe() waits for room
  struct Shared {
    std::deque<Job> queue;
    size_t queued_keyframes = 0;  // KeyframeJobs in queue (bounded)
    std::set<int64_t> submitted_ids;
    uint64_t newest_graph_version = 0;
    bool any_graph_submitted = false;
    bool busy = false;
    bool reintegrating = false;
    bool stopping = false;
    MapStats work;  // the worker's figures as of its last job
    uint64_t keyframes_rejected = 0;
    uint64_t graphs_received = 0;
    uint64_t queue_full_waits = 0;
    double queue_full_wait_ms = 0.0;
  } shared_ GUARDED_BY(mutex_);

  // --- the worker's own ---
  struct Entry {
    PackedCloud cloud;
    Pose integrated = Pose::Identity();
  };
  std::map<int64_t, Entry> keyframes_;
  std::unordered_map<int64_t, Pose> graph_poses_;  // newest graph pose per keyframe id
  std::unique_ptr<octomap::OcTree> base_;          // a loaded file under the keyframes
  std::string base_ot_;                            // base_ serialized (.ot), for the resume state
  // After resume(): keyframes in the tree whose clouds have not come back
  // yet, with the pose they were integrated at.
  std::map<int64_t, Pose> awaiting_;
  Clock::time_point resume_deadline_;  // a graph waits for awaiting_ until then
  struct Reintegration {
    std::vector<std::pair<int64_t, Pose>> todo;
    size_t next = 0;
    std::unique_ptr<octomap::OcTree> tree;
    uint64_t graph_version = 0;
    Clock::time_point start;
  };
  std::optional<Reintegration> reintegration_;
  // A graph that waits for a running re-integration or for restored clouds.
  std::optional<uint64_t> pending_graph_version_;
  KeyUpdateBuilder builder_;
  KeyUpdate update_;
  octomap::Pointcloud world_points_;
  Autosave autosave_;
  MapStats work_;  // the worker's counters (published into shared_.work)

  std::thread thread_;
};

}  // namespace rgbd::map::detail

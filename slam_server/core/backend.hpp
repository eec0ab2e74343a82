#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "common/config.hpp"
#include "common/result.hpp"
#include "common/thread_annotations.hpp"
#include "slam_server/core/depth_noise_model.hpp"
#include "slam_server/core/graph_optimizer.hpp"
#include "slam_server/core/graph_types.hpp"

namespace rgbd::slam {

// Settings of the back-end (paper section 2.1).
struct BackendConfig {
  bool threaded = true;        // solve in a worker thread; false: inside submit() (tests)
  OptimizerConfig optimizer;   // the solve after each batch of keyframes
  int final_iterations = 100;  // iterations of the last solve in finish()
  // The front-end builds measurement information matrices with this
  // (point_information); the back-end only carries it.
  // The SLAM weights depth less than the sensor's random noise alone would
  // suggest (structured Kinect errors; see deploy/config/slam_server.yaml).
  DepthNoiseConfig depth_noise{0.02, 1.0};

  // Reads the mapping of reader (sections "optimizer", "depth_noise"),
  // records range errors in it and rejects unknown keys; any thread.
  void load(ConfigReader& reader);
  // The effective settings in one line, for the start-up log.
  std::string to_string() const;
};

// Counters of the back-end, readable at any time.
struct BackendStats {
  uint64_t submitted = 0;  // accepted updates
  uint64_t rejected = 0;   // updates refused by submit()
  uint64_t solves = 0;     // successful solves (the final one included)
  uint64_t failed_solves = 0;
  double total_solve_ms = 0.0;
  double last_solve_ms = 0.0;
  double last_final_cost = 0.0;
  uint64_t keyframes = 0;  // in the graph the worker owns (pending ones excluded)
  uint64_t features = 0;
  uint64_t measurements = 0;
  uint64_t pose_constraints = 0;
  uint64_t loops = 0;             // loop constraints in the graph
  uint64_t snapshot_version = 0;  // version of the newest published snapshot
};

// The back-end of eq. (1). The front-end submits keyframe updates; the graph
// is solved on a copy, in a worker thread (threaded) or in submit()
// (sequential), and each solve publishes an immutable MapSnapshot. What
// arrives during a solve waits in a buffer (the paper's temporary graph) and is
// merged after it, keeping the front-end's values until the next solve.
class Backend {
 public:
  using SnapshotCallback = std::function<void(const std::shared_ptr<const MapSnapshot>&)>;

  // on_snapshot (optional) runs on the solving thread after each publish; it
  // must be quick and must not call back into this Backend's finish().
  explicit Backend(BackendConfig config, SnapshotCallback on_snapshot = {});
  // Calls finish().
  ~Backend();
  Backend(const Backend&) = delete;
  Backend& operator=(const Backend&) = delete;

  // Hands over a keyframe (T_world_kf in the map frame, features in its
  // camera frame, metres). Fails, changing nothing, if an id is taken, a
  // referenced keyframe or feature is unknown, a value is not finite, or
  // finish() has run. Sequential mode solves before returning. Call from one
  // producer thread (the front-end); safe against latest() and stats().
  Status submit(KeyframeUpdate update);

  // Hands over a loop between known keyframes of known features (from the
  // loop closer's thread: safe against submit() on another). Fails,
  // changing nothing, on unknown ids, non-finite values or after finish().
  // Sequential mode solves before returning.
  Status submit_loop(LoopConstraint loop);

  // The newest published snapshot (poses T_world_kf, points p_world in the
  // map frame); an empty version-0 snapshot before the first solve. Any thread.
  std::shared_ptr<const MapSnapshot> latest() const;

  // Merges everything pending, runs the final solve with final_iterations,
  // publishes and stops the worker. Idempotent; returns the final solve's
  // status. Call from the owning thread (not from on_snapshot).
  Status finish();

  // Counters; any thread.
  BackendStats stats() const;

  // A copy of the merged graph (pending updates excluded); any thread.
  PoseGraph graph() const;

  const BackendConfig& config() const { return config_; }

 private:
  void worker_loop();
  // Moves pending_ into graph_; takes pending_mutex_ and graph_mutex_.
  void merge_pending() EXCLUDES(pending_mutex_, graph_mutex_);
  // The rejection of an update: counted, logged, returned.
  Status reject(const std::string& what, const std::string& reason);
  // Counts an accepted update and wakes the worker, or (sequential) solves.
  Status accepted();
  // Sequential mode: merges and solves on the caller's thread.
  void solve_now() EXCLUDES(lifecycle_mutex_);
  // Copies graph_, solves the copy with config, writes the solved vertices
  // back into graph_ and publishes. Never throws; failures are counted.
  Status solve_and_publish(const OptimizerConfig& config);
  void publish();

  const BackendConfig config_;
  const SnapshotCallback on_snapshot_;

  // The buffer between submit() and the solver, and submit()'s id registry.
  mutable Mutex pending_mutex_;
  ConditionVariable pending_cv_;
  std::vector<KeyframeUpdate> pending_ GUARDED_BY(pending_mutex_);
  std::vector<LoopConstraint> pending_loops_ GUARDED_BY(pending_mutex_);
  std::set<KeyframeId> known_keyframes_ GUARDED_BY(pending_mutex_);
  std::set<FeatureId> known_features_ GUARDED_BY(pending_mutex_);
  bool stopping_ GUARDED_BY(pending_mutex_) = false;

  // Serialises submit() in sequential mode and finish() against each other.
  Mutex lifecycle_mutex_;
  bool finished_ GUARDED_BY(lifecycle_mutex_) = false;
  Status final_status_ GUARDED_BY(lifecycle_mutex_);

  // Written by the solving thread only.
  mutable Mutex graph_mutex_;
  PoseGraph graph_ GUARDED_BY(graph_mutex_);
  uint64_t loops_in_graph_ GUARDED_BY(graph_mutex_) = 0;

  mutable Mutex snapshot_mutex_;
  std::shared_ptr<const MapSnapshot> latest_ GUARDED_BY(snapshot_mutex_);

  mutable Mutex stats_mutex_;
  BackendStats stats_ GUARDED_BY(stats_mutex_);

  std::thread worker_;  // threaded mode only; started once every member exists
};

}  // namespace rgbd::slam

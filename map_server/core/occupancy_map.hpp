#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "common/result.hpp"
#include "common/slam_records.hpp"
#include "common/types.hpp"
#include "map_server/core/keyframe_cloud.hpp"
#include "map_server/core/map_config.hpp"
#include "map_server/core/map_types.hpp"

namespace octomap {
class OcTree;
}

namespace rgbd::map {

// The dense map: an OctoMap OcTree built from keyframe clouds and kept
// consistent with the SLAM graph. Thread-safe: any thread may submit and
// query at any time.
//
// Integration runs on one worker thread owned by the map; submitting only
// queues (keyframes in order, graphs coalesced to the newest). The queue is
// bounded (config.worker.queue_capacity keyframes): a keyframe submitted to
// a full queue makes its caller wait until the worker took one, so memory
// stays bounded and no keyframe is dropped; the waits are counted
// (MapStats::queue_full_waits, queue_full_wait_ms). Graphs never wait.
//
// Inside, three parts (map_server/core/README.md): the tree pair below (the
// only locks the queries touch), the integration worker (the one writer;
// one lock for its queue and published statistics) and persistence (files,
// the autosave run by the worker).
//
// Queries never wait for an integration. The map keeps two copies of the
// tree: the worker casts a keyframe's rays once, applies them to the copy no
// query reads, publishes that copy (a pointer swap with the new version), and
// then applies the same update to the other copy once the queries still on
// it have finished. Every answer therefore reflects exactly one map_version.
// The price is twice the tree memory and applying each update twice (the
// cheap half of an integration; the ray casting is done once).
//
// Graph updates: a keyframe's cloud is kept with the pose it was integrated
// at. OctoMap cannot take a scan out again exactly (clamped log-odds forget
// how much each scan contributed), so when a graph moves any keyframe beyond
// the re-integration thresholds the worker rebuilds the whole tree from all
// keyframe clouds at their newest poses, in keyframe-id order, into a new
// tree, and swaps it in when done (one map_version step). Meanwhile queries
// answer from the previous tree, and new keyframes go into the previous tree
// at once and into the new one before the swap. A graph that arrives during
// a rebuild waits and is evaluated against the rebuilt poses afterwards (no
// restart, so a slow rebuild cannot be starved by frequent graphs). A
// rebuild thus gives the very tree that inserting the keyframes at those
// poses from scratch gives (live insertion matches it too while keyframes
// arrive in id order).
// Cost: one keyframe integration per keyframe in the map (see the map
// benchmark), off the query path.
class OccupancyMap : public MapQuery {
 public:
  explicit OccupancyMap(const MapConfig& config);
  // Stops the worker (queued work is dropped, a load waiting for it fails)
  // and autosaves if configured and the map changed since the last save.
  ~OccupancyMap() override;
  OccupancyMap(const OccupancyMap&) = delete;
  OccupancyMap& operator=(const OccupancyMap&) = delete;

  // Queues a keyframe: its cloud in the camera frame and T_world_cam. When a
  // graph already gave this keyframe a pose, that pose is used instead. The
  // map keeps the points (rounded to 1 mm; colours are not kept) for
  // re-integration. Waits while the queue is full. Fails (and nothing is
  // queued) on a non-finite or non-rigid pose, a pose outside the tree's
  // extent, non-finite points, or an id already submitted.
  Status insert_keyframe(int64_t id, const KeyframeCloud& cloud, const Pose& T_world_cam);
  // Decodes the agent's frame on the calling thread (make_keyframe_cloud with
  // config().sensor) and queues it as above; the reason on failure.
  Status insert_keyframe(const KeyframeRecord& record);

  // Queues a graph update (re-integration decided on the worker). Fails on a
  // non-finite or non-rigid pose, a repeated keyframe id, or a version not
  // newer than the last graph submitted ("stale graph ...").
  Status apply_graph(const GraphRecord& graph);

  // Waits until nothing is queued and no re-integration runs; false on
  // timeout. For tests and tools.
  bool wait_idle(double timeout_s = 60.0) const;

  // MapQuery (common/map_query.hpp), in process: validated first against
  // config().limits (an error with the reason, never a crash or a stall),
  // then answered from the published tree without waiting for the worker.
  // The map service answers its requests with these very calls.
  Result<PointsAnswer> query_points(const PointsQuery& query) const override;
  Result<RayAnswer> cast_ray(const RayQuery& query) const override;
  Result<BoxAnswer> query_box(const BoxQuery& query) const override;
  Result<ElevationAnswer> elevation_grid(const ElevationQuery& query) const override;
  Result<StepHeightAnswer> step_height(const StepHeightQuery& query) const override;
  Result<MapBytes> map_bytes(MapFormat format) const override;
  // The part of stats() a planner sees (never fails).
  Result<MapSummary> summary() const override;

  MapStats stats() const;
  MapVersion version() const;

  // Writes the published tree to a .bt (writeBinaryConst: occupancy only,
  // readable by every OctoMap tool) or .ot (AbstractOcTree::write: log-odds)
  // file through a temporary file and a rename; the reason on failure.
  Status save(const std::string& path) const;

  // Replaces the map with a .bt or .ot file (its resolution must equal the
  // configured one; the configured sensor model applies from now on; a .bt
  // holds occupied/free only, so its voxels load at the clamping bounds).
  // The file holds neither keyframes nor versions: afterwards the keyframe
  // set is empty (ids may be submitted again), graph_version is 0 and
  // map_version keeps counting up. The loaded tree stays underneath: new
  // keyframes integrate on top of it and re-integrations start from it, but
  // what it contains can never move with the graph. A keyframe already in
  // the file that is submitted again is counted twice. Waits for the worker
  // to swap the tree in (it abandons a running re-integration).
  Status load(const std::string& path);

  // Restarts from the autosave's resume state (autosave.path + ".state",
  // written with every autosave): its tree is published at once, so queries
  // are answered before anything else arrives, and map_version goes on from
  // the saved one. The keyframes in that tree count as integrated: when
  // their records come again (the SLAM server's keyframe history), only
  // their clouds are kept, for later re-integrations, so none is integrated
  // twice; keyframes the state does not hold are integrated as usual. A
  // graph waits until every restored keyframe's cloud is back (at most
  // autosave.resume_wait_s): a re-integration without a cloud would drop
  // that keyframe from the map. It assumes the same SLAM session (keyframe
  // ids of a new session would be taken for the restored ones). Fails with
  // the reason on an unreadable, truncated or corrupt state or another
  // resolution, leaving the map as it was.
  Status resume(const std::string& state_path);
  // Where the autosave writes the resume state for this autosave path.
  static std::string resume_state_path(const std::string& autosave_path);

  // Runs visit on the published tree and its version (for queries not
  // offered here). The worker's next publication waits while it runs:
  // keep it short; never call back into the map.
  void read_tree(const std::function<void(const octomap::OcTree&, const MapVersion&)>& visit) const;

  const MapConfig& config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgbd::map

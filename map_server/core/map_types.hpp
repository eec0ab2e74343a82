#pragma once

// Requests and answers of the map's queries, as plain data for the DDS
// service to convert. Every answer says which map it was computed on.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace rgbd::map {

// map_version counts changes of the map (keyframe integrated, re-integration
// swapped in, file loaded); it never goes back within a process.
// graph_version is the GraphRecord::version whose poses the map reflects
// (every keyframe within the re-integration thresholds of that graph's pose),
// 0 before any graph and after a load.
struct MapVersion {
  uint64_t map_version = 0;
  uint64_t graph_version = 0;
};

enum class Occupancy : uint8_t { kUnknown, kFree, kOccupied };
const char* to_string(Occupancy occupancy);

// --- occupancy of points --------------------------------------------------
struct PointsQuery {
  std::vector<Eigen::Vector3d> points;  // world frame, at most limits.max_points
};
struct PointOccupancy {
  Occupancy state = Occupancy::kUnknown;
  float probability = 0.5f;  // of the voxel holding the point; the prior 0.5 when unknown
};
struct PointsAnswer {
  MapVersion version;
  std::vector<PointOccupancy> points;  // parallel to the query's points
};

// --- ray cast ---------------------------------------------------------------
struct RayQuery {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();  // need not be unit length
  double max_range_m = 5.0;                              // (0, limits.max_ray_range_m]
  bool ignore_unknown = false;  // true: unknown voxels are passed like free ones
};
enum class RayOutcome : uint8_t {
  kHit,      // an occupied voxel within max range
  kNoHit,    // only free (or ignored unknown) voxels up to max range
  kUnknown,  // stopped at an unknown voxel (possibly the origin's)
};
const char* to_string(RayOutcome outcome);
struct RayAnswer {
  MapVersion version;
  RayOutcome outcome = RayOutcome::kNoHit;
  // kHit / kUnknown: centre of the voxel where the ray stopped; kNoHit:
  // origin + max_range along the direction.
  Eigen::Vector3d end = Eigen::Vector3d::Zero();
  double distance_m = 0.0;  // from the origin to end
};

// --- axis-aligned box -------------------------------------------------------
// Counts the voxels of the map's grid that intersect the box.
struct BoxQuery {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();  // > min on every axis
  bool want_occupied_centres = false;
  size_t max_centres = 0;  // 0: limits.max_box_centres; at most that
};
struct BoxAnswer {
  MapVersion version;
  double voxel_size_m = 0.0;
  uint64_t occupied = 0;
  uint64_t free = 0;
  uint64_t unknown = 0;
  // Centres of occupied voxels (map resolution) when asked for; truncated at
  // the cap, in the octree's depth-first order.
  std::vector<Eigen::Vector3d> occupied_centres;
  bool centres_truncated = false;
};

// --- 2.5-D elevation grid ---------------------------------------------------
// Cells of cell_size_m over [min_xy, max_xy) (the last row / column may
// reach past max_xy), row-major with x fastest; each column looks at the
// voxels intersecting [z_min, z_max].
struct ElevationQuery {
  Eigen::Vector2d min_xy = Eigen::Vector2d::Zero();
  Eigen::Vector2d max_xy = Eigen::Vector2d::Zero();
  double cell_size_m = 0.05;
  double z_min = -1.0;
  double z_max = 3.0;
};
struct ElevationCell {
  // kOccupied: some voxel in the column is occupied, top_z is the top face of
  // the highest one (where a foot would stand, to one voxel); kFree: voxels
  // were observed and all are free; kUnknown: nothing observed in the column.
  Occupancy state = Occupancy::kUnknown;
  float top_z = 0.0f;  // only for kOccupied
};
struct ElevationAnswer {
  MapVersion version;
  int cols = 0;  // along x
  int rows = 0;  // along y
  double cell_size_m = 0.0;
  Eigen::Vector2d origin_xy = Eigen::Vector2d::Zero();  // corner of cell (0, 0)
  std::vector<ElevationCell> cells;                     // rows * cols, index row * cols + col
};

// --- whole map --------------------------------------------------------------
enum class MapFormat : uint8_t {
  kBinary,  // OctoMap .bt (writeBinaryConst): occupied/free per voxel, compact
  kFull,    // OctoMap .ot (AbstractOcTree::write): log-odds per voxel
};
struct MapBytes {
  MapVersion version;
  MapFormat format = MapFormat::kBinary;
  std::vector<uint8_t> bytes;
};

// --- statistics -------------------------------------------------------------
struct MapStats {
  MapVersion version;
  double resolution_m = 0.0;
  // The published tree (the map keeps two such trees, see OccupancyMap).
  size_t tree_nodes = 0;
  size_t tree_memory_bytes = 0;  // octomap's memoryUsage()
  size_t keyframes = 0;          // keyframes in the map (their clouds are kept)
  size_t cloud_memory_bytes = 0;
  // Everything the map holds: both copies of the tree, a loaded base tree,
  // the clouds (the tree figure estimated from the published copy).
  size_t total_memory_bytes = 0;
  size_t queued = 0;  // keyframes / graphs waiting for the worker
  bool reintegrating = false;
  bool has_loaded_base = false;  // a loaded file lies under the keyframes

  uint64_t keyframes_integrated = 0;  // into the live map
  // After OccupancyMap::resume: restored keyframes whose clouds came back
  // (not integrated again), those still awaited, and those given up on.
  uint64_t keyframes_restored = 0;
  size_t keyframes_awaiting = 0;
  uint64_t keyframes_restored_missing = 0;
  uint64_t keyframes_rejected = 0;
  uint64_t graphs_received = 0;
  uint64_t graphs_applied = 0;          // evaluated (a newer one may have replaced a queued one)
  uint64_t reintegrations_started = 0;  // graphs that moved some keyframe beyond the thresholds
  uint64_t reintegrations_completed = 0;
  uint64_t keyframes_reintegrated = 0;  // keyframe integrations done by re-integrations
  size_t last_moved_keyframes = 0;      // beyond the thresholds in the last graph applied

  double last_integration_ms = 0.0;  // ray casting + first tree update + publication
  double mean_integration_ms = 0.0;
  double max_integration_ms = 0.0;
  double last_reintegration_ms = 0.0;  // from the graph's evaluation to the swap
  uint64_t saves = 0;
  std::string last_save_error;
};

}  // namespace rgbd::map

#pragma once

// The one vocabulary of map queries: the requests and answers a planner
// exchanges with the dense map, and the MapQuery interface that both the map
// core (map_server/core, in process) and the planner client
// (clients/planner, over DDS) implement. A planner written against
// MapQuery& is tested on an in-process map and runs against the server
// unchanged. Plain C++ and Eigen: no DDS, no OctoMap. The wire form of these
// types and their one conversion live in common/dds/map_query_messages.hpp.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/result.hpp"

namespace rgbd {

// Which map an answer was computed on. map_version counts changes of the map
// (keyframe integrated, re-integration swapped in, file loaded); it never
// goes back within a map server. graph_version is the SLAM graph version
// whose poses the map reflects (every keyframe within the re-integration
// thresholds of that graph's pose), 0 before any graph and after a load.
struct MapVersion {
  uint64_t map_version = 0;
  uint64_t graph_version = 0;
};

enum class Occupancy : uint8_t { kUnknown, kFree, kOccupied };
const char* to_string(Occupancy occupancy);  // "unknown", "free", "occupied"

// Every answer carries the version of the map it was computed on, the
// map's voxel edge (resolution_m, metres) and frame_id: the name of the
// world frame its coordinates and heights are in (the frame of the keyframe
// poses the map is built from; MapConfig::frame_id, "map" by default), so
// that a planner transforming into its own frames never has to assume it.

// --- occupancy of points ----------------------------------------------------
struct PointsQuery {
  std::vector<Eigen::Vector3d> points;  // world frame, 1 .. limits.max_points
};
struct PointOccupancy {
  Occupancy state = Occupancy::kUnknown;
  float probability = 0.5f;  // of the voxel holding the point; the prior 0.5 when unknown
};
struct PointsAnswer {
  MapVersion version;
  double resolution_m = 0.0;
  std::string frame_id;
  std::vector<PointOccupancy> points;  // parallel to the query's points
};

// --- ray cast ---------------------------------------------------------------
struct RayQuery {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();  // need not be unit length
  // Metres, at most limits.max_ray_range_m; <= 0: that limit. NaN and
  // infinity are refused.
  double max_range_m = 5.0;
  bool ignore_unknown = false;  // true: unknown voxels are passed like free ones
};
enum class RayOutcome : uint8_t {
  kHit,      // an occupied voxel within max range
  kNoHit,    // only free (or ignored unknown) voxels up to max range
  kUnknown,  // stopped at an unknown voxel (possibly the origin's)
};
const char* to_string(RayOutcome outcome);  // "hit", "no_hit", "unknown"
struct RayAnswer {
  MapVersion version;
  double resolution_m = 0.0;
  std::string frame_id;
  RayOutcome outcome = RayOutcome::kNoHit;
  // kHit / kUnknown: centre of the voxel where the ray stopped; kNoHit:
  // origin + max range along the direction.
  Eigen::Vector3d end = Eigen::Vector3d::Zero();
  double distance_m = 0.0;  // from the origin to end
};

// --- axis-aligned box -------------------------------------------------------
// Counts the voxels of the map's grid whose interior meets [min, max).
struct BoxQuery {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();  // > min on every axis
  bool want_occupied_centres = false;
  size_t max_centres = 0;  // 0: limits.max_box_centres; at most that
};
struct BoxAnswer {
  MapVersion version;
  double resolution_m = 0.0;  // the voxel edge the counts are in
  std::string frame_id;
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
  // Only for kOccupied (0 otherwise), all within [z_min, z_max]. Counts are
  // in voxels of the map's resolution: a pruned coarser leaf counts as the
  // voxels of it inside the cell, and a voxel that a cell edge cuts counts
  // in both cells. They saturate at 2^32 - 1.
  float bottom_z = 0.0f;         // bottom face of the lowest occupied voxel in the column
  uint32_t occupied_voxels = 0;  // occupied voxels in the column
  // Occupied voxels whose top face is within one voxel of top_z (less than
  // one voxel below it: the top layer). A flat floor or table top supports
  // with the whole cell, (cell_size_m / resolution_m)^2 when the cells are
  // aligned with the voxels; a table edge or a thin post with a few voxels
  // (and then often a bottom_z at the floor beside them).
  uint32_t top_support = 0;
};
struct ElevationAnswer {
  MapVersion version;
  double resolution_m = 0.0;
  std::string frame_id;
  int cols = 0;  // along x
  int rows = 0;  // along y
  double cell_size_m = 0.0;
  // The CENTRE of cell (0, 0): min_xy + cell_size_m / 2. Cell (col, row) is
  // centred at origin_xy + cell_size_m * (col, row). The wire carries the
  // same (MapReply::grid_origin_x / _y).
  Eigen::Vector2d origin_xy = Eigen::Vector2d::Zero();
  std::vector<ElevationCell> cells;  // rows * cols, index row * cols + col

  const ElevationCell& at(int col, int row) const {
    return cells[static_cast<size_t>(row) * cols + col];
  }
};

// --- largest step between neighbouring cells --------------------------------
// The elevation grid of the same region (the same cells, validation and
// limits) reduced to where a foot would have to climb most: the largest
// difference of top_z between two 4-neighbouring cells that are both
// kOccupied. Unknown and free cells have no height and are skipped.
// The region is an elevation query's; a type of its own so that the two
// queries stay apart in overloads (the wire conversions).
struct StepHeightQuery : ElevationQuery {};
struct StepHeightAnswer {
  MapVersion version;
  double resolution_m = 0.0;
  std::string frame_id;
  uint64_t pairs_compared = 0;  // 4-neighbouring pairs of occupied cells
  // false: no two neighbouring cells were both occupied (nothing compared);
  // step_m, low and high are then 0. A flat region is found, with step 0.
  bool found = false;
  double step_m = 0.0;  // high.z() - low.z(), metres, >= 0
  // The pair's cells: the centre (x, y) of each with its top_z as z, low
  // the lower one. Of equal steps the first in the grid's order (rows from
  // min y, x fastest; each cell with its +x, then its +y neighbour).
  Eigen::Vector3d low = Eigen::Vector3d::Zero();
  Eigen::Vector3d high = Eigen::Vector3d::Zero();
};

// --- whole map --------------------------------------------------------------
enum class MapFormat : uint8_t {
  kBinary,  // OctoMap .bt (writeBinaryConst): occupied/free per voxel, compact
  kFull,    // OctoMap .ot (AbstractOcTree::write): log-odds per voxel
};
const char* to_string(MapFormat format);  // "binary", "full"
struct MapBytes {
  MapVersion version;
  double resolution_m = 0.0;
  std::string frame_id;
  MapFormat format = MapFormat::kBinary;
  std::vector<uint8_t> bytes;  // the file's contents
};

// --- summary ----------------------------------------------------------------
// What the map server's STATS request answers (the core's full statistics
// are map::MapStats).
struct MapSummary {
  MapVersion version;
  double resolution_m = 0.0;
  std::string frame_id;
  uint64_t keyframes = 0;       // keyframes in the map
  uint64_t tree_nodes = 0;      // of the published tree
  uint64_t memory_bytes = 0;    // the published tree plus the kept keyframe clouds
  uint64_t reintegrations = 0;  // completed re-integrations
};

// The queries a planner asks of the dense map. Validation is the map's
// (its limits): a bad query gives the reason, never a crash. Both
// implementations are thread-safe; the in-process one answers the same
// query with the same answer as the server does on the same map.
class MapQuery {
 public:
  virtual ~MapQuery() = default;

  virtual Result<PointsAnswer> query_points(const PointsQuery& query) const = 0;
  virtual Result<RayAnswer> cast_ray(const RayQuery& query) const = 0;
  virtual Result<BoxAnswer> query_box(const BoxQuery& query) const = 0;
  virtual Result<ElevationAnswer> elevation_grid(const ElevationQuery& query) const = 0;
  virtual Result<StepHeightAnswer> step_height(const StepHeightQuery& query) const = 0;
  virtual Result<MapBytes> map_bytes(MapFormat format) const = 0;
  virtual Result<MapSummary> summary() const = 0;
};

}  // namespace rgbd

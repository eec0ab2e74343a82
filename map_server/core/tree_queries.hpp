#pragma once

// Internal to rgbd_map_core: the queries on one (const) tree, validated
// against the configured limits. The answers' versions and resolution_m are
// left for the caller to fill in. Const OcTree methods only, so any number may run on one
// tree at once.

#include <cstdint>
#include <string>
#include <vector>

#include <octomap/OcTree.h>

#include "common/result.hpp"
#include "map_server/core/map_config.hpp"
#include "map_server/core/map_types.hpp"

namespace rgbd::map::detail {

Result<PointsAnswer> query_points(const octomap::OcTree& tree, const MapConfig::Limits& limits,
                                  const PointsQuery& query);
Result<RayAnswer> cast_ray(const octomap::OcTree& tree, const MapConfig::Limits& limits,
                           const RayQuery& query);
Result<BoxAnswer> query_box(const octomap::OcTree& tree, const MapConfig::Limits& limits,
                            const BoxQuery& query);
Result<ElevationAnswer> elevation_grid(const octomap::OcTree& tree, const MapConfig::Limits& limits,
                                       const ElevationQuery& query);
Result<StepHeightAnswer> step_height(const octomap::OcTree& tree, const MapConfig::Limits& limits,
                                     const StepHeightQuery& query);

// The tree as file bytes: .bt (writeBinaryConst) or .ot (write).
Result<std::string> serialize_tree(const octomap::OcTree& tree, MapFormat format);

}  // namespace rgbd::map::detail

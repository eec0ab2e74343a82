#pragma once

// Internal to rgbd_map_core: OctoMap files on disk.

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <octomap/OcTree.h>

#include "common/result.hpp"
#include "common/types.hpp"
#include "map_server/core/map_config.hpp"
#include "map_server/core/map_types.hpp"

namespace rgbd::map::detail {

// .bt -> kBinary, .ot -> kFull; anything else fails.
Result<MapFormat> format_of_path(const std::string& path);

// A new empty tree with the configured resolution and sensor model.
std::unique_ptr<octomap::OcTree> make_tree(const MapConfig& config);
// Sets the configured sensor model on a tree (files do not store it).
void configure_tree(octomap::OcTree& tree, const MapConfig& config);

// Reads a .bt or .ot file into an OcTree with the configured sensor model;
// fails on unreadable, truncated or foreign files and on a resolution other
// than the configured one.
Result<std::unique_ptr<octomap::OcTree>> read_tree_file(const std::string& path,
                                                        const MapConfig& config);

// What a restarted map server needs to go on without integrating a
// keyframe twice: the published tree, the loaded base under it (if any), and
// every keyframe in that tree with the pose it was integrated at. The
// keyframes' clouds are not in it: they come back from the SLAM server's
// keyframe history.
struct ResumeState {
  std::unique_ptr<octomap::OcTree> tree;
  std::unique_ptr<octomap::OcTree> base;            // null: none
  std::vector<std::pair<int64_t, Pose>> keyframes;  // in id order
  uint64_t map_version = 0;
  uint64_t graph_version = 0;
};

// "<autosave path>.state": the autosave writes it beside the map file.
std::string resume_state_path(const std::string& autosave_path);

// One self-contained file (magic, the keyframes, the trees as .ot, CRC-32),
// so that a single atomic rename keeps tree and keyframe list consistent.
std::string serialize_resume_state(const std::string& tree_ot, const std::string* base_ot,
                                   const std::vector<std::pair<int64_t, Pose>>& keyframes,
                                   uint64_t map_version, uint64_t graph_version);
// Fails with the reason on a foreign, truncated or corrupt file, on poses
// that are not rigid and on a resolution other than the configured one.
Result<ResumeState> parse_resume_state(const std::string& bytes, const MapConfig& config);
Result<ResumeState> read_resume_state(const std::string& path, const MapConfig& config);

}  // namespace rgbd::map::detail

#pragma once

// Internal to rgbd_map_core: OctoMap files on disk.

#include <memory>
#include <string>

#include <octomap/OcTree.h>

#include "common/result.hpp"
#include "map_server/core/map_config.hpp"
#include "map_server/core/map_types.hpp"

namespace rgbd::map::detail {

// .bt -> kBinary, .ot -> kFull; anything else fails.
Result<MapFormat> format_of_path(const std::string& path);

// Writes bytes to a unique temporary file beside path, syncs it and renames
// it over path, so that readers (and a crash) see the old file or the new
// one, never a part. Concurrent writers to one path do not collide.
Status write_file_atomically(const std::string& path, const std::string& bytes);

// A new empty tree with the configured resolution and sensor model.
std::unique_ptr<octomap::OcTree> make_tree(const MapConfig& config);
// Sets the configured sensor model on a tree (files do not store it).
void configure_tree(octomap::OcTree& tree, const MapConfig& config);

// Reads a .bt or .ot file into an OcTree with the configured sensor model;
// fails on unreadable, truncated or foreign files and on a resolution other
// than the configured one.
Result<std::unique_ptr<octomap::OcTree>> read_tree_file(const std::string& path,
                                                        const MapConfig& config);

}  // namespace rgbd::map::detail

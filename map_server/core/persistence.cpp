#include "map_server/core/persistence.hpp"

#include <memory>

#include "common/file_io.hpp"
#include "common/logging.hpp"
#include "map_server/core/tree_queries.hpp"

namespace rgbd::map::detail {

namespace {

Autosave::Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Autosave::Clock::duration>(std::chrono::duration<double>(s));
}

}  // namespace

Status save_published(const TreePair& trees, const std::string& path) {
  auto format = format_of_path(path);
  if (!format) return Status::failure(format.error());
  auto bytes = trees.read([&](const octomap::OcTree& tree, const MapVersion&) {
    return serialize_tree(tree, *format);
  });
  if (!bytes) return Status::failure(bytes.error());
  return write_file_atomically(path, *bytes);
}

Result<ResumeState> read_map_for_load(const std::string& path, const MapConfig& config) {
  auto tree = read_tree_file(path, config);
  if (!tree) return Result<ResumeState>::failure(tree.error());
  ResumeState state;
  state.base = std::make_unique<octomap::OcTree>(**tree);
  state.tree = std::move(*tree);
  return state;
}

Autosave::Autosave(const MapConfig& config)
    : path_(config.autosave.path),
      period_s_(config.autosave.period_s),
      next_(Clock::now() + seconds(config.autosave.period_s)) {}

bool Autosave::enabled() const {
  return !path_.empty() && period_s_ > 0.0;
}

void Autosave::maybe_save(const TreePair& trees,
                          const std::vector<std::pair<int64_t, Pose>>& integrated,
                          const std::string* base_ot, bool force) {
  if (!enabled()) return;
  const auto now = Clock::now();
  if (!force && now < next_) return;
  next_ = now + seconds(period_s_);
  if (trees.version().map_version == last_saved_version_) return;
  uint64_t saved_version = 0;
  const Status s = write(trees, integrated, base_ot, &saved_version);
  if (s) {
    last_saved_version_ = saved_version;
    ++saves_;
    last_error_.clear();
  } else {
    last_error_ = s.error();
    get_logger("map.core")->warn("autosave: {}", s.error());
  }
}

Status Autosave::write(const TreePair& trees,
                       const std::vector<std::pair<int64_t, Pose>>& integrated,
                       const std::string* base_ot, uint64_t* saved_version) const {
  auto format = format_of_path(path_);
  if (!format) return Status::failure(format.error());
  MapVersion version;
  Result<std::string> binary = std::string();
  // One read of the tree: the map file and the state hold the same version
  // (one serialization when the map file is an .ot).
  auto full = trees.read([&](const octomap::OcTree& t, const MapVersion& v) {
    version = v;
    if (*format == MapFormat::kBinary) binary = serialize_tree(t, MapFormat::kBinary);
    return serialize_tree(t, MapFormat::kFull);
  });
  if (!full) return Status::failure(full.error());
  if (!binary) return Status::failure(binary.error());
  const std::string& map_bytes = *format == MapFormat::kBinary ? *binary : *full;
  if (Status s = write_file_atomically(path_, map_bytes); !s) return s;
  if (Status s =
          write_file_atomically(resume_state_path(path_),
                                serialize_resume_state(*full, base_ot, integrated,
                                                       version.map_version, version.graph_version));
      !s)
    return s;
  *saved_version = version.map_version;
  return Status::success();
}

}  // namespace rgbd::map::detail

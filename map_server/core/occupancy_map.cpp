#include "map_server/core/occupancy_map.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <future>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <shared_mutex>
#include <thread>
#include <unordered_map>
#include <variant>

#include <octomap/OcTree.h>

#include "common/file_io.hpp"
#include "common/logging.hpp"
#include "map_server/core/key_update.hpp"
#include "map_server/core/map_files.hpp"
#include "map_server/core/tree_queries.hpp"

namespace rgbd::map {

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kPi = 3.14159265358979323846;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// A pose must be a finite rigid transform whose rays stay inside the tree.
Status check_pose(const Pose& T, double max_abs_translation) {
  if (!T.matrix().allFinite()) return Status::failure("pose is not finite");
  const Eigen::Matrix3d R = T.linear();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-3 || R.determinant() < 0.0)
    return Status::failure("pose rotation is not a rotation matrix");
  if (T.translation().cwiseAbs().maxCoeff() > max_abs_translation)
    return Status::failure("pose translation lies outside the map's extent (+-" +
                           std::to_string(max_abs_translation) + " m)");
  return Status::success();
}

bool moved_beyond(const Pose& a, const Pose& b, double translation_m, double rotation_rad) {
  if ((a.translation() - b.translation()).norm() > translation_m) return true;
  const Eigen::AngleAxisd delta(a.linear().transpose() * b.linear());
  return std::abs(delta.angle()) > rotation_rad;
}

// A keyframe cloud as the map keeps it for re-integration: millimetres in
// int16, half the memory of floats; 0.5 mm of rounding is far below the
// sensor's noise and the finest voxel. Live integration and re-integration
// both read this form, so they see the very same points.
struct PackedCloud {
  std::vector<int16_t> xyz;
  size_t bytes() const { return xyz.capacity() * sizeof(int16_t); }
};

constexpr float kPackedLimitM = 32.0f;

PackedCloud pack(const KeyframeCloud& cloud) {
  PackedCloud packed;
  packed.xyz.reserve(cloud.points.size() * 3);
  for (Eigen::Vector3f p : cloud.points) {
    // Only points beyond max range (which just clear along their direction)
    // can be this far: shortening them keeps the direction.
    const float extent = p.cwiseAbs().maxCoeff();
    if (extent > kPackedLimitM) p *= kPackedLimitM / extent;
    for (int a = 0; a < 3; ++a)
      packed.xyz.push_back(static_cast<int16_t>(std::lround(p[a] * 1000.0f)));
  }
  return packed;
}

struct KeyframeJob {
  int64_t id = 0;
  PackedCloud cloud;
  Pose pose = Pose::Identity();
};
struct GraphJob {
  GraphRecord graph;
};
// load() and resume(): the map is replaced by a file's content.
struct ReplaceJob {
  detail::ResumeState state;
  std::shared_ptr<std::promise<Status>> done;
};
using Job = std::variant<KeyframeJob, GraphJob, ReplaceJob>;

}  // namespace

struct OccupancyMap::Impl {
  explicit Impl(const MapConfig& c);
  ~Impl();

  // --- the published trees (see the class comment) ---
  struct Slot {
    mutable std::shared_mutex mutex;  // shared: queries; exclusive: the worker, off-front only
    std::unique_ptr<octomap::OcTree> tree;
  };
  template <typename F>
  auto with_front(F&& f) const;
  void install_tree(std::unique_ptr<octomap::OcTree> tree, uint64_t graph_version);
  void set_graph_version(uint64_t graph_version);
  int front_index() const;

  // --- worker ---
  void run();
  void process(KeyframeJob& job);
  void process(GraphJob& job);
  void process(ReplaceJob& job);
  Status replace(detail::ResumeState state);
  bool holding_graph() const;
  void release_pending_graph();
  void evaluate_graph(uint64_t graph_version);
  void reintegration_step();
  void finish_reintegration();
  void integrate(const PackedCloud& cloud, const Pose& pose, detail::KeyUpdate& out);
  void maybe_autosave(bool force);
  Status save(const std::string& path) const;
  Status write_autosave(uint64_t* saved_version) const;

  MapConfig config;
  double max_abs_translation = 0.0;

  std::array<Slot, 2> slots;
  mutable std::mutex select_mutex;
  int front = 0;         // guarded by select_mutex
  MapVersion published;  // guarded by select_mutex

  mutable std::mutex queue_mutex;
  std::condition_variable queue_cv;
  mutable std::condition_variable idle_cv;
  std::deque<Job> queue;              // guarded by queue_mutex
  std::set<int64_t> submitted_ids;    // guarded by queue_mutex
  uint64_t newest_graph_version = 0;  // guarded by queue_mutex
  bool any_graph_submitted = false;   // guarded by queue_mutex
  bool busy = false;                  // guarded by queue_mutex
  bool reintegrating = false;         // guarded by queue_mutex
  bool stopping = false;              // guarded by queue_mutex

  // Worker-only state.
  struct Entry {
    PackedCloud cloud;
    Pose integrated = Pose::Identity();
  };
  std::map<int64_t, Entry> keyframes;
  std::unordered_map<int64_t, Pose> graph_poses;  // newest graph pose per keyframe id
  std::unique_ptr<octomap::OcTree> base;          // a loaded file under the keyframes
  std::string base_ot;                            // base serialized (.ot), for the resume state
  // After resume(): keyframes in the tree whose clouds have not come back
  // yet, with the pose they were integrated at.
  std::map<int64_t, Pose> awaiting;
  Clock::time_point resume_deadline;  // a graph waits for `awaiting` until then
  struct Reintegration {
    std::vector<std::pair<int64_t, Pose>> todo;
    size_t next = 0;
    std::unique_ptr<octomap::OcTree> tree;
    uint64_t graph_version = 0;
    Clock::time_point start;
  };
  std::optional<Reintegration> reintegration;
  // A graph that waits for a running re-integration or for restored clouds.
  std::optional<uint64_t> pending_graph_version;
  detail::KeyUpdateBuilder builder;
  detail::KeyUpdate update;
  octomap::Pointcloud world_points;
  Clock::time_point next_autosave;

  // Counters: written by the worker (and submitters), read by stats().
  mutable std::mutex stats_mutex;
  MapStats counters;                // guarded by stats_mutex; the tree fields are unused
  size_t cloud_bytes = 0;           // guarded by stats_mutex
  size_t base_bytes = 0;            // guarded by stats_mutex
  uint64_t last_saved_version = 0;  // guarded by stats_mutex

  // Tree size per map version: memoryUsage() walks the whole tree.
  mutable std::mutex tree_stats_mutex;
  mutable uint64_t tree_stats_version = ~uint64_t{0};
  mutable size_t tree_nodes = 0;
  mutable size_t tree_memory = 0;

  std::thread worker;
};

OccupancyMap::Impl::Impl(const MapConfig& c) : config(c), builder(c.tree.resolution_m) {
  // The tree spans +-32768 voxels; a camera must stay far enough inside for
  // all its rays (and a query's one voxel of slack) to fit.
  max_abs_translation = 32768.0 * config.tree.resolution_m - config.sensor.max_range_m -
                        4.0 * config.tree.resolution_m;
  for (Slot& s : slots) s.tree = detail::make_tree(config);
  counters.resolution_m = config.tree.resolution_m;
  next_autosave = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                     std::chrono::duration<double>(config.autosave.period_s));
  worker = std::thread([this] { run(); });
}

OccupancyMap::Impl::~Impl() {
  {
    std::lock_guard<std::mutex> lock(queue_mutex);
    stopping = true;
  }
  queue_cv.notify_all();
  if (worker.joinable()) worker.join();
  for (Job& job : queue)
    if (auto* replace = std::get_if<ReplaceJob>(&job))
      replace->done->set_value(Status::failure("the map shut down before the load"));
  maybe_autosave(true);
}

int OccupancyMap::Impl::front_index() const {
  std::lock_guard<std::mutex> lock(select_mutex);
  return front;
}

template <typename F>
auto OccupancyMap::Impl::with_front(F&& f) const {
  std::shared_lock<std::shared_mutex> lock;
  const octomap::OcTree* tree = nullptr;
  MapVersion version;
  {
    // Taking the slot's lock under select_mutex means a query never waits
    // on a slot the worker is writing: the worker writes only the slot that
    // is not front, and switches front under select_mutex.
    std::lock_guard<std::mutex> select(select_mutex);
    const Slot& slot = slots[front];
    lock = std::shared_lock<std::shared_mutex>(slot.mutex);
    tree = slot.tree.get();
    version = published;
  }
  return f(*tree, version);
}

void OccupancyMap::Impl::install_tree(std::unique_ptr<octomap::OcTree> tree,
                                      uint64_t graph_version) {
  const int back = 1 - front_index();
  {
    std::unique_lock<std::shared_mutex> lock(slots[back].mutex);
    slots[back].tree.swap(tree);
  }
  tree.reset();  // the old tree is freed outside the lock
  {
    std::lock_guard<std::mutex> select(select_mutex);
    front = back;
    ++published.map_version;
    published.graph_version = graph_version;
  }
  // Copying reads the now-published tree alongside the queries (const).
  auto copy = std::make_unique<octomap::OcTree>(*slots[back].tree);
  {
    std::unique_lock<std::shared_mutex> lock(slots[1 - back].mutex);
    slots[1 - back].tree.swap(copy);
  }
}

void OccupancyMap::Impl::set_graph_version(uint64_t graph_version) {
  std::lock_guard<std::mutex> select(select_mutex);
  published.graph_version = graph_version;
}

void OccupancyMap::Impl::integrate(const PackedCloud& cloud, const Pose& pose,
                                   detail::KeyUpdate& out) {
  const Eigen::Matrix3f R = pose.linear().cast<float>() * 0.001f;  // from millimetres
  const Eigen::Vector3f t = pose.translation().cast<float>();
  world_points.clear();
  world_points.reserve(cloud.xyz.size() / 3);
  for (size_t i = 0; i + 2 < cloud.xyz.size(); i += 3) {
    const Eigen::Vector3f p(cloud.xyz[i], cloud.xyz[i + 1], cloud.xyz[i + 2]);
    const Eigen::Vector3f w = R * p + t;
    world_points.push_back(w.x(), w.y(), w.z());
  }
  builder.compute(world_points, octomap::point3d(t.x(), t.y(), t.z()), config.sensor.max_range_m,
                  config.tree.discretize, out);
}

void OccupancyMap::Impl::run() {
  for (;;) {
    std::optional<Job> job;
    {
      std::unique_lock<std::mutex> lock(queue_mutex);
      const auto ready = [&] { return stopping || !queue.empty() || reintegration.has_value(); };
      std::optional<Clock::time_point> wake;
      if (config.autosave.period_s > 0.0) wake = next_autosave;
      if (pending_graph_version && !awaiting.empty())
        wake = wake ? std::min(*wake, resume_deadline) : resume_deadline;
      if (wake)
        queue_cv.wait_until(lock, *wake, ready);
      else
        queue_cv.wait(lock, ready);
      if (stopping) return;
      if (!queue.empty()) {
        job = std::move(queue.front());
        queue.pop_front();
      }
      busy = true;
    }
    // One queued item and one re-integration step per round: new keyframes
    // reach the live map while a re-integration is under way.
    if (job) std::visit([this](auto& j) { process(j); }, *job);
    if (reintegration) reintegration_step();
    release_pending_graph();
    maybe_autosave(false);
    {
      std::lock_guard<std::mutex> lock(queue_mutex);
      busy = false;
      reintegrating = reintegration.has_value() || pending_graph_version.has_value();
      if (queue.empty() && !reintegrating) idle_cv.notify_all();
    }
  }
}

void OccupancyMap::Impl::process(KeyframeJob& job) {
  if (auto restored = awaiting.find(job.id); restored != awaiting.end()) {
    // Already in the resumed tree: keep the cloud for re-integrations only.
    const size_t bytes = job.cloud.bytes();
    keyframes[job.id] = Entry{std::move(job.cloud), restored->second};
    awaiting.erase(restored);
    if (awaiting.empty())
      get_logger("map.core")
          ->info("resume: every resumed keyframe is back ({} clouds)", keyframes.size());
    std::lock_guard<std::mutex> lock(stats_mutex);
    ++counters.keyframes_restored;
    counters.keyframes_awaiting = awaiting.size();
    cloud_bytes += bytes;
    return;
  }
  // A graph may have placed this keyframe before its record arrived.
  if (auto g = graph_poses.find(job.id); g != graph_poses.end()) job.pose = g->second;
  const auto start = Clock::now();
  integrate(job.cloud, job.pose, update);
  const int back = 1 - front_index();
  {
    std::unique_lock<std::shared_mutex> lock(slots[back].mutex);
    detail::apply_key_update(*slots[back].tree, update);
  }
  {
    std::lock_guard<std::mutex> select(select_mutex);
    front = back;
    ++published.map_version;
  }
  const double integration_ms = ms_since(start);
  {
    // Waits only for queries that began on this slot before the switch.
    std::unique_lock<std::shared_mutex> lock(slots[1 - back].mutex);
    detail::apply_key_update(*slots[1 - back].tree, update);
  }
  if (reintegration) reintegration->todo.emplace_back(job.id, job.pose);
  const size_t bytes = job.cloud.bytes();
  keyframes[job.id] = Entry{std::move(job.cloud), job.pose};
  std::lock_guard<std::mutex> lock(stats_mutex);
  MapStats& s = counters;
  ++s.keyframes_integrated;
  s.last_integration_ms = integration_ms;
  s.max_integration_ms = std::max(s.max_integration_ms, integration_ms);
  s.mean_integration_ms += (integration_ms - s.mean_integration_ms) / s.keyframes_integrated;
  cloud_bytes += bytes;
  s.keyframes = keyframes.size() + awaiting.size();
}

void OccupancyMap::Impl::process(GraphJob& job) {
  for (const KeyframePoseRecord& k : job.graph.keyframes)
    graph_poses[k.keyframe_id] = k.T_world_cam;
  {
    std::lock_guard<std::mutex> lock(stats_mutex);
    ++counters.graphs_applied;
  }
  // Also after the resume deadline: release_pending_graph counts the restored
  // keyframes that never came back and drops them before the evaluation.
  pending_graph_version = job.graph.version;
  release_pending_graph();
}

// A re-integration rebuilds from the clouds the map holds: one started
// before the restored keyframes' clouds are back would drop them.
bool OccupancyMap::Impl::holding_graph() const {
  return !awaiting.empty() && Clock::now() < resume_deadline;
}

void OccupancyMap::Impl::release_pending_graph() {
  if (!pending_graph_version || reintegration || holding_graph()) return;
  if (!awaiting.empty()) {
    get_logger("map.core")
        ->warn(
            "{} resumed keyframes did not come back in the keyframe history within {:.0f} s: "
            "the next re-integration leaves them out",
            awaiting.size(), config.autosave.resume_wait_s);
    std::lock_guard<std::mutex> lock(stats_mutex);
    counters.keyframes_restored_missing += awaiting.size();
    awaiting.clear();
    counters.keyframes_awaiting = 0;
    counters.keyframes = keyframes.size();
  }
  const uint64_t v = *pending_graph_version;
  pending_graph_version.reset();
  evaluate_graph(v);
}

void OccupancyMap::Impl::evaluate_graph(uint64_t graph_version) {
  const double rotation_rad = config.reintegration.rotation_deg * kPi / 180.0;
  size_t moved = 0;
  for (const auto& [id, entry] : keyframes) {
    auto g = graph_poses.find(id);
    if (g != graph_poses.end() &&
        moved_beyond(entry.integrated, g->second, config.reintegration.translation_m, rotation_rad))
      ++moved;
  }
  {
    std::lock_guard<std::mutex> lock(stats_mutex);
    counters.last_moved_keyframes = moved;
    if (moved > 0) ++counters.reintegrations_started;
  }
  if (moved == 0) {
    // Every keyframe is within the thresholds of this graph: the map
    // already reflects it.
    set_graph_version(graph_version);
    return;
  }
  Reintegration r;
  r.start = Clock::now();
  r.graph_version = graph_version;
  r.tree = base ? std::make_unique<octomap::OcTree>(*base) : detail::make_tree(config);
  r.todo.reserve(keyframes.size());
  for (const auto& [id, entry] : keyframes) {
    auto g = graph_poses.find(id);
    r.todo.emplace_back(id, g != graph_poses.end() ? g->second : entry.integrated);
  }
  get_logger("map.core")
      ->debug("graph {}: {} of {} keyframes moved, re-integrating", graph_version, moved,
              keyframes.size());
  reintegration = std::move(r);
}

void OccupancyMap::Impl::reintegration_step() {
  Reintegration& r = *reintegration;
  if (r.next < r.todo.size()) {
    const auto& [id, pose] = r.todo[r.next++];
    auto it = keyframes.find(id);
    if (it != keyframes.end()) {
      integrate(it->second.cloud, pose, update);
      detail::apply_key_update(*r.tree, update);
      std::lock_guard<std::mutex> lock(stats_mutex);
      ++counters.keyframes_reintegrated;
    }
  }
  if (r.next == r.todo.size()) finish_reintegration();
}

void OccupancyMap::Impl::finish_reintegration() {
  Reintegration r = std::move(*reintegration);
  reintegration.reset();
  for (const auto& [id, pose] : r.todo) {
    auto it = keyframes.find(id);
    if (it != keyframes.end()) it->second.integrated = pose;
  }
  install_tree(std::move(r.tree), r.graph_version);
  const double elapsed = ms_since(r.start);
  {
    std::lock_guard<std::mutex> lock(stats_mutex);
    ++counters.reintegrations_completed;
    counters.last_reintegration_ms = elapsed;
  }
  get_logger("map.core")
      ->debug("graph {}: re-integrated {} keyframes in {:.0f} ms", r.graph_version, r.todo.size(),
              elapsed);
}

void OccupancyMap::Impl::process(ReplaceJob& job) {
  detail::ResumeState& state = job.state;
  reintegration.reset();
  pending_graph_version.reset();
  {
    std::lock_guard<std::mutex> lock(queue_mutex);
    for (const auto& [id, entry] : keyframes) submitted_ids.erase(id);
    for (const auto& [id, pose] : awaiting) submitted_ids.erase(id);
  }
  keyframes.clear();
  awaiting = std::map<int64_t, Pose>(state.keyframes.begin(), state.keyframes.end());
  resume_deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(config.autosave.resume_wait_s));
  base = std::move(state.base);
  base_ot.clear();
  if (base) {
    auto bytes = detail::serialize_tree(*base, MapFormat::kFull);
    if (bytes) base_ot = std::move(*bytes);
  }
  {
    // Versions go on from the saved map's, so that no reader sees one twice.
    std::lock_guard<std::mutex> select(select_mutex);
    published.map_version = std::max(published.map_version, state.map_version);
  }
  install_tree(std::move(state.tree), state.graph_version);
  {
    std::lock_guard<std::mutex> lock(stats_mutex);
    counters.keyframes = awaiting.size();
    counters.keyframes_awaiting = awaiting.size();
    counters.has_loaded_base = base != nullptr;
    cloud_bytes = 0;
    base_bytes = base ? base->memoryUsage() : 0;
  }
  job.done->set_value(Status::success());
}

Status OccupancyMap::Impl::save(const std::string& path) const {
  auto format = detail::format_of_path(path);
  if (!format) return Status::failure(format.error());
  // Serialize under the slot's shared lock, write after releasing it: the
  // disk must not hold up the worker.
  auto bytes = with_front([&](const octomap::OcTree& tree, const MapVersion&) {
    return detail::serialize_tree(tree, *format);
  });
  if (!bytes) return Status::failure(bytes.error());
  return write_file_atomically(path, *bytes);
}

// The worker calls this between jobs, when the published tree holds exactly
// the keyframes' integrated poses (and the restored ones still awaited). The
// map file and the resume state come from one read of the tree (one
// serialization when the map file is an .ot), so both hold the same version.
Status OccupancyMap::Impl::write_autosave(uint64_t* saved_version) const {
  auto format = detail::format_of_path(config.autosave.path);
  if (!format) return Status::failure(format.error());
  std::vector<std::pair<int64_t, Pose>> integrated;
  integrated.reserve(keyframes.size() + awaiting.size());
  for (const auto& [id, entry] : keyframes) integrated.emplace_back(id, entry.integrated);
  integrated.insert(integrated.end(), awaiting.begin(), awaiting.end());
  std::sort(integrated.begin(), integrated.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  MapVersion version;
  Result<std::string> binary = std::string();
  auto full = with_front([&](const octomap::OcTree& t, const MapVersion& v) {
    version = v;
    if (*format == MapFormat::kBinary) binary = detail::serialize_tree(t, MapFormat::kBinary);
    return detail::serialize_tree(t, MapFormat::kFull);
  });
  if (!full) return Status::failure(full.error());
  if (!binary) return Status::failure(binary.error());
  const std::string& map_bytes = *format == MapFormat::kBinary ? *binary : *full;
  if (Status s = write_file_atomically(config.autosave.path, map_bytes); !s) return s;
  if (Status s = write_file_atomically(
          detail::resume_state_path(config.autosave.path),
          detail::serialize_resume_state(*full, base ? &base_ot : nullptr, integrated,
                                         version.map_version, version.graph_version));
      !s)
    return s;
  *saved_version = version.map_version;
  return Status::success();
}

void OccupancyMap::Impl::maybe_autosave(bool force) {
  if (config.autosave.path.empty() || config.autosave.period_s <= 0.0) return;
  const auto now = Clock::now();
  if (!force && now < next_autosave) return;
  next_autosave = now + std::chrono::duration_cast<Clock::duration>(
                            std::chrono::duration<double>(config.autosave.period_s));
  const uint64_t version =
      with_front([](const octomap::OcTree&, const MapVersion& v) { return v.map_version; });
  {
    std::lock_guard<std::mutex> lock(stats_mutex);
    if (version == last_saved_version) return;
  }
  uint64_t saved_version = 0;
  const Status s = write_autosave(&saved_version);
  std::lock_guard<std::mutex> lock(stats_mutex);
  if (s) {
    last_saved_version = saved_version;
    ++counters.saves;
    counters.last_save_error.clear();
  } else {
    counters.last_save_error = s.error();
    get_logger("map.core")->warn("autosave: {}", s.error());
  }
}

// --- OccupancyMap -------------------------------------------------------------

OccupancyMap::OccupancyMap(const MapConfig& config) : impl_(std::make_unique<Impl>(config)) {}
OccupancyMap::~OccupancyMap() = default;

const MapConfig& OccupancyMap::config() const {
  return impl_->config;
}

Status OccupancyMap::insert_keyframe(int64_t id, const KeyframeCloud& cloud,
                                     const Pose& T_world_cam) {
  const std::string which = "keyframe " + std::to_string(id) + ": ";
  const auto reject = [&](const std::string& reason) {
    std::lock_guard<std::mutex> lock(impl_->stats_mutex);
    ++impl_->counters.keyframes_rejected;
    return Status::failure(which + reason);
  };
  if (Status s = check_pose(T_world_cam, impl_->max_abs_translation); !s) return reject(s.error());
  for (const Eigen::Vector3f& p : cloud.points)
    if (!p.allFinite()) return reject("cloud has non-finite points");
  if (!cloud.colors.empty() && cloud.colors.size() != cloud.points.size())
    return reject("cloud has " + std::to_string(cloud.colors.size()) + " colours for " +
                  std::to_string(cloud.points.size()) + " points");
  PackedCloud packed = pack(cloud);
  bool duplicate = false;
  {
    std::lock_guard<std::mutex> lock(impl_->queue_mutex);
    if (impl_->stopping) return Status::failure(which + "the map is shutting down");
    duplicate = !impl_->submitted_ids.insert(id).second;
    if (!duplicate) impl_->queue.push_back(KeyframeJob{id, std::move(packed), T_world_cam});
  }
  if (duplicate) return reject("already submitted");
  impl_->queue_cv.notify_one();
  return Status::success();
}

Status OccupancyMap::insert_keyframe(const KeyframeRecord& record) {
  auto cloud = make_keyframe_cloud(record.frame, impl_->config.sensor);
  if (!cloud) {
    std::lock_guard<std::mutex> lock(impl_->stats_mutex);
    ++impl_->counters.keyframes_rejected;
    return Status::failure("keyframe " + std::to_string(record.id) + ": " + cloud.error());
  }
  return insert_keyframe(record.id, *cloud, record.T_world_cam);
}

Status OccupancyMap::apply_graph(const GraphRecord& graph) {
  const std::string which = "graph " + std::to_string(graph.version) + ": ";
  {
    std::lock_guard<std::mutex> lock(impl_->stats_mutex);
    ++impl_->counters.graphs_received;
  }
  std::set<int64_t> ids;
  for (const KeyframePoseRecord& k : graph.keyframes) {
    if (Status s = check_pose(k.T_world_cam, impl_->max_abs_translation); !s)
      return Status::failure(which + "keyframe " + std::to_string(k.keyframe_id) + ": " +
                             s.error());
    if (!ids.insert(k.keyframe_id).second)
      return Status::failure(which + "keyframe " + std::to_string(k.keyframe_id) +
                             " appears twice");
  }
  {
    std::lock_guard<std::mutex> lock(impl_->queue_mutex);
    if (impl_->stopping) return Status::failure(which + "the map is shutting down");
    if (impl_->any_graph_submitted && graph.version <= impl_->newest_graph_version)
      return Status::failure("stale graph " + std::to_string(graph.version) + ": not newer than " +
                             std::to_string(impl_->newest_graph_version));
    impl_->any_graph_submitted = true;
    impl_->newest_graph_version = graph.version;
    // Only the newest graph matters: a queued older one is replaced in place.
    for (Job& job : impl_->queue) {
      if (auto* g = std::get_if<GraphJob>(&job)) {
        g->graph = graph;
        return Status::success();
      }
    }
    impl_->queue.push_back(GraphJob{graph});
  }
  impl_->queue_cv.notify_one();
  return Status::success();
}

bool OccupancyMap::wait_idle(double timeout_s) const {
  std::unique_lock<std::mutex> lock(impl_->queue_mutex);
  return impl_->idle_cv.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] {
    return impl_->queue.empty() && !impl_->busy && !impl_->reintegrating;
  });
}

Result<PointsAnswer> OccupancyMap::query_points(const PointsQuery& query) const {
  return impl_->with_front([&](const octomap::OcTree& tree, const MapVersion& v) {
    auto answer = detail::query_points(tree, impl_->config.limits, query);
    if (answer) {
      answer->version = v;
      answer->resolution_m = impl_->config.tree.resolution_m;
    }
    return answer;
  });
}

Result<RayAnswer> OccupancyMap::cast_ray(const RayQuery& query) const {
  return impl_->with_front([&](const octomap::OcTree& tree, const MapVersion& v) {
    auto answer = detail::cast_ray(tree, impl_->config.limits, query);
    if (answer) {
      answer->version = v;
      answer->resolution_m = impl_->config.tree.resolution_m;
    }
    return answer;
  });
}

Result<BoxAnswer> OccupancyMap::query_box(const BoxQuery& query) const {
  return impl_->with_front([&](const octomap::OcTree& tree, const MapVersion& v) {
    auto answer = detail::query_box(tree, impl_->config.limits, query);
    if (answer) {
      answer->version = v;
      answer->resolution_m = impl_->config.tree.resolution_m;
    }
    return answer;
  });
}

Result<ElevationAnswer> OccupancyMap::elevation_grid(const ElevationQuery& query) const {
  return impl_->with_front([&](const octomap::OcTree& tree, const MapVersion& v) {
    auto answer = detail::elevation_grid(tree, impl_->config.limits, query);
    if (answer) {
      answer->version = v;
      answer->resolution_m = impl_->config.tree.resolution_m;
    }
    return answer;
  });
}

Result<MapBytes> OccupancyMap::map_bytes(MapFormat format) const {
  return impl_->with_front([&](const octomap::OcTree& tree, const MapVersion& v) {
    auto bytes = detail::serialize_tree(tree, format);
    if (!bytes) return Result<MapBytes>::failure(bytes.error());
    MapBytes out;
    out.version = v;
    out.resolution_m = impl_->config.tree.resolution_m;
    out.format = format;
    out.bytes.assign(bytes->begin(), bytes->end());
    return Result<MapBytes>(std::move(out));
  });
}

MapVersion OccupancyMap::version() const {
  std::lock_guard<std::mutex> select(impl_->select_mutex);
  return impl_->published;
}

MapStats OccupancyMap::stats() const {
  MapStats s;
  {
    std::lock_guard<std::mutex> lock(impl_->stats_mutex);
    s = impl_->counters;
    s.cloud_memory_bytes = impl_->cloud_bytes;
    s.total_memory_bytes = impl_->cloud_bytes + impl_->base_bytes;
  }
  {
    std::lock_guard<std::mutex> lock(impl_->queue_mutex);
    s.queued = impl_->queue.size();
    s.reintegrating = impl_->reintegrating;
  }
  impl_->with_front([&](const octomap::OcTree& tree, const MapVersion& v) {
    s.version = v;
    std::lock_guard<std::mutex> lock(impl_->tree_stats_mutex);
    if (impl_->tree_stats_version != v.map_version) {
      impl_->tree_stats_version = v.map_version;
      impl_->tree_nodes = tree.size();
      impl_->tree_memory = tree.memoryUsage();
    }
    s.tree_nodes = impl_->tree_nodes;
    s.tree_memory_bytes = impl_->tree_memory;
    s.total_memory_bytes += 2 * impl_->tree_memory;
    return 0;
  });
  return s;
}

Result<MapSummary> OccupancyMap::summary() const {
  const MapStats s = stats();
  MapSummary out;
  out.version = s.version;
  out.resolution_m = s.resolution_m;
  out.keyframes = s.keyframes;
  out.tree_nodes = s.tree_nodes;
  out.memory_bytes = s.tree_memory_bytes + s.cloud_memory_bytes;
  out.reintegrations = s.reintegrations_completed;
  return out;
}

Status OccupancyMap::save(const std::string& path) const {
  return impl_->save(path);
}

Status OccupancyMap::load(const std::string& path) {
  auto tree = detail::read_tree_file(path, impl_->config);
  if (!tree) return Status::failure(tree.error());
  detail::ResumeState state;
  state.base = std::make_unique<octomap::OcTree>(**tree);
  state.tree = std::move(*tree);
  return impl_->replace(std::move(state));
}

Status OccupancyMap::resume(const std::string& state_path) {
  auto state = detail::read_resume_state(state_path, impl_->config);
  if (!state) return Status::failure(state.error());
  return impl_->replace(std::move(*state));
}

std::string OccupancyMap::resume_state_path(const std::string& autosave_path) {
  return detail::resume_state_path(autosave_path);
}

Status OccupancyMap::Impl::replace(detail::ResumeState state) {
  auto done = std::make_shared<std::promise<Status>>();
  std::future<Status> result = done->get_future();
  {
    std::lock_guard<std::mutex> lock(queue_mutex);
    if (stopping) return Status::failure("the map is shutting down");
    queue.push_back(ReplaceJob{std::move(state), done});
  }
  queue_cv.notify_one();
  return result.get();
}

void OccupancyMap::read_tree(
    const std::function<void(const octomap::OcTree&, const MapVersion&)>& visit) const {
  impl_->with_front([&](const octomap::OcTree& tree, const MapVersion& v) {
    visit(tree, v);
    return 0;
  });
}

}  // namespace rgbd::map

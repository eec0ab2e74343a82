#include "map_server/core/integration_worker.hpp"

#include <algorithm>
#include <cmath>

#include "common/logging.hpp"
#include "map_server/core/tree_queries.hpp"

namespace rgbd::map::detail {

namespace {

using Clock = IntegrationWorker::Clock;
constexpr double kPi = 3.14159265358979323846;
constexpr float kPackedLimitM = 32.0f;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

bool moved_beyond(const Pose& a, const Pose& b, double translation_m, double rotation_rad) {
  if ((a.translation() - b.translation()).norm() > translation_m) return true;
  const Eigen::AngleAxisd delta(a.linear().transpose() * b.linear());
  return std::abs(delta.angle()) > rotation_rad;
}

}  // namespace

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

IntegrationWorker::IntegrationWorker(const MapConfig& config, TreePair& trees)
    : config_(config), trees_(trees), builder_(config.tree.resolution_m), autosave_(config) {
  work_.resolution_m = config_.tree.resolution_m;
  shared_.work = work_;
  thread_ = std::thread([this] { run(); });
}

IntegrationWorker::~IntegrationWorker() {
  {
    MutexLock lock(mutex_);
    shared_.stopping = true;
  }
  work_cv_.notify_all();
  room_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  {
    MutexLock lock(mutex_);
    for (Job& job : shared_.queue)
      if (auto* replace = std::get_if<ReplaceJob>(&job))
        replace->done->set_value(Status::failure("the map shut down before the load"));
  }
  autosave(true);
}

// --- submitting -----------------------------------------------------------------

Status IntegrationWorker::submit_keyframe(int64_t id, PackedCloud cloud, const Pose& pose) {
  {
    MutexLock lock(mutex_);
    if (shared_.stopping) return Status::failure("the map is shutting down");
    if (!shared_.submitted_ids.insert(id).second) {
      ++shared_.keyframes_rejected;
      return Status::failure("already submitted");
    }
    if (shared_.queued_keyframes >= config_.worker.queue_capacity) {
      // Back-pressure, see the class comment: the caller waits for room.
      const auto start = Clock::now();
      ++shared_.queue_full_waits;
      while (!shared_.stopping && shared_.queued_keyframes >= config_.worker.queue_capacity)
        room_cv_.wait(mutex_);
      shared_.queue_full_wait_ms += ms_since(start);
      if (shared_.stopping) return Status::failure("the map is shutting down");
    }
    shared_.queue.push_back(KeyframeJob{id, std::move(cloud), pose});
    ++shared_.queued_keyframes;
  }
  work_cv_.notify_one();
  return Status::success();
}

Status IntegrationWorker::submit_graph(const GraphRecord& graph) {
  {
    MutexLock lock(mutex_);
    if (shared_.stopping)
      return Status::failure("graph " + std::to_string(graph.version) +
                             ": the map is shutting down");
    if (shared_.any_graph_submitted && graph.version <= shared_.newest_graph_version)
      return Status::failure("stale graph " + std::to_string(graph.version) + ": not newer than " +
                             std::to_string(shared_.newest_graph_version));
    shared_.any_graph_submitted = true;
    shared_.newest_graph_version = graph.version;
    // Only the newest graph matters: a queued older one is replaced in place.
    for (Job& job : shared_.queue) {
      if (auto* g = std::get_if<GraphJob>(&job)) {
        g->graph = graph;
        return Status::success();
      }
    }
    shared_.queue.push_back(GraphJob{graph});
  }
  work_cv_.notify_one();
  return Status::success();
}

Status IntegrationWorker::replace(ResumeState state) {
  auto done = std::make_shared<std::promise<Status>>();
  std::future<Status> result = done->get_future();
  {
    MutexLock lock(mutex_);
    if (shared_.stopping) return Status::failure("the map is shutting down");
    shared_.queue.push_back(ReplaceJob{std::move(state), done});
  }
  work_cv_.notify_one();
  return result.get();
}

void IntegrationWorker::count_rejected_keyframe() {
  MutexLock lock(mutex_);
  ++shared_.keyframes_rejected;
}

void IntegrationWorker::count_received_graph() {
  MutexLock lock(mutex_);
  ++shared_.graphs_received;
}

bool IntegrationWorker::wait_idle(double timeout_s) const {
  MutexLock lock(mutex_);
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(timeout_s));
  while (!shared_.queue.empty() || shared_.busy || shared_.reintegrating)
    if (idle_cv_.wait_until(mutex_, deadline) == std::cv_status::timeout)
      return shared_.queue.empty() && !shared_.busy && !shared_.reintegrating;
  return true;
}

MapStats IntegrationWorker::stats() const {
  MutexLock lock(mutex_);
  MapStats s = shared_.work;
  s.keyframes_rejected = shared_.keyframes_rejected;
  s.graphs_received = shared_.graphs_received;
  s.queued = shared_.queue.size();
  s.queue_capacity = config_.worker.queue_capacity;
  s.queue_full_waits = shared_.queue_full_waits;
  s.queue_full_wait_ms = shared_.queue_full_wait_ms;
  s.reintegrating = shared_.reintegrating;
  return s;
}

// --- the worker thread ------------------------------------------------------------

void IntegrationWorker::publish_stats() {
  MutexLock lock(mutex_);
  shared_.work = work_;
}

void IntegrationWorker::run() {
  for (;;) {
    std::optional<Job> job;
    {
      MutexLock lock(mutex_);
      std::optional<Clock::time_point> wake;
      if (autosave_.enabled()) wake = autosave_.next_due();
      if (pending_graph_version_ && !awaiting_.empty())
        wake = wake ? std::min(*wake, resume_deadline_) : resume_deadline_;
      while (!shared_.stopping && shared_.queue.empty() && !reintegration_.has_value()) {
        if (!wake) {
          work_cv_.wait(mutex_);
        } else if (work_cv_.wait_until(mutex_, *wake) == std::cv_status::timeout) {
          break;  // the autosave or the resume deadline is due
        }
      }
      if (shared_.stopping) return;
      if (!shared_.queue.empty()) {
        job = std::move(shared_.queue.front());
        shared_.queue.pop_front();
        if (std::holds_alternative<KeyframeJob>(*job)) {
          --shared_.queued_keyframes;
          room_cv_.notify_one();
        }
      }
      shared_.busy = true;
    }
    // One queued item and one re-integration step per round: new keyframes
    // reach the live map while a re-integration is under way.
    if (job) std::visit([this](auto& j) { process(j); }, *job);
    if (reintegration_) reintegration_step();
    release_pending_graph();
    autosave(false);
    {
      MutexLock lock(mutex_);
      shared_.work = work_;
      shared_.busy = false;
      shared_.reintegrating = reintegration_.has_value() || pending_graph_version_.has_value();
      if (shared_.queue.empty() && !shared_.reintegrating) idle_cv_.notify_all();
    }
  }
}

void IntegrationWorker::integrate(const PackedCloud& cloud, const Pose& pose, KeyUpdate& out) {
  const Eigen::Matrix3f R = pose.linear().cast<float>() * 0.001f;  // from millimetres
  const Eigen::Vector3f t = pose.translation().cast<float>();
  world_points_.clear();
  world_points_.reserve(cloud.xyz.size() / 3);
  for (size_t i = 0; i + 2 < cloud.xyz.size(); i += 3) {
    const Eigen::Vector3f p(cloud.xyz[i], cloud.xyz[i + 1], cloud.xyz[i + 2]);
    const Eigen::Vector3f w = R * p + t;
    world_points_.push_back(w.x(), w.y(), w.z());
  }
  builder_.compute(world_points_, octomap::point3d(t.x(), t.y(), t.z()), config_.sensor.max_range_m,
                   config_.tree.discretize, out);
}

void IntegrationWorker::process(KeyframeJob& job) {
  if (auto restored = awaiting_.find(job.id); restored != awaiting_.end()) {
    // Already in the resumed tree: keep the cloud for re-integrations only.
    const size_t bytes = job.cloud.bytes();
    keyframes_[job.id] = Entry{std::move(job.cloud), restored->second};
    awaiting_.erase(restored);
    if (awaiting_.empty())
      get_logger("map.core")
          ->info("resume: every resumed keyframe is back ({} clouds)", keyframes_.size());
    ++work_.keyframes_restored;
    work_.keyframes_awaiting = awaiting_.size();
    work_.cloud_memory_bytes += bytes;
    work_.total_memory_bytes += bytes;
    return;
  }
  // A graph may have placed this keyframe before its record arrived.
  if (auto g = graph_poses_.find(job.id); g != graph_poses_.end()) job.pose = g->second;
  const auto start = Clock::now();
  integrate(job.cloud, job.pose, update_);
  double integration_ms = 0.0;
  trees_.apply(update_, [&] { integration_ms = ms_since(start); });
  if (reintegration_) reintegration_->todo.emplace_back(job.id, job.pose);
  const size_t bytes = job.cloud.bytes();
  keyframes_[job.id] = Entry{std::move(job.cloud), job.pose};
  MapStats& s = work_;
  ++s.keyframes_integrated;
  s.last_integration_ms = integration_ms;
  s.max_integration_ms = std::max(s.max_integration_ms, integration_ms);
  s.mean_integration_ms += (integration_ms - s.mean_integration_ms) / s.keyframes_integrated;
  s.cloud_memory_bytes += bytes;
  s.total_memory_bytes += bytes;
  s.keyframes = keyframes_.size() + awaiting_.size();
}

void IntegrationWorker::process(GraphJob& job) {
  for (const KeyframePoseRecord& k : job.graph.keyframes)
    graph_poses_[k.keyframe_id] = k.T_world_cam;
  ++work_.graphs_applied;
  // Also after the resume deadline: release_pending_graph counts the restored
  // keyframes that never came back and drops them before the evaluation.
  pending_graph_version_ = job.graph.version;
  release_pending_graph();
}

// A re-integration rebuilds from the clouds the map holds: one started
// before the restored keyframes' clouds are back would drop them.
bool IntegrationWorker::holding_graph() const {
  return !awaiting_.empty() && Clock::now() < resume_deadline_;
}

void IntegrationWorker::release_pending_graph() {
  if (!pending_graph_version_ || reintegration_ || holding_graph()) return;
  if (!awaiting_.empty()) {
    get_logger("map.core")
        ->warn(
            "{} resumed keyframes did not come back in the keyframe history within {:.0f} s: "
            "the next re-integration leaves them out",
            awaiting_.size(), config_.autosave.resume_wait_s);
    work_.keyframes_restored_missing += awaiting_.size();
    awaiting_.clear();
    work_.keyframes_awaiting = 0;
    work_.keyframes = keyframes_.size();
  }
  const uint64_t v = *pending_graph_version_;
  pending_graph_version_.reset();
  evaluate_graph(v);
}

void IntegrationWorker::evaluate_graph(uint64_t graph_version) {
  const double rotation_rad = config_.reintegration.rotation_deg * kPi / 180.0;
  size_t moved = 0;
  for (const auto& [id, entry] : keyframes_) {
    auto g = graph_poses_.find(id);
    if (g != graph_poses_.end() && moved_beyond(entry.integrated, g->second,
                                                config_.reintegration.translation_m, rotation_rad))
      ++moved;
  }
  work_.last_moved_keyframes = moved;
  if (moved > 0) ++work_.reintegrations_started;
  if (moved == 0) {
    // Every keyframe is within the thresholds of this graph: the map
    // already reflects it.
    trees_.set_graph_version(graph_version);
    return;
  }
  Reintegration r;
  r.start = Clock::now();
  r.graph_version = graph_version;
  r.tree = base_ ? std::make_unique<octomap::OcTree>(*base_) : make_tree(config_);
  r.todo.reserve(keyframes_.size());
  for (const auto& [id, entry] : keyframes_) {
    auto g = graph_poses_.find(id);
    r.todo.emplace_back(id, g != graph_poses_.end() ? g->second : entry.integrated);
  }
  get_logger("map.core")
      ->debug("graph {}: {} of {} keyframes moved, re-integrating", graph_version, moved,
              keyframes_.size());
  reintegration_ = std::move(r);
}

void IntegrationWorker::reintegration_step() {
  Reintegration& r = *reintegration_;
  if (r.next < r.todo.size()) {
    const auto& [id, pose] = r.todo[r.next++];
    auto it = keyframes_.find(id);
    if (it != keyframes_.end()) {
      integrate(it->second.cloud, pose, update_);
      apply_key_update(*r.tree, update_);
      ++work_.keyframes_reintegrated;
    }
  }
  if (r.next == r.todo.size()) finish_reintegration();
}

void IntegrationWorker::finish_reintegration() {
  Reintegration r = std::move(*reintegration_);
  reintegration_.reset();
  for (const auto& [id, pose] : r.todo) {
    auto it = keyframes_.find(id);
    if (it != keyframes_.end()) it->second.integrated = pose;
  }
  trees_.install(std::move(r.tree), r.graph_version);
  const double elapsed = ms_since(r.start);
  ++work_.reintegrations_completed;
  work_.last_reintegration_ms = elapsed;
  get_logger("map.core")
      ->debug("graph {}: re-integrated {} keyframes in {:.0f} ms", r.graph_version, r.todo.size(),
              elapsed);
}

void IntegrationWorker::process(ReplaceJob& job) {
  ResumeState& state = job.state;
  reintegration_.reset();
  pending_graph_version_.reset();
  {
    MutexLock lock(mutex_);
    for (const auto& [id, entry] : keyframes_) shared_.submitted_ids.erase(id);
    for (const auto& [id, pose] : awaiting_) shared_.submitted_ids.erase(id);
  }
  keyframes_.clear();
  awaiting_ = std::map<int64_t, Pose>(state.keyframes.begin(), state.keyframes.end());
  resume_deadline_ = Clock::now() + seconds(config_.autosave.resume_wait_s);
  base_ = std::move(state.base);
  base_ot_.clear();
  if (base_) {
    auto bytes = serialize_tree(*base_, MapFormat::kFull);
    if (bytes) base_ot_ = std::move(*bytes);
  }
  // Versions go on from the saved map's, so that no reader sees one twice.
  trees_.raise_map_version(state.map_version);
  trees_.install(std::move(state.tree), state.graph_version);
  work_.keyframes = awaiting_.size();
  work_.keyframes_awaiting = awaiting_.size();
  work_.has_loaded_base = base_ != nullptr;
  work_.cloud_memory_bytes = 0;
  work_.total_memory_bytes = base_ ? base_->memoryUsage() : 0;
  // The caller's next stats() sees the new map.
  publish_stats();
  job.done->set_value(Status::success());
}

// Between jobs, when the published tree holds exactly the keyframes'
// integrated poses (and the restored ones still awaited).
void IntegrationWorker::autosave(bool force) {
  if (!autosave_.enabled() || !(force || Clock::now() >= autosave_.next_due())) return;
  std::vector<std::pair<int64_t, Pose>> integrated;
  integrated.reserve(keyframes_.size() + awaiting_.size());
  for (const auto& [id, entry] : keyframes_) integrated.emplace_back(id, entry.integrated);
  integrated.insert(integrated.end(), awaiting_.begin(), awaiting_.end());
  std::sort(integrated.begin(), integrated.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  autosave_.maybe_save(trees_, integrated, base_ ? &base_ot_ : nullptr, force);
  work_.saves = autosave_.saves();
  work_.last_save_error = autosave_.last_error();
}

}  // namespace rgbd::map::detail

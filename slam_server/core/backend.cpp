#include "slam_server/core/backend.hpp"

#include <chrono>
#include <exception>
#include <optional>
#include <sstream>
#include <utility>

#include "common/logging.hpp"

namespace rgbd::slam {

void BackendConfig::load(ConfigReader& reader) {
  reader.read("threaded", threaded);
  reader.read("final_iterations", final_iterations);
  ConfigReader optimizer_reader = reader.section("optimizer");
  optimizer.load(optimizer_reader);
  ConfigReader noise_reader = reader.section("depth_noise");
  noise_reader.read("depth_sigma_at_1m", depth_noise.depth_sigma_at_1m);
  noise_reader.read("pixel_sigma", depth_noise.pixel_sigma);
  noise_reader.require(depth_noise.depth_sigma_at_1m > 0.0 && depth_noise.depth_sigma_at_1m <= 0.1,
                       "depth_sigma_at_1m", "in (0, 0.1] m");
  noise_reader.require(depth_noise.pixel_sigma > 0.0 && depth_noise.pixel_sigma <= 20.0,
                       "pixel_sigma", "in (0, 20] px");
  noise_reader.reject_unknown_keys();
  reader.require(final_iterations >= 0 && final_iterations <= 10000, "final_iterations",
                 "in [0, 10000] (0 skips the final solve)");
  reader.reject_unknown_keys();
}

std::string BackendConfig::to_string() const {
  std::ostringstream out;
  out << "threaded=" << (threaded ? "true" : "false") << " final_iterations=" << final_iterations
      << " depth_sigma_at_1m=" << depth_noise.depth_sigma_at_1m
      << " pixel_sigma=" << depth_noise.pixel_sigma << " optimizer{" << optimizer.to_string()
      << "}";
  return out.str();
}

namespace {

bool finite_pose(const Pose& T) {
  return T.matrix().allFinite();
}

double elapsed_ms(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

// The map-frame view of a graph the front-end and the map server consume.
std::shared_ptr<const MapSnapshot> make_snapshot(const PoseGraph& graph, uint64_t version,
                                                 uint64_t loops) {
  auto snapshot = std::make_shared<MapSnapshot>();
  snapshot->version = version;
  snapshot->loops = loops;
  for (const auto& [id, keyframe] : graph.keyframes)
    snapshot->T_world_kf.emplace_hint(snapshot->T_world_kf.end(), id, keyframe.T_world_kf);
  for (const auto& [id, feature] : graph.features) {
    const auto anchor = graph.keyframes.find(feature.anchor);
    if (anchor == graph.keyframes.end()) continue;
    snapshot->p_world.emplace_hint(snapshot->p_world.end(), id,
                                   anchor->second.T_world_kf * feature.p_anchor);
  }
  return snapshot;
}

// The ids a check may refer to: those of the graph, and those an update
// brings along (a keyframe update's own keyframe and new features).
struct KnownIds {
  const std::set<KeyframeId>& keyframes;
  const std::set<FeatureId>& features;
  std::optional<KeyframeId> new_keyframe;
  const std::set<FeatureId>* new_features = nullptr;

  bool keyframe(KeyframeId id) const { return id == new_keyframe || keyframes.count(id) > 0; }
  bool feature(FeatureId id) const {
    return features.count(id) > 0 || (new_features && new_features->count(id) > 0);
  }
};

// Why a measurement cannot enter the graph (empty: it can).
std::string measurement_problem(const FeatureMeasurement& m, const KnownIds& known) {
  if (!known.keyframe(m.keyframe))
    return "measurement by unknown keyframe " + std::to_string(m.keyframe);
  if (!known.feature(m.feature))
    return "measurement of unknown feature " + std::to_string(m.feature);
  if (!m.p_kf.allFinite() || !m.information.allFinite())
    return "measurement of feature " + std::to_string(m.feature) + " is not finite";
  return {};
}

// Why a pose-to-pose edge (`what`: its kind) cannot enter the graph.
std::string constraint_problem(const PoseConstraint& c, const KnownIds& known,
                               const std::string& what) {
  const std::string name = what + " " + std::to_string(c.from) + "->" + std::to_string(c.to);
  if (c.from == c.to || !known.keyframe(c.from) || !known.keyframe(c.to))
    return name + " names an unknown keyframe";
  if (!finite_pose(c.T_from_to) || !c.information.allFinite()) return name + " is not finite";
  return {};
}

}  // namespace

Backend::Backend(BackendConfig config, SnapshotCallback on_snapshot)
    : config_(std::move(config)),
      on_snapshot_(std::move(on_snapshot)),
      latest_(std::make_shared<const MapSnapshot>()) {
  get_logger("slam.backend")->info("back-end: {}", config_.to_string());
  if (config_.threaded) worker_ = std::thread([this] { worker_loop(); });
}

Backend::~Backend() {
  // The final solve's failure is counted and logged by finish().
  static_cast<void>(finish());
}

Status Backend::reject(const std::string& what, const std::string& reason) {
  {
    MutexLock lock(stats_mutex_);
    ++stats_.rejected;
  }
  get_logger("slam.backend")->warn("rejected {}: {}", what, reason);
  return Status::failure(reason);
}

void Backend::solve_now() {
  MutexLock lifecycle(lifecycle_mutex_);
  merge_pending();
  // A failed solve is counted and logged, the update stays in the graph.
  static_cast<void>(solve_and_publish(config_.optimizer));
}

Status Backend::submit(KeyframeUpdate update) {
  auto reject = [this](const std::string& reason) {
    return this->reject("keyframe update", reason);
  };
  {
    MutexLock lock(pending_mutex_);
    if (stopping_) return reject("the back-end has finished");
    const KeyframeId kf = update.keyframe.id;
    if (known_keyframes_.count(kf)) return reject("keyframe " + std::to_string(kf) + " exists");
    if (!finite_pose(update.keyframe.T_world_kf))
      return reject("keyframe " + std::to_string(kf) + " has a non-finite pose");
    std::set<FeatureId> new_ids;
    const KnownIds known{known_keyframes_, known_features_, kf, &new_ids};
    for (const GraphFeature& f : update.new_features) {
      if (known_features_.count(f.id) || !new_ids.insert(f.id).second)
        return reject("feature " + std::to_string(f.id) + " exists");
      if (!known.keyframe(f.anchor))
        return reject("feature " + std::to_string(f.id) + " has an unknown anchor");
      if (!f.p_anchor.allFinite())
        return reject("feature " + std::to_string(f.id) + " is not finite");
    }
    for (const FeatureMeasurement& m : update.measurements)
      if (std::string why = measurement_problem(m, known); !why.empty()) return reject(why);
    for (const PoseConstraint& c : update.pose_constraints)
      if (std::string why = constraint_problem(c, known, "pose constraint"); !why.empty())
        return reject(why);

    known_keyframes_.insert(kf);
    known_features_.insert(new_ids.begin(), new_ids.end());
    pending_.push_back(std::move(update));
  }
  return accepted();
}

Status Backend::accepted() {
  {
    MutexLock lock(stats_mutex_);
    ++stats_.submitted;
  }
  if (config_.threaded) {
    pending_cv_.notify_one();
    return Status::success();
  }
  // Sequential: the caller's thread is the solving thread. A failed solve is
  // counted and logged, not returned: the update itself was accepted.
  solve_now();
  return Status::success();
}

Status Backend::submit_loop(LoopConstraint loop) {
  auto reject = [this](const std::string& reason) { return this->reject("loop", reason); };
  {
    MutexLock lock(pending_mutex_);
    if (stopping_) return reject("the back-end has finished");
    const KnownIds known{known_keyframes_, known_features_, std::nullopt, nullptr};
    for (const FeatureMeasurement& m : loop.measurements)
      if (std::string why = measurement_problem(m, known); !why.empty()) return reject(why);
    if (std::string why = constraint_problem(loop.edge, known, "loop edge"); !why.empty())
      return reject(why);
    pending_loops_.push_back(std::move(loop));
  }
  return accepted();
}

std::shared_ptr<const MapSnapshot> Backend::latest() const {
  MutexLock lock(snapshot_mutex_);
  return latest_;
}

BackendStats Backend::stats() const {
  MutexLock lock(stats_mutex_);
  return stats_;
}

PoseGraph Backend::graph() const {
  MutexLock lock(graph_mutex_);
  return graph_;
}

Status Backend::finish() {
  MutexLock lifecycle(lifecycle_mutex_);
  if (finished_) return final_status_;
  {
    MutexLock lock(pending_mutex_);
    stopping_ = true;
  }
  pending_cv_.notify_all();
  // The worker ends its running solve, if any, and leaves the rest to us.
  if (worker_.joinable()) worker_.join();
  merge_pending();
  if (config_.final_iterations > 0) {
    OptimizerConfig final_config = config_.optimizer;
    final_config.max_iterations = config_.final_iterations;
    final_status_ = solve_and_publish(final_config);
  } else {
    publish();
  }
  finished_ = true;
  const BackendStats s = stats();
  get_logger("slam.backend")
      ->info(
          "back-end finished: {} keyframes, {} features, {} measurements, {} pose "
          "constraints; {} solves ({} failed), {:.1f} ms solving",
          s.keyframes, s.features, s.measurements, s.pose_constraints, s.solves, s.failed_solves,
          s.total_solve_ms);
  return final_status_;
}

void Backend::worker_loop() {
  for (;;) {
    {
      MutexLock lock(pending_mutex_);
      while (!stopping_ && pending_.empty() && pending_loops_.empty())
        pending_cv_.wait(pending_mutex_);
      if (stopping_) return;  // finish() merges the rest and runs the final solve
    }
    merge_pending();
    // A failed solve is counted and logged; the next batch tries again.
    static_cast<void>(solve_and_publish(config_.optimizer));
  }
}

void Backend::merge_pending() {
  std::vector<KeyframeUpdate> updates;
  std::vector<LoopConstraint> loops;
  {
    MutexLock lock(pending_mutex_);
    updates.swap(pending_);
    loops.swap(pending_loops_);
  }
  if (updates.empty() && loops.empty()) return;
  BackendStats counts;
  {
    MutexLock lock(graph_mutex_);
    for (KeyframeUpdate& u : updates) {
      graph_.keyframes[u.keyframe.id] = u.keyframe;
      for (GraphFeature& f : u.new_features) graph_.features[f.id] = f;
      graph_.measurements.insert(graph_.measurements.end(), u.measurements.begin(),
                                 u.measurements.end());
      graph_.pose_constraints.insert(graph_.pose_constraints.end(), u.pose_constraints.begin(),
                                     u.pose_constraints.end());
    }
    // After the keyframes: a loop names keyframes submitted before it.
    for (LoopConstraint& loop : loops) {
      graph_.measurements.insert(graph_.measurements.end(), loop.measurements.begin(),
                                 loop.measurements.end());
      graph_.pose_constraints.push_back(loop.edge);
    }
    loops_in_graph_ += loops.size();
    counts.loops = loops_in_graph_;
    counts.keyframes = graph_.keyframes.size();
    counts.features = graph_.features.size();
    counts.measurements = graph_.measurements.size();
    counts.pose_constraints = graph_.pose_constraints.size();
  }
  MutexLock lock(stats_mutex_);
  stats_.keyframes = counts.keyframes;
  stats_.features = counts.features;
  stats_.measurements = counts.measurements;
  stats_.pose_constraints = counts.pose_constraints;
  stats_.loops = counts.loops;
}

Status Backend::solve_and_publish(const OptimizerConfig& config) {
  const auto logger = get_logger("slam.backend");
  const auto start = std::chrono::steady_clock::now();
  PoseGraph work;
  {
    MutexLock lock(graph_mutex_);
    work = graph_;
  }
  // No lock is held while solving: submit(), latest() and graph() go on.
  Result<OptimizationSummary> result = [&]() -> Result<OptimizationSummary> {
    try {
      return optimize_graph(work, config);
    } catch (const std::exception& e) {
      return Result<OptimizationSummary>::failure(std::string("exception: ") + e.what());
    } catch (...) {
      return Result<OptimizationSummary>::failure("unknown exception");
    }
  }();
  const double ms = elapsed_ms(start);

  if (!result) {
    {
      MutexLock lock(stats_mutex_);
      ++stats_.failed_solves;
    }
    logger->warn("solve failed after {:.1f} ms: {}", ms, result.error());
    return Status::failure(result.error());
  }

  {
    // Write back by id: a vertex that is not in the copy keeps its value.
    MutexLock lock(graph_mutex_);
    for (const auto& [id, keyframe] : work.keyframes) {
      auto it = graph_.keyframes.find(id);
      if (it != graph_.keyframes.end()) it->second.T_world_kf = keyframe.T_world_kf;
    }
    for (const auto& [id, feature] : work.features) {
      auto it = graph_.features.find(id);
      if (it != graph_.features.end()) it->second.p_anchor = feature.p_anchor;
    }
  }
  {
    MutexLock lock(stats_mutex_);
    ++stats_.solves;
    stats_.total_solve_ms += ms;
    stats_.last_solve_ms = ms;
    stats_.last_final_cost = result->final_cost;
  }
  logger->debug(
      "solve: {} keyframes, {} features, {} residuals, {} iterations, cost {:.4g} -> {:.4g}, "
      "{:.1f} ms",
      result->keyframes, result->features, result->residuals, result->iterations,
      result->initial_cost, result->final_cost, ms);
  publish();
  return Status::success();
}

void Backend::publish() {
  uint64_t version = 0;
  {
    MutexLock lock(stats_mutex_);
    version = ++stats_.snapshot_version;
  }
  std::shared_ptr<const MapSnapshot> snapshot;
  {
    MutexLock lock(graph_mutex_);
    snapshot = make_snapshot(graph_, version, loops_in_graph_);
  }
  {
    MutexLock lock(snapshot_mutex_);
    latest_ = snapshot;
  }
  if (!on_snapshot_) return;
  try {
    on_snapshot_(snapshot);
  } catch (const std::exception& e) {
    get_logger("slam.backend")->warn("snapshot callback threw: {}", e.what());
  } catch (...) {
    get_logger("slam.backend")->warn("snapshot callback threw");
  }
}

}  // namespace rgbd::slam

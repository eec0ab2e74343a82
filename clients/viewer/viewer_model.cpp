#include "clients/viewer/viewer_model.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

#include "common/codecs/encoded_frame.hpp"
#include "common/keyframe_preview.hpp"

namespace rgbd::viewer {

namespace {

using nlohmann::json;

constexpr uint32_t kKindCloud = 1;
constexpr uint32_t kKindVoxels = 2;
// Poses per `trajectory` message of a snapshot: keeps each text frame under
// about 1 MB.
constexpr size_t kPosesPerChunk = 10000;

template <typename T>
void put(std::string& out, T value) {
  char raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));  // the protocol is little-endian, as is every target here
  out.append(raw, sizeof(T));
}

// Seven floats: translation, then the quaternion (x, y, z, w).
std::array<float, 7> pose_floats(const Pose& pose) {
  const Eigen::Quaterniond q(pose.rotation());
  const Eigen::Vector3d t = pose.translation();
  return {static_cast<float>(t.x()), static_cast<float>(t.y()), static_cast<float>(t.z()),
          static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z()),
          static_cast<float>(q.w())};
}

json status_json(const ProcessStatusRecord& s) {
  json rejected = json::object();
  for (const auto& [reason, n] : s.rejected) rejected[reason] = n;
  json events = json::object();
  for (const auto& [name, n] : s.events) events[name] = n;
  return {{"type", "status"},           {"process", s.process},
          {"stamp_ns", s.stamp_ns},     {"frames_in", s.frames_in},
          {"frames_out", s.frames_out}, {"dropped", s.dropped},
          {"rejected", rejected},       {"events", events}};
}

std::shared_ptr<const WireMessage> make_message(uint64_t seq, bool binary, std::string bytes) {
  auto m = std::make_shared<WireMessage>();
  m->seq = seq;
  m->binary = binary;
  m->bytes = std::move(bytes);
  return m;
}

}  // namespace

const char* tracking_state_name(TrackingState state) {
  switch (state) {
    case TrackingState::kInitialized:
      return "INITIALIZED";
    case TrackingState::kTracking:
      return "OK";
    case TrackingState::kVoOnly:
      return "VO_ONLY";
    case TrackingState::kMapOnly:
      return "MAP_ONLY";
    case TrackingState::kLost:
      return "LOST";
  }
  return "LOST";
}

std::string encode_voxels(bool reset, uint64_t map_version, double resolution,
                          const std::vector<uint64_t>& added,
                          const std::vector<uint64_t>& removed) {
  std::string out;
  out.reserve(32 + 8 * (added.size() + removed.size()));
  put<uint32_t>(out, kKindVoxels);
  put<uint32_t>(out, reset ? 1u : 0u);
  put<double>(out, static_cast<double>(map_version));
  put<double>(out, resolution);
  put<uint32_t>(out, static_cast<uint32_t>(added.size()));
  put<uint32_t>(out, static_cast<uint32_t>(removed.size()));
  // Packed keys stay below 2^53 (common/voxel_key.hpp): exact as doubles.
  for (uint64_t k : added) put<double>(out, static_cast<double>(k));
  for (uint64_t k : removed) put<double>(out, static_cast<double>(k));
  return out;
}

ViewerModel::ViewerModel(std::string name, const CloudOptions& options, Sink sink)
    : name_(std::move(name)), options_(options), sink_(std::move(sink)) {}

void ViewerModel::emit(bool binary, std::string bytes) {
  auto message = make_message(++seq_, binary, std::move(bytes));
  ++counters_.messages;
  if (sink_) sink_(message);
}

void ViewerModel::on_pose(const PoseRecord& pose) {
  const auto f = pose_floats(pose.T_world_cam);
  const double t_s = static_cast<double>(pose.stamp_ns) * 1e-9;
  json j = {{"type", "pose"},
            {"seq", pose.seq},
            {"t", t_s},
            {"p", {f[0], f[1], f[2]}},
            {"q", {f[3], f[4], f[5], f[6]}},
            {"status", tracking_state_name(pose.state)},
            {"keyframe_id", pose.keyframe_id},
            {"map_matches", pose.map_matches},
            {"frame", pose.frame_id},
            {"gravity_aligned", pose.gravity_aligned}};
  std::string text = j.dump();
  std::lock_guard<std::mutex> lock(mutex_);
  ++counters_.poses;
  frame_id_ = pose.frame_id;
  gravity_aligned_ = pose.gravity_aligned;
  trajectory_.push_back({pose.seq, t_s, {f[0], f[1], f[2]}, {f[3], f[4], f[5], f[6]}, pose.state});
  while (trajectory_.size() > options_.max_poses) {
    trajectory_.pop_front();
    ++counters_.poses_dropped_old;
  }
  emit(false, std::move(text));
}

Status ViewerModel::on_keyframe(const KeyframeRecord& keyframe) {
  if (keyframe_observer_) keyframe_observer_(keyframe);
  codec::DecodeFailure failure = codec::DecodeFailure::kNone;
  auto frame = codec::decode_frame(keyframe.frame, &failure);
  Result<KeyframePreviewRecord> preview =
      frame ? make_keyframe_preview(*frame, keyframe.frame.camera, std::max(1, options_.pixel_step))
            : Result<KeyframePreviewRecord>::failure(frame.error());
  if (!preview) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++counters_.keyframes_refused;
    return Status::failure("keyframe " + std::to_string(keyframe.id) + ": " + preview.error());
  }
  preview->id = keyframe.id;
  preview->T_world_cam = keyframe.T_world_cam;
  add_cloud(*preview, 1);
  return Status::success();
}

Status ViewerModel::on_keyframe_preview(const KeyframePreviewRecord& preview) {
  if (Status s = check_keyframe_preview(preview); !s) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++counters_.keyframes_refused;
    return Status::failure("keyframe " + std::to_string(preview.id) + ": " + s.error());
  }
  const int step = std::max(1, options_.pixel_step);
  add_cloud(preview, std::max(1, (step + preview.step - 1) / preview.step));
  return Status::success();
}

void ViewerModel::add_cloud(const KeyframePreviewRecord& preview, int take) {
  const CameraIntrinsics& camera = preview.camera;
  const double metres_per_unit = 1.0 / camera.depth_units_per_metre;
  const int columns = (preview.width + take - 1) / take;
  const int rows = (preview.height + take - 1) / take;
  std::vector<float> xyz;
  std::vector<uint8_t> rgb;
  xyz.reserve(3 * static_cast<size_t>(columns) * static_cast<size_t>(rows));
  rgb.reserve(3 * static_cast<size_t>(columns) * static_cast<size_t>(rows));
  for (int j = 0; j < preview.height; j += take) {
    const size_t row = static_cast<size_t>(j) * static_cast<size_t>(preview.width);
    const double v = static_cast<double>(j) * preview.step;
    for (int i = 0; i < preview.width; i += take) {
      const size_t k = row + static_cast<size_t>(i);
      const uint16_t d = preview.depth[k];
      if (d == 0) continue;
      const double z = d * metres_per_unit;
      if (z > options_.max_range_m) continue;
      const Eigen::Vector3d p = camera.backproject(static_cast<double>(i) * preview.step, v, z);
      xyz.insert(xyz.end(),
                 {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())});
      rgb.insert(rgb.end(), {preview.rgb[3 * k], preview.rgb[3 * k + 1], preview.rgb[3 * k + 2]});
    }
  }
  const uint32_t n = static_cast<uint32_t>(xyz.size() / 3);
  std::string bytes;
  bytes.reserve(44 + 15 * size_t{n});
  put<uint32_t>(bytes, kKindCloud);
  put<uint32_t>(bytes, n);
  put<double>(bytes, static_cast<double>(preview.id));
  for (float f : pose_floats(preview.T_world_cam)) put<float>(bytes, f);
  bytes.append(reinterpret_cast<const char*>(xyz.data()), xyz.size() * sizeof(float));
  bytes.append(reinterpret_cast<const char*>(rgb.data()), rgb.size());

  std::lock_guard<std::mutex> lock(mutex_);
  auto message = make_message(++seq_, true, std::move(bytes));
  auto [it, inserted] = clouds_.insert_or_assign(preview.id, message);
  (void)it;
  if (inserted) ++counters_.keyframes;
  counters_.cloud_points += n;
  ++counters_.messages;
  if (sink_) sink_(message);
}

std::string ViewerModel::graph_json_locked() const {
  json keyframes = json::array();
  for (const KeyframePoseRecord& k : graph_.keyframes) {
    const auto f = pose_floats(k.T_world_cam);
    keyframes.push_back({k.keyframe_id, f[0], f[1], f[2], f[3], f[4], f[5], f[6]});
  }
  return json{{"type", "graph"}, {"version", graph_.version}, {"keyframes", keyframes}}.dump();
}

void ViewerModel::on_graph(const GraphRecord& graph) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++counters_.graphs;
  if (graph.version <= graph_.version && graph_.version != 0) return;  // older than shown
  graph_ = graph;
  counters_.graph_version = graph.version;
  emit(false, graph_json_locked());
}

Status ViewerModel::on_map_update(const MapUpdateRecord& update) {
  std::lock_guard<std::mutex> lock(mutex_);
  const VoxelChange change = voxels_.apply(update);
  switch (change.outcome) {
    case VoxelChange::kApplied:
      break;
    case VoxelChange::kIgnored:
      ++counters_.map_updates_ignored;
      return Status::success();
    case VoxelChange::kGap:
      ++counters_.map_gaps;
      return Status::failure("map update " + std::to_string(update.sequence) + ": " +
                             change.reason);
    case VoxelChange::kRefused:
      ++counters_.map_updates_refused;
      return Status::failure("map update " + std::to_string(update.sequence) + ": " +
                             change.reason);
  }
  ++counters_.map_updates;
  counters_.map_version = voxels_.version();
  counters_.voxels = voxels_.voxels().size();
  if (change.reset || !change.added.empty() || !change.removed.empty()) {
    emit(true, encode_voxels(change.reset, voxels_.version(), voxels_.resolution(), change.added,
                             change.removed));
  }
  return Status::success();
}

void ViewerModel::on_status(const ProcessStatusRecord& status) {
  std::string text = status_json(status).dump();
  std::lock_guard<std::mutex> lock(mutex_);
  ++counters_.statuses;
  auto message = make_message(++seq_, false, std::move(text));
  statuses_[status.process] = message;
  ++counters_.messages;
  if (sink_) sink_(message);
}

std::string ViewerModel::counters_json_locked(const BrowserCounters& browsers,
                                              double uptime_s) const {
  const ViewerCounters& c = counters_;
  json last_pose = nullptr;  // the newest pose (its position and quaternion x, y, z, w)
  if (!trajectory_.empty()) {
    const TrajectoryPoint& p = trajectory_.back();
    last_pose = {{"p", {p.p[0], p.p[1], p.p[2]}}, {"q", {p.q[0], p.q[1], p.q[2], p.q[3]}}};
  }
  return json{{"type", "counters"},
              {"viewer", name_},
              {"browsers", browsers.browsers},
              {"resyncs", browsers.resyncs},
              {"poses", c.poses},
              {"frame", frame_id_},
              {"gravity_aligned", gravity_aligned_},
              {"keyframes", c.keyframes},
              {"keyframes_refused", c.keyframes_refused},
              {"graph_version", c.graph_version},
              {"map_version", c.map_version},
              {"voxels", c.voxels},
              {"map_updates", c.map_updates},
              {"map_updates_ignored", c.map_updates_ignored},
              {"map_gaps", c.map_gaps},
              {"map_updates_refused", c.map_updates_refused},
              {"cloud_points", c.cloud_points},
              {"last_pose", last_pose},
              {"uptime_s", uptime_s}}
      .dump();
}

void ViewerModel::emit_counters(const BrowserCounters& browsers, double uptime_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  emit(false, counters_json_locked(browsers, uptime_s));
}

std::string ViewerModel::counters_json(const BrowserCounters& browsers, double uptime_s) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counters_json_locked(browsers, uptime_s);
}

Snapshot ViewerModel::snapshot(uint64_t session) const {
  Snapshot s;
  auto add = [&](bool binary, std::string bytes) {
    s.bytes += bytes.size();
    s.messages.push_back(make_message(0, binary, std::move(bytes)));
  };
  std::lock_guard<std::mutex> lock(mutex_);
  s.last_seq = seq_;
  add(false,
      json{{"type", "hello"}, {"protocol", 1}, {"viewer", name_}, {"session", session}}.dump());
  for (size_t begin = 0; begin < trajectory_.size(); begin += kPosesPerChunk) {
    json poses = json::array();
    const size_t end = std::min(trajectory_.size(), begin + kPosesPerChunk);
    for (size_t i = begin; i < end; ++i) {
      const TrajectoryPoint& p = trajectory_[i];
      poses.push_back({p.seq, p.t_s, p.p[0], p.p[1], p.p[2], p.q[0], p.q[1], p.q[2], p.q[3],
                       tracking_state_name(p.state)});
    }
    add(false, json{{"type", "trajectory"},
                    {"poses", poses},
                    {"frame", frame_id_},
                    {"gravity_aligned", gravity_aligned_}}
                   .dump());
  }
  for (const auto& [id, cloud] : clouds_) {
    s.bytes += cloud->bytes.size();
    s.messages.push_back(cloud);  // shared, not copied: the seq is ignored inside a snapshot
  }
  if (graph_.version > 0) add(false, graph_json_locked());
  if (voxels_.in_sync())
    add(true, encode_voxels(true, voxels_.version(), voxels_.resolution(), voxels_.voxels(), {}));
  for (const auto& [process, status] : statuses_) {
    s.bytes += status->bytes.size();
    s.messages.push_back(status);
  }
  add(false, json{{"type", "snapshot_end"}}.dump());
  return s;
}

ViewerCounters ViewerModel::counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counters_;
}

}  // namespace rgbd::viewer

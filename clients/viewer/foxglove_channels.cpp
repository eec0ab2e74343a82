#include "clients/viewer/foxglove_channels.hpp"

#include <cmath>
#include <cstring>
#include <set>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <nlohmann/json.hpp>

#include "common/voxel_key.hpp"
#include "foxglove/CompressedImage.pb.h"
#include "foxglove/FrameTransform.pb.h"
#include "foxglove/PointCloud.pb.h"
#include "foxglove/PosesInFrame.pb.h"

namespace rgbd::viewer::foxglove {

namespace {

using nlohmann::json;
namespace pb = google::protobuf;

constexpr uint32_t kKindCloud = 1;
constexpr uint32_t kKindVoxels = 2;
constexpr size_t kCloudHeader = 44;  // kind, count, id, 7 floats (PROTOCOL.md)
constexpr size_t kVoxelHeader = 32;
constexpr const char* kCameraFrame = "camera";

constexpr const char* kStatusSchema = R"({"type":"object","title":"rgbd.ProcessStatus",)"
                                      R"("properties":{"type":{"type":"string"},)"
                                      R"("process":{"type":"string"},)"
                                      R"("stamp_ns":{"type":"integer"},)"
                                      R"("frames_in":{"type":"integer"},)"
                                      R"("frames_out":{"type":"integer"},)"
                                      R"("dropped":{"type":"integer"},)"
                                      R"("rejected":{"type":"object"},)"
                                      R"("events":{"type":"object"}}})";

void add_file(const pb::FileDescriptor* file, std::set<std::string>& seen,
              pb::FileDescriptorSet& set) {
  if (!seen.insert(file->name()).second) return;
  for (int i = 0; i < file->dependency_count(); ++i) add_file(file->dependency(i), seen, set);
  file->CopyTo(set.add_file());
}

ChannelInfo protobuf_channel(uint32_t id, std::string topic, const pb::Descriptor* descriptor) {
  pb::FileDescriptorSet set;
  std::set<std::string> seen;
  add_file(descriptor->file(), seen, set);
  ChannelInfo c;
  c.id = id;
  c.topic = std::move(topic);
  c.encoding = "protobuf";
  c.schema_name = descriptor->full_name();
  c.schema = base64(set.SerializeAsString());
  c.schema_encoding = "protobuf";
  return c;
}

template <typename T>
T get(const std::string& bytes, size_t offset) {
  T value;
  std::memcpy(&value, bytes.data() + offset, sizeof(T));  // little-endian, as the protocol
  return value;
}

uint64_t to_ns(double seconds) {
  return seconds > 0.0 ? static_cast<uint64_t>(std::llround(seconds * 1e9)) : 0;
}

void set_stamp(pb::Timestamp* t, uint64_t ns) {
  t->set_seconds(static_cast<int64_t>(ns / 1000000000u));
  t->set_nanos(static_cast<int32_t>(ns % 1000000000u));
}

template <typename PoseMsg>
void set_pose(PoseMsg* pose, const std::array<float, 7>& f) {
  pose->mutable_position()->set_x(f[0]);
  pose->mutable_position()->set_y(f[1]);
  pose->mutable_position()->set_z(f[2]);
  pose->mutable_orientation()->set_x(f[3]);
  pose->mutable_orientation()->set_y(f[4]);
  pose->mutable_orientation()->set_z(f[5]);
  pose->mutable_orientation()->set_w(f[6]);
}

void add_field(::foxglove::PointCloud& cloud, const char* name, uint32_t offset,
               ::foxglove::PackedElementField::NumericType type) {
  auto* f = cloud.add_fields();
  f->set_name(name);
  f->set_offset(offset);
  f->set_type(type);
}

bool moved(const std::array<float, 7>& a, const std::array<float, 7>& b, double move_m,
           double turn_rad) {
  const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  if (dx * dx + dy * dy + dz * dz > move_m * move_m) return true;
  // Angle between the two rotations: 2 acos |<qa, qb>|.
  const double dot = std::abs(double{a[3]} * b[3] + double{a[4]} * b[4] + double{a[5]} * b[5] +
                              double{a[6]} * b[6]);
  return 2.0 * std::acos(std::min(1.0, dot)) > turn_rad;
}

std::array<float, 7> floats7(const json& values, size_t first) {
  std::array<float, 7> f{};
  for (size_t i = 0; i < 7; ++i) f[i] = values.at(first + i).get<float>();
  return f;
}

}  // namespace

std::string base64(const std::string& bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = uint32_t{static_cast<uint8_t>(bytes[i])} << 16 |
                       uint32_t{static_cast<uint8_t>(bytes[i + 1])} << 8 |
                       uint32_t{static_cast<uint8_t>(bytes[i + 2])};
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i < bytes.size()) {
    uint32_t v = uint32_t{static_cast<uint8_t>(bytes[i])} << 16;
    if (i + 1 < bytes.size()) v |= uint32_t{static_cast<uint8_t>(bytes[i + 1])} << 8;
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

const std::vector<ChannelInfo>& channels() {
  static const std::vector<ChannelInfo> all = [] {
    std::vector<ChannelInfo> c;
    c.push_back(protobuf_channel(kImage, "/slam/keyframe_image",
                                 ::foxglove::CompressedImage::descriptor()));
    c.push_back(protobuf_channel(kTransform, "/tf", ::foxglove::FrameTransform::descriptor()));
    c.push_back(
        protobuf_channel(kTrajectory, "/slam/trajectory", ::foxglove::PosesInFrame::descriptor()));
    c.push_back(
        protobuf_channel(kCloud, "/slam/keyframe_cloud", ::foxglove::PointCloud::descriptor()));
    c.push_back(protobuf_channel(kVoxels, "/map/voxels", ::foxglove::PointCloud::descriptor()));
    ChannelInfo status;
    status.id = kStatus;
    status.topic = "/status";
    status.encoding = "json";
    status.schema_name = "rgbd.ProcessStatus";
    status.schema = kStatusSchema;
    status.schema_encoding = "jsonschema";
    c.push_back(std::move(status));
    return c;
  }();
  return all;
}

ChannelState::ChannelState(const ChannelOptions& options) : options_(options) {}

void ChannelState::push(uint32_t channel, uint64_t log_time_ns, std::string payload,
                        std::vector<Outgoing>& out) {
  ++counters_.encoded[channel];
  out.push_back({channel, log_time_ns, std::make_shared<const std::string>(std::move(payload))});
}

void ChannelState::on_wire(const WireMessagePtr& ptr, uint32_t wanted, std::vector<Outgoing>& out) {
  const WireMessage& message = *ptr;
  try {
    if (message.binary) {
      if (message.bytes.size() < 8) throw std::runtime_error("short binary message");
      const uint32_t kind = get<uint32_t>(message.bytes, 0);
      // The cloud is kept by reference: the message is shared with the model.
      if (kind == kKindCloud)
        on_cloud(ptr, wanted, out);
      else if (kind == kKindVoxels)
        on_voxels(message.bytes);
      return;
    }
    const json j = json::parse(message.bytes);
    const std::string type = j.value("type", "");
    if (type == "pose") {
      on_pose_json(j, wanted, out);
    } else if (type == "trajectory") {
      on_trajectory_json(j);
    } else if (type == "graph") {
      on_graph_json(j, wanted, out);
    } else if (type == "status") {
      auto text = std::make_shared<const std::string>(message.bytes);
      statuses_[j.at("process").get<std::string>()] = text;
      ++counters_.encoded[kStatus];
      if (wanted & (1u << kStatus)) out.push_back({kStatus, last_stamp_ns_, text});
    }
  } catch (const std::exception&) {
    ++counters_.refused;
  }
}

void ChannelState::on_pose_json(const json& j, uint32_t wanted, std::vector<Outgoing>& out) {
  PosePoint p;
  p.stamp_ns = to_ns(j.at("t").get<double>());
  const json& pos = j.at("p");
  const json& q = j.at("q");
  p.pose = {pos.at(0).get<float>(), pos.at(1).get<float>(), pos.at(2).get<float>(),
            q.at(0).get<float>(),   q.at(1).get<float>(),   q.at(2).get<float>(),
            q.at(3).get<float>()};
  frame_ = j.value("frame", frame_);
  last_stamp_ns_ = p.stamp_ns;
  trajectory_.push_back(p);
  while (trajectory_.size() > options_.max_poses) trajectory_.pop_front();
  trajectory_dirty_ = true;
  if (wanted & (1u << kTransform)) push(kTransform, p.stamp_ns, encode_transform(p), out);
}

void ChannelState::on_trajectory_json(const json& j) {
  // Only in snapshots: the trajectory so far.
  frame_ = j.value("frame", frame_);
  for (const json& row : j.at("poses")) {
    PosePoint p;
    p.stamp_ns = to_ns(row.at(1).get<double>());
    p.pose = floats7(row, 2);
    trajectory_.push_back(p);
    last_stamp_ns_ = p.stamp_ns;
  }
  while (trajectory_.size() > options_.max_poses) trajectory_.pop_front();
  trajectory_dirty_ = true;
}

void ChannelState::on_cloud(const WireMessagePtr& message, uint32_t wanted,
                            std::vector<Outgoing>& out) {
  const std::string& b = message->bytes;
  if (b.size() < kCloudHeader) throw std::runtime_error("short cloud");
  const uint32_t n = get<uint32_t>(b, 4);
  if (b.size() != kCloudHeader + 15 * size_t{n}) throw std::runtime_error("cloud size");
  const auto id = static_cast<int64_t>(get<double>(b, 8));
  Cloud cloud;
  cloud.message = message;
  for (size_t i = 0; i < 7; ++i) cloud.pose[i] = get<float>(b, 16 + 4 * i);
  // A keyframe the graph already placed keeps that place.
  if (auto it = clouds_.find(id); it != clouds_.end()) {
    cloud.pose = it->second.pose;
    cloud.stamp_ns = it->second.stamp_ns;
  } else {
    cloud.stamp_ns = last_stamp_ns_;
  }
  cloud.sent = cloud.pose;
  auto& stored = clouds_[id] = std::move(cloud);
  if (wanted & (1u << kCloud)) {
    ++counters_.encoded[kCloud];
    out.push_back({kCloud, last_stamp_ns_, cloud_payload(stored)});
  }
}

void ChannelState::on_graph_json(const json& j, uint32_t wanted, std::vector<Outgoing>& out) {
  for (const json& row : j.at("keyframes")) {
    auto it = clouds_.find(row.at(0).get<int64_t>());
    if (it == clouds_.end()) continue;  // its cloud comes later, placed by the keyframe itself
    Cloud& c = it->second;
    c.pose = floats7(row, 1);
    if (!moved(c.pose, c.sent, options_.resend_move_m, options_.resend_turn_rad)) continue;
    c.sent = c.pose;
    if (wanted & (1u << kCloud)) {
      ++counters_.encoded[kCloud];
      out.push_back({kCloud, last_stamp_ns_, cloud_payload(c)});
    }
  }
}

void ChannelState::on_voxels(const std::string& b) {
  if (b.size() < kVoxelHeader) throw std::runtime_error("short voxel message");
  const bool reset = get<uint32_t>(b, 4) != 0;
  const double resolution = get<double>(b, 16);
  const uint32_t added = get<uint32_t>(b, 24), removed = get<uint32_t>(b, 28);
  if (b.size() != kVoxelHeader + 8 * (size_t{added} + removed))
    throw std::runtime_error("voxel message size");
  if (reset) voxel_keys_.clear();
  voxel_resolution_ = resolution;
  voxels_known_ = true;
  for (uint32_t i = 0; i < added; ++i)
    voxel_keys_.insert(static_cast<uint64_t>(get<double>(b, kVoxelHeader + 8 * size_t{i})));
  for (uint32_t i = 0; i < removed; ++i)
    voxel_keys_.erase(
        static_cast<uint64_t>(get<double>(b, kVoxelHeader + 8 * (size_t{added} + i))));
  voxels_dirty_ = true;
}

void ChannelState::on_image(int64_t stamp_ns, std::shared_ptr<const std::string> jpeg,
                            uint32_t wanted, std::vector<Outgoing>& out) {
  ::foxglove::CompressedImage image;
  image_stamp_ns_ = stamp_ns > 0 ? static_cast<uint64_t>(stamp_ns) : last_stamp_ns_;
  set_stamp(image.mutable_timestamp(), image_stamp_ns_);
  image.set_frame_id(kCameraFrame);
  image.set_data(*jpeg);
  image.set_format("jpeg");
  image_ = std::make_shared<const std::string>(image.SerializeAsString());
  ++counters_.encoded[kImage];
  if (wanted & (1u << kImage)) out.push_back({kImage, image_stamp_ns_, image_});
}

void ChannelState::flush(uint32_t wanted, std::vector<Outgoing>& out) {
  if (trajectory_dirty_ && (wanted & (1u << kTrajectory)) && !trajectory_.empty())
    push(kTrajectory, trajectory_.back().stamp_ns, encode_trajectory(), out);
  trajectory_dirty_ = false;
  if (voxels_dirty_ && (wanted & (1u << kVoxels)))
    push(kVoxels, last_stamp_ns_, encode_voxels(), out);
  voxels_dirty_ = false;
}

void ChannelState::state(uint32_t channel, std::vector<Outgoing>& out) {
  switch (channel) {
    case kImage:
      if (image_) out.push_back({kImage, image_stamp_ns_, image_});
      break;
    case kTransform:
      if (!trajectory_.empty())
        push(kTransform, trajectory_.back().stamp_ns, encode_transform(trajectory_.back()), out);
      break;
    case kTrajectory:
      if (!trajectory_.empty())
        push(kTrajectory, trajectory_.back().stamp_ns, encode_trajectory(), out);
      break;
    case kCloud:
      for (auto& [id, cloud] : clouds_)
        out.push_back({kCloud, cloud.stamp_ns, cloud_payload(cloud)});
      break;
    case kVoxels:
      if (voxels_known_) push(kVoxels, last_stamp_ns_, encode_voxels(), out);
      break;
    case kStatus:
      for (const auto& [process, text] : statuses_) out.push_back({kStatus, last_stamp_ns_, text});
      break;
    default:
      break;
  }
}

std::string ChannelState::encode_transform(const PosePoint& p) const {
  ::foxglove::FrameTransform t;
  set_stamp(t.mutable_timestamp(), p.stamp_ns);
  t.set_parent_frame_id(frame_);
  t.set_child_frame_id(kCameraFrame);
  t.mutable_translation()->set_x(p.pose[0]);
  t.mutable_translation()->set_y(p.pose[1]);
  t.mutable_translation()->set_z(p.pose[2]);
  t.mutable_rotation()->set_x(p.pose[3]);
  t.mutable_rotation()->set_y(p.pose[4]);
  t.mutable_rotation()->set_z(p.pose[5]);
  t.mutable_rotation()->set_w(p.pose[6]);
  return t.SerializeAsString();
}

std::string ChannelState::encode_trajectory() const {
  ::foxglove::PosesInFrame m;
  set_stamp(m.mutable_timestamp(), trajectory_.back().stamp_ns);
  m.set_frame_id(frame_);
  // Thinned evenly when longer than a message should be; the newest pose is always in.
  const size_t n = trajectory_.size();
  const size_t step = (n + options_.max_trajectory_out - 1) / options_.max_trajectory_out;
  for (size_t i = (n - 1) % step; i < n; i += step) set_pose(m.add_poses(), trajectory_[i].pose);
  return m.SerializeAsString();
}

const std::shared_ptr<const std::string>& ChannelState::cloud_payload(Cloud& cloud) {
  if (!cloud.encoded || cloud.encoded_pose != cloud.pose) {
    cloud.encoded = std::make_shared<const std::string>(encode_cloud(cloud));
    cloud.encoded_pose = cloud.pose;
  }
  return cloud.encoded;
}

std::string ChannelState::encode_cloud(const Cloud& cloud) const {
  const std::string& b = cloud.message->bytes;
  const uint32_t n = get<uint32_t>(b, 4);
  ::foxglove::PointCloud m;
  set_stamp(m.mutable_timestamp(), cloud.stamp_ns);
  m.set_frame_id(frame_);
  set_pose(m.mutable_pose(), cloud.pose);
  m.set_point_stride(16);
  using F = ::foxglove::PackedElementField;
  add_field(m, "x", 0, F::FLOAT32);
  add_field(m, "y", 4, F::FLOAT32);
  add_field(m, "z", 8, F::FLOAT32);
  add_field(m, "red", 12, F::UINT8);
  add_field(m, "green", 13, F::UINT8);
  add_field(m, "blue", 14, F::UINT8);
  add_field(m, "alpha", 15, F::UINT8);
  std::string data(16 * size_t{n}, '\0');
  const char* xyz = b.data() + kCloudHeader;
  const char* rgb = xyz + 12 * size_t{n};
  for (size_t i = 0; i < n; ++i) {
    char* point = data.data() + 16 * i;
    std::memcpy(point, xyz + 12 * i, 12);
    std::memcpy(point + 12, rgb + 3 * i, 3);
    point[15] = static_cast<char>(0xff);
  }
  m.set_data(std::move(data));
  return m.SerializeAsString();
}

std::string ChannelState::encode_voxels() const {
  ::foxglove::PointCloud m;
  set_stamp(m.mutable_timestamp(), last_stamp_ns_);
  m.set_frame_id(frame_);
  m.mutable_pose()->mutable_orientation()->set_w(1.0);
  m.set_point_stride(16);
  using F = ::foxglove::PackedElementField;
  add_field(m, "x", 0, F::FLOAT32);
  add_field(m, "y", 4, F::FLOAT32);
  add_field(m, "z", 8, F::FLOAT32);
  add_field(m, "size", 12, F::FLOAT32);  // edge of the voxel (pruned blocks are larger)
  std::string data(16 * voxel_keys_.size(), '\0');
  size_t i = 0;
  for (uint64_t key : voxel_keys_) {
    const VoxelLeaf leaf = unpack_voxel_key(key);
    const Eigen::Vector3d c = voxel_center(leaf, voxel_resolution_);
    const float f[4] = {static_cast<float>(c.x()), static_cast<float>(c.y()),
                        static_cast<float>(c.z()),
                        static_cast<float>(voxel_size(leaf, voxel_resolution_))};
    std::memcpy(data.data() + 16 * i++, f, sizeof f);
  }
  m.set_data(std::move(data));
  return m.SerializeAsString();
}

}  // namespace rgbd::viewer::foxglove

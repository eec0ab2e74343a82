#pragma once

// The synthetic desk scene as the map server sees it: keyframe records
// (frames rendered by SyntheticSource, compressed with codec::encode_frame)
// with their ground-truth poses, rendered once per test program.

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "common/codecs/encoded_frame.hpp"
#include "common/sim/synthetic_source.hpp"
#include "common/slam_records.hpp"
#include "map_server/core/map_config.hpp"
#include "map_server/core/occupancy_map.hpp"

namespace rgbd::map::test {

struct DeskScene {
  CameraIntrinsics camera;
  std::vector<KeyframeRecord> keyframes;  // id 1, 2, ... one second apart
  std::vector<RgbdFrame> frames;          // the decoded frames, parallel
};

namespace detail {

// Rendering and compressing the keyframes takes most of a test process's
// time, and ctest starts one process per test: the first process stores
// them beside the test executable, keyed by the executable's modification
// time (a rebuild of the renderer relinks it), and the others read them.
class SceneCache {
 public:
  static std::string path() {
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (ec) return "";
    const auto stamp = fs::last_write_time(exe, ec).time_since_epoch().count();
    if (ec) return "";
    return (exe.parent_path() /
            (prefix(exe) + std::to_string(static_cast<uint64_t>(stamp)) + ".bin"))
        .string();
  }

  static bool load(const std::string& path, std::vector<KeyframeRecord>& out) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return false;
    uint64_t magic = 0, count = 0;
    get(in, magic);
    get(in, count);
    if (!in || magic != kMagic || count > 100) return false;
    out.resize(count);
    for (KeyframeRecord& r : out) {
      get(in, r.id);
      for (int i = 0; i < 16; ++i) get(in, r.T_world_cam.matrix().data()[i]);
      codec::EncodedFrame& f = r.frame;
      get(in, f.sequence);
      get(in, f.stamp_ns);
      get(in, f.depth_stamp_ns);
      get(in, f.camera.width);
      get(in, f.camera.height);
      get(in, f.camera.fx);
      get(in, f.camera.fy);
      get(in, f.camera.cx);
      get(in, f.camera.cy);
      for (double& d : f.camera.distortion) get(in, d);
      get(in, f.camera.depth_units_per_metre);
      get(in, f.color_codec);
      get(in, f.depth_codec);
      bytes(in, f.color);
      bytes(in, f.depth);
      f.camera_id = "synthetic";
    }
    return static_cast<bool>(in);
  }

  static void store(const std::string& path, const std::vector<KeyframeRecord>& records) {
    const std::string tmp = path + ".tmp." + std::to_string(::getpid());
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      put(out, kMagic);
      put(out, static_cast<uint64_t>(records.size()));
      for (const KeyframeRecord& r : records) {
        put(out, r.id);
        for (int i = 0; i < 16; ++i) put(out, r.T_world_cam.matrix().data()[i]);
        const codec::EncodedFrame& f = r.frame;
        put(out, f.sequence);
        put(out, f.stamp_ns);
        put(out, f.depth_stamp_ns);
        put(out, f.camera.width);
        put(out, f.camera.height);
        put(out, f.camera.fx);
        put(out, f.camera.fy);
        put(out, f.camera.cx);
        put(out, f.camera.cy);
        for (double d : f.camera.distortion) put(out, d);
        put(out, f.camera.depth_units_per_metre);
        put(out, f.color_codec);
        put(out, f.depth_codec);
        put_bytes(out, f.color);
        put_bytes(out, f.depth);
      }
      if (!out) return;
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) return;  // whole or not at all
    // Caches of earlier builds of this executable are stale.
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::path current(path);
    const std::string stem = prefix(fs::read_symlink("/proc/self/exe", ec));
    for (const auto& entry : fs::directory_iterator(current.parent_path(), ec)) {
      const std::string name = entry.path().filename().string();
      if (name.rfind(stem, 0) == 0 && entry.path() != current) fs::remove(entry.path(), ec);
    }
  }

 private:
  static std::string prefix(const std::filesystem::path& exe) {
    return exe.filename().string() + ".desk_scene.";
  }
  static constexpr uint64_t kMagic = 0x31656e6563736b64ULL;  // "dkscene1"
  template <typename T>
  static void put(std::ofstream& out, const T& v) {
    out.write(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  template <typename T>
  static void get(std::ifstream& in, T& v) {
    in.read(reinterpret_cast<char*>(&v), sizeof(T));
  }
  static void put_bytes(std::ofstream& out, const std::vector<uint8_t>& b) {
    put(out, static_cast<uint64_t>(b.size()));
    out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  }
  static void bytes(std::ifstream& in, std::vector<uint8_t>& b) {
    uint64_t n = 0;
    get(in, n);
    if (!in || n > (uint64_t{64} << 20)) {
      in.setstate(std::ios::failbit);
      return;
    }
    b.resize(n);
    in.read(reinterpret_cast<char*>(b.data()), static_cast<std::streamsize>(n));
  }
};

inline std::vector<KeyframeRecord> render_desk_keyframes() {
  SyntheticSource::Options options;
  options.scene = "desk";
  options.frames = 300;
  auto source = SyntheticSource::open(options);
  if (!source) throw std::runtime_error(source.error());
  std::vector<KeyframeRecord> records;
  for (size_t k = 0; k < 6; ++k) {
    const size_t index = k * 30;
    auto frame = (*source)->render_frame(index);
    if (!frame) throw std::runtime_error(frame.error());
    auto encoded =
        codec::encode_frame(*frame, (*source)->camera(), codec::FrameEncoding{}, "synthetic");
    if (!encoded) throw std::runtime_error(encoded.error());
    KeyframeRecord record;
    record.id = static_cast<int64_t>(k + 1);
    record.T_world_cam = (*source)->groundtruth()[index].T_world_cam;
    record.frame = std::move(*encoded);
    records.push_back(std::move(record));
  }
  return records;
}

}  // namespace detail

// Frames 0, 30, 60, ... of the desk path (seed 1, no noise).
inline const DeskScene& desk_scene() {
  static const DeskScene scene = [] {
    DeskScene s;
    const std::string cache = detail::SceneCache::path();
    if (cache.empty() || !detail::SceneCache::load(cache, s.keyframes)) {
      s.keyframes = detail::render_desk_keyframes();
      if (!cache.empty()) detail::SceneCache::store(cache, s.keyframes);
    }
    s.camera = s.keyframes.front().frame.camera;
    // Both ways the frames are what the map decodes (JPEG colour, exact depth).
    for (const KeyframeRecord& r : s.keyframes) {
      auto frame = codec::decode_frame(r.frame);
      if (!frame) throw std::runtime_error(frame.error());
      s.frames.push_back(std::move(*frame));
    }
    return s;
  }();
  return scene;
}

// Test maps: 5 cm voxels (fast), everything else the defaults.
inline MapConfig test_config() {
  MapConfig config;
  config.tree.resolution_m = 0.05;
  return config;
}

// World points of the surfaces keyframe k sees: every step-th pixel with depth.
inline std::vector<Eigen::Vector3d> surface_points(size_t k, int step = 23,
                                                   double max_range = 3.5) {
  const DeskScene& s = desk_scene();
  const RgbdFrame& f = s.frames[k];
  std::vector<Eigen::Vector3d> points;
  for (int v = step / 2; v < f.depth.rows; v += step)
    for (int u = step / 2; u < f.depth.cols; u += step) {
      const uint16_t raw = f.depth.at<uint16_t>(v, u);
      if (raw == 0) continue;
      const Eigen::Vector3d p = s.camera.backproject(u, v, raw / f.depth_units_per_metre);
      if (p.norm() > max_range) continue;
      points.push_back(s.keyframes[k].T_world_cam * p);
    }
  return points;
}

// Fraction of points in the given state.
inline double fraction(const PointsAnswer& answer, Occupancy state) {
  size_t n = 0;
  for (const PointOccupancy& p : answer.points) n += p.state == state;
  return answer.points.empty() ? 0.0 : static_cast<double>(n) / answer.points.size();
}

// What the ground-truth depth of keyframes [0, n) says about a world point:
// seen free (in front of every surface near its pixel in some view, within
// range), hidden (behind the surfaces or out of view in every view), or too
// close to a surface, a depth edge or the edge of the view to tell at the
// map's resolution.
enum class Truth { kFree, kHidden, kAmbiguous };

inline Truth ground_truth(const Eigen::Vector3d& p, size_t n, double resolution, double max_range) {
  const DeskScene& s = desk_scene();
  const double margin = 2.0 * resolution;
  bool free = false;
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d c = s.keyframes[k].T_world_cam.inverse() * p;
    if (c.z() <= 0.05) continue;  // behind the camera
    // Every pixel whose ray may cross the point's voxel.
    const int half = static_cast<int>(std::ceil(2.0 * resolution * s.camera.fx / c.z())) + 1;
    const Eigen::Vector2d px = s.camera.project(c);
    const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
    if (u < -half || v < -half || u >= s.camera.width + half || v >= s.camera.height + half)
      continue;  // out of view
    if (!s.camera.in_image(px)) return Truth::kAmbiguous;
    const cv::Mat& depth = s.frames[k].depth;
    double min_z = 1e9, max_z = 0.0;
    for (int y = std::max(0, v - half); y <= std::min(depth.rows - 1, v + half); ++y)
      for (int x = std::max(0, u - half); x <= std::min(depth.cols - 1, u + half); ++x) {
        const uint16_t raw = depth.at<uint16_t>(y, x);
        if (raw == 0) return Truth::kAmbiguous;
        const double z = raw / s.frames[k].depth_units_per_metre;
        min_z = std::min(min_z, z);
        max_z = std::max(max_z, z);
      }
    if (c.z() > max_z + margin) continue;  // hidden in this view
    if (c.z() < min_z - margin) {
      if (c.norm() < max_range - margin) {
        free = true;
        continue;
      }
      if (c.norm() > max_range + margin) continue;  // out of range
    }
    return Truth::kAmbiguous;
  }
  return free ? Truth::kFree : Truth::kHidden;
}

inline Pose translated(const Pose& pose, const Eigen::Vector3d& shift) {
  Pose out = pose;
  out.translation() += shift;
  return out;
}

// A map with the first n scene keyframes (poses overridable), integrated.
inline std::unique_ptr<OccupancyMap> map_with(size_t n, const MapConfig& config,
                                              const std::vector<Pose>& poses = {}) {
  auto map = std::make_unique<OccupancyMap>(config);
  const DeskScene& s = desk_scene();
  for (size_t k = 0; k < n; ++k) {
    KeyframeRecord record = s.keyframes[k];
    if (k < poses.size()) record.T_world_cam = poses[k];
    const Status st = map->insert_keyframe(record);
    EXPECT_TRUE(st.ok()) << st.error();
  }
  EXPECT_TRUE(map->wait_idle());
  return map;
}

// A hand-made map with known heights, for exact column answers. In voxel
// indices (i, j, k) of 5 cm voxels, voxel (i, j, k) spanning
// [i, i + 1) x [j, j + 1) x [k, k + 1) * 5 cm:
//   floor: occupied k = 0 over i, j in [0, 20) (x, y in [0, 1) m, the top
//          face at 0.05), free k in [1, 4) above it outside the box;
//   box:   occupied i, j in [9, 13), k in [1, 6) on the floor (x, y in
//          [0.45, 0.65), the top face at 0.30), whose 2 x 2 x 2 blocks on
//          even indices OctoMap prunes into coarser leaves;
//   post:  occupied i = j = 12, k in [6, 10) on the box's corner (top 0.50);
//   free:  i in [20, 24), j in [0, 20), k in [0, 4) (x in [1.0, 1.2));
//   everything else unknown.
struct FloorAndBox {
  static constexpr double kResolution = 0.05;
  static constexpr int kFloorEnd = 20;  // floor voxels 0 .. 19
  static constexpr int kBoxBegin = 9, kBoxEnd = 13, kBoxTopEnd = 6;
  static constexpr int kPost = 12, kPostTopEnd = 10;
  static constexpr int kFreeEnd = 24;
};

inline std::unique_ptr<OccupancyMap> floor_and_box_map(MapConfig config = test_config()) {
  using B = FloorAndBox;
  config.tree.resolution_m = B::kResolution;
  octomap::OcTree tree(B::kResolution);
  const auto set = [&](int i, int j, int k, bool occupied) {
    const auto key = [](int v) { return static_cast<octomap::key_type>(32768 + v); };
    tree.updateNode(octomap::OcTreeKey(key(i), key(j), key(k)), occupied);
  };
  const auto in_box = [](int i, int j) {
    return i >= B::kBoxBegin && i < B::kBoxEnd && j >= B::kBoxBegin && j < B::kBoxEnd;
  };
  for (int i = 0; i < B::kFreeEnd; ++i)
    for (int j = 0; j < B::kFloorEnd; ++j) {
      if (i >= B::kFloorEnd) {
        for (int k = 0; k < 4; ++k) set(i, j, k, false);
        continue;
      }
      set(i, j, 0, true);
      const int top = i == B::kPost && j == B::kPost ? B::kPostTopEnd
                      : in_box(i, j)                 ? B::kBoxTopEnd
                                                     : 1;
      for (int k = 1; k < top; ++k) set(i, j, k, true);
      for (int k = top; k < 4; ++k) set(i, j, k, false);
    }
  tree.prune();
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("floor_and_box." + std::to_string(::getpid()) + ".bt"))
                               .string();
  EXPECT_TRUE(tree.writeBinary(path));
  auto map = std::make_unique<OccupancyMap>(config);
  const Status loaded = map->load(path);
  EXPECT_TRUE(loaded.ok()) << loaded.error();
  std::filesystem::remove(path);
  return map;
}

}  // namespace rgbd::map::test

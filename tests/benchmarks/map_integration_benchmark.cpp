// Cost of the map core on real fr1 depth, per resolution (run by hand):
//   clouds   : decoding a keyframe record and back-projecting it (make_keyframe_cloud)
//   octomap  : OctoMap's own OcTree::insertPointCloud on the same world clouds
//              (the STACK.md budget), on the first few keyframes
//   integrate: OccupancyMap, keyframes submitted at once; ms per keyframe until it
//              is published (ray casting + the first tree), and worker time per
//              keyframe including the second tree
//   reintegrate: a graph that moves every keyframe (a loop closure): time from the
//              graph's evaluation to the swap
//   memory   : the published tree, the kept clouds, and all the map holds (two
//              trees and the clouds)
// Usage: map_integration_benchmark [--dataset DIR] [--keyframes N] [--every K]
//                                  [--resolutions 0.05,0.02,0.01] [--config FILE]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <octomap/OcTree.h>
#include <CLI/CLI.hpp>

#include "common/codecs/encoded_frame.hpp"
#include "common/logging.hpp"
#include "common/slam_records.hpp"
#include "common/sources/tum_folder_source.hpp"
#include "common/tum_io.hpp"
#include "map_server/core/occupancy_map.hpp"

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Nearest ground-truth pose (100 Hz) to a stamp.
const rgbd::StampedPose* nearest(const rgbd::Trajectory& gt, int64_t stamp_ns) {
  const rgbd::StampedPose* best = nullptr;
  for (const auto& p : gt)
    if (!best || std::llabs(p.stamp_ns - stamp_ns) < std::llabs(best->stamp_ns - stamp_ns))
      best = &p;
  return best && std::llabs(best->stamp_ns - stamp_ns) < 20'000'000 ? best : nullptr;
}

std::string rss_mb() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmRSS:", 0) == 0) return line.substr(6);
  return "?";
}

}  // namespace

int main(int argc, char** argv) {
  std::string dataset = std::string(RGBD_SOURCE_DIR) + "/../shared/data/rgbd_dataset_freiburg1_xyz";
  std::string config_path = std::string(RGBD_SOURCE_DIR) + "/deploy/config/map_server.yaml";
  size_t keyframes = 25;
  size_t every = 8;
  size_t octomap_keyframes = 3;
  std::vector<double> resolutions{0.05, 0.02, 0.01};
  CLI::App app{"Keyframe integration and re-integration cost of the map core on TUM depth."};
  app.add_option("--dataset", dataset, "TUM RGB-D folder")->capture_default_str();
  app.add_option("--config", config_path, "map configuration")->capture_default_str();
  app.add_option("--keyframes", keyframes, "keyframes to integrate")->capture_default_str();
  app.add_option("--every", every, "one keyframe every this many frames")->capture_default_str();
  app.add_option("--octomap-keyframes", octomap_keyframes,
                 "keyframes for OctoMap's insertPointCloud baseline")
      ->capture_default_str();
  app.add_option("--resolutions", resolutions, "voxel sizes (m)")->delimiter(',');
  CLI11_PARSE(app, argc, argv);
  rgbd::set_log_level("warn");

  auto base_config = rgbd::map::MapConfig::load(config_path);
  if (!base_config) {
    std::fprintf(stderr, "benchmark: %s\n", base_config.error().c_str());
    return 2;
  }
  auto source = rgbd::TumFolderSource::open(dataset);
  if (!source) {
    std::fprintf(stderr, "benchmark: %s\n", source.error().c_str());
    return 2;
  }
  auto gt = rgbd::read_trajectory(dataset + "/groundtruth.txt");
  if (!gt) {
    std::fprintf(stderr, "benchmark: %s\n", gt.error().c_str());
    return 2;
  }
  const rgbd::CameraIntrinsics camera = (*source)->camera();

  // Keyframe records as the SLAM server publishes them: the agent's codecs,
  // ground-truth poses.
  std::vector<rgbd::KeyframeRecord> records;
  for (size_t i = 0; records.size() < keyframes; ++i) {
    rgbd::SourceItem item = (*source)->next();
    if (item.kind == rgbd::SourceItem::Kind::kEnd) break;
    if (item.kind != rgbd::SourceItem::Kind::kFrame || i % every != 0) continue;
    const rgbd::StampedPose* pose = nearest(*gt, item.frame.stamp_ns);
    if (!pose) continue;
    auto encoded =
        rgbd::codec::encode_frame(item.frame, camera, rgbd::codec::FrameEncoding{}, "fr1");
    if (!encoded) continue;
    rgbd::KeyframeRecord r;
    r.id = static_cast<int64_t>(records.size() + 1);
    r.T_world_cam = pose->T_world_cam;
    r.frame = std::move(*encoded);
    records.push_back(std::move(r));
  }
  if (records.empty()) {
    std::fprintf(stderr, "benchmark: no frames with ground truth in %s\n", dataset.c_str());
    return 2;
  }
  const auto& sensor = base_config->sensor;
  std::printf(
      "dataset %s: %zu keyframes (every %zu-th frame), %dx%d, pixel_step %d, "
      "max range %.1f m, discretize %s, undistort %s\n",
      dataset.c_str(), records.size(), every, camera.width, camera.height, sensor.pixel_step,
      sensor.max_range_m, base_config->tree.discretize ? "on" : "off",
      sensor.undistort ? "on" : "off");

  // Clouds (independent of the resolution).
  std::vector<rgbd::map::KeyframeCloud> clouds;
  const auto cloud_start = Clock::now();
  size_t points = 0;
  for (const auto& r : records) {
    auto cloud = rgbd::map::make_keyframe_cloud(r.frame, sensor);
    if (!cloud) {
      std::fprintf(stderr, "benchmark: %s\n", cloud.error().c_str());
      return 2;
    }
    points += cloud->points.size();
    clouds.push_back(std::move(*cloud));
  }
  std::printf("clouds: %.1f ms per keyframe (decode + back-project), %.0f points per keyframe\n\n",
              ms_since(cloud_start) / records.size(), static_cast<double>(points) / records.size());

  std::printf("%-6s %13s %13s %13s %14s %11s %10s %9s %10s %9s\n", "res m", "octomap ms/kf",
              "publish ms/kf", "worker ms/kf", "reintegr. ms", "reint/kf ms", "nodes", "tree MB",
              "clouds MB", "total MB");
  for (double res : resolutions) {
    rgbd::map::MapConfig config = *base_config;
    config.tree.resolution_m = res;

    // OctoMap's own insertion of the same clouds, as the reference cost.
    double octomap_ms = 0.0;
    const size_t nref = std::min(octomap_keyframes, records.size());
    {
      octomap::OcTree tree(res);
      for (size_t k = 0; k < nref; ++k) {
        octomap::Pointcloud world;
        for (const auto& p : clouds[k].points) {
          const Eigen::Vector3d w = records[k].T_world_cam * p.cast<double>();
          world.push_back(static_cast<float>(w.x()), static_cast<float>(w.y()),
                          static_cast<float>(w.z()));
        }
        const Eigen::Vector3d o = records[k].T_world_cam.translation();
        const auto start = Clock::now();
        tree.insertPointCloud(world,
                              octomap::point3d(static_cast<float>(o.x()), static_cast<float>(o.y()),
                                               static_cast<float>(o.z())),
                              sensor.max_range_m, false, config.tree.discretize);
        octomap_ms += ms_since(start);
      }
    }

    rgbd::map::OccupancyMap map(config);
    const auto start = Clock::now();
    for (size_t k = 0; k < records.size(); ++k) {
      const rgbd::Status s = map.insert_keyframe(records[k].id, clouds[k], records[k].T_world_cam);
      if (!s) {
        std::fprintf(stderr, "benchmark: %s\n", s.error().c_str());
        return 2;
      }
    }
    map.wait_idle(3600.0);
    const double worker_ms = ms_since(start) / records.size();
    const rgbd::map::MapStats integrated = map.stats();

    // A loop closure: every keyframe moves by 3 cm and 1.5 degrees.
    rgbd::GraphRecord graph;
    graph.version = 1;
    for (const auto& r : records) {
      rgbd::Pose moved = r.T_world_cam;
      moved.translation() += Eigen::Vector3d(0.03, 0.0, 0.0);
      moved.linear() = Eigen::AngleAxisd(1.5 * 3.14159265358979 / 180.0, Eigen::Vector3d::UnitZ()) *
                       moved.linear();
      graph.keyframes.push_back({r.id, r.frame.stamp_ns, moved});
    }
    if (const rgbd::Status applied = map.apply_graph(graph); !applied) {
      std::fprintf(stderr, "map_integration_benchmark: graph refused: %s\n",
                   applied.error().c_str());
      return 1;
    }
    map.wait_idle(3600.0);
    const rgbd::map::MapStats after = map.stats();
    std::printf("%-6.2f %13.1f %13.1f %13.1f %14.0f %11.1f %10zu %9.1f %10.1f %9.1f\n", res,
                octomap_ms / nref, integrated.mean_integration_ms, worker_ms,
                after.last_reintegration_ms, after.last_reintegration_ms / records.size(),
                after.tree_nodes, after.tree_memory_bytes / 1e6, after.cloud_memory_bytes / 1e6,
                after.total_memory_bytes / 1e6);
    std::fflush(stdout);
  }
  std::printf("\nprocess RSS at the end: %s\n", rss_mb().c_str());
  return 0;
}

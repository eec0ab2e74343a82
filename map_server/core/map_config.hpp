#pragma once

#include <cstddef>
#include <string>

#include <yaml-cpp/yaml.h>

#include "common/result.hpp"

namespace rgbd::map {

// Every setting of the map core. The defaults are octomap_server's sensor
// model with the budget of STACK.md (5 cm, discretized rays, every second
// pixel); deploy/config/map_server.yaml is this struct written out.
struct MapConfig {
  // The name of the world frame every answer says it is in
  // (rgbd::*Answer::frame_id): the frame of the keyframe poses. Not empty.
  std::string frame_id = "map";

  struct Tree {
    double resolution_m = 0.05;  // voxel edge, 0.01 .. 1
    // Ray-cast once per endpoint voxel instead of once per pixel
    // (computeDiscreteUpdate): 2-4x faster, endpoints snap to voxel centres.
    bool discretize = true;
  } tree;

  // How a keyframe's depth becomes a point cloud (KeyframeCloud).
  struct Sensor {
    int pixel_step = 2;        // every n-th pixel in both directions, 1 .. 16
    double min_range_m = 0.1;  // nearer points are dropped (sensor minimum)
    double max_range_m = 4.0;  // farther endpoints are not marked occupied
    // Points beyond max_range_m still clear the free space along their ray up
    // to max_range_m (octomap_server's behaviour); false drops them.
    bool clear_beyond_max_range = true;
    bool undistort = true;  // rays through the camera model's undistorted pixels
    bool color = false;     // also keep each point's colour (the map itself stores none)
  } sensor;

  // Occupancy update per observation, as probabilities (octomap_server's defaults).
  struct SensorModel {
    double prob_hit = 0.7;
    double prob_miss = 0.4;
    double clamping_min = 0.12;
    double clamping_max = 0.97;
    double occupancy_threshold = 0.5;  // above: occupied, below: free
  } sensor_model;

  // A graph update re-integrates only when a keyframe's optimized pose moved
  // this much from the pose its cloud was integrated with.
  struct Reintegration {
    double translation_m = 0.02;
    double rotation_deg = 1.0;
  } reintegration;

  // Bounds on one request, so that no query can stall the server or blow up
  // a reply.
  struct Limits {
    size_t max_points = 100000;         // points per occupancy query
    double max_ray_range_m = 20.0;      // ray-cast length
    double max_region_extent_m = 50.0;  // box / elevation-grid edge
    size_t max_box_centres = 100000;    // occupied voxel centres in a box reply
    size_t max_grid_cells = 1000000;    // elevation-grid cells
  } limits;

  // The map's integration worker.
  struct Worker {
    // Keyframes that may wait for integration (each holds its packed cloud,
    // about 0.5 MB at pixel_step 2). A keyframe submitted to a full queue
    // waits for room (counted in MapStats::queue_full_waits); graphs are
    // coalesced and never wait.
    size_t queue_capacity = 64;  // 1 .. 100000
  } worker;

  // Periodic save by the map's worker; off unless both are set.
  // Every autosave also writes path + ".state" for map_server --resume.
  struct Autosave {
    std::string path;       // .bt (occupancy only) or .ot (log-odds); "" = off
    double period_s = 0.0;  // 0 = off
    // After a resume, how long a graph waits for the restored keyframes'
    // clouds to come back before re-integrating without the missing ones.
    double resume_wait_s = 30.0;
  } autosave;

  // map/updates: the occupied leaves for viewers, as deltas with a periodic
  // snapshot (MapNode). The writer keeps 2 * snapshot_every publications for
  // late joiners, so that its history always holds a snapshot and every delta
  // after it.
  struct Updates {
    double period_s = 0.5;    // publish at most this often (when the map changed); 0 = off
    int snapshot_every = 16;  // every n-th publication is a snapshot, 1 .. 1024
  } updates;

  // Reads a YAML file (empty path: defaults), validates ranges and rejects
  // unknown keys; every problem is listed in the error.
  static Result<MapConfig> load(const std::string& path);
  static Result<MapConfig> from_yaml(const YAML::Node& root);
  // The effective configuration as YAML, for the start-up log and the test
  // that keeps the shipped file equal to the defaults.
  std::string to_yaml() const;
};

}  // namespace rgbd::map

#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/result.hpp"

namespace rgbd::planner {

// What a motion planner asks the map server, over DDS request/reply, without
// seeing DDS: each call sends one request with a fresh correlation id and
// waits for its reply up to the timeout. Every answer carries the map and
// graph versions it reflects. Thread-safe: several planner threads may share
// one client.

enum class Occupancy { kUnknown, kFree, kOccupied };
const char* to_string(Occupancy occupancy);

struct Versions {
  uint64_t map = 0;
  uint64_t graph = 0;
  double resolution = 0.0;
};

struct PointOccupancy {
  Occupancy state = Occupancy::kUnknown;
  float probability = 0.5f;
};
struct PointsAnswer {
  Versions versions;
  std::vector<PointOccupancy> points;  // in request order
};

struct RayAnswer {
  Versions versions;
  // kOccupied: hit at `end`; kFree: nothing within range; kUnknown: the ray
  // ran into unknown space at `end`.
  Occupancy result = Occupancy::kUnknown;
  Eigen::Vector3d end = Eigen::Vector3d::Zero();
  double distance = 0.0;
};

struct BoxAnswer {
  Versions versions;
  uint64_t occupied = 0;
  uint64_t free = 0;
  uint64_t unknown = 0;
  std::vector<Eigen::Vector3d> occupied_centres;  // when asked for
  bool truncated = false;                         // more centres than the cap
};

// Max occupied height per x-y cell, for foothold planning.
struct ElevationAnswer {
  Versions versions;
  uint32_t cols = 0;
  uint32_t rows = 0;
  double origin_x = 0.0;  // centre of cell (0, 0)
  double origin_y = 0.0;
  double cell_size = 0.0;
  std::vector<float> height;     // row-major, x fastest; NaN: nothing occupied known
  std::vector<uint8_t> unknown;  // 1: the whole column is unknown
  float at(uint32_t col, uint32_t row) const { return height[row * cols + col]; }
};

struct StatsAnswer {
  Versions versions;
  uint64_t keyframes = 0;
  uint64_t nodes = 0;
  uint64_t memory_bytes = 0;
  uint64_t reintegrations = 0;
};

struct ClientOptions {
  std::string dds_xml;  // deploy/dds/*.xml
  std::string dds_profile = "rgbd_one_host";
  uint32_t domain = 0;
  std::string client_id;  // "" = host name + pid
  std::chrono::milliseconds timeout{2000};
};

struct ClientCounters {
  uint64_t requests = 0;
  uint64_t replies = 0;
  uint64_t timeouts = 0;
  uint64_t errors = 0;         // replies with ok == false
  uint64_t stray_replies = 0;  // for this client, but nobody waits (late or unknown id)
  uint64_t mismatched = 0;     // reply of another query type than its request id asked
};

class PlannerClient {
 public:
  static Result<std::unique_ptr<PlannerClient>> connect(const ClientOptions& options);
  ~PlannerClient();
  PlannerClient(const PlannerClient&) = delete;
  PlannerClient& operator=(const PlannerClient&) = delete;

  // Waits until a map server matched both topics; false on timeout.
  bool wait_for_server(std::chrono::milliseconds timeout);

  Result<PointsAnswer> occupancy(const std::vector<Eigen::Vector3d>& points);
  // max_range <= 0: the server's limit.
  Result<RayAnswer> cast_ray(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                             double max_range = 0.0);
  // max_centres 0: the server's cap.
  Result<BoxAnswer> box(const Eigen::Vector3d& min, const Eigen::Vector3d& max,
                        bool with_centres = false, uint32_t max_centres = 0);
  // Over [min.x, max.x] x [min.y, max.y]; occupied voxels with z in [min.z, max.z].
  Result<ElevationAnswer> elevation(const Eigen::Vector3d& min, const Eigen::Vector3d& max,
                                    double cell_size);
  // The whole map as OctoMap binary (.bt contents).
  Result<std::string> full_map();
  Result<StatsAnswer> stats();
  // Makes the server write its map (.bt or .ot by extension) at `path` on its
  // disk; returns the path written.
  Result<std::string> save(const std::string& path);

  const std::string& client_id() const;
  ClientCounters counters() const;
  void set_timeout(std::chrono::milliseconds timeout);

 private:
  PlannerClient();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgbd::planner

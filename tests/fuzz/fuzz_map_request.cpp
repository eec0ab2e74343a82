// libFuzzer target for a planner request as it comes off the wire: the CDR
// bytes of an rgbd_msg::MapRequest sample, deserialized by its PubSubType and
// answered by map::answer_request (the map service's handler) from a small
// real OccupancyMap built once: two synthetic keyframes (a wall, a floor and
// a box) at 5 cm, the service's default limits. SAVE requests may write into
// a private temporary folder, emptied after each one.
//
// Properties: nothing crashes, throws or hangs; the reply carries the
// request's correlation ids and type; a refusal has a reason; answers are
// consistent with the request (one point per point, a grid of cols x rows
// whose columns' bottoms and counts agree with their tops, a step that is
// its two cells' difference, centres within the cap, a saved file inside the
// map dir); every reply serializes for the reply writer.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>

#include <Eigen/Geometry>

#include "map_server/core/keyframe_cloud.hpp"
#include "map_server/core/map_config.hpp"
#include "map_server/core/occupancy_map.hpp"
#include "map_server/dds/map_service.hpp"
#include "rgbd_msg/rgbd_mapPubSubTypes.h"
#include "tests/fuzz/fuzz_cdr.hpp"

namespace {

namespace fs = std::filesystem;
using rgbd::map::KeyframeCloud;
using rgbd::map::MapConfig;
using rgbd::map::OccupancyMap;

// A wall 2 m ahead, a floor 1 m below the camera and a box between them,
// in the camera frame (x right, y down, z forward).
KeyframeCloud scene_cloud() {
  KeyframeCloud cloud;
  for (double x = -1.0; x <= 1.0; x += 0.04) {
    for (double y = -0.8; y <= 1.0; y += 0.04) cloud.points.emplace_back(x, y, 2.0);
    for (double z = 0.3; z <= 2.0; z += 0.04) cloud.points.emplace_back(x, 1.0, z);
  }
  for (double x = -0.2; x <= 0.2; x += 0.02)
    for (double y = 0.6; y <= 1.0; y += 0.02) cloud.points.emplace_back(x, y, 1.2);
  return cloud;
}

struct Fixture {
  std::unique_ptr<OccupancyMap> map;
  rgbd::map::SaveRules save_rules;
};

Fixture& fixture() {
  static Fixture f = [] {
    Fixture out;
    MapConfig config;
    config.tree.resolution_m = 0.05;
    out.map = std::make_unique<OccupancyMap>(config);
    const KeyframeCloud cloud = scene_cloud();
    rgbd::Pose second = rgbd::Pose::Identity();
    second.translate(Eigen::Vector3d(0.3, 0.0, 0.1));
    second.rotate(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()));
    for (const auto& [id, pose] : {std::pair<int64_t, rgbd::Pose>{1, rgbd::Pose::Identity()},
                                   std::pair<int64_t, rgbd::Pose>{2, second}}) {
      const rgbd::Status s = out.map->insert_keyframe(id, cloud, pose);
      RGBD_FUZZ_CHECK(s.ok(), s.error());
    }
    RGBD_FUZZ_CHECK(out.map->wait_idle(), "map integration timed out");
    char dir_template[] = "/tmp/fuzz_map_request.XXXXXX";
    const char* dir = ::mkdtemp(dir_template);
    RGBD_FUZZ_CHECK(dir != nullptr, "mkdtemp");
    out.save_rules.map_dir = dir;
    return out;
  }();
  return f;
}

void empty_dir(const std::string& dir) {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) fs::remove_all(entry.path(), ec);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fixture();
  std::atexit([] {
    std::error_code ec;
    fs::remove_all(fixture().save_rules.map_dir, ec);
  });
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  rgbd_msg::MapRequest request;
  if (!rgbd::fuzz::deserialize<rgbd_msg::MapRequestPubSubType>(data, size, &request)) return 0;
  Fixture& f = fixture();
  rgbd::map::ServiceCounters counters;
  const rgbd_msg::MapReply reply =
      rgbd::map::answer_request(*f.map, request, f.save_rules, &counters);

  RGBD_FUZZ_CHECK(reply.client_id() == request.client_id(), "client id");
  RGBD_FUZZ_CHECK(reply.request_id() == request.request_id(), "request id");
  RGBD_FUZZ_CHECK(reply.type() == request.type(), "type");
  RGBD_FUZZ_CHECK(counters.requests == 1, "requests counter");
  RGBD_FUZZ_CHECK(reply.ok() == (counters.answered == 1) && reply.ok() == counters.refused.empty(),
                  "answered/refused counters");
  if (!reply.ok()) {
    RGBD_FUZZ_CHECK(!reply.error().empty(), "a refusal without a reason");
  } else {
    switch (request.type()) {
      case rgbd_msg::MAP_QUERY_POINTS:
        RGBD_FUZZ_CHECK(reply.points().size() == request.points().size(), "one answer per point");
        break;
      case rgbd_msg::MAP_QUERY_ELEVATION: {
        const size_t cells = size_t{reply.grid_cols()} * reply.grid_rows();
        RGBD_FUZZ_CHECK(
            cells > 0 && cells <= f.map->config().limits.max_grid_cells,
            std::to_string(reply.grid_cols()) + "x" + std::to_string(reply.grid_rows()));
        RGBD_FUZZ_CHECK(
            reply.elevation().size() == cells && reply.unknown_cells().size() == cells &&
                reply.elevation_bottom().size() == cells &&
                reply.occupied_voxels().size() == cells && reply.top_support().size() == cells,
            "grid arrays");
        for (size_t i = 0; i < cells; ++i) {
          const bool occupied = !std::isnan(reply.elevation()[i]);
          RGBD_FUZZ_CHECK(occupied != std::isnan(reply.elevation_bottom()[i]),
                          "bottom of a column");
          RGBD_FUZZ_CHECK(!occupied || reply.elevation_bottom()[i] < reply.elevation()[i],
                          "bottom above top");
          RGBD_FUZZ_CHECK(occupied == (reply.occupied_voxels()[i] > 0), "voxels of a column");
          RGBD_FUZZ_CHECK(occupied == (reply.top_support()[i] > 0) &&
                              reply.top_support()[i] <= reply.occupied_voxels()[i],
                          "top support of a column");
        }
        break;
      }
      case rgbd_msg::MAP_QUERY_STEP_HEIGHT: {
        RGBD_FUZZ_CHECK(reply.step_found() == (reply.step_pairs() > 0), "step without pairs");
        const double step = reply.step_height();
        RGBD_FUZZ_CHECK(std::isfinite(step) && step >= 0.0, std::to_string(step));
        RGBD_FUZZ_CHECK(step == reply.step_high().z() - reply.step_low().z(), "step of its cells");
        break;
      }
      case rgbd_msg::MAP_QUERY_BOX:
        RGBD_FUZZ_CHECK(reply.voxels().size() <= f.map->config().limits.max_box_centres,
                        "centres over the cap");
        RGBD_FUZZ_CHECK(request.include_voxels() || reply.voxels().empty(), "unasked centres");
        break;
      case rgbd_msg::MAP_QUERY_SAVE: {
        const fs::path saved(reply.saved_path());
        RGBD_FUZZ_CHECK(saved.parent_path() == fs::path(f.save_rules.map_dir), reply.saved_path());
        RGBD_FUZZ_CHECK(fs::is_regular_file(saved), reply.saved_path());
        break;
      }
      default:
        break;
    }
  }
  if (request.type() == rgbd_msg::MAP_QUERY_SAVE) empty_dir(f.save_rules.map_dir);
  rgbd::fuzz::serialize<rgbd_msg::MapReplyPubSubType>(reply);
  return 0;
}

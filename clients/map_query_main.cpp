// map_query: asks the map server one question over DDS (through the planner
// client library) and prints the answer, e.g.
//   map_query point 1.0 0.2 0.5
//   map_query elevation -1 -1 1 1 0.05
//   map_query step -1 -1 1 1 0.05
//   map_query save /tmp/map.bt
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "clients/planner/planner_client.hpp"

namespace {

using rgbd::planner::PlannerClient;

template <typename Answer>
void print_versions(const Answer& a) {
  std::printf("map version %llu, graph version %llu, resolution %.3f m, frame %s\n",
              static_cast<unsigned long long>(a.version.map_version),
              static_cast<unsigned long long>(a.version.graph_version), a.resolution_m,
              a.frame_id.c_str());
}

template <typename T>
bool check(const rgbd::Result<T>& r) {
  if (r) return true;
  std::fprintf(stderr, "map_query: %s\n", r.error().c_str());
  return false;
}

// MINX MINY MAXX MAXY CELL_SIZE and the z range: the region of a column query
// (elevation, step height).
void set_region(const std::vector<double>& args, double zmin, double zmax,
                rgbd::ElevationQuery& q) {
  q.min_xy = {args[0], args[1]};
  q.max_xy = {args[2], args[3]};
  q.z_min = zmin;
  q.z_max = zmax;
  q.cell_size_m = args[4];
}

}  // namespace

int main(int argc, char** argv) {
  rgbd::planner::ClientOptions options;
  options.dds_xml = RGBD_DEFAULT_DDS_XML;
  int64_t timeout_ms = 5000;
  double wait_s = 10.0;
  CLI::App app{
      "map_query: occupancy questions to the map server over DDS. Every answer first says the "
      "map and graph versions it reflects, the map's resolution and the world frame (frame_id) "
      "its coordinates and heights are in"};
  app.add_option("--domain", options.domain, "DDS domain id")->capture_default_str();
  app.add_option("--dds-xml", options.dds_xml, "Fast DDS XML profiles")->capture_default_str();
  app.add_option("--dds-profile", options.dds_profile, "participant profile")
      ->capture_default_str();
  app.add_option("--timeout-ms", timeout_ms, "reply timeout")->capture_default_str();
  app.add_option("--wait", wait_s, "seconds to wait for a map server to appear")
      ->capture_default_str();
  app.require_subcommand(1);

  std::vector<double> point_args;
  auto* point = app.add_subcommand("point", "occupancy of points: X Y Z [X Y Z ...]");
  point->add_option("xyz", point_args, "coordinates, metres")->required();

  std::vector<double> ray_args;
  double max_range = 0.0;
  auto* ray = app.add_subcommand("ray", "first occupied voxel: OX OY OZ DX DY DZ");
  ray->add_option("origin_direction", ray_args, "origin and direction")->required()->expected(6);
  ray->add_option("--max-range", max_range, "metres (0: the server's limit)");
  bool ignore_unknown = false;
  ray->add_flag("--ignore-unknown", ignore_unknown, "pass unknown voxels like free ones");

  std::vector<double> box_args;
  bool with_voxels = false;
  uint32_t max_voxels = 0;
  auto* box = app.add_subcommand("box", "voxel counts in a box: MINX MINY MINZ MAXX MAXY MAXZ");
  box->add_option("corners", box_args, "min and max corner")->required()->expected(6);
  box->add_flag("--voxels", with_voxels, "also print the occupied voxel centres");
  box->add_option("--max-voxels", max_voxels, "cap on centres (0: the server's)");

  std::vector<double> elevation_args;
  double zmin = -10.0, zmax = 10.0;
  auto* elevation = app.add_subcommand(
      "elevation",
      "2.5-D height grid: MINX MINY MAXX MAXY CELL_SIZE. Prints the grid of top_z (the top face "
      "of the highest occupied voxel per cell), then one line per occupied cell: its centre, "
      "top_z, bottom_z (the bottom face of the lowest occupied voxel), occupied_voxels (at the "
      "map's resolution) and top_support (those in the top layer: a flat cell supports with all "
      "its voxel columns, a table edge with a few)");
  elevation->add_option("region", elevation_args, "x-y region and cell size")
      ->required()
      ->expected(5);
  elevation->add_option("--zmin", zmin, "lowest height considered")->capture_default_str();
  elevation->add_option("--zmax", zmax, "highest height considered")->capture_default_str();

  std::vector<double> step_args;
  auto* step = app.add_subcommand(
      "step",
      "largest step: MINX MINY MAXX MAXY CELL_SIZE. On the elevation grid of that region, the "
      "largest top_z difference between two 4-neighbouring occupied cells (unknown and free "
      "cells are skipped), the two cells' centres and tops, and how many pairs were compared");
  step->alias("step-height");
  step->add_option("region", step_args, "x-y region and cell size")->required()->expected(5);
  step->add_option("--zmin", zmin, "lowest height considered")->capture_default_str();
  step->add_option("--zmax", zmax, "highest height considered")->capture_default_str();

  std::string save_path;
  auto* save = app.add_subcommand("save", "make the server write its map (.bt or .ot) to FILE");
  save->add_option("file", save_path, "path on the server's machine")->required();

  std::string get_path;
  auto* get = app.add_subcommand("get", "download the whole map as OctoMap binary into FILE");
  get->add_option("file", get_path, "local .bt file")->required();
  bool log_odds = false;
  get->add_flag("--log-odds", log_odds, "download the .ot file (log-odds per voxel) instead");

  auto* stats = app.add_subcommand("stats", "map size, versions and counters");
  CLI11_PARSE(app, argc, argv);

  if (point->parsed() && point_args.size() % 3 != 0) {
    std::fprintf(stderr, "map_query: point needs X Y Z triples\n");
    return 2;
  }
  options.timeout = std::chrono::milliseconds(timeout_ms);
  auto client = PlannerClient::connect(options);
  if (!check(client)) return 1;
  if (!(*client)->wait_for_server(std::chrono::milliseconds(static_cast<int64_t>(wait_s * 1000)))) {
    std::fprintf(stderr, "map_query: no map server on domain %u within %.0f s\n", options.domain,
                 wait_s);
    return 1;
  }
  const PlannerClient& c = **client;

  if (point->parsed()) {
    rgbd::PointsQuery q;
    std::vector<Eigen::Vector3d>& points = q.points;
    for (size_t i = 0; i + 2 < point_args.size(); i += 3)
      points.emplace_back(point_args[i], point_args[i + 1], point_args[i + 2]);
    auto r = c.query_points(q);
    if (!check(r)) return 1;
    print_versions(*r);
    for (size_t i = 0; i < points.size(); ++i) {
      std::printf("%.3f %.3f %.3f: %s (p = %.3f)\n", points[i].x(), points[i].y(), points[i].z(),
                  rgbd::to_string(r->points[i].state), r->points[i].probability);
    }
  } else if (ray->parsed()) {
    rgbd::RayQuery q;
    q.origin = {ray_args[0], ray_args[1], ray_args[2]};
    q.direction = {ray_args[3], ray_args[4], ray_args[5]};
    q.max_range_m = max_range;
    q.ignore_unknown = ignore_unknown;
    auto r = c.cast_ray(q);
    if (!check(r)) return 1;
    print_versions(*r);
    std::printf("%s at %.3f %.3f %.3f, distance %.3f m\n",
                r->outcome == rgbd::RayOutcome::kHit     ? "hit"
                : r->outcome == rgbd::RayOutcome::kNoHit ? "no hit (free) up to"
                                                         : "unknown space",
                r->end.x(), r->end.y(), r->end.z(), r->distance_m);
  } else if (box->parsed()) {
    rgbd::BoxQuery q;
    q.min = {box_args[0], box_args[1], box_args[2]};
    q.max = {box_args[3], box_args[4], box_args[5]};
    q.want_occupied_centres = with_voxels;
    q.max_centres = max_voxels;
    auto r = c.query_box(q);
    if (!check(r)) return 1;
    print_versions(*r);
    std::printf("occupied %llu, free %llu, unknown %llu voxels\n",
                static_cast<unsigned long long>(r->occupied),
                static_cast<unsigned long long>(r->free),
                static_cast<unsigned long long>(r->unknown));
    for (const auto& v : r->occupied_centres) std::printf("%.3f %.3f %.3f\n", v.x(), v.y(), v.z());
    if (r->centres_truncated) std::printf("(centres truncated at the cap)\n");
  } else if (elevation->parsed()) {
    rgbd::ElevationQuery q;
    set_region(elevation_args, zmin, zmax, q);
    auto r = c.elevation_grid(q);
    if (!check(r)) return 1;
    print_versions(*r);
    // origin_xy is the centre of cell (0, 0).
    std::printf(
        "%d x %d cells of %.3f m, cell (0,0) at %.3f %.3f; rows from min y, '?' unknown, "
        "'.' no occupied voxel\n",
        r->cols, r->rows, r->cell_size_m, r->origin_xy.x(), r->origin_xy.y());
    for (int row = 0; row < r->rows; ++row) {
      for (int col = 0; col < r->cols; ++col) {
        const rgbd::ElevationCell& cell = r->at(col, row);
        if (cell.state == rgbd::Occupancy::kUnknown) {
          std::printf("      ?");
        } else if (cell.state == rgbd::Occupancy::kFree) {
          std::printf("      .");
        } else {
          std::printf(" %6.3f", cell.top_z);
        }
      }
      std::printf("\n");
    }
    // The columns under the heights, for a foothold planner's checks.
    std::printf("occupied columns: col row x y top_z bottom_z occupied_voxels top_support\n");
    for (int row = 0; row < r->rows; ++row) {
      for (int col = 0; col < r->cols; ++col) {
        const rgbd::ElevationCell& cell = r->at(col, row);
        if (cell.state != rgbd::Occupancy::kOccupied) continue;
        const Eigen::Vector2d centre = r->origin_xy + r->cell_size_m * Eigen::Vector2d(col, row);
        std::printf("%d %d %.3f %.3f %.3f %.3f %u %u\n", col, row, centre.x(), centre.y(),
                    cell.top_z, cell.bottom_z, cell.occupied_voxels, cell.top_support);
      }
    }
  } else if (step->parsed()) {
    rgbd::StepHeightQuery q;
    set_region(step_args, zmin, zmax, q);
    auto r = c.step_height(q);
    if (!check(r)) return 1;
    print_versions(*r);
    if (!r->found) {
      std::printf("no two neighbouring occupied cells: nothing compared\n");
    } else {
      std::printf("largest step %.3f m: from %.3f %.3f (top %.3f) to %.3f %.3f (top %.3f)\n",
                  r->step_m, r->low.x(), r->low.y(), r->low.z(), r->high.x(), r->high.y(),
                  r->high.z());
    }
    std::printf("%llu pairs of neighbouring occupied cells compared\n",
                static_cast<unsigned long long>(r->pairs_compared));
  } else if (save->parsed()) {
    auto r = c.save(save_path);
    if (!check(r)) return 1;
    std::printf("saved %s\n", r->c_str());
  } else if (get->parsed()) {
    auto r = c.map_bytes(log_odds ? rgbd::MapFormat::kFull : rgbd::MapFormat::kBinary);
    if (!check(r)) return 1;
    std::ofstream out(get_path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(r->bytes.data()),
              static_cast<std::streamsize>(r->bytes.size()));
    if (!out) {
      std::fprintf(stderr, "map_query: cannot write %s\n", get_path.c_str());
      return 1;
    }
    std::printf("%zu bytes written to %s\n", r->bytes.size(), get_path.c_str());
  } else if (stats->parsed()) {
    auto r = c.summary();
    if (!check(r)) return 1;
    print_versions(*r);
    std::printf("keyframes %llu, nodes %llu, memory %.1f MB, re-integrations %llu\n",
                static_cast<unsigned long long>(r->keyframes),
                static_cast<unsigned long long>(r->tree_nodes), r->memory_bytes / 1e6,
                static_cast<unsigned long long>(r->reintegrations));
  }
  // What this client put on the wire, to compare with the server's count.
  const rgbd::planner::ClientCounters sent = c.counters();
  std::fprintf(stderr, "map_query: sent %llu request(s) and %llu readiness probe(s)\n",
               static_cast<unsigned long long>(sent.requests),
               static_cast<unsigned long long>(sent.probes));
  return 0;
}

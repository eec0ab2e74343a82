#include "map_server/core/map_config.hpp"

#include <cmath>

#include "common/config.hpp"

namespace rgbd::map {

namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

bool in_open(double v, double lo, double hi) {
  return std::isfinite(v) && v > lo && v < hi;
}

}  // namespace

// The sections' field lists and checks, in this namespace (not an anonymous
// one) so that common/config.hpp's section reader and emitter find them.

// One field list per section serves reading (ConfigReader) and writing
// (FieldEmitter), so the two cannot drift apart.
template <typename V>
static void fields(V& v, MapConfig::Tree& c) {
  v.field("resolution_m", c.resolution_m);
  v.field("discretize", c.discretize);
}

static void check(ConfigReader& r, const MapConfig::Tree& c) {
  r.require(std::isfinite(c.resolution_m) && c.resolution_m >= 0.01 && c.resolution_m <= 1.0,
            "resolution_m", "in [0.01, 1]");
}

template <typename V>
static void fields(V& v, MapConfig::Sensor& c) {
  v.field("pixel_step", c.pixel_step);
  v.field("min_range_m", c.min_range_m);
  v.field("max_range_m", c.max_range_m);
  v.field("clear_beyond_max_range", c.clear_beyond_max_range);
  v.field("undistort", c.undistort);
  v.field("color", c.color);
}

static void check(ConfigReader& r, const MapConfig::Sensor& c) {
  r.require(c.pixel_step >= 1 && c.pixel_step <= 16, "pixel_step", "in [1, 16]");
  r.require(std::isfinite(c.min_range_m) && c.min_range_m >= 0.0, "min_range_m", ">= 0");
  r.require(std::isfinite(c.max_range_m) && c.max_range_m > c.min_range_m && c.max_range_m <= 20.0,
            "max_range_m", "> min_range_m and <= 20");
}

template <typename V>
static void fields(V& v, MapConfig::SensorModel& c) {
  v.field("prob_hit", c.prob_hit);
  v.field("prob_miss", c.prob_miss);
  v.field("clamping_min", c.clamping_min);
  v.field("clamping_max", c.clamping_max);
  v.field("occupancy_threshold", c.occupancy_threshold);
}

static void check(ConfigReader& r, const MapConfig::SensorModel& c) {
  // OctoMap asserts a hit raises and a miss lowers the log-odds.
  r.require(in_open(c.prob_hit, 0.5, 1.0), "prob_hit", "in (0.5, 1)");
  r.require(in_open(c.prob_miss, 0.0, 0.5), "prob_miss", "in (0, 0.5)");
  r.require(in_open(c.clamping_min, 0.0, 0.5), "clamping_min", "in (0, 0.5)");
  r.require(in_open(c.clamping_max, 0.5, 1.0), "clamping_max", "in (0.5, 1)");
  r.require(in_open(c.occupancy_threshold, c.clamping_min, c.clamping_max), "occupancy_threshold",
            "between clamping_min and clamping_max");
}

template <typename V>
static void fields(V& v, MapConfig::Reintegration& c) {
  v.field("translation_m", c.translation_m);
  v.field("rotation_deg", c.rotation_deg);
}

static void check(ConfigReader& r, const MapConfig::Reintegration& c) {
  r.require(std::isfinite(c.translation_m) && c.translation_m >= 0.0, "translation_m", ">= 0");
  r.require(std::isfinite(c.rotation_deg) && c.rotation_deg >= 0.0 && c.rotation_deg <= 180.0,
            "rotation_deg", "in [0, 180]");
}

template <typename V>
static void fields(V& v, MapConfig::Limits& c) {
  v.field("max_points", c.max_points);
  v.field("max_ray_range_m", c.max_ray_range_m);
  v.field("max_region_extent_m", c.max_region_extent_m);
  v.field("max_box_centres", c.max_box_centres);
  v.field("max_grid_cells", c.max_grid_cells);
}

static void check(ConfigReader& r, const MapConfig::Limits& c) {
  r.require(c.max_points >= 1 && c.max_points <= 10'000'000, "max_points", "in [1, 1e7]");
  r.require(
      std::isfinite(c.max_ray_range_m) && c.max_ray_range_m > 0.0 && c.max_ray_range_m <= 300.0,
      "max_ray_range_m", "in (0, 300]");
  r.require(std::isfinite(c.max_region_extent_m) && c.max_region_extent_m > 0.0 &&
                c.max_region_extent_m <= 300.0,
            "max_region_extent_m", "in (0, 300]");
  r.require(c.max_box_centres <= 10'000'000, "max_box_centres", "<= 1e7");
  r.require(c.max_grid_cells >= 1 && c.max_grid_cells <= 100'000'000, "max_grid_cells",
            "in [1, 1e8]");
}

template <typename V>
static void fields(V& v, MapConfig::Worker& c) {
  v.field("queue_capacity", c.queue_capacity);
}

static void check(ConfigReader& r, const MapConfig::Worker& c) {
  r.require(c.queue_capacity >= 1 && c.queue_capacity <= 100'000, "queue_capacity",
            "in [1, 100000]");
}

template <typename V>
static void fields(V& v, MapConfig::Autosave& c) {
  v.field("path", c.path);
  v.field("period_s", c.period_s);
  v.field("resume_wait_s", c.resume_wait_s);
}

static void check(ConfigReader& r, const MapConfig::Autosave& c) {
  r.require(std::isfinite(c.period_s) && c.period_s >= 0.0, "period_s", ">= 0");
  r.require(std::isfinite(c.resume_wait_s) && c.resume_wait_s >= 0.0 && c.resume_wait_s <= 3600.0,
            "resume_wait_s", "0 .. 3600");
  r.require(c.path.empty() || ends_with(c.path, ".bt") || ends_with(c.path, ".ot"), "path",
            "empty or a .bt / .ot file");
  r.require(c.period_s == 0.0 || !c.path.empty(), "path", "set when period_s > 0");
}

template <typename V>
static void fields(V& v, MapConfig::Updates& c) {
  v.field("period_s", c.period_s);
  v.field("snapshot_every", c.snapshot_every);
}

static void check(ConfigReader& r, const MapConfig::Updates& c) {
  r.require(std::isfinite(c.period_s) && c.period_s >= 0.0 && c.period_s <= 3600.0, "period_s",
            "in [0, 3600]");
  // The writer's history holds 2 * snapshot_every samples, snapshots among
  // them: the bound keeps that memory sane.
  r.require(c.snapshot_every >= 1 && c.snapshot_every <= 1024, "snapshot_every", "in [1, 1024]");
}

Result<MapConfig> MapConfig::from_yaml(const YAML::Node& root) {
  std::vector<std::string> errors;
  MapConfig c;
  ConfigReader r(root, "", &errors);
  r.read("frame_id", c.frame_id);
  r.require(!c.frame_id.empty(), "frame_id", "a non-empty name");
  load_checked_section(r, "tree", c.tree);
  load_checked_section(r, "sensor", c.sensor);
  load_checked_section(r, "sensor_model", c.sensor_model);
  load_checked_section(r, "reintegration", c.reintegration);
  load_checked_section(r, "limits", c.limits);
  load_checked_section(r, "worker", c.worker);
  load_checked_section(r, "autosave", c.autosave);
  load_checked_section(r, "updates", c.updates);
  r.reject_unknown_keys();
  if (Status s = config_status(errors); !s) return Result<MapConfig>::failure(s.error());
  return c;
}

Result<MapConfig> MapConfig::load(const std::string& path) {
  return load_config_file<MapConfig>(path);
}

std::string MapConfig::to_yaml() const {
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "frame_id" << YAML::Value << frame_id;
  emit_section(e, "tree", tree);
  emit_section(e, "sensor", sensor);
  emit_section(e, "sensor_model", sensor_model);
  emit_section(e, "reintegration", reintegration);
  emit_section(e, "limits", limits);
  emit_section(e, "worker", worker);
  emit_section(e, "autosave", autosave);
  emit_section(e, "updates", updates);
  e << YAML::EndMap;
  return e.c_str();
}

}  // namespace rgbd::map

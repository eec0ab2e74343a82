#include "clients/viewer/viewer_config.hpp"

#include <cmath>
#include <vector>

#include "common/config.hpp"

namespace rgbd::viewer {

// One field list per section serves loading and printing, so the shipped
// file, the loader and to_yaml() cannot disagree on a key.
template <typename Visitor>
static void fields(Visitor& v, ViewerConfig::Http& c) {
  v.field("bind_address", c.bind_address);
  v.field("port", c.port);
  v.field("web_root", c.web_root);
}
template <typename Visitor>
static void fields(Visitor& v, ViewerConfig::Dds& c) {
  v.field("xml", c.xml);
  v.field("profile", c.profile);
  v.field("domain", c.domain);
  v.field("keyframe_history", c.keyframe_history);
  v.field("batch_ms", c.batch_ms);
}
template <typename Visitor>
static void fields(Visitor& v, ViewerConfig::Cloud& c) {
  v.field("pixel_step", c.pixel_step);
  v.field("max_range_m", c.max_range_m);
}
template <typename Visitor>
static void fields(Visitor& v, ViewerConfig::Browsers& c) {
  v.field("max_queue_mb", c.max_queue_mb);
  v.field("counters_period_s", c.counters_period_s);
  v.field("max_poses", c.max_poses);
}

template <typename Visitor>
static void fields(Visitor& v, ViewerConfig::Foxglove& c) {
  v.field("enabled", c.enabled);
  v.field("path", c.path);
  v.field("max_queue_mb", c.max_queue_mb);
  v.field("flush_period_s", c.flush_period_s);
}

namespace {

void check(const ViewerConfig& c, std::vector<std::string>& errors) {
  auto require = [&](bool ok, const std::string& what) {
    if (!ok) errors.push_back(what);
  };
  require(!c.name.empty(), "name must not be empty");
  require(c.http.port >= 0 && c.http.port <= 65535, "http.port must be 0..65535");
  require(!c.http.bind_address.empty(), "http.bind_address must not be empty");
  require(c.dds.domain <= 232, "dds.domain must be 0..232");
  require(!c.dds.profile.empty(), "dds.profile must not be empty");
  require(c.dds.keyframe_history >= 1, "dds.keyframe_history must be >= 1");
  require(c.dds.batch_ms >= 1 && c.dds.batch_ms <= 1000, "dds.batch_ms must be 1..1000");
  require(c.cloud.pixel_step >= 1 && c.cloud.pixel_step <= 64, "cloud.pixel_step must be 1..64");
  require(std::isfinite(c.cloud.max_range_m) && c.cloud.max_range_m > 0.0,
          "cloud.max_range_m must be > 0");
  require(c.browsers.max_queue_mb >= 1 && c.browsers.max_queue_mb <= 4096,
          "browsers.max_queue_mb must be 1..4096");
  require(std::isfinite(c.browsers.counters_period_s) && c.browsers.counters_period_s > 0.0,
          "browsers.counters_period_s must be > 0");
  require(c.browsers.max_poses >= 1, "browsers.max_poses must be >= 1");
  require(c.foxglove.path.size() >= 2 && c.foxglove.path.front() == '/' &&
              c.foxglove.path != "/ws" && c.foxglove.path.find_first_of("?# ") == std::string::npos,
          "foxglove.path must start with '/', differ from /ws and hold no '?', '#' or space");
  require(c.foxglove.max_queue_mb >= 1 && c.foxglove.max_queue_mb <= 4096,
          "foxglove.max_queue_mb must be 1..4096");
  require(std::isfinite(c.foxglove.flush_period_s) && c.foxglove.flush_period_s > 0.0,
          "foxglove.flush_period_s must be > 0");
}

}  // namespace

Result<ViewerConfig> ViewerConfig::from_yaml(const YAML::Node& root) {
  std::vector<std::string> errors;
  ViewerConfig config;
  ConfigReader r(root, "", &errors);
  r.field("name", config.name);
  read_section(r, "http", config.http);
  read_section(r, "dds", config.dds);
  read_section(r, "cloud", config.cloud);
  read_section(r, "browsers", config.browsers);
  read_section(r, "foxglove", config.foxglove);
  r.reject_unknown_keys();
  if (errors.empty()) check(config, errors);
  if (Status s = config_status(errors); !s) return Result<ViewerConfig>::failure(s.error());
  return config;
}

Result<ViewerConfig> ViewerConfig::load(const std::string& path) {
  return load_config_file<ViewerConfig>(path);
}

Status ViewerConfig::validate() const {
  std::vector<std::string> errors;
  check(*this, errors);
  return config_status(errors);
}

std::string ViewerConfig::to_yaml() const {
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "name" << YAML::Value << name;
  emit_section(e, "http", http);
  emit_section(e, "dds", dds);
  emit_section(e, "cloud", cloud);
  emit_section(e, "browsers", browsers);
  emit_section(e, "foxglove", foxglove);
  e << YAML::EndMap;
  return e.c_str();
}

std::string ViewerConfig::web_root_path() const {
  return http.web_root.empty() ? std::string(RGBD_DEFAULT_WEB_ROOT) : http.web_root;
}

std::string ViewerConfig::dds_xml_path() const {
  return dds.xml.empty() ? std::string(RGBD_DEFAULT_DDS_XML) : dds.xml;
}

}  // namespace rgbd::viewer

#pragma once

#include <cstdint>
#include <string>

#include <yaml-cpp/yaml.h>

#include "common/result.hpp"

namespace rgbd::viewer {

// Every setting of slam_viewer. The defaults are the built-in configuration;
// deploy/config/slam_viewer.yaml lists them (a test keeps the two equal).
struct ViewerConfig {
  std::string name = "slam_viewer";  // shown in the page; tells several viewers apart

  struct Http {
    std::string bind_address = "127.0.0.1";  // 0.0.0.0 to serve other machines
    int port = 8080;                         // 0: any free port (logged)
    std::string web_root;  // "" = the repository's clients/viewer/web (set at build time)
  } http;

  struct Dds {
    std::string xml;  // "" = the repository's deploy/dds/one_host.xml
    std::string profile = "rgbd_one_host";
    uint32_t domain = 0;
    int keyframe_history = 4096;  // as the SLAM server keeps
    // The viewer takes what DDS delivered at most once per this period (one
    // wake-up and one send to the browsers per batch, not per sample).
    int batch_ms = 40;
  } dds;

  struct Cloud {
    // Every n-th pixel and row of a keyframe: 80x60 points at VGA. Taken from
    // the SLAM server's keyframe previews (every 4th pixel by default): a
    // step that is not a multiple of the preview's is rounded up to one.
    int pixel_step = 8;
    double max_range_m = 4.0;  // farther points are left out
  } cloud;

  struct Browsers {
    int max_queue_mb = 16;           // a browser further behind gets a fresh snapshot
    double counters_period_s = 1.0;  // `counters` message period
    uint64_t max_poses = 200000;     // trajectory kept for late browsers (~2 h at 30 Hz)
  } browsers;

  struct Foxglove {
    bool enabled = true;
    std::string path = "/foxglove";  // WebSocket path on the HTTP port
    int max_queue_mb = 16;           // a client further behind is dropped to the latest state
    double flush_period_s = 0.5;     // trajectory and voxel messages, at most this often
  } foxglove;

  static Result<ViewerConfig> load(const std::string& path);
  static Result<ViewerConfig> from_yaml(const YAML::Node& root);
  Status validate() const;
  std::string to_yaml() const;

  std::string web_root_path() const;
  std::string dds_xml_path() const;
};

}  // namespace rgbd::viewer

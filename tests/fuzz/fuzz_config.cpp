// libFuzzer target for the YAML configuration loaders: the input is a
// config file's bytes, parsed as load_yaml_file does (YAML errors are the
// loaders' failures) and handed to every config's from_yaml: the agent's
// (sensor_agent/agent_config), the SLAM server's (slam_server/core/
// slam_config), the map server's (map_server/core/map_config) and the
// viewer's (clients/viewer/viewer_config); and as a camera file to
// load_camera (common/camera).
//
// Properties: no loader crashes or throws, whatever the YAML holds (wrong
// types, nested keys, aliases, huge numbers); a refusal has a reason; a
// config that loads prints (to_yaml) a YAML that loads again to the same
// config, for the configs whose to_yaml is meant to be read back.

#include <cstddef>
#include <cstdint>
#include <string>

#include <yaml-cpp/yaml.h>

#include "clients/viewer/viewer_config.hpp"
#include "common/camera.hpp"
#include "common/logging.hpp"
#include "map_server/core/map_config.hpp"
#include "sensor_agent/agent_config.hpp"
#include "slam_server/core/slam_config.hpp"
#include "tests/fuzz/fuzz_util.hpp"

namespace {

// Loads, and for a loaded config checks that its printout loads to the same printout.
template <typename Config>
void check_config(const YAML::Node& root, bool round_trip) {
  auto config = Config::from_yaml(root);
  if (!config) {
    RGBD_FUZZ_CHECK(!config.error().empty(), "a refusal without a reason");
    return;
  }
  const std::string printed = config->to_yaml();
  if (!round_trip) return;
  YAML::Node again_root;
  try {
    again_root = YAML::Load(printed);
  } catch (const YAML::Exception& e) {
    rgbd::fuzz::fail("to_yaml() is not YAML", printed + "\n" + e.what());
  }
  auto again = Config::from_yaml(again_root);
  RGBD_FUZZ_CHECK(again.ok(), "to_yaml() does not load again:\n" + printed + "\n" + again.error());
  RGBD_FUZZ_CHECK(again->to_yaml() == printed, printed + "\nthen\n" + again->to_yaml());
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  rgbd::set_log_level("off");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static rgbd::fuzz::MemFile file("fuzz_config.yaml");
  const std::string text(reinterpret_cast<const char*>(data), size);

  // The camera loader reads the file itself (load_yaml_file).
  auto camera = rgbd::load_camera(file.write(data, size));
  if (camera) {
    RGBD_FUZZ_CHECK(camera->validate().ok(), "load_camera returned an invalid camera");
  } else {
    RGBD_FUZZ_CHECK(!camera.error().empty(), "a refusal without a reason");
  }

  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception&) {
    return 0;  // load_yaml_file's failure: the loaders never see it
  }
  check_config<rgbd::agent::AgentConfig>(root, true);
  check_config<rgbd::slam::SlamConfig>(root, false);  // to_yaml is a log line for the back-end
  check_config<rgbd::map::MapConfig>(root, true);
  check_config<rgbd::viewer::ViewerConfig>(root, true);
  return 0;
}

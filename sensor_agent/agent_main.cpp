// sensor_agent: reads RGB-D frames (OpenNI2 device or .oni file, TUM folder,
// recording, synthetic scene), compresses them (JPEG colour, lossless depth)
// and publishes them on rgbd/frames over Fast DDS, paced by the stamps, by
// the consumer's acks, or as fast as possible. Exit codes: 0 done, 1 runtime
// failure, 2 bad arguments or configuration, 3 the source cannot be opened.
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "common/allocator_tuning.hpp"
#include "common/logging.hpp"
#include "common/timing.hpp"
#include "sensor_agent/agent_config.hpp"
#include "sensor_agent/agent_runner.hpp"
#include "sensor_agent/dds_link.hpp"
#include "sensor_agent/frame_producer.hpp"
#include "sensor_agent/recording/recording.hpp"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitRuntime = 1;
constexpr int kExitUsage = 2;
constexpr int kExitSource = 3;

std::atomic<bool> g_stop{false};

void on_signal(int) {
  g_stop.store(true);
}

void install_signal_handlers() {
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  // No SA_RESTART: a blocking call returns early and the loop sees the flag.
  action.sa_flags = 0;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

}  // namespace

int main(int argc, char** argv) {
  rgbd::keep_frame_buffers_in_heap();
  using rgbd::agent::AgentConfig;
  CLI::App app{
      "sensor_agent: read RGB-D frames, compress them (JPEG colour, lossless depth) and publish "
      "them on rgbd/frames over Fast DDS"};
  // Command-line values override the configuration file only when given, so
  // each option binds to a scratch value and is applied after loading.
  AgentConfig cli;
  std::string config_path;
  std::string log_level = "info";
  bool print_config = false;
  app.add_option("--config", config_path, "YAML configuration (deploy/config/sensor_agent.yaml)");
  auto* o_source =
      app.add_option("--source", cli.source,
                     "openni2 | oni:FILE | tum:DIR | recording:FILE | synthetic:SCENE (desk, "
                     "rotation, messor_tripod95, messor_tripod45, messor_crawl); default " +
                         cli.source);
  auto* o_camera = app.add_option("--camera", cli.camera,
                                  "intrinsics: auto (the source's own), a preset or a YAML file");
  auto* o_camera_id = app.add_option("--camera-id", cli.camera_id,
                                     "camera id in the frames (default: from source)");
  auto* o_pace =
      app.add_option("--pace", cli.pace,
                     "recorded (stamp rate) | reliable (consumer acks) | max; default " + cli.pace);
  auto* o_qos = app.add_option("--qos", cli.qos,
                               "rgbd/frames QoS: auto (live for a device, else replay) | live | "
                               "replay");
  auto* o_codec = app.add_option("--depth-codec", cli.depth_codec,
                                 "png16 | zstd | rvl; default " + cli.depth_codec);
  auto* o_quality =
      app.add_option("--jpeg-quality", cli.jpeg_quality, "colour JPEG quality 1..100");
  auto* o_record = app.add_option("--record", cli.record, "write what is sent to this recording");
  auto* o_robot = app.add_option("--robot", cli.robot,
                                 "robot description sent with the frames (deploy/config/robots/"
                                 "*.yaml); default: the TUM folder's robot.yaml, the synthetic "
                                 "walking scene's mounting");
  auto* o_max = app.add_option("--max-frames", cli.max_frames, "stop after N frames (0 = all)");
  auto* o_start = app.add_option("--start-frame", cli.start_frame,
                                 "skip the source's first N frames (resume a replay)");
  auto* o_loop = app.add_flag("--loop", cli.loop, "start the source again at its end");
  auto* o_frames = app.add_option("--frames", cli.synthetic.frames, "synthetic: frames per pass");
  auto* o_seed = app.add_option("--seed", cli.synthetic.seed, "synthetic: scene seed");
  auto* o_window =
      app.add_option("--ack-window", cli.ack_window, "reliable pace: frames in flight at most");
  auto* o_ack_timeout =
      app.add_option("--ack-timeout", cli.ack_timeout_s,
                     "reliable pace: seconds without ack progress before failing");
  auto* o_match = app.add_option("--match-timeout", cli.match_timeout_s,
                                 "replay: seconds to wait for a subscriber (0 = do not wait)");
  auto* o_domain =
      app.add_option("--domain", cli.dds.domain, "DDS domain id")->check(CLI::Range(0, 232));
  auto* o_xml =
      app.add_option("--dds-xml", cli.dds.xml, "Fast DDS XML profiles (default one_host.xml)");
  auto* o_profile = app.add_option("--dds-profile", cli.dds.profile, "participant profile");
  // Not in the YAML configuration: a lossy link is for tests, never a deployment.
  double test_loss = 0.0;
  auto* o_test_loss =
      app.add_option("--dds-test-loss", test_loss,
                     "FOR TESTS ONLY: drop this percentage (0..100) of the DDS datagrams of user "
                     "data, acks and heartbeats (Fast DDS's lossy test UDP transport replaces the "
                     "profile's transports, no SHM)")
          ->check(CLI::Range(0.0, 100.0));
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")
      ->capture_default_str();
  app.add_flag("--print-config", print_config, "print the effective configuration and exit");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitUsage;
  }
  if (!rgbd::set_log_level(log_level)) {
    std::cerr << "sensor_agent: unknown log level '" << log_level << "'\n";
    return kExitUsage;
  }
  auto logger = rgbd::get_logger("agent");

  auto loaded = AgentConfig::load(config_path);
  if (!loaded) {
    std::cerr << "sensor_agent: " << loaded.error() << "\n";
    return kExitUsage;
  }
  AgentConfig config = *loaded;
  const auto given = [](const CLI::Option* o) { return o->count() > 0; };
  if (given(o_source)) config.source = cli.source;
  if (given(o_camera)) config.camera = cli.camera;
  if (given(o_camera_id)) config.camera_id = cli.camera_id;
  if (given(o_pace)) config.pace = cli.pace;
  if (given(o_qos)) config.qos = cli.qos;
  if (given(o_codec)) config.depth_codec = cli.depth_codec;
  if (given(o_quality)) config.jpeg_quality = cli.jpeg_quality;
  if (given(o_record)) config.record = cli.record;
  if (given(o_robot)) config.robot = cli.robot;
  if (given(o_max)) config.max_frames = cli.max_frames;
  if (given(o_start)) config.start_frame = cli.start_frame;
  if (given(o_loop)) config.loop = cli.loop;
  if (given(o_frames)) config.synthetic.frames = cli.synthetic.frames;
  if (given(o_seed)) config.synthetic.seed = cli.synthetic.seed;
  if (given(o_window)) config.ack_window = cli.ack_window;
  if (given(o_ack_timeout)) config.ack_timeout_s = cli.ack_timeout_s;
  if (given(o_match)) config.match_timeout_s = cli.match_timeout_s;
  if (given(o_domain)) config.dds.domain = cli.dds.domain;
  if (given(o_xml)) config.dds.xml = cli.dds.xml;
  if (given(o_profile)) config.dds.profile = cli.dds.profile;
  if (rgbd::Status valid = config.validate(); !valid) {
    std::cerr << "sensor_agent: " << valid.error() << "\n";
    return kExitUsage;
  }
  if (print_config) {
    std::cout << config.to_yaml() << "\n";
    return kExitOk;
  }

  auto producer = rgbd::agent::open_producer(config);
  if (!producer) {
    std::cerr << "sensor_agent: cannot open source '" << config.source << "': " << producer.error()
              << "\n";
    return kExitSource;
  }
  logger->info("source: {}", (*producer)->describe());

  // Before DDS: a bad --record path fails without touching the network.
  std::unique_ptr<rgbd::agent::RecordingWriter> recording;
  if (!config.record.empty()) {
    rgbd::agent::RecordingInfo info;
    info.camera_id = (*producer)->camera_id();
    info.source = config.source;
    info.created_unix_ns = rgbd::unix_time_ns();
    auto writer = rgbd::agent::RecordingWriter::create(config.record, info);
    if (!writer) {
      std::cerr << "sensor_agent: cannot create the recording '" << config.record
                << "': " << writer.error() << "\n";
      return kExitRuntime;
    }
    recording = std::move(writer.value());
    logger->info("recording what is sent to '{}'", config.record);
  }

  install_signal_handlers();
  rgbd::agent::DdsLinkOptions link_options;
  link_options.xml = config.dds_xml_path();
  link_options.profile = config.dds.profile;
  link_options.domain = config.dds.domain;
  link_options.replay = config.effective_qos() == rgbd::agent::QosChoice::kReplay;
  // Every pace reads the consumer's acks: reliable pace is paced by them, the
  // others count the frames no consumer acknowledged (a dead server, loss).
  link_options.acks = true;
  if (given(o_test_loss)) link_options.test_loss_percent = test_loss;
  // A window wider than the writer's history would block on the history, not on the acks.
  link_options.replay_depth = std::max(link_options.replay_depth, config.ack_window + 1);
  auto link = rgbd::agent::create_dds_link(link_options);
  if (!link) {
    std::cerr << "sensor_agent: " << link.error() << "\n";
    return kExitRuntime;
  }
  const auto runner_options = rgbd::agent::AgentRunner::options_from(config);
  logger->info("publishing: {}; pace {}", (*link)->describe(),
               rgbd::agent::to_string(runner_options.pace));

  rgbd::agent::AgentRunner runner(runner_options, **producer, **link, recording.get(), &g_stop);
  const rgbd::Status result = runner.run();
  std::fputs(runner.summary().c_str(), stdout);
  std::fflush(stdout);
  if (!result) {
    std::cerr << "sensor_agent: " << result.error() << "\n";
    return kExitRuntime;
  }
  return kExitOk;
}

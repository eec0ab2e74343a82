// slam_server: the PUT RGB-D SLAM server. On DDS (--dds) it takes the
// agent's frames and publishes poses, keyframes, the graph and status; offline
// it reads a TUM folder or the built-in synthetic scene directly. Either way
// it writes the TUM trajectory at the end of the stream or on SIGINT/SIGTERM.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "common/allocator_tuning.hpp"
#include "common/file_io.hpp"
#include "common/logging.hpp"
#include "common/robot_description.hpp"
#include "common/sim/synthetic_source.hpp"
#include "common/sources/prefetching_source.hpp"
#include "common/sources/tum_folder_source.hpp"
#include "common/tum_io.hpp"
#include "slam_server/core/slam_pipeline.hpp"
#include "slam_server/dds/slam_node.hpp"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop = true;
}

struct Options {
  std::string dataset;
  std::string trajectory = "trajectory.txt";
  std::string config;
  std::string camera = "auto";
  std::string log_level = "info";
  std::string frontend_trajectory;
  std::string frame_stats;
  size_t max_frames = 0;
  size_t synthetic_frames = 300;
  uint32_t synthetic_seed = 1;
  bool dds = false;
  rgbd::slam::SlamNodeOptions node;
  std::string frames_qos = "replay";
  std::string robot;  // robot description; empty: the dataset's robot.yaml, else hand-held
};

// The robot description: --robot, else the dataset folder's robot.yaml, else
// a hand-held camera.
rgbd::Result<rgbd::RobotDescription> resolve_robot(const Options& options) {
  using R = rgbd::Result<rgbd::RobotDescription>;
  auto log = rgbd::get_logger("slam_server");
  if (!options.robot.empty()) {
    auto robot = rgbd::RobotDescription::load(options.robot);
    if (robot) log->info("robot: '{}' from {}", robot->name, options.robot);
    return robot;
  }
  if (!options.dataset.empty()) {
    auto found = rgbd::find_robot_description(options.dataset);
    if (!found) return R::failure(found.error());
    if (found->has_value()) {
      log->info("robot: '{}' from the dataset's {}", (*found)->name, rgbd::kRobotDescriptionFile);
      return std::move(**found);
    }
  }
  log->info(
      "robot: a hand-held camera (no robot description): map frame from an accelerometer "
      "if the source has one, else the first camera frame");
  return rgbd::RobotDescription{};
}

std::unique_ptr<rgbd::FrameSource> open_source(const Options& options, std::string* error) {
  if (!options.dataset.empty()) {
    rgbd::TumFolderSource::Options tum;
    tum.camera_preset = options.camera;
    auto source = rgbd::TumFolderSource::open(options.dataset, tum);
    if (!source) {
      *error = source.error();
      return nullptr;
    }
    return std::move(*source);
  }
  rgbd::SyntheticSource::Options synthetic;
  synthetic.scene = "desk";
  synthetic.frames = options.synthetic_frames;
  synthetic.seed = options.synthetic_seed;
  synthetic.noise = 0.001;
  auto source = rgbd::SyntheticSource::open(synthetic);
  if (!source) {
    *error = source.error();
    return nullptr;
  }
  // Written beside the trajectory so slam_eval can score the run.
  const std::string groundtruth = options.trajectory + ".groundtruth.txt";
  if (auto written = rgbd::write_trajectory(groundtruth, (*source)->groundtruth(),
                                            "ground truth of the synthetic 'desk' scene");
      !written) {
    *error = written.error();
    return nullptr;
  }
  rgbd::get_logger("slam_server")->info("synthetic ground truth written to {}", groundtruth);
  return std::move(*source);
}

}  // namespace

void print_summary(const rgbd::slam::SlamPipeline& pipeline, uint64_t bad_frames, double front_s,
                   double total_s) {
  const auto c = pipeline.counters();
  const auto b = pipeline.backend_stats();
  std::fprintf(stderr, "\nper-stage timing (front-end thread):\n%s",
               pipeline.frontend_timings().summary().c_str());
  std::fprintf(stderr,
               "back-end: %llu solves, %.1f ms total, last %.1f ms; graph %llu keyframes, %llu "
               "features, %llu measurements, %llu pose edges\n",
               static_cast<unsigned long long>(b.solves), b.total_solve_ms, b.last_solve_ms,
               static_cast<unsigned long long>(b.keyframes),
               static_cast<unsigned long long>(b.features),
               static_cast<unsigned long long>(b.measurements),
               static_cast<unsigned long long>(b.pose_constraints));
  std::fprintf(
      stderr,
      "frames %llu (bad, skipped: %llu): tracking %llu, vo-only %llu, map-only %llu, "
      "lost %llu, vo failures %llu, relocalized %llu; keyframes %llu (refused %llu, revisits "
      "instead %llu, deferred as blurred %llu, loops closed %llu); blurred frames %llu\n",
      static_cast<unsigned long long>(c.frames), static_cast<unsigned long long>(bad_frames),
      static_cast<unsigned long long>(c.tracking), static_cast<unsigned long long>(c.vo_only),
      static_cast<unsigned long long>(c.map_only), static_cast<unsigned long long>(c.lost),
      static_cast<unsigned long long>(c.vo_failures),
      static_cast<unsigned long long>(c.relocalizations),
      static_cast<unsigned long long>(c.keyframes),
      static_cast<unsigned long long>(c.rejected_keyframes),
      static_cast<unsigned long long>(c.revisits),
      static_cast<unsigned long long>(c.deferred_keyframes),
      static_cast<unsigned long long>(c.loop_closures), static_cast<unsigned long long>(c.blurred));
  std::fprintf(stderr,
               "re-anchoring (sharp frames with few map matches): %llu moved, %llu kept their "
               "pose\n",
               static_cast<unsigned long long>(c.reanchored),
               static_cast<unsigned long long>(c.reanchor_refused));
  const rgbd::slam::MapFrame& frame = pipeline.map_frame();
  std::fprintf(stderr,
               "map frame '%s': gravity from %s%s; frames whose accelerometer contradicted the "
               "mounting: %llu\n",
               frame.robot().map_frame.c_str(), frame.gravity_source(),
               frame.settled() ? " (settled)" : "",
               static_cast<unsigned long long>(c.gravity_refused));
  std::fprintf(stderr, "dense alignment: %llu frames refined, %llu refused (feature pose kept)\n",
               static_cast<unsigned long long>(c.dense_refined),
               static_cast<unsigned long long>(c.dense_refused));
  const auto l = pipeline.loop_stats();
  std::fprintf(
      stderr,
      "loop closer: %llu keyframes, %llu queries, %llu candidates verified, "
      "%llu loops closed (%llu refused), %llu queries waited for a loop's solve, "
      "queue max %llu\n%s",
      static_cast<unsigned long long>(l.keyframes), static_cast<unsigned long long>(l.queries),
      static_cast<unsigned long long>(l.verifications), static_cast<unsigned long long>(l.loops),
      static_cast<unsigned long long>(l.refused_loops), static_cast<unsigned long long>(l.waits),
      static_cast<unsigned long long>(l.queue_max), pipeline.loop_timings().summary().c_str());
  std::fprintf(stderr,
               "throughput: %.1f frames/s (front-end loop %.2f s, with final solve %.2f s)\n",
               c.frames / front_s, front_s, total_s);
}

int write_outputs(const Options& options, const rgbd::slam::SlamPipeline& pipeline,
                  const std::string& origin) {
  const rgbd::Trajectory trajectory = pipeline.map_trajectory();
  if (auto written =
          rgbd::write_trajectory(options.trajectory, trajectory,
                                 origin + ", " + std::to_string(trajectory.size()) + " poses");
      !written) {
    std::fprintf(stderr, "slam_server: %s\n", written.error().c_str());
    return 1;
  }
  if (!options.frontend_trajectory.empty()) {
    rgbd::Trajectory raw;
    for (const auto& r : pipeline.frame_results())
      raw.push_back({r.stamp_ns, pipeline.map_frame().T_map_camera(r.T_world_cam)});
    if (auto written = rgbd::write_trajectory(options.frontend_trajectory, raw); !written)
      rgbd::get_logger("slam_server")->warn("{}", written.error());
  }
  if (!options.frame_stats.empty()) {
    std::string csv =
        "seq,stamp_s,status,tracks,vo_inliers,map_matches,guided_matches,keyframe,sharpness,"
        "blurred\n";
    char stamp[32];
    for (const auto& r : pipeline.frame_results()) {
      // Fixed microseconds: TUM stamps are ~1e9 s, %g would drop the fraction.
      std::snprintf(stamp, sizeof(stamp), "%.6f", static_cast<double>(r.stamp_ns) * 1e-9);
      csv += std::to_string(r.sequence) + "," + stamp + "," + rgbd::slam::to_string(r.status) +
             "," + std::to_string(r.tracks) + "," + std::to_string(r.vo_inliers) + "," +
             std::to_string(r.map_matches) + "," + std::to_string(r.guided_matches) + "," +
             (r.is_keyframe ? "1" : "0") + ",";
      char sharpness[32];
      std::snprintf(sharpness, sizeof(sharpness), "%.1f", r.sharpness);
      csv += std::string(sharpness) + "," + (r.blurred ? "1" : "0") + "\n";
    }
    if (auto written = rgbd::write_file_atomically(options.frame_stats, csv); !written)
      rgbd::get_logger("slam_server")->warn("{}", written.error());
  }
  const rgbd::slam::MapFrame& frame = pipeline.map_frame();
  const Eigen::Vector3d up_in_world = frame.T_map_world().inverse().linear().col(2);
  rgbd::get_logger("slam_server")
      ->info(
          "trajectory: {} poses written to {}, the camera in the '{}' frame (gravity from {}; "
          "its up in the first camera frame: {:.4f} {:.4f} {:.4f})",
          trajectory.size(), options.trajectory, frame.robot().map_frame, frame.gravity_source(),
          up_in_world.x(), up_in_world.y(), up_in_world.z());
  return 0;
}

int run_dds(const Options& options, const rgbd::slam::SlamConfig& config) {
  auto log = rgbd::get_logger("slam_server");
  auto node = rgbd::slam::SlamNode::create(options.node, config);
  if (!node) {
    std::fprintf(stderr, "slam_server: DDS: %s\n", node.error().c_str());
    return 1;
  }
  const auto start = std::chrono::steady_clock::now();
  const rgbd::Status ran = (*node)->run(g_stop);
  const double total_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const rgbd::ProcessStatusRecord status = (*node)->status();
  const rgbd::slam::SlamNodeCounters c = (*node)->counters();
  std::fprintf(stderr, "\nper-stage timing (node thread):\n%s",
               (*node)->timings().summary().c_str());
  std::string reasons;
  for (const auto& [reason, count] : status.rejected)
    reasons += " " + reason + "=" + std::to_string(count);
  std::fprintf(stderr,
               "DDS: %llu frames received, %llu rejected%s%s, %llu missing (sequence gaps), "
               "%llu dropped; published %llu poses, %llu keyframes, %llu graphs; end of stream "
               "%s (%llu frames announced)\n",
               static_cast<unsigned long long>(c.received),
               static_cast<unsigned long long>(status.rejected_total()), reasons.empty() ? "" : ":",
               reasons.c_str(), static_cast<unsigned long long>(c.missing),
               static_cast<unsigned long long>(c.dropped),
               static_cast<unsigned long long>(c.poses_published),
               static_cast<unsigned long long>(c.keyframes_published),
               static_cast<unsigned long long>(c.graphs_published),
               c.end_of_stream ? "received" : "not received",
               static_cast<unsigned long long>(c.expected_frames));
  // The last record published on slam/status, for scripts.
  std::fprintf(stderr, "DDS slam/status: frames_in=%llu frames_out=%llu dropped=%llu\n",
               static_cast<unsigned long long>(status.frames_in),
               static_cast<unsigned long long>(status.frames_out),
               static_cast<unsigned long long>(status.dropped));
  std::fprintf(stderr, "DDS streams: %llu agent stream(s), %llu lost without an end of stream\n",
               static_cast<unsigned long long>(
                   status.events.count("streams") ? status.events.at("streams") : 0),
               static_cast<unsigned long long>(
                   status.events.count("agent_lost") ? status.events.at("agent_lost") : 0));
  if (!ran) {
    // Stopped (systemctl stop, Ctrl-C) before any stream came: nothing to write, not a failure.
    if (g_stop) {
      log->warn("stopped before any frame was accepted: no trajectory written");
      return 0;
    }
    std::fprintf(stderr, "slam_server: %s\n", ran.error().c_str());
    return 1;
  }
  print_summary(*(*node)->pipeline(), status.rejected_total(), total_s, total_s);
  if (g_stop) log->warn("interrupted: trajectory holds the frames processed so far");
  return write_outputs(options, *(*node)->pipeline(), "slam_server over DDS");
}

int main(int argc, char** argv) {
  rgbd::keep_frame_buffers_in_heap();
  Options options;
  CLI::App app{
      "slam_server (offline): PUT RGB-D SLAM on a TUM RGB-D folder, or on the synthetic "
      "'desk' scene when no --dataset is given; writes a TUM trajectory with a pose for "
      "every frame."};
  app.add_option("--dataset", options.dataset, "TUM RGB-D folder (rgb.txt, depth.txt, images)");
  app.add_option("--trajectory", options.trajectory, "output trajectory, TUM format")
      ->capture_default_str();
  app.add_option("--config", options.config, "YAML configuration (deploy/config/slam_server.yaml)");
  app.add_option(
         "--camera", options.camera,
         "camera: auto (from the folder name), a preset (freiburg1, freiburg2, freiburg3, kinect, "
         "synthetic) or a YAML camera file")
      ->capture_default_str();
  app.add_option("--robot", options.robot,
                 "robot description (deploy/config/robots/*.yaml: the camera's mounting, gravity); "
                 "default: the dataset folder's robot.yaml, else a hand-held camera");
  app.add_option("--frontend-trajectory", options.frontend_trajectory,
                 "also write the front-end's poses as estimated at the time (diagnosis)");
  app.add_option("--frame-stats", options.frame_stats,
                 "also write per-frame front-end counts as CSV (seq,stamp_s,status,tracks,"
                 "vo_inliers,map_matches,guided_matches,keyframe,sharpness,blurred), for slam_eval "
                 "--frame-stats");
  app.add_option("--max-frames", options.max_frames, "stop after this many frames (0: all)");
  app.add_option("--synthetic-frames", options.synthetic_frames,
                 "frames of the synthetic scene without --dataset")
      ->capture_default_str();
  app.add_option("--log-level", options.log_level, "trace, debug, info, warn, error")
      ->capture_default_str();
  auto* dds = app.add_flag("--dds", options.dds,
                           "take frames from the sensor agent over DDS instead of a folder");
  options.node.dds_xml = RGBD_DEFAULT_DDS_XML;
  app.add_option("--domain", options.node.domain, "DDS domain id")
      ->needs(dds)
      ->capture_default_str();
  app.add_option("--dds-xml", options.node.dds_xml, "Fast DDS XML profiles (deploy/dds/*.xml)")
      ->needs(dds)
      ->capture_default_str();
  app.add_option("--dds-profile", options.node.dds_profile, "participant profile in --dds-xml")
      ->needs(dds)
      ->capture_default_str();
  app.add_option("--frames-qos", options.frames_qos,
                 "replay: reliable, nothing lost (dataset replay); live: best-effort (camera); "
                 "must match the agent's")
      ->check(CLI::IsMember({"replay", "live"}))
      ->needs(dds)
      ->capture_default_str();
  app.add_option("--idle-timeout", options.node.idle_timeout_s,
                 "stop when no frame came for this many seconds (0: wait for the end of stream)")
      ->needs(dds)
      ->capture_default_str();
  app.add_option("--keyframe-history", options.node.keyframe_history,
                 "keyframes kept for late-joining map servers and viewers")
      ->needs(dds)
      ->capture_default_str();
  app.add_option("--preview-step", options.node.preview_step,
                 "slam/keyframe_previews: every n-th pixel of every n-th row of each keyframe, "
                 "for viewers")
      ->check(CLI::Range(1, 64))
      ->needs(dds)
      ->capture_default_str();
  app.add_option("--status-period", options.node.status_period_s, "seconds between status samples")
      ->needs(dds)
      ->capture_default_str();
  double test_loss = 0.0;
  auto* o_test_loss =
      app.add_option("--dds-test-loss", test_loss,
                     "FOR TESTS ONLY: drop this percentage (0..100) of the DDS datagrams of user "
                     "data, acks and heartbeats (Fast DDS's lossy test UDP transport replaces the "
                     "profile's transports, no SHM)")
          ->check(CLI::Range(0.0, 100.0))
          ->needs(dds);
  CLI11_PARSE(app, argc, argv);
  options.node.live_frames = options.frames_qos == "live";
  if (o_test_loss->count() > 0) options.node.dds_test_loss_percent = test_loss;
  if (options.dds && (!options.dataset.empty() || options.max_frames)) {
    std::fprintf(stderr,
                 "slam_server: --dds takes frames from DDS: no --dataset or --max-frames\n");
    return 2;
  }

  if (!rgbd::set_log_level(options.log_level)) {
    std::fprintf(stderr, "slam_server: unknown log level '%s'\n", options.log_level.c_str());
    return 2;
  }
  auto log = rgbd::get_logger("slam_server");

  auto config = rgbd::slam::SlamConfig::load(options.config);
  if (!config) {
    std::fprintf(stderr, "slam_server: %s\n", config.error().c_str());
    return 2;
  }
  // Over DDS without --robot, the agent's description (sent with its frames) wins.
  if (!options.dds || !options.robot.empty()) {
    auto robot = resolve_robot(options);
    if (!robot) {
      std::fprintf(stderr, "slam_server: %s\n", robot.error().c_str());
      return 2;
    }
    options.node.robot = *robot;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  if (options.dds) return run_dds(options, *config);

  std::string error;
  auto inner = open_source(options, &error);
  if (!inner) {
    std::fprintf(stderr, "slam_server: %s\n", error.c_str());
    return 2;
  }
  const rgbd::CameraIntrinsics camera = inner->camera();
  if (auto valid = camera.validate(); !valid) {
    std::fprintf(stderr, "slam_server: %s\n", valid.error().c_str());
    return 2;
  }
  log->info("input: {}", inner->describe());
  log->info("camera: {}x{} fx {} fy {} cx {} cy {}{}", camera.width, camera.height, camera.fx,
            camera.fy, camera.cx, camera.cy, camera.has_distortion() ? " (distorted)" : "");
  log->debug("configuration:\n{}", config->to_yaml());
  const std::optional<size_t> total = inner->size_hint();
  rgbd::PrefetchingSource source(std::move(inner), 8);

  // Per-frame results only when they are written out (a bounded dataset).
  const bool keep_results = !options.frontend_trajectory.empty() || !options.frame_stats.empty();
  rgbd::slam::SlamPipeline pipeline(*config, camera, keep_results,
                                    options.node.robot.value_or(rgbd::RobotDescription{}));
  uint64_t bad_frames = 0;
  const auto start = std::chrono::steady_clock::now();
  auto last_report = start;
  while (!g_stop) {
    if (options.max_frames && pipeline.counters().frames >= options.max_frames) break;
    rgbd::SourceItem item = source.next();
    if (item.kind == rgbd::SourceItem::Kind::kEnd) break;
    if (item.kind == rgbd::SourceItem::Kind::kBadFrame) {
      ++bad_frames;
      log->warn("skipped a bad frame: {}", item.error);
      continue;
    }
    const auto result = pipeline.process(item.frame);
    if (!pipeline.map_frame_status()) {
      std::fprintf(stderr, "slam_server: frame %llu refused: %s\n",
                   static_cast<unsigned long long>(result.sequence),
                   pipeline.map_frame_status().error().c_str());
      return 2;
    }
    if (result.status == rgbd::slam::TrackingStatus::kLost)
      log->warn("frame {} lost: {}", result.sequence, result.failure);
    const auto now = std::chrono::steady_clock::now();
    if (now - last_report > std::chrono::seconds(2)) {
      const double s = std::chrono::duration<double>(now - start).count();
      log->info("frame {}{}: {:.1f} frames/s, {} keyframes, {} tracks, {} map matches",
                pipeline.counters().frames, total ? "/" + std::to_string(*total) : std::string(),
                pipeline.counters().frames / s, pipeline.counters().keyframes, result.tracks,
                result.map_matches);
      last_report = now;
    }
  }
  if (g_stop) log->warn("interrupted: finishing with the frames processed so far");
  const double front_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const rgbd::Status finished = pipeline.finish();
  if (!finished) log->warn("final optimization: {}", finished.error());
  const double total_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  print_summary(pipeline, bad_frames, front_s, total_s);
  if (int rc = write_outputs(options, pipeline, "slam_server offline"); rc != 0) return rc;
  return pipeline.counters().frames > 0 ? 0 : 1;
}

// Throughput of the offline SLAM on a TUM folder, per stage, on this machine.
// Three measurements, each repeated (median reported):
//   decode   : reading + PNG decoding of every frame (the source alone)
//   slam     : the pipeline on frames already in memory (front-end on this
//              thread, back-end in its own), up to the last frame processed,
//              then the final optimisation separately
//   offline  : what `slam_server --dataset` does: prefetching source + pipeline
// Usage: slam_throughput_benchmark [--dataset DIR] [--repetitions N]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/logging.hpp"
#include "common/sources/prefetching_source.hpp"
#include "common/sources/tum_folder_source.hpp"
#include "slam_server/core/slam_pipeline.hpp"

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  std::string dataset = std::string(RGBD_SOURCE_DIR) + "/../shared/data/rgbd_dataset_freiburg1_xyz";
  std::string config_path = std::string(RGBD_SOURCE_DIR) + "/deploy/config/slam_server.yaml";
  int repetitions = 3;
  CLI::App app{"Frames per second of the offline SLAM run, per stage."};
  app.add_option("--dataset", dataset, "TUM RGB-D folder")->capture_default_str();
  app.add_option("--config", config_path, "SLAM configuration")->capture_default_str();
  app.add_option("--repetitions", repetitions, "runs of each measurement")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  rgbd::set_log_level("warn");

  auto config = rgbd::slam::SlamConfig::load(config_path);
  if (!config) {
    std::fprintf(stderr, "benchmark: %s\n", config.error().c_str());
    return 2;
  }

  // decode
  std::vector<rgbd::RgbdFrame> frames;
  std::vector<double> decode_fps;
  rgbd::CameraIntrinsics camera;
  for (int r = 0; r < repetitions; ++r) {
    auto source = rgbd::TumFolderSource::open(dataset);
    if (!source) {
      std::fprintf(stderr, "benchmark: %s\n", source.error().c_str());
      return 2;
    }
    camera = (*source)->camera();
    frames.clear();
    const auto start = Clock::now();
    for (;;) {
      rgbd::SourceItem item = (*source)->next();
      if (item.kind == rgbd::SourceItem::Kind::kEnd) break;
      if (item.kind == rgbd::SourceItem::Kind::kFrame) frames.push_back(std::move(item.frame));
    }
    decode_fps.push_back(frames.size() / seconds_since(start));
  }

  // slam on frames in memory
  std::vector<double> slam_fps, final_ms;
  std::map<std::string, rgbd::StageTimings::Stats> stages;
  rgbd::slam::BackendStats backend;
  for (int r = 0; r < repetitions; ++r) {
    rgbd::slam::SlamPipeline pipeline(*config, camera);
    const auto start = Clock::now();
    for (const rgbd::RgbdFrame& frame : frames) pipeline.process(frame);
    slam_fps.push_back(frames.size() / seconds_since(start));
    const auto finish_start = Clock::now();
    if (const rgbd::Status finished = pipeline.finish(); !finished)
      std::fprintf(stderr, "slam_throughput_benchmark: final solve: %s\n",
                   finished.error().c_str());
    final_ms.push_back(seconds_since(finish_start) * 1e3);
    if (r == repetitions - 1) {
      stages = pipeline.frontend_timings().snapshot();
      backend = pipeline.backend_stats();
    }
  }

  // offline: prefetching source + pipeline, final solve included
  std::vector<double> offline_fps;
  for (int r = 0; r < repetitions; ++r) {
    auto inner = rgbd::TumFolderSource::open(dataset);
    rgbd::PrefetchingSource source(std::move(*inner), 8);
    rgbd::slam::SlamPipeline pipeline(*config, camera);
    const auto start = Clock::now();
    size_t n = 0;
    for (;;) {
      rgbd::SourceItem item = source.next();
      if (item.kind == rgbd::SourceItem::Kind::kEnd) break;
      if (item.kind != rgbd::SourceItem::Kind::kFrame) continue;
      pipeline.process(item.frame);
      ++n;
    }
    if (const rgbd::Status finished = pipeline.finish(); !finished)
      std::fprintf(stderr, "slam_throughput_benchmark: final solve: %s\n",
                   finished.error().c_str());
    offline_fps.push_back(n / seconds_since(start));
  }

  std::printf("dataset: %s (%zu frames), %d repetitions, medians\n", dataset.c_str(), frames.size(),
              repetitions);
  std::printf("decode (read + PNG, colour and depth in parallel):%7.1f frames/s\n",
              median(decode_fps));
  std::printf("slam, frames in memory (to last frame):   %7.1f frames/s\n", median(slam_fps));
  std::printf("slam final optimisation:                  %7.1f ms\n", median(final_ms));
  std::printf("offline run (prefetch + slam + final):    %7.1f frames/s\n", median(offline_fps));
  std::printf("\nfront-end stages (last in-memory run), ms per call and per frame:\n");
  std::printf("%-24s %8s %10s %12s\n", "stage", "calls", "mean ms", "ms/frame");
  for (const auto& [name, s] : stages)
    std::printf("%-24s %8ld %10.3f %12.3f\n", name.c_str(), s.count, s.mean_ms(),
                s.total_ms / frames.size());
  std::printf(
      "back-end (last run): %llu solves, %.1f ms solving in total (own thread), %llu "
      "keyframes, %llu features, %llu measurements\n",
      static_cast<unsigned long long>(backend.solves), backend.total_solve_ms,
      static_cast<unsigned long long>(backend.keyframes),
      static_cast<unsigned long long>(backend.features),
      static_cast<unsigned long long>(backend.measurements));
  return 0;
}

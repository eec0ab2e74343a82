// synth_rgbd: renders a synthetic scene into a TUM RGB-D folder (rgb/, depth/,
// rgb.txt, depth.txt, groundtruth.txt) that every TUM tool and the SLAM
// server's offline mode read.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "common/file_io.hpp"
#include "common/sim/synthetic_source.hpp"
#include "common/sources/tum_folder_writer.hpp"

namespace {

// The options of the command line; returns --frames (unset: the scene's own
// length).
CLI::Option* add_options(CLI::App& app, rgbd::SyntheticSource::Options& options,
                         std::string& out_dir, bool& quiet) {
  std::string scenes;
  for (const auto& name : rgbd::SyntheticSource::scene_names())
    scenes += (scenes.empty() ? "" : ", ") + name;
  app.add_option("--scene", options.scene, "scene and camera motion: " + scenes)
      ->required()
      ->check(CLI::IsMember(rgbd::SyntheticSource::scene_names()));
  auto* frames_option =
      app.add_option("--frames", options.frames,
                     "number of frames (30 Hz); default the scene's: 300, the walking scenes " +
                         std::to_string(rgbd::SyntheticSource::kWalkDefaultLaps) + " laps")
          ->check(CLI::Range(1, 1'000'000));
  app.add_option("--seed", options.seed, "seed of textures, motion phases and noise")->required();
  app.add_option("--out", out_dir, "output folder (created if missing)")->required();
  app.add_option("--noise", options.noise,
                 "depth noise sigma at 1 m in metres, growing with depth squared (0 = off)")
      ->check(CLI::Range(0.0, 0.05))
      ->capture_default_str();
  app.add_option("--blur", options.blur,
                 "fixed motion blur length in pixels (0 = off; the walking scenes: their gait "
                 "blur)")
      ->check(CLI::Range(0.0, 64.0))
      ->capture_default_str();
  app.add_option("--gait-blur", options.gait_blur,
                 "walking scenes: scale of the blur by the gait's motion over a 20 ms exposure "
                 "(0 = off)")
      ->check(CLI::Range(0.0, 4.0))
      ->capture_default_str();
  app.add_flag("--quiet", quiet, "no progress display");
  return frames_option;
}

// The walking scenes' gaits, from the code that moves them (the help's footer).
std::string walking_scenes_table() {
  std::string walks =
      "Walking scenes (Messor II hexapod, camera 0.40 m high on a 0.25 m mast, tilted down 20 "
      "deg, laps around a 1.4 m square on a 2 x 2 m mockup):\n"
      "  scene            gait    speed  step     bounce  pitch    roll     shake\n";
  for (const auto& name : rgbd::SyntheticSource::scene_names()) {
    auto path = rgbd::CameraPath::make(name, 1);
    if (!path || !path->gait()) continue;
    const rgbd::HexapodGait& g = *path->gait();
    char row[200];
    std::snprintf(row, sizeof row,
                  "  %-16s %-7s %.3f  %.2f Hz  %.1f mm  %.1f deg  %.1f deg  %.2f deg at %.0f Hz\n",
                  name.c_str(), g.name.c_str(), g.speed_mps, path->step_hz(), 1000.0 * g.bounce_m,
                  g.pitch_deg, g.roll_deg, g.vibration_deg, g.vibration_hz);
    walks += row;
  }
  return walks;
}

// Writes every frame of the source (progress on stderr unless quiet);
// counts them in done. Fails on a bad frame or a failed write.
rgbd::Status write_frames(rgbd::SyntheticSource& source, rgbd::TumFolderWriter& writer,
                          size_t frames, bool quiet, size_t& done) {
  for (;;) {
    rgbd::SourceItem item = source.next();
    if (item.kind == rgbd::SourceItem::Kind::kEnd) return rgbd::Status::success();
    if (item.kind == rgbd::SourceItem::Kind::kBadFrame) return rgbd::Status::failure(item.error);
    rgbd::Status s = writer.write(item.frame);
    if (!s) return s;
    ++done;
    if (quiet || !(done % 10 == 0 || done == frames)) continue;
    std::fprintf(stderr, "\r  frame %zu / %zu (%3.0f %%)", done, frames,
                 100.0 * static_cast<double>(done) / static_cast<double>(frames));
    std::fflush(stderr);
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Render a synthetic RGB-D scene into a TUM RGB-D folder"};
  rgbd::SyntheticSource::Options options;
  std::string out_dir;
  bool quiet = false;
  CLI::Option* frames_option = add_options(app, options, out_dir, quiet);
  app.footer(walking_scenes_table());
  CLI11_PARSE(app, argc, argv);
  if (frames_option->count() == 0)
    options.frames = rgbd::SyntheticSource::default_frames(options.scene);

  auto source = rgbd::SyntheticSource::open(options);
  if (!source) {
    std::cerr << "synth_rgbd: " << source.error() << "\n";
    return 2;
  }
  rgbd::TumFolderWriter::Options writer_options;
  writer_options.description =
      "synth_rgbd --scene " + options.scene + " --seed " + std::to_string(options.seed);
  auto writer = rgbd::TumFolderWriter::create(out_dir, writer_options);
  if (!writer) {
    std::cerr << "synth_rgbd: " << writer.error() << "\n";
    return 1;
  }
  if (!quiet) std::cerr << "synth_rgbd: " << (*source)->describe() << " -> " << out_dir << "\n";

  const auto start = std::chrono::steady_clock::now();
  size_t done = 0;
  rgbd::Status s = write_frames(**source, **writer, options.frames, quiet, done);
  if (s) s = (*writer)->finish((*source)->groundtruth());
  // The mounting beside the frames: slam_server --dataset maps the folder
  // in its gravity frame with no flags.
  if (const auto robot = rgbd::SyntheticSource::robot(options.scene); s && robot)
    s = rgbd::write_file_atomically(
        (std::filesystem::path(out_dir) / rgbd::kRobotDescriptionFile).string(),
        "# " + writer_options.description + ": the camera's mounting on the robot\n" +
            robot->to_yaml());
  if (!s) {
    std::cerr << "\nsynth_rgbd: " << s.error() << "\n";
    return 1;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!quiet)
    std::fprintf(stderr, "\nsynth_rgbd: wrote %zu frames to %s in %.1f s (%.1f ms per frame)\n",
                 done, out_dir.c_str(), seconds, 1000.0 * seconds / static_cast<double>(done));
  return 0;
}

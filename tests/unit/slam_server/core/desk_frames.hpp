#pragma once

// Two rendered frames of the synthetic desk scene and their true poses, for
// the stage tests that need images.
#include <memory>

#include "common/sim/synthetic_source.hpp"

namespace rgbd::slam::testing {

struct DeskFrames {
  std::unique_ptr<SyntheticSource> source;
  RgbdFrame first, second;
  Pose T_world_first = Pose::Identity(), T_world_second = Pose::Identity();
};

// Frames `first` and `second` of a 10-frame desk stream (seed 5); empty
// source (and the reason in *error) when rendering fails.
inline DeskFrames desk_frames(size_t first, size_t second, std::string* error) {
  SyntheticSource::Options options;
  options.scene = "desk";
  options.frames = 10;
  options.seed = 5;
  DeskFrames out;
  auto source = SyntheticSource::open(options);
  if (!source.ok()) {
    *error = source.error();
    return out;
  }
  auto a = (*source)->render_frame(first);
  auto b = (*source)->render_frame(second);
  if (!a.ok() || !b.ok()) {
    *error = a.ok() ? b.error() : a.error();
    return out;
  }
  out.first = std::move(*a);
  out.second = std::move(*b);
  out.T_world_first = (*source)->groundtruth()[first].T_world_cam;
  out.T_world_second = (*source)->groundtruth()[second].T_world_cam;
  out.source = std::move(*source);
  return out;
}

}  // namespace rgbd::slam::testing

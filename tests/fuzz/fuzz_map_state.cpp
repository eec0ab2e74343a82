// libFuzzer target for the map server's resume state (map_server --resume
// reads autosave.path + ".state"): detail::parse_resume_state on the input
// with a correct CRC-32 appended, so that mutations reach the header, the
// keyframe list and the embedded trees behind the checksum. The file is our
// own, but it lies on a disk a crash, a full disk or a user may have
// damaged.
//
// Properties: nothing crashes or throws; a refusal has a reason; an
// accepted state has a tree, strictly increasing keyframe ids and rigid
// poses, and writing it again gives a state that parses to the same
// keyframes and versions.

#include <cstddef>
#include <cstdint>
#include <string>

#include "map_server/core/map_files.hpp"
#include "map_server/core/tree_queries.hpp"
#include "tests/fuzz/fuzz_util.hpp"

namespace {

using rgbd::map::detail::ResumeState;

void check_accepted(const ResumeState& s) {
  RGBD_FUZZ_CHECK(s.tree != nullptr, "an accepted state without a tree");
  for (size_t i = 0; i < s.keyframes.size(); ++i) {
    RGBD_FUZZ_CHECK(i == 0 || s.keyframes[i].first > s.keyframes[i - 1].first, "keyframe order");
    const Eigen::Matrix3d R = s.keyframes[i].second.linear();
    RGBD_FUZZ_CHECK((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-5, "rigid pose");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const rgbd::map::MapConfig config;  // the defaults: 5 cm voxels
  std::string bytes(reinterpret_cast<const char*>(data), size);
  const uint32_t crc = rgbd::fuzz::crc32(data, size);
  bytes.append(reinterpret_cast<const char*>(&crc), sizeof(crc));

  auto state = rgbd::map::detail::parse_resume_state(bytes, config);
  if (!state) {
    RGBD_FUZZ_CHECK(!state.error().empty(), "a refusal without a reason");
    return 0;
  }
  check_accepted(*state);

  auto tree = rgbd::map::detail::serialize_tree(*state->tree, rgbd::MapFormat::kFull);
  RGBD_FUZZ_CHECK(tree.ok(), tree.ok() ? "" : tree.error());
  std::string base;
  if (state->base) {
    auto b = rgbd::map::detail::serialize_tree(*state->base, rgbd::MapFormat::kFull);
    RGBD_FUZZ_CHECK(b.ok(), b.ok() ? "" : b.error());
    base = *b;
  }
  const std::string again = rgbd::map::detail::serialize_resume_state(
      *tree, state->base ? &base : nullptr, state->keyframes, state->map_version,
      state->graph_version);
  auto reparsed = rgbd::map::detail::parse_resume_state(again, config);
  RGBD_FUZZ_CHECK(reparsed.ok(), reparsed.ok() ? "" : reparsed.error());
  RGBD_FUZZ_CHECK(reparsed->keyframes.size() == state->keyframes.size(), "keyframe count");
  for (size_t i = 0; i < state->keyframes.size(); ++i)
    RGBD_FUZZ_CHECK(
        reparsed->keyframes[i].first == state->keyframes[i].first &&
            reparsed->keyframes[i].second.matrix() == state->keyframes[i].second.matrix(),
        "keyframe " + std::to_string(i));
  RGBD_FUZZ_CHECK(reparsed->map_version == state->map_version &&
                      reparsed->graph_version == state->graph_version,
                  "versions");
  RGBD_FUZZ_CHECK((reparsed->base != nullptr) == (state->base != nullptr), "base");
  return 0;
}

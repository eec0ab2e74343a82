// libFuzzer target for map/updates as a viewer receives them: a sequence of
// CDR samples of rgbd_msg::MapUpdate, each deserialized by its PubSubType,
// converted by rgbd::dds::from_msg and applied in order to one VoxelMirror
// (what the viewer node does with every sample).
//
// Input: samples, each as [length: uint16 little-endian] [CDR bytes]; the
// last one may be shorter than its length says.
//
// Properties: nothing crashes or throws; the mirror always holds strictly
// ascending valid keys; after an applied update it holds occupied_total
// keys at the update's map version, and the change it reports turns the
// previous set into the new one (or, on a reset, is the new set).

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <iterator>
#include <string>
#include <vector>

#include "common/dds/map_messages.hpp"
#include "common/map_update.hpp"
#include "common/voxel_key.hpp"
#include "rgbd_msg/rgbd_mapPubSubTypes.h"
#include "tests/fuzz/fuzz_cdr.hpp"

namespace {

bool strictly_ascending_valid(const std::vector<uint64_t>& keys) {
  for (size_t i = 0; i < keys.size(); ++i) {
    if (!rgbd::voxel_key_valid(keys[i])) return false;
    if (i > 0 && keys[i] <= keys[i - 1]) return false;
  }
  return true;
}

void check_change(const std::vector<uint64_t>& before, const rgbd::VoxelMirror& mirror,
                  const rgbd::VoxelChange& change, const rgbd::MapUpdateRecord& record) {
  const std::vector<uint64_t>& after = mirror.voxels();
  RGBD_FUZZ_CHECK(strictly_ascending_valid(after), "mirror keys");
  if (change.outcome != rgbd::VoxelChange::kApplied) {
    RGBD_FUZZ_CHECK(after == before, "a refused or ignored update changed the mirror");
    RGBD_FUZZ_CHECK(!change.reason.empty(), "not applied without a reason");
    return;
  }
  RGBD_FUZZ_CHECK(mirror.in_sync(), "applied but out of sync");
  RGBD_FUZZ_CHECK(after.size() == record.occupied_total, std::to_string(after.size()));
  RGBD_FUZZ_CHECK(mirror.version() == record.map_version, "version");
  RGBD_FUZZ_CHECK(
      strictly_ascending_valid(change.added) && strictly_ascending_valid(change.removed),
      "change keys");
  if (change.reset) {
    RGBD_FUZZ_CHECK(change.added == after && change.removed.empty(), "reset change");
    return;
  }
  std::vector<uint64_t> kept;
  std::set_difference(before.begin(), before.end(), change.removed.begin(), change.removed.end(),
                      std::back_inserter(kept));
  RGBD_FUZZ_CHECK(kept.size() + change.removed.size() == before.size(), "removed unknown keys");
  std::vector<uint64_t> rebuilt;
  std::merge(kept.begin(), kept.end(), change.added.begin(), change.added.end(),
             std::back_inserter(rebuilt));
  RGBD_FUZZ_CHECK(rebuilt == after, "change does not turn the old set into the new one");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  rgbd::VoxelMirror mirror;
  size_t at = 0;
  while (at + 2 <= size) {
    const size_t length = std::min<size_t>(data[at] | size_t{data[at + 1]} << 8, size - at - 2);
    const uint8_t* sample = data + at + 2;
    at += 2 + length;
    rgbd_msg::MapUpdate msg;
    if (!rgbd::fuzz::deserialize<rgbd_msg::MapUpdatePubSubType>(sample, length, &msg)) continue;
    auto record = rgbd::dds::from_msg(msg);
    if (!record) continue;
    RGBD_FUZZ_CHECK(rgbd::validate(*record).ok(), "from_msg passed an invalid record");
    const std::vector<uint64_t> before = mirror.voxels();
    const rgbd::VoxelChange change = mirror.apply(*record);
    check_change(before, mirror, change, *record);
  }
  return 0;
}

// map/updates on the wire: exact round trips, and refusal of what a
// VoxelMirror could not use.

#include "common/dds/map_messages.hpp"

#include <gtest/gtest.h>

#include <limits>

#include "common/voxel_key.hpp"

namespace rgbd::dds {
namespace {

uint64_t key(uint16_t x, uint8_t depth = 16) {
  return pack_voxel_key({x, 32768, 65532, depth});
}

MapUpdateRecord sample_delta() {
  MapUpdateRecord r;
  r.sequence = 17;
  r.kind = MapUpdateKind::kDelta;
  r.from_map_version = 40;
  r.map_version = 43;
  r.graph_version = 6;
  r.resolution = 0.05;
  // Keys near the top of the contract's range (depth 16 = bit 52 set).
  r.added = {key(4, 14), key(0), key(65535)};  // coarser leaves sort first
  r.removed = {key(8, 15), key(12)};
  r.occupied_total = 1234;
  return r;
}

TEST(WireMapUpdates, RoundTripIsExact) {
  MapUpdateRecord snapshot = sample_delta();
  snapshot.kind = MapUpdateKind::kSnapshot;
  snapshot.removed.clear();
  snapshot.occupied_total = snapshot.added.size();
  for (const MapUpdateRecord& in : {sample_delta(), snapshot}) {
    const rgbd_msg::MapUpdate msg = to_msg(in);
    EXPECT_EQ(msg.kind(), in.kind == MapUpdateKind::kSnapshot ? rgbd_msg::MAP_UPDATE_SNAPSHOT
                                                              : rgbd_msg::MAP_UPDATE_DELTA);
    auto out = from_msg(msg);
    ASSERT_TRUE(out.ok()) << out.error();
    EXPECT_EQ(out->sequence, in.sequence);
    EXPECT_EQ(out->kind, in.kind);
    EXPECT_EQ(out->from_map_version, in.from_map_version);
    EXPECT_EQ(out->map_version, in.map_version);
    EXPECT_EQ(out->graph_version, in.graph_version);
    EXPECT_EQ(out->resolution, in.resolution);
    EXPECT_EQ(out->added, in.added);
    EXPECT_EQ(out->removed, in.removed);
    EXPECT_EQ(out->occupied_total, in.occupied_total);
  }
  // The payload is the keys: 8 bytes each, plus a fixed header.
  const rgbd_msg::MapUpdate msg = to_msg(sample_delta());
  const size_t bytes = rgbd_msg::MapUpdate::getCdrSerializedSize(msg);
  EXPECT_GE(bytes, 5u * 8u);
  EXPECT_LE(bytes, 5u * 8u + 96u);
}

TEST(WireMapUpdates, UnknownKindIsRefused) {
  rgbd_msg::MapUpdate msg = to_msg(sample_delta());
  msg.kind(static_cast<rgbd_msg::MapUpdateKind>(7));
  auto out = from_msg(msg);
  ASSERT_FALSE(out.ok());
  EXPECT_NE(out.error().find("kind"), std::string::npos) << out.error();
}

TEST(WireMapUpdates, MalformedUpdatesAreRefused) {
  auto refused = [](const rgbd_msg::MapUpdate& msg, const char* why) {
    auto out = from_msg(msg);
    EXPECT_FALSE(out.ok()) << why;
    if (!out.ok()) {
      EXPECT_NE(out.error().find("map update 17"), std::string::npos) << out.error();
    }
  };
  rgbd_msg::MapUpdate msg = to_msg(sample_delta());
  msg.resolution(std::numeric_limits<double>::quiet_NaN());
  refused(msg, "NaN resolution");
  msg = to_msg(sample_delta());
  msg.resolution(0.0);
  refused(msg, "zero resolution");
  msg = to_msg(sample_delta());
  msg.added({key(4), key(0)});
  refused(msg, "unsorted added");
  msg = to_msg(sample_delta());
  msg.removed({key(12), key(12)});
  refused(msg, "duplicate removed");
  msg = to_msg(sample_delta());
  msg.added({key(1, 15)});
  refused(msg, "low bits below the depth");
  msg = to_msg(sample_delta());
  msg.added({uint64_t{1} << 53});
  refused(msg, "beyond 2^53");
  msg = to_msg(sample_delta());
  msg.map_version(msg.from_map_version());
  refused(msg, "delta that does not go forward");
  msg = to_msg(sample_delta());
  msg.kind(rgbd_msg::MAP_UPDATE_SNAPSHOT);
  refused(msg, "snapshot with removed keys");
  msg.removed({});
  refused(msg, "snapshot whose total is not its size");
  msg.occupied_total(msg.added().size());
  EXPECT_TRUE(from_msg(msg).ok());
}

}  // namespace
}  // namespace rgbd::dds

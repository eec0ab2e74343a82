#include "common/dds/map_messages.hpp"

#include <string>
#include <utility>

namespace rgbd::dds {

namespace {

rgbd_msg::MapUpdateKind to_msg(MapUpdateKind kind) {
  return kind == MapUpdateKind::kSnapshot ? rgbd_msg::MAP_UPDATE_SNAPSHOT
                                          : rgbd_msg::MAP_UPDATE_DELTA;
}

Result<MapUpdateKind> from_msg(rgbd_msg::MapUpdateKind kind) {
  switch (kind) {
    case rgbd_msg::MAP_UPDATE_DELTA:
      return MapUpdateKind::kDelta;
    case rgbd_msg::MAP_UPDATE_SNAPSHOT:
      return MapUpdateKind::kSnapshot;
  }
  // Values appended to the contract later, or a corrupt sample.
  return Result<MapUpdateKind>::failure("unknown map update kind " +
                                        std::to_string(static_cast<int>(kind)));
}

}  // namespace

rgbd_msg::MapUpdate to_msg(const MapUpdateRecord& update) {
  rgbd_msg::MapUpdate msg;
  msg.update_seq(update.sequence);
  msg.kind(to_msg(update.kind));
  msg.from_map_version(update.from_map_version);
  msg.map_version(update.map_version);
  msg.graph_version(update.graph_version);
  msg.resolution(update.resolution);
  msg.added(update.added);
  msg.removed(update.removed);
  msg.occupied_total(update.occupied_total);
  return msg;
}

Result<MapUpdateRecord> from_msg(const rgbd_msg::MapUpdate& msg) {
  auto kind = from_msg(msg.kind());
  if (!kind) return Result<MapUpdateRecord>::failure(kind.error());
  MapUpdateRecord record;
  record.sequence = msg.update_seq();
  record.kind = *kind;
  record.from_map_version = msg.from_map_version();
  record.map_version = msg.map_version();
  record.graph_version = msg.graph_version();
  record.resolution = msg.resolution();
  record.added = msg.added();
  record.removed = msg.removed();
  record.occupied_total = msg.occupied_total();
  if (Status s = validate(record); !s) {
    return Result<MapUpdateRecord>::failure("map update " + std::to_string(record.sequence) + ": " +
                                            s.error());
  }
  return record;
}

}  // namespace rgbd::dds
